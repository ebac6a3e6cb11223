//! # Which run: its arm, index and seed, its budget, and how a stage seeds its episodes
//!
//! Every draw of a run derives from its seed (see [`crate::train`]'s module docs).
//!
//! A run may also evaluate its centre without exploration ([`EvalSchedule`]): at the
//! points of [`TrainConfig::eval_grid`], 0, k, 2k, …, episodes (k = `eval_every`), the
//! centre μ plays the `eval_episodes` held-out starts of [`TrainConfig::eval_seeds`],
//! start j reset with `derive_seed(s, Eval, j)` (s the seed the run's episodes derive
//! from), and the mean return of those is the evaluated curve's value there.

use serde::{Deserialize, Serialize};

use crate::policy::ParamInit;
use crate::rng::{Rng, Stream, derive_seed, rng_from_seed};
use crate::{Error, Result};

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

/// The largest `window` (episodes averaged into a curve point): 10⁷.
pub const MAX_WINDOW: usize = 10_000_000;

/// The most points a run's curve may have (`episodes / record_every`, plus the last
/// episode): 10⁷.
pub const MAX_GRID_POINTS: usize = 10_000_000;

/// The most held-out episodes one evaluation of the centre may play (`eval_episodes`):
/// 10⁴.
pub const MAX_EVAL_EPISODES: u64 = 10_000;

/// Noise-free evaluation of a run's centre (see the [module docs](self)): every `every`
/// episodes of the budget the centre plays `episodes` held-out starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSchedule {
    /// Episodes of training between two evaluation points (`eval_every`, ≥ 1).
    pub every: u64,
    /// Held-out episodes per evaluation (`eval_episodes`, 1 to [`MAX_EVAL_EPISODES`]).
    pub episodes: u64,
}

/// Budget and recording of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Episode budget (default: 4000, the authors' pole-balancing budget).
    pub episodes: u64,
    /// Episodes between two curve points (default: 20).
    pub record_every: u64,
    /// Episodes averaged into each curve point (default: 50).
    pub window: usize,
    /// Noise-free evaluation of the centre (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval: Option<EvalSchedule>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            episodes: 4000,
            record_every: 20,
            window: 50,
            eval: None,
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
        if let Some(eval) = self.eval {
            if eval.every == 0 {
                return Err(Error::invalid("eval_every", "must be at least 1"));
            }
            if self.episodes / eval.every >= MAX_GRID_POINTS as u64 {
                return Err(Error::invalid(
                    "eval_every",
                    format!(
                        "episodes / eval_every must be below {MAX_GRID_POINTS} \
                         (the evaluated curve's points); raise eval_every or lower episodes"
                    ),
                ));
            }
            if !(1..=MAX_EVAL_EPISODES).contains(&eval.episodes) {
                return Err(Error::invalid(
                    "eval_episodes",
                    format!("must be between 1 and {MAX_EVAL_EPISODES}"),
                ));
            }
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

    /// The evaluated curve's episode grid: 0, k, 2k, …, episodes (k = `eval.every`; the
    /// budget is always the last point); empty without evaluation. The point at g is
    /// evaluated at the first generation boundary at or past g (at 0: before the first
    /// generation, μ_init).
    pub fn eval_grid(&self) -> Vec<u64> {
        let Some(eval) = self.eval else {
            return Vec::new();
        };
        let mut g: Vec<u64> = (0..=self.episodes / eval.every)
            .map(|k| k * eval.every)
            .collect();
        if g.last() != Some(&self.episodes) {
            g.push(self.episodes);
        }
        g
    }

    /// The held-out starts of the evaluations of a run whose episodes derive from
    /// `seed`: start j resets with `derive_seed(seed, Eval, j)`; empty without evaluation.
    pub fn eval_seeds(&self, seed: u64) -> Vec<u64> {
        let n = self.eval.map_or(0, |e| e.episodes);
        (0..n).map(|j| derive_seed(seed, Stream::Eval, j)).collect()
    }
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
            eval: None,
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

    #[test]
    fn the_evaluation_grid_and_its_seeds_by_hand() {
        let with = |episodes, every, n| TrainConfig {
            episodes,
            eval: Some(EvalSchedule { every, episodes: n }),
            ..TrainConfig::default()
        };
        assert!(TrainConfig::default().eval_grid().is_empty());
        assert!(TrainConfig::default().eval_seeds(3).is_empty());
        assert_eq!(with(100, 40, 2).eval_grid(), [0, 40, 80, 100]);
        assert_eq!(with(80, 40, 2).eval_grid(), [0, 40, 80]);
        assert_eq!(with(30, 40, 2).eval_grid(), [0, 30]);
        let seeds = with(100, 40, 3).eval_seeds(9);
        let by_hand: Vec<u64> = (0..3).map(|j| derive_seed(9, Stream::Eval, j)).collect();
        assert_eq!(seeds, by_hand);
        // the same starts for another run's training episodes are other seeds
        assert_ne!(seeds[0], derive_seed(9, Stream::Episode, 0));
    }

    #[test]
    fn bad_evaluation_settings_name_their_field() {
        let err = |every, n| {
            let cfg = TrainConfig {
                eval: Some(EvalSchedule { every, episodes: n }),
                ..TrainConfig::default()
            };
            cfg.validate().unwrap_err().to_string()
        };
        assert!(err(0, 10).contains("eval_every"));
        assert!(err(10, 0).contains("eval_episodes"));
        assert!(err(10, MAX_EVAL_EPISODES + 1).contains("eval_episodes"));
        let huge = TrainConfig {
            episodes: u64::MAX,
            record_every: u64::MAX / 2,
            eval: Some(EvalSchedule {
                every: 1,
                episodes: 1,
            }),
            ..TrainConfig::default()
        };
        assert!(
            huge.validate()
                .unwrap_err()
                .to_string()
                .contains("eval_every")
        );
        let ok = TrainConfig {
            eval: Some(EvalSchedule {
                every: 1,
                episodes: MAX_EVAL_EPISODES,
            }),
            ..TrainConfig::default()
        };
        assert!(ok.validate().is_ok());
    }
}
