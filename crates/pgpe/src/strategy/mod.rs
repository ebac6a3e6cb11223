//! # Strategies: the ask/tell interface
//!
//! A [`Strategy`] proposes candidate parameter vectors ([`Strategy::ask`]) and learns
//! from their episode returns ([`Strategy::tell`]). It never sees an environment: the
//! caller evaluates the candidates however it likes (our evaluators, a simulator of its
//! own, a Gymnasium loop) and reports one return per candidate, in ask order.
//!
//! ```
//! use pgpe::prelude::*;
//!
//! // Maximise −‖θ − 1‖² with the paper's PGPE (symmetric sampling, one pair per update).
//! let mut strategy = StrategyConfig::Pgpe(PgpeConfig::default()).build(&[0.0; 3], &TaskInfo::default())?;
//! let mut rng = pgpe::rng::rng_from_seed(1);
//! let mut pop = Population::new();
//! for _ in 0..300 {
//!     strategy.ask(&mut rng, &mut pop);
//!     let returns: Vec<f64> = pop
//!         .rows()
//!         .map(|theta| -theta.iter().map(|x| (x - 1.0).powi(2)).sum::<f64>())
//!         .collect();
//!     strategy.tell(&returns)?;
//! }
//! assert!(strategy.center().iter().all(|m| (m - 1.0).abs() < 0.3));
//! # Ok::<(), pgpe::Error>(())
//! ```

pub mod cmaes;
pub mod enac;
pub mod es;
pub mod explore;
pub mod kernels;
pub mod pgpe;
pub mod reinforce;
pub mod reuse;
pub mod shaping;
pub mod snes;
pub mod spsa;
pub mod supersym;

use serde::{Deserialize, Serialize};

pub use crate::population::{ActionNoise, Population, Unperturbed};
use crate::{Error, Result};
pub use cmaes::{CmaEs, CmaEsConfig};
pub use enac::{Enac, EnacConfig};
pub use es::{Es, EsConfig, EsVariant, Selection};
pub use pgpe::{
    Baseline, Noise, Normalization, Numbers, Optimizer, Pgpe, PgpeConfig, PopulationMode, Preset,
    Reduction, Sampling as PgpeSampling, Shaping, SigmaUpdate, StepScale,
};
pub use reinforce::{Reinforce, ReinforceConfig};
pub use snes::{Snes, SnesConfig};
pub use spsa::{Gradient, Sampling, Schedule, Spsa, SpsaConfig};

/// The most candidates one generation of any strategy may ask for (PGPE's `samples`, ES's
/// `lambda` and `mu`, REINFORCE's and eNAC's `batch_size`): 2²⁴.
pub const MAX_POPSIZE: usize = 1 << 24;

/// What a strategy can report about its state (for logs and observers).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StrategyStats {
    /// Mean exploration standard deviation, if the strategy has one.
    pub mean_sigma: Option<f64>,
    /// The moving-average baseline b, once set.
    pub baseline: Option<f64>,
    /// The best single return seen so far (m of Eq. 15), once set.
    pub best: Option<f64>,
    /// The effective sample size (Σw)²/Σw² of the last IW-PGPE update (sample reuse).
    pub ess: Option<f64>,
}

/// Where a strategy explores, and so what its caller must do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchSpace {
    /// Candidates are parameter vectors: play each, tell one return per candidate (a plain
    /// ask/tell loop works; PGPE, SPSA, ES).
    Parameters,
    /// Candidates are played with action noise and learn from the episodes' scores
    /// Σ∇log π (REINFORCE, eNAC): an evaluator must play them.
    Actions,
}

/// A search strategy over parameter vectors, maximising episode returns.
pub trait Strategy: Send {
    /// Short name (`"pgpe"`).
    fn name(&self) -> &'static str;
    /// Length of the parameter vectors.
    fn dim(&self) -> usize;
    /// Number of candidates per generation.
    fn popsize(&self) -> usize;
    /// Fills `pop` with the next generation's candidates, in the order documented by the
    /// strategy (PGPE with symmetric sampling: μ+ε₁, μ−ε₁, μ+ε₂, μ−ε₂, …).
    fn ask(&mut self, rng: &mut dyn rand::Rng, pop: &mut Population);
    /// Learns from one return per candidate of the last `ask`, in the same order.
    /// Errors: [`Error::TellBeforeAsk`], [`Error::BatchMismatch`], or
    /// [`Error::NonFiniteReturn`] for a NaN/infinite return (the state is then unchanged).
    /// Strategies that put [`ActionNoise`] into the population need score rows and fail
    /// here with [`Error::ScoreMismatch`]: use [`tell_scored`](Strategy::tell_scored).
    fn tell(&mut self, returns: &[f64]) -> Result<()>;
    /// [`tell`](Strategy::tell) with the episodes' score rows (`returns.len() ×
    /// `[`Population::score_dim`], row-major, as the evaluators write them). The default
    /// ignores `scores` (parameter-space strategies).
    fn tell_scored(&mut self, returns: &[f64], scores: &[f64]) -> Result<()> {
        let _ = scores;
        self.tell(returns)
    }
    /// The current centre of the search (μ for PGPE).
    fn center(&self) -> &[f64];
    /// Where the strategy explores (default: [`SearchSpace::Parameters`]). The
    /// action-space strategies answer [`SearchSpace::Actions`]: their candidates carry
    /// [`ActionNoise`] and their `tell` needs the episodes' scores, so they are played by
    /// an [`Evaluator`](crate::eval::Evaluator) (`evaluate_scored`, then `tell_scored`,
    /// as [`train`](crate::train::train) does), not by a plain ask/tell loop.
    fn search_space(&self) -> SearchSpace {
        SearchSpace::Parameters
    }
    /// Diagnostics.
    fn stats(&self) -> StrategyStats {
        StrategyStats::default()
    }
    /// The strategy's complete state (settings, distribution, baselines, optimiser
    /// moments, replay window, the last ask): [`SavedStrategy::into_strategy`] gives back
    /// a strategy that continues bit for bit as this one would.
    fn save(&self) -> SavedStrategy;
}

/// A strategy's complete state as plain serde data (serde tag `kind`, as
/// [`StrategyConfig`]): what a checkpoint keeps of it ([`crate::checkpoint`]). Read back,
/// it continues exactly where [`Strategy::save`] left it, given the same generator.
/// Only what a strategy saved should be read back: a state edited by hand may make a
/// strategy fail or panic later (checkpoint files carry a checksum against that).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SavedStrategy {
    /// PGPE.
    Pgpe(Pgpe),
    /// REINFORCE.
    Reinforce(Reinforce),
    /// eNAC.
    Enac(Enac),
    /// SPSA.
    Spsa(Spsa),
    /// An evolution strategy.
    Es(Es),
    /// SNES.
    Snes(Snes),
    /// CMA-ES.
    Cmaes(CmaEs),
}

impl SavedStrategy {
    /// The strategy again.
    pub fn into_strategy(self) -> Box<dyn Strategy> {
        match self {
            SavedStrategy::Pgpe(s) => Box::new(s),
            SavedStrategy::Reinforce(s) => Box::new(s),
            SavedStrategy::Enac(s) => Box::new(s),
            SavedStrategy::Spsa(s) => Box::new(s),
            SavedStrategy::Es(s) => Box::new(s),
            SavedStrategy::Snes(s) => Box::new(s),
            SavedStrategy::Cmaes(s) => Box::new(s),
        }
    }

    /// The length of its parameter vectors.
    pub fn dim(&self) -> usize {
        match self {
            SavedStrategy::Pgpe(s) => s.dim(),
            SavedStrategy::Reinforce(s) => s.dim(),
            SavedStrategy::Enac(s) => s.dim(),
            SavedStrategy::Spsa(s) => s.dim(),
            SavedStrategy::Es(s) => s.dim(),
            SavedStrategy::Snes(s) => s.dim(),
            SavedStrategy::Cmaes(s) => s.dim(),
        }
    }

    /// The settings it was built with.
    pub fn config(&self) -> StrategyConfig {
        match self {
            SavedStrategy::Pgpe(s) => StrategyConfig::Pgpe(s.config().clone()),
            SavedStrategy::Reinforce(s) => StrategyConfig::Reinforce(s.config().clone()),
            SavedStrategy::Enac(s) => StrategyConfig::Enac(s.config().clone()),
            SavedStrategy::Spsa(s) => StrategyConfig::Spsa(s.config().clone()),
            SavedStrategy::Es(s) => StrategyConfig::Es(s.config().clone()),
            SavedStrategy::Snes(s) => StrategyConfig::Snes(s.config().clone()),
            SavedStrategy::Cmaes(s) => StrategyConfig::Cmaes(s.config().clone()),
        }
    }
}

/// Checks the outcome count and finiteness common to every `tell`.
pub(crate) fn check_returns(expected: Option<usize>, returns: &[f64]) -> Result<()> {
    let expected = expected.ok_or(Error::TellBeforeAsk)?;
    if returns.len() != expected {
        return Err(Error::BatchMismatch {
            expected,
            got: returns.len(),
        });
    }
    if let Some((i, &value)) = returns.iter().enumerate().find(|(_, r)| !r.is_finite()) {
        return Err(Error::NonFiniteReturn { index: i, value });
    }
    Ok(())
}

/// What a strategy may need to know about the task it searches for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskInfo {
    /// The action dimension A: REINFORCE and eNAC learn one exploration parameter per
    /// action (default: 1; parameter-space strategies ignore it).
    pub act_dim: usize,
    /// The known maximum return r_max, needed by `normalization = "known_max"`
    /// (default: none).
    pub max_return: Option<f64>,
}

impl Default for TaskInfo {
    fn default() -> Self {
        TaskInfo {
            act_dim: 1,
            max_return: None,
        }
    }
}

impl TaskInfo {
    /// The action dimension and known maximum return of `env`.
    pub fn of(env: &dyn crate::env::Env) -> Self {
        TaskInfo {
            act_dim: env.action_space().dim(),
            max_return: env.max_return(),
        }
    }
}

/// Which strategy to build, with its settings; serde tag `kind`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StrategyConfig {
    /// Parameter-exploring Policy Gradients (the paper's method).
    Pgpe(PgpeConfig),
    /// Episodic REINFORCE with action-space exploration (Williams 1992).
    Reinforce(ReinforceConfig),
    /// Episodic Natural Actor-Critic with action-space exploration (Peters & Schaal 2008).
    Enac(EnacConfig),
    /// SPSA (Spall 1998, Eq. 16) and its Section 4.1 variants (LikeGrad, LocExp).
    Spsa(SpsaConfig),
    /// Evolution strategies (Section 4.2): ES Original, ES Derandom, ES Gradient (Eq. 17).
    Es(EsConfig),
    /// Separable natural evolution strategies (Schaul et al. 2011).
    Snes(SnesConfig),
    /// CMA-ES (Hansen's tutorial, 2016).
    Cmaes(CmaEsConfig),
}

impl Default for StrategyConfig {
    fn default() -> Self {
        StrategyConfig::Pgpe(PgpeConfig::default())
    }
}

impl StrategyConfig {
    /// One default configuration of every strategy kind (for `pgpe list` and the
    /// conformance tests).
    pub fn all_defaults() -> Vec<StrategyConfig> {
        vec![
            StrategyConfig::Pgpe(PgpeConfig::default()),
            StrategyConfig::Reinforce(ReinforceConfig::default()),
            StrategyConfig::Enac(EnacConfig::default()),
            StrategyConfig::Spsa(SpsaConfig::default()),
            StrategyConfig::Es(EsConfig::default()),
            StrategyConfig::Snes(SnesConfig::default()),
            StrategyConfig::Cmaes(CmaEsConfig::default()),
        ]
    }

    /// The same settings with the initial exploration width `sigma_init` set to `sigma`,
    /// checked; a `sigma` that is not finite and positive, and SPSA, which has no such
    /// width, are errors naming `field`.
    pub fn with_sigma_init(&self, sigma: f64, field: &str) -> Result<StrategyConfig> {
        crate::error::check_positive(field, sigma)?;
        let mut c = self.clone();
        match &mut c {
            StrategyConfig::Pgpe(c) => c.sigma_init = sigma,
            StrategyConfig::Reinforce(c) => c.sigma_init = sigma,
            StrategyConfig::Enac(c) => c.sigma_init = sigma,
            StrategyConfig::Es(c) => c.sigma_init = sigma,
            StrategyConfig::Snes(c) => c.sigma_init = sigma,
            StrategyConfig::Cmaes(c) => c.sigma_init = sigma,
            StrategyConfig::Spsa(_) => {
                return Err(Error::invalid(field, "SPSA has no sigma_init to set"));
            }
        }
        c.validate().map_err(|e| e.in_field(field))?;
        Ok(c)
    }

    /// The serde tag of the kind (`"pgpe"`).
    pub fn kind(&self) -> &'static str {
        match self {
            StrategyConfig::Pgpe(_) => "pgpe",
            StrategyConfig::Reinforce(_) => "reinforce",
            StrategyConfig::Enac(_) => "enac",
            StrategyConfig::Spsa(_) => "spsa",
            StrategyConfig::Es(_) => "es",
            StrategyConfig::Snes(_) => "snes",
            StrategyConfig::Cmaes(_) => "cmaes",
        }
    }

    /// Checks the settings; errors name the field (`strategy.samples`).
    pub fn validate(&self) -> Result<()> {
        match self {
            StrategyConfig::Pgpe(c) => c.validate(),
            StrategyConfig::Reinforce(c) => c.validate(),
            StrategyConfig::Enac(c) => c.validate(),
            StrategyConfig::Spsa(c) => c.validate(),
            StrategyConfig::Es(c) => c.validate(),
            StrategyConfig::Snes(c) => c.validate(),
            StrategyConfig::Cmaes(c) => c.validate(),
        }
        .map_err(|e| e.in_field("strategy"))
    }

    /// Builds the strategy starting at `init` for a task described by `task`.
    pub fn build(&self, init: &[f64], task: &TaskInfo) -> Result<Box<dyn Strategy>> {
        self.validate()?;
        let (act_dim, max_return) = (task.act_dim, task.max_return);
        Ok(match self {
            StrategyConfig::Reinforce(c) => Box::new(
                Reinforce::new(c.clone(), init.to_vec(), act_dim)
                    .map_err(|e| e.in_field("strategy"))?,
            ),
            StrategyConfig::Enac(c) => Box::new(
                Enac::new(c.clone(), init.to_vec(), act_dim).map_err(|e| e.in_field("strategy"))?,
            ),
            StrategyConfig::Pgpe(c) => Box::new(
                Pgpe::new(c.clone(), init.to_vec(), max_return)
                    .map_err(|e| e.in_field("strategy"))?,
            ),
            StrategyConfig::Spsa(c) => Box::new(
                Spsa::new(c.clone(), init.to_vec(), max_return)
                    .map_err(|e| e.in_field("strategy"))?,
            ),
            StrategyConfig::Es(c) => {
                Box::new(Es::new(c.clone(), init.to_vec()).map_err(|e| e.in_field("strategy"))?)
            }
            StrategyConfig::Snes(c) => {
                Box::new(Snes::new(c.clone(), init.to_vec()).map_err(|e| e.in_field("strategy"))?)
            }
            StrategyConfig::Cmaes(c) => {
                Box::new(CmaEs::new(c.clone(), init.to_vec()).map_err(|e| e.in_field("strategy"))?)
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigma_init_is_set_where_a_strategy_has_one_and_refused_for_spsa() {
        for c in StrategyConfig::all_defaults() {
            let set = c.with_sigma_init(0.25, "restart_sigma");
            if c.kind() == "spsa" {
                let err = set.unwrap_err().to_string();
                assert!(err.contains("restart_sigma"), "{err}");
                continue;
            }
            let set = set.unwrap();
            assert_ne!(set, c, "{}", c.kind());
            assert_eq!(set.with_sigma_init(1.0, "x").unwrap().kind(), c.kind());
            for bad in [0.0, -1.0, f64::NAN] {
                assert!(c.with_sigma_init(bad, "restart_sigma").is_err());
            }
        }
    }
}
