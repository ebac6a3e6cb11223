//! # One run: ask → evaluate → tell until the episode budget is spent
//!
//! [`train`] owns the loop, the episode counter, the episode seeds and the learning
//! curve; strategies hold only their mathematics. The budget counts **episodes** (a
//! symmetric pair spends two), the paper's x-axis.
//!
//! Seeds: a [`Run`] has one seed, and every draw of the run derives from it as an
//! experiment derives them (so `train` with [`Learner::start`] and seed S is run 0 of an
//! experiment with run seed S):
//!
//! ```text
//! μ_init            from derive_seed(seed, Init, 0)       (Learner::start)
//! strategy draws    from derive_seed(seed, Strategy, 0)   (Learner::new)
//! episode e reset   with derive_seed(seed, Episode, e)    (train; e counted over the stage)
//! ```
//!
//! so every arm of an experiment meets the same start states in run r, whatever the
//! thread count. A stage of a staged experiment seeds its episodes from a seed of its
//! own ([`EpisodeSeeds::Stage`]).
//!
//! ```
//! use pgpe::prelude::*;
//! use pgpe::testing::Quadratic;
//!
//! // PGPE on a one-step task whose return is −‖θ − target‖².
//! let env = Quadratic::new(vec![0.5, -1.0]);
//! let policy = PolicySpec::default();
//! let mut evaluator = SequentialEvaluator::new(&env, &policy)?;
//! let run = Run::new(0, 7);
//! let strategy = StrategyConfig::default();
//! let mut learner = Learner::start(&strategy, ParamInit::Normal, &policy, &env, run)?;
//! let cfg = TrainConfig { episodes: 1000, ..TrainConfig::default() };
//! let history = train(&mut learner, &mut evaluator, &cfg, &())?;
//! assert!(history.final_value() > -0.05);
//! # Ok::<(), pgpe::Error>(())
//! ```
//!
//! Action-space strategies (REINFORCE, eNAC) put [`ActionNoise`](crate::strategy::ActionNoise)
//! into the population: the loop then sizes a score buffer (one row of
//! [`Population::score_dim`] per candidate), lets the evaluator fill it
//! ([`Evaluator::evaluate_scored`]) and hands it to [`Strategy::tell_scored`]. For
//! parameter-space strategies the buffer is empty and the calls reduce to `evaluate` and
//! `tell`.
//!
//! Curve: at every grid point g = record_every, 2·record_every, …, episodes (the budget
//! is always the last point), the run records the mean return of its last `window`
//! episodes, taken at the end of the first generation that reaches g.
//!
//! Evaluated curve (only with [`TrainConfig::eval`], `eval_every` in an experiment): at
//! every point g of [`TrainConfig::eval_grid`] (0, eval_every, 2·eval_every, …, episodes)
//! the centre μ, played without exploration (also for REINFORCE and eNAC: no action
//! noise), plays the run's held-out starts ([`TrainConfig::eval_seeds`]) through the
//! evaluator `train` was given, and the mean of those returns is recorded. The point 0
//! is evaluated before the first generation (μ_init), every other at the end of the first
//! generation that reaches it; a generation that passes several points records the same
//! value at each. The evaluation draws nothing from the learner's generator and counts no
//! episode of the budget, so the sampled curve and the strategy's path are the same with
//! and without it; its episodes are pure functions of their seeds, so it is the same for
//! any evaluator and thread count.

use std::time::Instant;

use crate::checkpoint::{Checkpoint, Progress};
use crate::env::MakeEnv;
use crate::eval::Evaluator;
pub use crate::history::RunHistory;
use crate::observe::{GenerationRecord, Observer};
use crate::policy::{ParamInit, PolicySpec};
use crate::population::Population;
use crate::rng::{Rng, Stream, derive_seed};
pub use crate::run::{EpisodeSeeds, MAX_GRID_POINTS, MAX_WINDOW, Run, TrainConfig};
use crate::strategy::{Strategy, StrategyConfig, StrategyStats, TaskInfo};
use crate::{Error, Result};

/// A strategy on its way through a run: the strategy, the generator of its draws and
/// the run it belongs to. [`train`] moves it on; a staged experiment trains the same
/// learner once per stage, so every stage continues from the last (centre, σ, baseline,
/// generator). A learner read back from a [`Checkpoint`]
/// ([`Learner::resume`]) carries the progress its stage had made.
pub struct Learner {
    /// The strategy.
    pub strategy: Box<dyn Strategy>,
    /// The generator of its draws.
    pub rng: Rng,
    /// The run.
    pub run: Run,
    /// The stage being trained (0 unless set by a staged experiment).
    pub stage: usize,
    /// How the stage's episodes are seeded (default: from the run's seed).
    pub seeds: EpisodeSeeds,
    /// The histories of the stages this learner finished (a staged experiment keeps
    /// them for its checkpoints).
    pub earlier: Vec<RunHistory>,
    /// Where the current stage stands when the learner was resumed from a checkpoint
    /// (`None`: at its start); [`train`] takes it.
    pub progress: Option<Progress>,
}

impl Learner {
    /// `strategy` at the start of `run`: draws from [`Run::strategy_rng`], stage 0.
    pub fn new(strategy: Box<dyn Strategy>, run: Run) -> Self {
        Learner {
            strategy,
            rng: run.strategy_rng(),
            run,
            stage: 0,
            seeds: EpisodeSeeds::Run,
            earlier: Vec::new(),
            progress: None,
        }
    }

    /// Builds `strategy` for controllers `policy` on the environments of `make`, at a
    /// μ_init drawn as `init` says ([`Run::init`]), exactly as an experiment starts run
    /// `run`: the parameter count comes from the policy and the environment's spaces.
    pub fn start(
        strategy: &StrategyConfig,
        init: ParamInit,
        policy: &PolicySpec,
        make: &dyn MakeEnv,
        run: Run,
    ) -> Result<Self> {
        let env = make.make()?;
        let mu = run.init(init, policy.validate_for(env.as_ref())?);
        let strategy = strategy.build(&mu, &TaskInfo::of(env.as_ref()))?;
        Ok(Learner::new(strategy, run))
    }
}

impl Learner {
    /// The learner's checkpoint at `progress` in its current stage (`None`: at the
    /// stage's start).
    pub fn checkpoint(&self, progress: Option<&Progress>) -> Checkpoint {
        Checkpoint {
            run: self.run,
            stage: self.stage,
            seeds: self.seeds,
            earlier: self.earlier.clone(),
            progress: progress.cloned(),
            strategy: self.strategy.save(),
            rng: self.rng.clone(),
        }
    }

    /// The learner of a checkpoint: [`train`] continues its stage
    /// from where the checkpoint was taken.
    pub fn resume(checkpoint: Checkpoint) -> Self {
        Learner {
            strategy: checkpoint.strategy.into_strategy(),
            rng: checkpoint.rng,
            run: checkpoint.run,
            stage: checkpoint.stage,
            seeds: checkpoint.seeds,
            earlier: checkpoint.earlier,
            progress: checkpoint.progress,
        }
    }
}

/// Trains `learner` on `evaluator` for `cfg.episodes` episodes, the episodes seeded as
/// `learner.seeds` says, from the start of the stage or from the progress of a resumed
/// learner. A NaN or infinite return stops the run with [`Error::NonFinite`] naming the
/// run and the episode; a centre or σ that is no longer finite after an update (the
/// strategy diverged) with [`Error::Diverged`] naming the run and the generation.
/// Between generations it hands the observer a checkpoint whenever the observer's
/// [`checkpoint_every`](Observer::checkpoint_every) says one is due (never after the last
/// generation: the finished history supersedes it).
pub fn train(
    learner: &mut Learner,
    evaluator: &mut dyn Evaluator,
    cfg: &TrainConfig,
    observer: &dyn Observer,
) -> Result<RunHistory> {
    cfg.validate()?;
    let start = Instant::now();
    let run = learner.run;
    let seed = learner.seeds.base(&run);
    let grid = cfg.grid();
    let mut p = match learner.progress.take() {
        Some(p) => {
            if let Some(why) = p.mismatch(cfg) {
                return Err(Error::invalid("checkpoint", why));
            }
            p
        }
        None => Progress::start(cfg),
    };
    let mut held_out = HeldOut {
        grid: cfg.eval_grid(),
        seeds: cfg.eval_seeds(seed),
        pop: Population::new(),
        returns: Vec::new(),
    };
    held_out.due(
        evaluator,
        learner.strategy.center(),
        p.episodes,
        &mut p.eval_values,
    )?;
    let seconds_before = p.seconds;
    let every = observer.checkpoint_every();
    let mut last_checkpoint = Instant::now();
    let mut pop = Population::new();
    let mut seeds = Vec::new();
    let mut returns = Vec::new();
    let mut scores = Vec::new();
    while p.episodes < cfg.episodes {
        let strategy = learner.strategy.as_mut();
        strategy.ask(&mut learner.rng, &mut pop);
        let n = pop.len();
        if n == 0 {
            return Err(Error::invalid("strategy", "asked for an empty population"));
        }
        let seen = p.episodes;
        seeds.clear();
        seeds.extend((0..n as u64).map(|i| derive_seed(seed, Stream::Episode, seen + i)));
        returns.resize(n, 0.0);
        scores.resize(n * pop.score_dim(), 0.0);
        evaluator.evaluate_scored(&pop, &seeds, &mut returns, &mut scores)?;
        for (i, &r) in returns.iter().enumerate() {
            if !r.is_finite() {
                return Err(Error::NonFinite {
                    run: run.index,
                    episode: seen + i as u64,
                    value: r,
                });
            }
            p.window[((seen + i as u64) % cfg.window as u64) as usize] = r;
            p.best_return = p.best_return.max(r);
        }
        strategy.tell_scored(&returns, &scores)?;
        let stats = strategy.stats();
        if let Some(what) = diverged(strategy.center(), &stats) {
            return Err(Error::Diverged {
                run: run.index,
                generation: p.generation,
                what,
            });
        }
        let seen = seen + n as u64;
        p.episodes = seen;
        while p.values.len() < grid.len() && seen >= grid[p.values.len()] {
            let k = (seen as usize).min(cfg.window);
            // the last k entries written, in a fixed order: deterministic sums
            let sum: f64 = (0..k)
                .map(|j| p.window[((seen - 1 - j as u64) % cfg.window as u64) as usize])
                .sum();
            p.values.push(sum / k as f64);
        }
        held_out.due(evaluator, strategy.center(), seen, &mut p.eval_values)?;
        p.seconds = seconds_before + start.elapsed().as_secs_f64();
        observer.on_generation(&GenerationRecord {
            arm: run.arm,
            run: run.index,
            stage: learner.stage,
            generation: p.generation,
            episodes: seen,
            returns: &returns,
            best_return: p.best_return,
            center: strategy.center(),
            stats,
            seconds: p.seconds,
        });
        p.generation += 1;
        if seen < cfg.episodes
            && every.is_some_and(|e| e.due(p.generation, last_checkpoint.elapsed()))
        {
            observer.on_checkpoint(&learner.checkpoint(Some(&p)))?;
            last_checkpoint = Instant::now();
        }
    }
    Ok(RunHistory {
        run: run.index,
        seed,
        grid,
        values: p.values,
        best_return: p.best_return,
        episodes: p.episodes,
        final_center: learner.strategy.center().to_vec(),
        eval_grid: held_out.grid,
        eval_values: p.eval_values,
    })
}

/// The noise-free evaluation of one stage: its grid, its held-out starts and the
/// buffers of the population that plays them.
struct HeldOut {
    grid: Vec<u64>,
    seeds: Vec<u64>,
    pop: Population,
    returns: Vec<f64>,
}

impl HeldOut {
    /// If an evaluation point at or before `seen` episodes has no value in `values` yet:
    /// plays `center` once on every held-out start (one row per start, no action noise)
    /// and records the mean return at each point so reached.
    fn due(
        &mut self,
        evaluator: &mut dyn Evaluator,
        center: &[f64],
        seen: u64,
        values: &mut Vec<f64>,
    ) -> Result<()> {
        let reached = |values: &Vec<f64>| self.grid.get(values.len()).is_some_and(|&g| g <= seen);
        if !reached(values) {
            return Ok(());
        }
        let n = self.seeds.len();
        self.pop.resize(n, center.len());
        for i in 0..n {
            self.pop.row_mut(i).copy_from_slice(center);
        }
        self.returns.resize(n, 0.0);
        evaluator.evaluate(&self.pop, &self.seeds, &mut self.returns)?;
        let mean = self.returns.iter().sum::<f64>() / n as f64;
        while reached(values) {
            values.push(mean);
        }
        Ok(())
    }
}

/// What is no longer finite after an update: `"centre"` or `"σ"`, or `None`.
fn diverged(center: &[f64], stats: &StrategyStats) -> Option<&'static str> {
    if !center.iter().all(|x| x.is_finite()) {
        Some("centre")
    } else if stats.mean_sigma.is_some_and(|s| !s.is_finite()) {
        Some("σ")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::SequentialEvaluator;
    use crate::strategy::{PgpeConfig, Shaping};
    use crate::testing::{LinearSystem, Quadratic};

    #[test]
    fn a_diverging_strategy_stops_the_run_naming_the_run_and_generation() {
        // far from the start with huge rates: the first step overflows the centre
        let env = Quadratic::new(vec![1e6, -1e6]);
        let policy = PolicySpec::default();
        let strategy = StrategyConfig::Pgpe(PgpeConfig {
            shaping: Shaping::None,
            learning_rate: 1e308,
            sigma_learning_rate: 1e308,
            ..PgpeConfig::default()
        });
        let mut learner =
            Learner::start(&strategy, ParamInit::Normal, &policy, &env, Run::new(3, 1)).unwrap();
        let mut evaluator = SequentialEvaluator::new(&env, &policy).unwrap();
        let cfg = TrainConfig::default();
        let err = train(&mut learner, &mut evaluator, &cfg, &()).unwrap_err();
        let text = err.to_string();
        let Error::Diverged {
            run,
            generation,
            what,
        } = err
        else {
            panic!("{text}")
        };
        assert_eq!(run, 3);
        assert!(generation < 10, "{generation}");
        assert!(["centre", "σ"].contains(&what));
        assert!(
            text.starts_with(&format!("diverged in run 3, generation {generation}")),
            "{text}"
        );
    }

    /// Records (episodes, centre) after every generation.
    #[derive(Default)]
    struct Centres(std::sync::Mutex<Vec<(u64, Vec<f64>)>>);

    impl Observer for Centres {
        fn on_generation(&self, g: &GenerationRecord<'_>) {
            let entry = (g.episodes, g.center.to_vec());
            self.0.lock().unwrap().push(entry);
        }
    }

    fn evaluated(cfg: &TrainConfig, every: u64, episodes: u64) -> TrainConfig {
        TrainConfig {
            eval: Some(crate::run::EvalSchedule { every, episodes }),
            ..cfg.clone()
        }
    }

    #[test]
    fn the_centre_is_evaluated_at_the_first_generation_past_each_point() {
        // one step, return −‖θ − target‖² whatever the seed: the centre's value is known
        let target = [0.5, -1.0];
        let env = Quadratic::new(target.to_vec());
        let value = |c: &[f64]| -> f64 {
            let r = -c
                .iter()
                .zip(&target)
                .map(|(a, t)| (a - t) * (a - t))
                .sum::<f64>();
            // the mean of three equal returns, summed in order as the loop does
            [r, r, r].iter().sum::<f64>() / 3.0
        };
        let policy = PolicySpec::default();
        let strategy = StrategyConfig::default(); // symmetric pairs: 2 episodes/generation
        let plain = TrainConfig {
            episodes: 61,
            record_every: 20,
            window: 10,
            eval: None,
        };
        let cfg = evaluated(&plain, 15, 3);
        let start = || Learner::start(&strategy, ParamInit::Normal, &policy, &env, Run::new(0, 4));
        let mut learner = start().unwrap();
        let mu_init = learner.strategy.center().to_vec();
        let centres = Centres::default();
        let mut ev = SequentialEvaluator::new(&env, &policy).unwrap();
        let h = train(&mut learner, &mut ev, &cfg, &centres).unwrap();
        assert_eq!(h.eval_grid, [0, 15, 30, 45, 60, 61]);
        let centres = centres.0.into_inner().unwrap();
        // one symmetric pair per generation: point 15 is evaluated after 16 episodes
        assert_eq!(centres[0].0, 2);
        let mut expected = vec![value(&mu_init)];
        for &g in &h.eval_grid[1..] {
            let (_, c) = centres.iter().find(|(e, _)| *e >= g).unwrap();
            expected.push(value(c));
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&h.eval_values), bits(&expected));
        assert_eq!(h.eval_values.last(), Some(&value(&h.final_center)));
        // the evaluation changes nothing else: the same sampled curve, centre and generator
        let mut alone = start().unwrap();
        let mut ev = SequentialEvaluator::new(&env, &policy).unwrap();
        let without = train(&mut alone, &mut ev, &plain, &()).unwrap();
        let sampled_only = RunHistory {
            eval_grid: Vec::new(),
            eval_values: Vec::new(),
            ..h.clone()
        };
        let text = |h: &RunHistory| serde_json::to_string(h).unwrap();
        assert_eq!(text(&sampled_only), text(&without));
        assert_eq!(learner.rng, alone.rng);
    }

    #[test]
    fn action_space_centres_are_evaluated_without_noise_on_the_held_out_starts() {
        use crate::eval::{Scratch, rollout};
        use crate::strategy::ReinforceConfig;
        let env = LinearSystem::new(2, 10);
        let policy = PolicySpec::default();
        let strategy = StrategyConfig::Reinforce(ReinforceConfig::default());
        let cfg = evaluated(
            &TrainConfig {
                episodes: 40,
                record_every: 10,
                window: 10,
                eval: None,
            },
            20,
            4,
        );
        let run = Run::new(2, 11);
        let mut learner = Learner::start(&strategy, ParamInit::Normal, &policy, &env, run).unwrap();
        let mu_init = learner.strategy.center().to_vec();
        let mut ev = SequentialEvaluator::new(&env, &policy).unwrap();
        let h = train(&mut learner, &mut ev, &cfg, &()).unwrap();
        // by hand: plain rollouts (no Explore) from derive_seed(run seed, Eval, j)
        let by_hand = |params: &[f64]| {
            let mut e = env.make().unwrap();
            let mut p = policy.build(2, 2);
            let mut scratch = Scratch::for_env(e.as_ref());
            let returns: Vec<f64> = (0..4)
                .map(|j| {
                    let seed = derive_seed(11, Stream::Eval, j);
                    rollout(
                        e.as_mut(),
                        p.as_mut(),
                        params,
                        seed,
                        None,
                        &mut scratch,
                        |_| (),
                    )
                    .ret
                })
                .collect();
            returns.iter().sum::<f64>() / 4.0
        };
        assert_eq!(h.eval_grid, [0, 20, 40]);
        assert_eq!(h.eval_values[0].to_bits(), by_hand(&mu_init).to_bits());
        assert_eq!(
            h.eval_values[2].to_bits(),
            by_hand(&h.final_center).to_bits()
        );
    }

    #[test]
    fn the_evaluation_is_the_same_on_any_evaluator_and_thread_count() {
        use crate::eval::RayonEvaluator;
        let env = LinearSystem::new(2, 10);
        let policy = PolicySpec::default();
        let cfg = evaluated(
            &TrainConfig {
                episodes: 60,
                record_every: 20,
                window: 10,
                eval: None,
            },
            10,
            7,
        );
        let play = |ev: &mut dyn Evaluator| {
            let strategy = StrategyConfig::default();
            let mut l = Learner::start(&strategy, ParamInit::Normal, &policy, &env, Run::new(0, 3))
                .unwrap();
            train(&mut l, ev, &cfg, &()).unwrap()
        };
        let sequential = play(&mut SequentialEvaluator::new(&env, &policy).unwrap());
        assert_eq!(sequential.eval_values.len(), 7);
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let make: std::sync::Arc<dyn MakeEnv> = std::sync::Arc::new(env.clone());
            let mut ev = RayonEvaluator::new(make, policy.clone()).unwrap();
            let h = pool.install(|| play(&mut ev));
            assert_eq!(
                serde_json::to_string(&h).unwrap(),
                serde_json::to_string(&sequential).unwrap()
            );
        }
    }
}
