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
//! let mut strategy = StrategyConfig::Pgpe(PgpeConfig::default()).build(&[0.0; 3], None)?;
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

pub mod kernels;
pub mod pgpe;

use serde::{Deserialize, Serialize};

use crate::rng::Rng;
use crate::{Error, Result};
pub use pgpe::{Normalization, Pgpe, PgpeConfig, SigmaUpdate};

/// The candidates of one generation: a `len × dim` row-major matrix of parameter vectors,
/// owned by the caller and reused across generations (no allocation once sized).
#[derive(Clone, Debug, Default)]
pub struct Population {
    dim: usize,
    params: Vec<f64>,
}

impl Population {
    /// An empty population; [`Strategy::ask`] sizes it.
    pub fn new() -> Self {
        Population::default()
    }

    /// Resizes to `len` candidates of dimension `dim` (contents unspecified afterwards).
    pub fn resize(&mut self, len: usize, dim: usize) {
        self.dim = dim;
        self.params.resize(len * dim, 0.0);
    }

    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.params.len().checked_div(self.dim).unwrap_or(0)
    }

    /// Whether there are no candidates.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Length of each parameter vector.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Candidate `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.params[i * self.dim..(i + 1) * self.dim]
    }

    /// Candidate `i`, writable.
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.params[i * self.dim..(i + 1) * self.dim]
    }

    /// The candidates in order.
    pub fn rows(&self) -> std::slice::ChunksExact<'_, f64> {
        self.params.chunks_exact(self.dim.max(1))
    }

    /// The whole matrix, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.params
    }
}

/// What a strategy can report about its state (for logs and observers).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StrategyStats {
    /// Mean exploration standard deviation, if the strategy has one.
    pub mean_sigma: Option<f64>,
    /// The moving-average baseline b, once set.
    pub baseline: Option<f64>,
    /// The best single return seen so far (m of Eq. 15), once set.
    pub best: Option<f64>,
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
    fn ask(&mut self, rng: &mut Rng, pop: &mut Population);
    /// Learns from one return per candidate of the last `ask`, in the same order.
    /// Errors: [`Error::TellBeforeAsk`], [`Error::BatchMismatch`], or
    /// [`Error::NonFiniteReturn`] for a NaN/infinite return (the state is then unchanged).
    fn tell(&mut self, returns: &[f64]) -> Result<()>;
    /// The current centre of the search (μ for PGPE).
    fn center(&self) -> &[f64];
    /// Diagnostics.
    fn stats(&self) -> StrategyStats {
        StrategyStats::default()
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

/// Which strategy to build, with its settings; serde tag `kind`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StrategyConfig {
    /// Parameter-exploring Policy Gradients (the paper's method).
    Pgpe(PgpeConfig),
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
        vec![StrategyConfig::Pgpe(PgpeConfig::default())]
    }

    /// The serde tag of the kind (`"pgpe"`).
    pub fn kind(&self) -> &'static str {
        match self {
            StrategyConfig::Pgpe(_) => "pgpe",
        }
    }

    /// Checks the settings; errors name the field (`strategy.samples`).
    pub fn validate(&self) -> Result<()> {
        match self {
            StrategyConfig::Pgpe(c) => c.validate(),
        }
        .map_err(|e| e.in_field("strategy"))
    }

    /// Builds the strategy starting at `init`; `max_return` is the environment's known
    /// maximum return (needed by `normalization = "known_max"`).
    pub fn build(&self, init: &[f64], max_return: Option<f64>) -> Result<Box<dyn Strategy>> {
        self.validate()?;
        Ok(match self {
            StrategyConfig::Pgpe(c) => Box::new(
                Pgpe::new(c.clone(), init.to_vec(), max_return)
                    .map_err(|e| e.in_field("strategy"))?,
            ),
        })
    }
}
