//! Your own environment: an `Env` and its `MakeEnv` recipe, trained with the library's loop.
//!
//! ```text
//! cargo run -p pgpe --example custom_env
//! ```
//!
//! A point mass in the plane starts at rest somewhere in [−1, 1]² and should be driven to
//! the origin: observation (position, velocity), action a force in [−1, 1]², reward −‖x‖²
//! per step, 30 steps per episode. PGPE trains a linear controller (2 × 4 weights) with
//! `Learner::start` + `train` + `SequentialEvaluator`; an observer of our own prints a line
//! every 500 generations. At the end, the same environment with its time limit switched
//! off (it never sets `truncated`) shows that `rollout` stops at `max_steps` anyway.

use pgpe::eval::{Episode, Scratch, rollout};
use pgpe::observe::{GenerationRecord, Progress};
use pgpe::prelude::*;
use rand::RngExt;

/// The environment: its spaces, its state and the length of an episode.
#[derive(Clone)]
struct PointMass {
    steps: u32,
    /// Whether `step` reports the time limit (`truncated`); `false` makes an environment
    /// whose episodes never end by themselves.
    ends: bool,
    t: u32,
    x: [f64; 2],
    v: [f64; 2],
    obs_space: BoxSpace,
    act_space: BoxSpace,
}

impl PointMass {
    fn new(steps: u32) -> Self {
        PointMass {
            steps,
            ends: true,
            t: 0,
            x: [0.0; 2],
            v: [0.0; 2],
            obs_space: BoxSpace::unbounded(4),
            act_space: BoxSpace::uniform(2, -1.0, 1.0),
        }
    }
}

impl Env for PointMass {
    fn observation_space(&self) -> &BoxSpace {
        &self.obs_space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.act_space
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) {
        // The start position comes from the episode's seed: an episode is reproducible.
        let mut rng = pgpe::rng::rng_from_seed(seed.unwrap_or(0));
        let mut uniform = || 2.0 * rng.random::<f64>() - 1.0; // in [−1, 1)
        (self.x, self.v, self.t) = ([uniform(), uniform()], [0.0; 2], 0);
        obs.copy_from_slice(&[self.x[0], self.x[1], 0.0, 0.0]);
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        let mut a = [action[0], action[1]];
        self.act_space.clip(&mut a); // an Env clips its actions itself
        for ((v, x), a) in self.v.iter_mut().zip(&mut self.x).zip(a) {
            *v += 0.1 * a;
            *x += 0.1 * *v;
        }
        self.t += 1;
        obs.copy_from_slice(&[self.x[0], self.x[1], self.v[0], self.v[1]]);
        Transition {
            reward: -(self.x[0].powi(2) + self.x[1].powi(2)),
            terminated: false,
            truncated: self.ends && self.t >= self.steps,
        }
    }
    fn max_steps(&self) -> u32 {
        self.steps
    }
}

/// The recipe: every evaluator (and every worker thread) makes its own environment.
impl MakeEnv for PointMass {
    fn make(&self) -> Result<Box<dyn Env>> {
        if self.steps == 0 {
            return Err(Error::invalid("steps", "must be at least 1"));
        }
        Ok(Box::new(self.clone()))
    }
    fn label(&self) -> String {
        "point_mass".into()
    }
}

/// An observer of our own: one line every `every` generations.
struct PrintEvery(u64);

impl Observer for PrintEvery {
    fn on_generation(&self, g: &GenerationRecord<'_>) {
        if g.generation.is_multiple_of(self.0) {
            let mean = g.returns.iter().sum::<f64>() / g.returns.len() as f64;
            let sigma = g.stats.mean_sigma.unwrap_or(f64::NAN);
            println!(
                "generation {:5}: episodes {:5}, mean return {mean:8.3}, mean σ {sigma:.3}",
                g.generation, g.episodes
            );
        }
    }
}

/// One episode of `params` (no exploration) on `env` from the start state of `seed`.
fn play(env: &mut PointMass, params: &[f64], seed: u64) -> Episode {
    let mut controller = PolicySpec::default().build(4, 2);
    let mut scratch = Scratch::for_env(env);
    rollout(
        env,
        controller.as_mut(),
        params,
        seed,
        None,
        &mut scratch,
        |_| (),
    )
}

fn main() -> Result<()> {
    let env = PointMass::new(30);
    let policy = PolicySpec::default(); // linear, no bias: a = W·(x, v), 8 parameters
    let mut evaluator = SequentialEvaluator::new(&env, &policy)?;
    // Run 0 with seed 3: μ_init, the strategy's draws and the episodes derive from it.
    let pgpe = StrategyConfig::default(); // the paper's PGPE
    let mut learner = Learner::start(&pgpe, ParamInit::Zeros, &policy, &env, Run::new(0, 3))?;
    let cfg = TrainConfig {
        episodes: 4000,
        ..TrainConfig::default()
    };
    // Two observers at once: ours, and a counter of episodes (a progress bar's source).
    let progress = Progress::new(|_| ());
    let observers = (PrintEvery(500), &progress);
    let history = train(&mut learner, &mut evaluator, &cfg, &observers)?;
    assert_eq!(progress.episodes(), history.episodes);

    // The trained controller against no force at all, on 100 fresh start states.
    let mut test_env = PointMass::new(30);
    let mut mean = |params: &[f64]| {
        (0..100)
            .map(|k| play(&mut test_env, params, 10_000 + k).ret)
            .sum::<f64>()
            / 100.0
    };
    let (untrained, trained) = (mean(&[0.0; 8]), mean(&history.final_center));
    println!("mean return on 100 fresh episodes: no force {untrained:.3}, trained {trained:.3}");
    assert!(
        trained > 0.5 * untrained,
        "the cost did not halve: {trained} vs {untrained}"
    );

    // `rollout` ends every episode at `max_steps`, even when the environment never does.
    let mut endless = PointMass {
        ends: false,
        ..PointMass::new(7)
    };
    let episode = play(&mut endless, &history.final_center, 1);
    println!(
        "an episode that never ends by itself stopped after {} steps",
        episode.steps
    );
    assert_eq!(episode.steps, endless.max_steps());
    Ok(())
}
