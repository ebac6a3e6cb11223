//! # Evaluation: returns from parameter vectors
//!
//! [`fresh`] plays one parameter vector without exploration on many fresh episodes (what
//! `pgpe eval` reports).
//!
//! [`rollout`] plays one episode; an [`Evaluator`] plays one episode per candidate of a
//! [`Population`], each with its own episode seed, and writes the returns in order.
//! Because every episode resets its environment with its own seed and its policy state,
//! a return depends only on (candidate, seed): the sequential and the parallel
//! evaluators give bitwise-identical results for any thread count.
//!
//! A population with [`ActionNoise`] (REINFORCE, eNAC) is played with [`Explore`]
//! through [`Evaluator::evaluate_scored`], which also writes each
//! episode's score row Σ_t ∇ log π(a_t|s_t) with respect to (θ, σ)
//! ([`crate::strategy::explore`] has the equations). The noise of an episode is drawn
//! from `derive_seed(seed, ActionNoise, 0)` of its episode seed, so scores too are
//! independent of the thread count.

pub mod fresh;
mod parallel;

pub use fresh::{Evaluation, evaluate_fresh};
pub use parallel::RayonEvaluator;

use rand::RngExt;

use crate::env::{Env, MakeEnv, Metric};
use crate::policy::{Policy, PolicySpec};
use crate::rng::{Rng, Stream, derive_seed, rng_from_seed, standard_normal};
use crate::strategy::{ActionNoise, Population, Unperturbed};
use crate::{Error, Result};

/// Buffers one episode needs (observation, action, and for an explored episode the
/// controller output and the action gradient); reused across episodes.
#[derive(Clone, Debug)]
pub struct Scratch {
    obs: Vec<f64>,
    action: Vec<f64>,
    mean: Vec<f64>,
    d_action: Vec<f64>,
    /// The noise of the last perturbed step (`unperturbed = "hold"`).
    held: Vec<f64>,
}

impl Scratch {
    /// Buffers for an environment.
    pub fn for_env<E: Env + ?Sized>(env: &E) -> Self {
        let act_dim = env.action_space().dim();
        Scratch {
            obs: vec![0.0; env.observation_space().dim()],
            action: vec![0.0; act_dim],
            mean: vec![0.0; act_dim],
            d_action: vec![0.0; act_dim],
            held: vec![0.0; act_dim],
        }
    }
}

/// Checks that a population's noise fits the environment of `scratch` and that the score
/// buffer has one row per candidate.
fn check_noise(
    pop: &Population,
    noise: &ActionNoise,
    scratch: &Scratch,
    scores: usize,
) -> Result<()> {
    if noise.std.len() != scratch.action.len() {
        return Err(Error::invalid(
            "strategy",
            format!(
                "the action noise has {} dimensions but the environment has {} actions",
                noise.std.len(),
                scratch.action.len()
            ),
        ));
    }
    check_scores(pop, scores)
}

/// Checks that `scores` values are one score row per candidate of `pop` (none without
/// action noise): [`Error::ScoreMismatch`] otherwise. For evaluators of other crates.
pub fn check_scores(pop: &Population, scores: usize) -> Result<()> {
    let row = pop.score_dim();
    let expected = if pop.action_noise().is_some() {
        pop.len() * row
    } else {
        0
    };
    if scores != expected {
        return Err(Error::ScoreMismatch {
            expected,
            got: scores,
            row,
        });
    }
    Ok(())
}

/// One episode and what it gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode {
    /// The undiscounted sum of rewards.
    pub ret: f64,
    /// Steps taken.
    pub steps: u32,
}

/// What an episode explores with, for the action-space strategies: the population's
/// [`ActionNoise`] and the row its score is written to (length P + A).
pub struct Explore<'a> {
    /// The noise every step is perturbed with (with probability `noise.prob`).
    pub noise: &'a ActionNoise,
    /// The episode's score Σ_t ∇ log π(a_t|s_t) with respect to (θ, σ) (overwritten).
    pub score: &'a mut [f64],
}

/// Plays one episode of `params` on `env`, the one episode loop of the library: reset the
/// policy and the environment (with `seed`), then observe → act → step until the
/// environment says terminated or truncated, or [`Env::max_steps`] steps have been played
/// (an environment that never ends its episodes still stops there). The return is the
/// plain sum of rewards (NaN and infinities pass through; the caller checks).
///
/// `watch` sees the environment after the reset and after every step (pictures of an
/// episode record it; training passes `|_| ()`, which compiles to nothing).
///
/// With `explore` (REINFORCE, eNAC), at each step with probability `noise.prob` (always
/// when it is 1, without a draw) the action is a = μ + n, n_j ~ N(0, `noise.std[j]`²), and
/// the step's score is added to `explore.score`: (∂μ/∂θ)ᵀ (a − μ)/σ² into the first P
/// entries (through [`Policy::backprop`]), ((a_j − μ_j)² − σ_j²)/σ_j³ into the last A.
/// Unperturbed steps play a = μ (with `unperturbed = "hold"`: a = μ + the last perturbed
/// step's noise, zero before the first) and add nothing. The draws come from
/// `derive_seed(seed, ActionNoise, 0)`. No allocation.
pub fn rollout<E: Env + ?Sized>(
    env: &mut E,
    policy: &mut dyn Policy,
    params: &[f64],
    seed: u64,
    explore: Option<Explore<'_>>,
    scratch: &mut Scratch,
    mut watch: impl FnMut(&E),
) -> Episode {
    let mut explore = explore.map(|x| {
        debug_assert_eq!(x.score.len(), params.len() + x.noise.std.len());
        x.score.fill(0.0);
        scratch.held.fill(0.0);
        let rng = rng_from_seed(derive_seed(seed, Stream::ActionNoise, 0));
        (x, rng)
    });
    policy.reset();
    env.reset(Some(seed), &mut scratch.obs);
    watch(env);
    let limit = env.max_steps();
    let mut ret = 0.0;
    let mut steps = 0;
    loop {
        match explore.as_mut() {
            None => policy.act(params, &scratch.obs, &mut scratch.action),
            Some((x, rng)) => explore_step(policy, params, x, rng, scratch),
        }
        let t = env.step(&scratch.action, &mut scratch.obs);
        ret += t.reward;
        steps += 1;
        watch(env);
        if t.done() || steps >= limit {
            return Episode { ret, steps };
        }
    }
}

/// The action of one step of an explored episode (see [`rollout`]), its score added.
fn explore_step(
    policy: &mut dyn Policy,
    params: &[f64],
    x: &mut Explore<'_>,
    rng: &mut Rng,
    scratch: &mut Scratch,
) {
    policy.act(params, &scratch.obs, &mut scratch.mean);
    let noise = x.noise;
    if noise.prob >= 1.0 || rng.random::<f64>() < noise.prob {
        let (score_theta, score_sigma) = x.score.split_at_mut(params.len());
        let dims = noise.std.iter().zip(score_sigma.iter_mut());
        let bufs = scratch.action.iter_mut().zip(&scratch.mean);
        let outs = scratch.d_action.iter_mut().zip(scratch.held.iter_mut());
        for ((&sigma, ds), ((a, mu), (da, held))) in dims.zip(bufs.zip(outs)) {
            let n = sigma * standard_normal(rng);
            *a = mu + n;
            *held = n;
            *da = n / (sigma * sigma);
            *ds += (n * n - sigma * sigma) / (sigma * sigma * sigma);
        }
        policy.backprop(
            params,
            &scratch.obs,
            &scratch.mean,
            &scratch.d_action,
            score_theta,
        );
    } else {
        match noise.unperturbed {
            Unperturbed::Mean => scratch.action.copy_from_slice(&scratch.mean),
            Unperturbed::Hold => {
                let bufs = scratch.mean.iter().zip(&scratch.held);
                for (a, (mu, n)) in scratch.action.iter_mut().zip(bufs) {
                    *a = mu + n;
                }
            }
        }
    }
}

/// Evaluates whole populations.
pub trait Evaluator: Send {
    /// Plays candidate `i` with episode seed `seeds[i]` and writes its return to
    /// `returns[i]`. `seeds` and `returns` have one entry per candidate.
    fn evaluate(&mut self, pop: &Population, seeds: &[u64], returns: &mut [f64]) -> Result<()>;
    /// [`evaluate`](Evaluator::evaluate) for populations that may carry
    /// [`ActionNoise`]: then candidate `i` is played with [`Explore`] and its
    /// score written to row `i` of `scores` (`pop.len() ×` [`Population::score_dim`],
    /// row-major); without noise `scores` is empty and this is `evaluate`. The default
    /// rejects noisy populations.
    fn evaluate_scored(
        &mut self,
        pop: &Population,
        seeds: &[u64],
        returns: &mut [f64],
        scores: &mut [f64],
    ) -> Result<()> {
        let _ = scores;
        if pop.action_noise().is_some() {
            return Err(Error::invalid(
                "strategy",
                "this evaluator cannot play action noise (REINFORCE, eNAC)",
            ));
        }
        self.evaluate(pop, seeds, returns)
    }
}

/// One environment, one policy and their buffers: what plays the episodes of one thread.
pub(crate) struct Worker {
    env: Box<dyn Env>,
    policy: Box<dyn Policy>,
    scratch: Scratch,
    /// The candidate of a streamed population, generated here.
    params: Vec<f64>,
}

impl Worker {
    /// A worker for the environments of `make` and the controller `spec`.
    pub(crate) fn new(make: &dyn MakeEnv, spec: &PolicySpec) -> Result<Self> {
        let env = make.make()?;
        let policy = spec.build(env.observation_space().dim(), env.action_space().dim());
        let scratch = Scratch::for_env(env.as_ref());
        Ok(Worker {
            env,
            policy,
            scratch,
            params: Vec::new(),
        })
    }

    /// Checks that `noise` fits this worker's environment and `scores` has a row per
    /// candidate.
    pub(crate) fn check(&self, pop: &Population, noise: &ActionNoise, scores: usize) -> Result<()> {
        check_noise(pop, noise, &self.scratch, scores)
    }

    /// The return of candidate `i` of `pop` (materialised, or streamed and then written
    /// into the worker's own buffer) in the episode of `seed`, with `noise` (writing the
    /// score row) when there is some.
    pub(crate) fn play(
        &mut self,
        pop: &Population,
        i: usize,
        seed: u64,
        noise: Option<&ActionNoise>,
        score: &mut [f64],
    ) -> f64 {
        let mut buf = std::mem::take(&mut self.params);
        let ret = self
            .episode(pop.candidate(i, &mut buf), seed, noise, score)
            .ret;
        self.params = buf;
        ret
    }

    /// The episode of `seed` played by `params` without exploration, and the metrics the
    /// environment reports of it.
    pub(crate) fn play_fresh(&mut self, params: &[f64], seed: u64) -> (Episode, Vec<Metric>) {
        let episode = self.episode(params, seed, None, &mut []);
        (episode, self.env.episode_metrics())
    }

    /// The one call of [`rollout`] of a worker.
    fn episode(
        &mut self,
        params: &[f64],
        seed: u64,
        noise: Option<&ActionNoise>,
        score: &mut [f64],
    ) -> Episode {
        let (env, policy) = (self.env.as_mut(), self.policy.as_mut());
        let explore = noise.map(|noise| Explore { noise, score });
        rollout(
            env,
            policy,
            params,
            seed,
            explore,
            &mut self.scratch,
            |_| (),
        )
    }
}

/// Makes the evaluator each run plays a stage with: [`Local`] (the run's own thread)
/// unless the caller sends the episodes elsewhere (another machine, a message queue).
/// Whatever it makes must give the returns a [`SequentialEvaluator`] gives for the same
/// population and seeds, so where the episodes play never changes a result.
pub trait MakeEvaluator<E: ?Sized>: Sync {
    /// The evaluator of `run` for environments of `env` with the controller `policy`.
    fn make_evaluator(
        &self,
        env: &E,
        policy: &PolicySpec,
        run: crate::run::Run,
    ) -> Result<Box<dyn Evaluator>>;
}

/// Every run plays its episodes on its own thread ([`SequentialEvaluator`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Local;

impl<E: MakeEnv> MakeEvaluator<E> for Local {
    fn make_evaluator(
        &self,
        env: &E,
        policy: &PolicySpec,
        _run: crate::run::Run,
    ) -> Result<Box<dyn Evaluator>> {
        Ok(Box::new(SequentialEvaluator::new(env, policy)?))
    }
}

/// One environment and one policy, candidates in order on the calling thread.
pub struct SequentialEvaluator {
    worker: Worker,
}

impl SequentialEvaluator {
    /// An evaluator for the environments of `make` and the controller `spec`; fails if
    /// `make` cannot make an environment.
    pub fn new(make: &dyn MakeEnv, spec: &PolicySpec) -> Result<Self> {
        Ok(SequentialEvaluator {
            worker: Worker::new(make, spec)?,
        })
    }
}

impl Evaluator for SequentialEvaluator {
    fn evaluate(&mut self, pop: &Population, seeds: &[u64], returns: &mut [f64]) -> Result<()> {
        self.evaluate_scored(pop, seeds, returns, &mut [])
    }

    fn evaluate_scored(
        &mut self,
        pop: &Population,
        seeds: &[u64],
        returns: &mut [f64],
        scores: &mut [f64],
    ) -> Result<()> {
        debug_assert_eq!(pop.len(), seeds.len());
        let noise = pop.action_noise();
        if let Some(noise) = noise {
            self.worker.check(pop, noise, scores.len())?;
        }
        let width = pop.score_dim();
        for (i, (&seed, r)) in seeds.iter().zip(returns.iter_mut()).enumerate() {
            let score = match noise {
                Some(_) => &mut scores[i * width..(i + 1) * width],
                None => &mut [],
            };
            *r = self.worker.play(pop, i, seed, noise, score);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{BoxSpace, Transition};

    /// An environment that never ends its episodes and counts what it is shown.
    struct Endless {
        space: BoxSpace,
        steps: u32,
    }

    impl Env for Endless {
        fn observation_space(&self) -> &BoxSpace {
            &self.space
        }
        fn action_space(&self) -> &BoxSpace {
            &self.space
        }
        fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) {
            self.steps = 0;
            obs[0] = 1.0;
        }
        fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
            self.steps += 1;
            obs[0] = 1.0;
            Transition {
                reward: action[0],
                terminated: false,
                truncated: false,
            }
        }
        fn max_steps(&self) -> u32 {
            7
        }
    }

    #[test]
    fn rollout_stops_at_max_steps_and_shows_every_state() {
        let mut env = Endless {
            space: BoxSpace::unbounded(1),
            steps: 0,
        };
        let mut policy = PolicySpec::default().build(1, 1);
        let mut scratch = Scratch::for_env(&env);
        let mut seen = Vec::new();
        let episode = rollout(
            &mut env,
            policy.as_mut(),
            &[0.5],
            3,
            None,
            &mut scratch,
            |e| seen.push(e.steps),
        );
        assert_eq!(episode, Episode { ret: 3.5, steps: 7 });
        // after the reset and after each of the 7 steps
        assert_eq!(seen, (0..=7).collect::<Vec<u32>>());
    }
}
