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

use serde::{Deserialize, Serialize};

use std::time::Instant;

use crate::env::MakeEnv;
use crate::eval::Evaluator;
pub use crate::history::RunHistory;
use crate::observe::{GenerationRecord, Observer};
use crate::policy::{ParamInit, PolicySpec};
use crate::population::Population;
use crate::rng::{Rng, Stream, derive_seed, rng_from_seed};
use crate::strategy::{Strategy, StrategyConfig, TaskInfo};
use crate::{Error, Result};

/// The largest `window` (episodes averaged into a curve point): 10⁷.
pub const MAX_WINDOW: usize = 10_000_000;

/// The most points a run's curve may have (`episodes / record_every`, plus the last
/// episode): 10⁷.
pub const MAX_GRID_POINTS: usize = 10_000_000;

/// Budget and recording of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Episode budget (default: 4000, the authors' pole-balancing budget).
    pub episodes: u64,
    /// Episodes between two curve points (default: 20).
    pub record_every: u64,
    /// Episodes averaged into each curve point (default: 50).
    pub window: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            episodes: 4000,
            record_every: 20,
            window: 50,
        }
    }
}

impl TrainConfig {
    /// Checks the settings; errors name the field.
    pub fn validate(&self) -> Result<()> {
        if self.episodes == 0 {
            return Err(Error::invalid("episodes", "must be at least 1"));
        }
        if self.record_every == 0 {
            return Err(Error::invalid("record_every", "must be at least 1"));
        }
        if self.window == 0 {
            return Err(Error::invalid("window", "must be at least 1"));
        }
        if self.window > MAX_WINDOW {
            return Err(Error::invalid(
                "window",
                format!("must be at most {MAX_WINDOW}"),
            ));
        }
        if self.episodes / self.record_every >= MAX_GRID_POINTS as u64 {
            return Err(Error::invalid(
                "record_every",
                format!(
                    "episodes / record_every must be below {MAX_GRID_POINTS} \
                     (the curve's grid points); raise record_every or lower episodes"
                ),
            ));
        }
        Ok(())
    }

    /// The curve's episode grid.
    pub fn grid(&self) -> Vec<u64> {
        let mut g: Vec<u64> = (1..=self.episodes / self.record_every)
            .map(|k| k * self.record_every)
            .collect();
        if g.last() != Some(&self.episodes) {
            g.push(self.episodes);
        }
        g
    }
}

/// Which run this is: its arm and index, and the seed every draw of the run derives from
/// (see the [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Run {
    /// The arm of the experiment (0 outside experiments; only reported to observers).
    pub arm: usize,
    /// The run index r.
    pub index: usize,
    /// The run's seed.
    pub seed: u64,
}

impl Run {
    /// Run `index` with seed `seed`, of arm 0.
    pub fn new(index: usize, seed: u64) -> Self {
        Run {
            arm: 0,
            index,
            seed,
        }
    }

    /// The generator of the strategy's draws: `derive_seed(seed, Strategy, 0)`.
    pub fn strategy_rng(&self) -> Rng {
        rng_from_seed(derive_seed(self.seed, Stream::Strategy, 0))
    }

    /// μ_init drawn as `init` says, from `derive_seed(seed, Init, 0)`.
    pub fn init(&self, init: ParamInit, dim: usize) -> Vec<f64> {
        init.sample(
            dim,
            &mut rng_from_seed(derive_seed(self.seed, Stream::Init, 0)),
        )
    }
}

/// How the episodes of a stage are seeded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeSeeds {
    /// Episode e resets with `derive_seed(run.seed, Episode, e)` (default: a plain run).
    #[default]
    Run,
    /// Episode e resets with `derive_seed(s, Episode, e)`, s = `derive_seed(run.seed,
    /// Episode, k)`: a stage of its own (the grasping curriculum's phase p uses k = 1000 + p).
    Stage(u64),
}

impl EpisodeSeeds {
    /// The seed the episodes of run `run` derive from (and that its history records).
    pub fn base(self, run: &Run) -> u64 {
        match self {
            EpisodeSeeds::Run => run.seed,
            EpisodeSeeds::Stage(k) => derive_seed(run.seed, Stream::Episode, k),
        }
    }
}

/// A strategy on its way through a run: the strategy, the generator of its draws and
/// the run it belongs to. [`train`] moves it on; a staged experiment trains the same
/// learner once per stage, so every stage continues from the last (centre, σ, baseline,
/// generator).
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

/// Trains `learner` on `evaluator` for `cfg.episodes` episodes, the episodes seeded as
/// `learner.seeds` says. A NaN or infinite return stops the run with
/// [`Error::NonFinite`] naming the run and the episode.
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
    let strategy = learner.strategy.as_mut();
    let grid = cfg.grid();
    let mut values = Vec::with_capacity(grid.len());
    let mut window = vec![0.0; cfg.window];
    let mut seen: u64 = 0;
    let mut best = f64::NEG_INFINITY;
    let mut pop = Population::new();
    let mut seeds = Vec::new();
    let mut returns = Vec::new();
    let mut scores = Vec::new();
    let mut generation = 0;
    while seen < cfg.episodes {
        strategy.ask(&mut learner.rng, &mut pop);
        let n = pop.len();
        if n == 0 {
            return Err(Error::invalid("strategy", "asked for an empty population"));
        }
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
            window[((seen + i as u64) % cfg.window as u64) as usize] = r;
            best = best.max(r);
        }
        strategy.tell_scored(&returns, &scores)?;
        seen += n as u64;
        while values.len() < grid.len() && seen >= grid[values.len()] {
            let k = (seen as usize).min(cfg.window);
            // the last k entries written, in a fixed order: deterministic sums
            let sum: f64 = (0..k)
                .map(|j| window[((seen - 1 - j as u64) % cfg.window as u64) as usize])
                .sum();
            values.push(sum / k as f64);
        }
        observer.on_generation(&GenerationRecord {
            arm: run.arm,
            run: run.index,
            stage: learner.stage,
            generation,
            episodes: seen,
            returns: &returns,
            best_return: best,
            center: strategy.center(),
            stats: strategy.stats(),
            seconds: start.elapsed().as_secs_f64(),
        });
        generation += 1;
    }
    Ok(RunHistory {
        run: run.index,
        seed,
        grid,
        values,
        best_return: best,
        episodes: seen,
        final_center: strategy.center().to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_beyond_the_maxima_are_rejected_naming_the_field() {
        assert!(TrainConfig::default().validate().is_ok());
        let cfg = |episodes, record_every, window| TrainConfig {
            episodes,
            record_every,
            window,
        };
        let err = |c: TrainConfig| c.validate().unwrap_err().to_string();
        assert!(err(cfg(4000, 20, usize::MAX)).contains("window"));
        assert!(err(cfg(4000, 20, MAX_WINDOW + 1)).contains("window"));
        assert!(cfg(4000, 20, MAX_WINDOW).validate().is_ok());
        assert!(err(cfg(u64::MAX, 1, 50)).contains("record_every"));
        assert!(err(cfg(MAX_GRID_POINTS as u64, 1, 50)).contains("record_every"));
        let ok = cfg(MAX_GRID_POINTS as u64 - 1, 1, 50);
        assert!(ok.validate().is_ok());
        assert!(ok.grid().len() <= MAX_GRID_POINTS);
        assert!(cfg(u64::MAX, u64::MAX / 2, 50).validate().is_ok());
    }
}
