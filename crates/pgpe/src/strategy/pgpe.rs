//! # PGPE: Parameter-exploring Policy Gradients (Algorithm 1 of the paper)
//!
//! The controller parameters are drawn from a diagonal Gaussian θ ~ N(μ, diag σ²); each
//! sample is evaluated with one deterministic episode, and μ, σ follow the likelihood
//! gradient (Eq. 9–10) with Williams' step sizes α·σ².
//!
//! **Without symmetric sampling** (Algorithm 1, left; Eq. 11), N samples θₙ = μ + εₙ:
//!
//! ```text
//! Δμᵢ = α_μ Σₙ fₙ εₙᵢ,   Δσᵢ = α_σ Σₙ fₙ (εₙᵢ² − σᵢ²)/σᵢ,   fₙ = (rₙ − b)/(m − b)
//! ```
//!
//! **With symmetric sampling** (Algorithm 1, right; Eq. 13–15), N/2 pairs θ± = μ ± εₖ:
//!
//! ```text
//! Δμᵢ = α_μ Σₖ εₖᵢ (rₖ⁺ − rₖ⁻)/(2m − rₖ⁺ − rₖ⁻)
//! Δσᵢ = α_σ Σₖ (r̄ₖ − b)/(m − b) · (εₖᵢ² − σᵢ²)/σᵢ,     r̄ₖ = (rₖ⁺ + rₖ⁻)/2
//! ```
//!
//! m is the best single return seen so far, including the current batch (Eq. 15,
//! [`Normalization::Adaptive`]); [`Normalization::KnownMax`] divides by the known
//! maximum return instead (Table 1, version 4) and [`Normalization::None`] uses the
//! plain Eqs. 11, 13, 14. The baseline is the moving average b ← 0.9·b + 0.1·r̄ over
//! batches (r̄ = mean return of the batch), computed after the batch's signals.
//!
//! Details the paper leaves open follow the authors' code (PyBrain `pgpe.py`), each a
//! named field: the first batch only seeds b (no parameter change); the divisions are
//! guarded (r⁺ = r⁻ ⇒ f_μ = 0, m = b ⇒ f = 0); σ follows only positive signals
//! ([`SigmaUpdate::PositiveOnly`]; [`SigmaUpdate::Always`] is the literal Eq. 14/15);
//! σ is kept above `min_sigma`, which the literal variant needs (σ can otherwise reach 0
//! or below). Defaults: α_μ = 0.2, α_σ = 0.1, σ_init = 2.0 (paper §3, "in all tasks").
//!
//! Candidate order of [`Strategy::ask`]:
//!
//! ```text
//! symmetric:      [ μ+ε₁, μ−ε₁, μ+ε₂, μ−ε₂, … ]   (samples/2 pairs)
//! not symmetric:  [ μ+ε₁, μ+ε₂, … ]               (samples)
//! ```
//!
//! ## References
//! 1. F. Sehnke, C. Osendorfer, T. Rückstieß, A. Graves, J. Peters, J. Schmidhuber,
//!    "Parameter-exploring policy gradients", Neural Networks 23(4):551–559, 2010.
//! 2. R. J. Williams, "Simple statistical gradient-following algorithms for
//!    connectionist reinforcement learning", Machine Learning 8:229–256, 1992.
//! 3. PyBrain, `pybrain/optimization/finitedifference/pgpe.py` (the authors' code).

use serde::{Deserialize, Serialize};

use super::kernels::{self, Scale};
use super::{Population, Strategy, StrategyStats, check_returns};
use crate::error::{check_positive, check_range};
use crate::rng::standard_normal;
use crate::{Error, Result};

/// How returns are normalised (Eq. 15, or Table 1 version 4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalization {
    /// Eq. 15 with m = the best return seen so far (default).
    #[default]
    Adaptive,
    /// Divide by the environment's known maximum return r_max (Table 1, version 4).
    KnownMax,
    /// No normalisation (Eqs. 11, 13, 14 as printed).
    None,
}

/// When σ is updated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SigmaUpdate {
    /// Only when the sample's (or pair's) baseline signal is positive, as the authors'
    /// code does (default).
    #[default]
    PositiveOnly,
    /// Always, as Eq. 14/15 are printed.
    Always,
}

/// Settings of [`Pgpe`]. `Default` is the paper's configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PgpeConfig {
    /// α_μ, step size of the mean (default: 0.2).
    pub learning_rate: f64,
    /// α_σ, step size of the standard deviations (default: 0.1).
    pub sigma_learning_rate: f64,
    /// σ_init, the initial standard deviation of every parameter (default: 2.0).
    pub sigma_init: f64,
    /// Symmetric sampling θ± = μ ± ε (Eq. 12–14) (default: true).
    pub symmetric: bool,
    /// Episodes per update N: with symmetric sampling an even number (N/2 pairs)
    /// (default: 2, one pair).
    pub samples: usize,
    /// Reward normalisation (default: adaptive, Eq. 15).
    pub normalization: Normalization,
    /// Decay of the moving-average baseline, b ← decay·b + (1 − decay)·r̄ (default: 0.9).
    pub baseline_decay: f64,
    /// When σ is updated (default: positive_only, the authors' code).
    pub sigma_update: SigmaUpdate,
    /// Floor applied to every σᵢ after each update (default: 1e-6).
    pub min_sigma: f64,
}

impl Default for PgpeConfig {
    fn default() -> Self {
        PgpeConfig {
            learning_rate: 0.2,
            sigma_learning_rate: 0.1,
            sigma_init: 2.0,
            symmetric: true,
            samples: 2,
            normalization: Normalization::Adaptive,
            baseline_decay: 0.9,
            sigma_update: SigmaUpdate::PositiveOnly,
            min_sigma: 1e-6,
        }
    }
}

impl PgpeConfig {
    /// Checks every field; errors name the field (`samples`).
    pub fn validate(&self) -> Result<()> {
        check_positive("learning_rate", self.learning_rate)?;
        check_positive("sigma_learning_rate", self.sigma_learning_rate)?;
        check_positive("sigma_init", self.sigma_init)?;
        if self.min_sigma.is_nan() || self.min_sigma < 0.0 || !self.min_sigma.is_finite() {
            return Err(Error::invalid(
                "min_sigma",
                format!("must be finite and ≥ 0, got {}", self.min_sigma),
            ));
        }
        if self.min_sigma > self.sigma_init {
            return Err(Error::invalid(
                "min_sigma",
                format!("must not exceed sigma_init = {}", self.sigma_init),
            ));
        }
        check_range("baseline_decay", self.baseline_decay, 0.0, 1.0)?;
        if self.samples == 0 {
            return Err(Error::invalid("samples", "must be at least 1"));
        }
        if self.symmetric && !self.samples.is_multiple_of(2) {
            return Err(Error::invalid(
                "samples",
                format!(
                    "must be even with symmetric sampling (pairs μ ± ε), got {}",
                    self.samples
                ),
            ));
        }
        Ok(())
    }
}

/// PGPE state: the search distribution N(μ, diag σ²), the baseline b and the best
/// return m.
#[derive(Clone, Debug)]
pub struct Pgpe {
    config: PgpeConfig,
    mu: Vec<f64>,
    sigma: Vec<f64>,
    /// The perturbations of the last ask: one row of length P per sample (or per pair).
    eps: Vec<f64>,
    /// Candidates of the last ask not yet told.
    pending: Option<usize>,
    /// b, m and the update of Algorithm 1.
    learner: LikelihoodUpdate,
}

impl Pgpe {
    /// PGPE starting at μ = `init`, σ = σ_init. `max_return` is required (and must be
    /// > 0) for [`Normalization::KnownMax`]; errors name the field.
    pub fn new(config: PgpeConfig, init: Vec<f64>, max_return: Option<f64>) -> Result<Self> {
        config.validate()?;
        let scale = scale_for(config.normalization, max_return)?;
        let dim = init.len();
        let directions = if config.symmetric {
            config.samples / 2
        } else {
            config.samples
        };
        Ok(Pgpe {
            sigma: vec![config.sigma_init; dim],
            eps: vec![0.0; directions * dim],
            learner: LikelihoodUpdate::new(dim, scale, true),
            mu: init,
            pending: None,
            config,
        })
    }

    /// The standard deviations σ.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// The settings.
    pub fn config(&self) -> &PgpeConfig {
        &self.config
    }
}

/// The return scaling of a [`Normalization`]; `max_return` is the environment's known
/// maximum return, required (and > 0) for [`Normalization::KnownMax`].
pub(crate) fn scale_for(normalization: Normalization, max_return: Option<f64>) -> Result<Scale> {
    Ok(match normalization {
        Normalization::Adaptive => Scale::Adaptive,
        Normalization::None => Scale::None,
        Normalization::KnownMax => match max_return {
            Some(r) if r.is_finite() && r > 0.0 => Scale::KnownMax(r),
            Some(r) => {
                return Err(Error::invalid(
                    "normalization",
                    format!("known_max needs a maximum return > 0, the environment reports {r}"),
                ));
            }
            None => {
                return Err(Error::invalid(
                    "normalization",
                    "known_max needs an environment with a known maximum return",
                ));
            }
        },
    })
}

/// Draws the perturbations εₖ = σ ⊙ zₖ, z ~ N(0, I), one row of `eps` per sample (or
/// pair), and writes the candidates to `pop` in PGPE's order (μ+ε₁, μ−ε₁, … with
/// symmetric sampling, μ+ε₁, μ+ε₂, … without). Shared with SPSA's Gaussian variants
/// and ES Gradient, so that their draws are PGPE's draws.
pub(crate) fn ask_gaussian(
    rng: &mut dyn rand::Rng,
    mu: &[f64],
    sigma: &[f64],
    symmetric: bool,
    eps: &mut [f64],
    pop: &mut Population,
) {
    let dim = mu.len();
    let directions = eps.len().checked_div(dim).unwrap_or(0);
    pop.resize(
        if symmetric {
            2 * directions
        } else {
            directions
        },
        dim,
    );
    for (k, eps) in eps.chunks_exact_mut(dim.max(1)).enumerate() {
        for (e, s) in eps.iter_mut().zip(sigma) {
            *e = s * standard_normal(rng);
        }
        if symmetric {
            for ((p, m), e) in pop.row_mut(2 * k).iter_mut().zip(mu).zip(&*eps) {
                *p = m + e;
            }
            for ((p, m), e) in pop.row_mut(2 * k + 1).iter_mut().zip(mu).zip(&*eps) {
                *p = m - e;
            }
        } else {
            for ((p, m), e) in pop.row_mut(k).iter_mut().zip(mu).zip(&*eps) {
                *p = m + e;
            }
        }
    }
}

/// The update of Algorithm 1 (Eqs. 11, 13–15) as a reusable piece: the baseline b, the
/// best return m and the step accumulators. PGPE, SPSA's likelihood variants (Section
/// 4.1) and ES Gradient (Eq. 17) all learn through [`LikelihoodUpdate::tell`], so SPSA
/// LocExp is PGPE by construction.
#[derive(Clone, Debug)]
pub(crate) struct LikelihoodUpdate {
    scale: Scale,
    /// Whether σ follows Eq. 14/15 (false: σ is left as it is, set by the caller).
    learn_sigma: bool,
    baseline: Option<f64>,
    best: Option<f64>,
    delta_mu: Vec<f64>,
    delta_sigma: Vec<f64>,
}

impl LikelihoodUpdate {
    /// A learner for `dim` parameters with no baseline and no best return yet.
    pub(crate) fn new(dim: usize, scale: Scale, learn_sigma: bool) -> Self {
        LikelihoodUpdate {
            scale,
            learn_sigma,
            baseline: None,
            best: None,
            delta_mu: vec![0.0; dim],
            delta_sigma: vec![0.0; dim],
        }
    }

    /// The moving-average baseline b, once seeded.
    pub(crate) fn baseline(&self) -> Option<f64> {
        self.baseline
    }

    /// The best single return m so far, once set.
    pub(crate) fn best(&self) -> Option<f64> {
        self.best
    }

    /// One update of μ (and σ if learned) from the perturbations `eps` of the last ask
    /// (one row per sample, or per pair with `config.symmetric`) and their `returns`
    /// (already checked). Uses `learning_rate`, `sigma_learning_rate`, `symmetric`,
    /// `baseline_decay`, `sigma_update` and `min_sigma` of `config`.
    pub(crate) fn tell(
        &mut self,
        config: &PgpeConfig,
        eps: &[f64],
        returns: &[f64],
        mu: &mut [f64],
        sigma: &mut [f64],
    ) {
        // m includes the current batch before the signals are formed (authors' code).
        let batch_best = returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let best = self.best.map_or(batch_best, |m| m.max(batch_best));
        self.best = Some(best);
        let batch_mean = returns.iter().sum::<f64>() / returns.len() as f64;
        let Some(b) = self.baseline else {
            // The first batch only seeds the baseline.
            self.baseline = Some(batch_mean);
            return;
        };
        let dim = mu.len();
        let (a_mu, a_sigma) = (config.learning_rate, config.sigma_learning_rate);
        let allow_sigma = |f: f64| {
            self.learn_sigma
                && match config.sigma_update {
                    SigmaUpdate::PositiveOnly => f > 0.0,
                    SigmaUpdate::Always => true,
                }
        };
        for (k, eps) in eps.chunks_exact(dim.max(1)).enumerate() {
            if config.symmetric {
                let (rp, rm) = (returns[2 * k], returns[2 * k + 1]);
                let f_mu = kernels::pair_mu_signal(rp, rm, best, self.scale);
                kernels::add_mu_step(&mut self.delta_mu, eps, a_mu, f_mu);
                let f_sigma = kernels::baseline_signal(0.5 * (rp + rm), b, best, self.scale);
                if allow_sigma(f_sigma) {
                    kernels::add_sigma_step(&mut self.delta_sigma, eps, sigma, a_sigma, f_sigma);
                }
            } else {
                let f = kernels::baseline_signal(returns[k], b, best, self.scale);
                kernels::add_mu_step(&mut self.delta_mu, eps, a_mu, f);
                if allow_sigma(f) {
                    kernels::add_sigma_step(&mut self.delta_sigma, eps, sigma, a_sigma, f);
                }
            }
        }
        kernels::apply_step(mu, &mut self.delta_mu);
        if self.learn_sigma {
            kernels::apply_sigma_step(sigma, &mut self.delta_sigma, config.min_sigma);
        }
        self.baseline = Some(kernels::ema(b, batch_mean, config.baseline_decay));
    }
}

impl Strategy for Pgpe {
    fn name(&self) -> &'static str {
        "pgpe"
    }

    fn dim(&self) -> usize {
        self.mu.len()
    }

    fn popsize(&self) -> usize {
        self.config.samples
    }

    fn ask(&mut self, rng: &mut dyn rand::Rng, pop: &mut Population) {
        let symmetric = self.config.symmetric;
        ask_gaussian(rng, &self.mu, &self.sigma, symmetric, &mut self.eps, pop);
        self.pending = Some(self.config.samples);
    }

    fn tell(&mut self, returns: &[f64]) -> Result<()> {
        check_returns(self.pending, returns)?;
        self.pending = None;
        let (mu, sigma) = (&mut self.mu, &mut self.sigma);
        self.learner
            .tell(&self.config, &self.eps, returns, mu, sigma);
        Ok(())
    }

    fn center(&self) -> &[f64] {
        &self.mu
    }

    fn stats(&self) -> StrategyStats {
        StrategyStats {
            mean_sigma: Some(self.sigma.iter().sum::<f64>() / self.sigma.len().max(1) as f64),
            baseline: self.learner.baseline(),
            best: self.learner.best(),
        }
    }
}
