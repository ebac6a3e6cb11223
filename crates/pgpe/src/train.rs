//! # One run: ask → evaluate → tell until the episode budget is spent
//!
//! [`train`] owns the loop, the episode counter, the episode seeds and the learning
//! curve; strategies hold only their mathematics. The budget counts **episodes** (a
//! symmetric pair spends two), the paper's x-axis.
//!
//! Seeds: episode `e` (0-based, counted over the whole run) is reset with
//! `derive_seed(run_seed, Episode, e)`, so every arm of an experiment meets the same
//! start states in run r, whatever the thread count.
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

use crate::eval::Evaluator;
use crate::rng::{Rng, Stream, derive_seed};
use crate::strategy::{Population, Strategy, StrategyStats};
use crate::{Error, Result};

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

/// What an observer sees after each generation.
#[derive(Clone, Debug)]
pub struct GenerationRecord<'a> {
    /// Run index.
    pub run: usize,
    /// Generation index (0-based).
    pub generation: u64,
    /// Episodes spent so far, including this generation.
    pub episodes: u64,
    /// The returns of this generation, in ask order.
    pub returns: &'a [f64],
    /// The best return of the run so far.
    pub best_return: f64,
    /// The strategy's centre after its update.
    pub center: &'a [f64],
    /// The strategy's diagnostics after its update.
    pub stats: StrategyStats,
}

/// Watches a run; every method has a no-op default, and `()` is the no-op observer.
pub trait Observer {
    /// Called after every generation's update.
    fn on_generation(&mut self, _record: &GenerationRecord<'_>) {}
}

impl Observer for () {}

/// The outcome of one run. It serialises losslessly: with serde_json a history reads back
/// bit for bit, non-finite values included (written as `"NaN"`, `"inf"`, `"-inf"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunHistory {
    /// Run index.
    pub run: usize,
    /// The run's seed.
    pub seed: u64,
    /// Episode grid of the curve.
    pub grid: Vec<u64>,
    /// Mean return of the last `window` episodes at each grid point.
    #[serde(with = "crate::serde_float::vec")]
    pub values: Vec<f64>,
    /// The best single return of the run.
    #[serde(with = "crate::serde_float")]
    pub best_return: f64,
    /// Episodes actually played (≥ the budget when the last generation overshoots it).
    pub episodes: u64,
    /// The strategy's centre at the end.
    #[serde(with = "crate::serde_float::vec")]
    pub final_center: Vec<f64>,
}

impl RunHistory {
    /// The last curve value (the run's final mean).
    pub fn final_value(&self) -> f64 {
        self.values.last().copied().unwrap_or(f64::NAN)
    }
}

/// Runs `strategy` on `evaluator` for `cfg.episodes` episodes. The strategy's draws come
/// from `rng`; episode seeds are derived from `run_seed`. A NaN or infinite return stops
/// the run with [`Error::NonFinite`] naming the run and the episode.
pub fn train(
    strategy: &mut dyn Strategy,
    evaluator: &mut dyn Evaluator,
    cfg: &TrainConfig,
    run: usize,
    run_seed: u64,
    rng: &mut Rng,
    observer: &mut dyn Observer,
) -> Result<RunHistory> {
    cfg.validate()?;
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
        strategy.ask(rng, &mut pop);
        let n = pop.len();
        if n == 0 {
            return Err(Error::invalid("strategy", "asked for an empty population"));
        }
        seeds.clear();
        seeds.extend((0..n as u64).map(|i| derive_seed(run_seed, Stream::Episode, seen + i)));
        returns.resize(n, 0.0);
        scores.resize(n * pop.score_dim(), 0.0);
        evaluator.evaluate_scored(&pop, &seeds, &mut returns, &mut scores)?;
        for (i, &r) in returns.iter().enumerate() {
            if !r.is_finite() {
                return Err(Error::NonFinite {
                    run,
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
            run,
            generation,
            episodes: seen,
            returns: &returns,
            best_return: best,
            center: strategy.center(),
            stats: strategy.stats(),
        });
        generation += 1;
    }
    Ok(RunHistory {
        run,
        seed: run_seed,
        grid,
        values,
        best_return: best,
        episodes: seen,
        final_center: strategy.center().to_vec(),
    })
}
