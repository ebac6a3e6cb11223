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
    })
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
    use crate::testing::Quadratic;

    #[test]
    fn a_diverging_strategy_stops_the_run_naming_the_run_and_generation() {
        let env = Quadratic::bounded(vec![1.0, -1.0]);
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
}
