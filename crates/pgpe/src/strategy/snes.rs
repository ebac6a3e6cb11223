//! # SNES: separable natural evolution strategies
//!
//! A diagonal Gaussian search distribution N(μ, diag σ²) over n parameters, moved along
//! the natural gradient of the expected fitness with NES utilities instead of raw
//! returns. One generation of λ candidates:
//!
//! ```text
//! sₖ ~ N(0, I),  xₖ = μ + σ ⊙ sₖ                    k = 1..λ   (ask, row by row)
//! uₖ = NES utility of xₖ's return                    (shaping::nes_utilities, Σ uₖ = 0)
//! ∇_μ = Σₖ uₖ sₖ,   ∇_σ = Σₖ uₖ (sₖ² − 1)
//! μ ← μ + η_μ · σ ⊙ ∇_μ
//! σ ← σ ⊙ exp(η_σ/2 · ∇_σ)                           (then σ ≥ min_sigma)
//! ```
//!
//! Defaults (Wierstra et al. 2014, Table 1; EvoTorch uses the same):
//! λ = 4 + ⌊3 ln n⌋, η_μ = 1, η_σ = 0.2 (3 + ln n)/√n, computed with n = max(n, 1).
//! The σ step is the natural gradient in log-σ coordinates, half of PGPE's σ²-scaled
//! step (see `kernels::add_log_sigma_step`); SNES is PGPE's closest relative: PGPE with
//! plain sampling, NES utilities and a multiplicative σ step, with η_μ = 1 in units of σ.
//!
//! Candidate order of [`Strategy::ask`]: x₁ … x_λ, each drawing its n normals in
//! coordinate order. [`Strategy::center`] is μ.
//!
//! ## References
//! 1. T. Schaul, T. Glasmachers, J. Schmidhuber, "High dimensions and heavy tails for
//!    natural evolution strategies", GECCO 2011 (SNES).
//! 2. D. Wierstra, T. Schaul, T. Glasmachers, Y. Sun, J. Peters, J. Schmidhuber,
//!    "Natural evolution strategies", JMLR 15:949–980, 2014 (Algorithm 6, the default
//!    settings in Table 1).

use serde::{Deserialize, Serialize};

use super::shaping::{Ranks, nes_utilities};
use super::{MAX_POPSIZE, Population, Strategy, StrategyStats, check_returns};
use crate::error::{check_non_negative, check_positive};
use crate::rng::fill_standard_normal;
use crate::{Error, Result};

/// Settings of [`Snes`]. `Default` is the published defaults: λ, η_σ from the dimension,
/// η_μ = 1, σ_init = 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SnesConfig {
    /// λ, candidates (episodes) per generation; none: 4 + ⌊3 ln n⌋ (default: none).
    pub popsize: Option<usize>,
    /// Initial standard deviation of every parameter (default: 1.0).
    pub sigma_init: f64,
    /// η_μ, the centre's learning rate (default: 1.0).
    pub center_learning_rate: f64,
    /// η_σ, the step sizes' learning rate; none: 0.2 (3 + ln n)/√n (default: none).
    pub sigma_learning_rate: Option<f64>,
    /// Floor of every σᵢ after a step (default: 0.0, no floor).
    pub min_sigma: f64,
}

impl Default for SnesConfig {
    fn default() -> Self {
        SnesConfig {
            popsize: None,
            sigma_init: 1.0,
            center_learning_rate: 1.0,
            sigma_learning_rate: None,
            min_sigma: 0.0,
        }
    }
}

impl SnesConfig {
    /// Checks every field; errors name the field (`popsize`).
    pub fn validate(&self) -> Result<()> {
        if let Some(p) = self.popsize
            && !(2..=MAX_POPSIZE).contains(&p)
        {
            return Err(Error::invalid(
                "popsize",
                format!("must lie in [2, {MAX_POPSIZE}], got {p}"),
            ));
        }
        check_positive("sigma_init", self.sigma_init)?;
        check_positive("center_learning_rate", self.center_learning_rate)?;
        if let Some(eta) = self.sigma_learning_rate {
            check_non_negative("sigma_learning_rate", eta)?;
        }
        check_non_negative("min_sigma", self.min_sigma)?;
        if self.min_sigma > self.sigma_init {
            return Err(Error::invalid(
                "min_sigma",
                format!("must not exceed sigma_init = {}", self.sigma_init),
            ));
        }
        Ok(())
    }

    /// λ for `dim` parameters: the setting, or [`default_popsize`].
    pub fn popsize_for(&self, dim: usize) -> usize {
        self.popsize.unwrap_or_else(|| default_popsize(dim))
    }

    /// η_σ for `dim` parameters: the setting, or [`default_sigma_learning_rate`].
    pub fn sigma_learning_rate_for(&self, dim: usize) -> f64 {
        self.sigma_learning_rate
            .unwrap_or_else(|| default_sigma_learning_rate(dim))
    }
}

/// λ = 4 + ⌊3 ln n⌋ with n = max(n, 1).
pub fn default_popsize(dim: usize) -> usize {
    4 + (3.0 * (dim.max(1) as f64).ln()).floor() as usize
}

/// η_σ = 0.2 (3 + ln n)/√n with n = max(n, 1).
pub fn default_sigma_learning_rate(dim: usize) -> f64 {
    let n = dim.max(1) as f64;
    0.2 * (3.0 + n.ln()) / n.sqrt()
}

/// One SNES step from λ standard-normal rows `noise` (λ × n, row-major) and their
/// utilities: μ += η_μ σ ⊙ Σₖ uₖ sₖ, then σ ⊙= exp(η_σ/2 Σₖ uₖ (sₖ² − 1)), σ ≥ `floor`.
/// The μ step uses σ before its own step.
///
/// # Panics
/// If the lengths disagree (`noise.len() != utilities.len() · mu.len()`, `sigma.len() !=
/// mu.len()`).
pub fn snes_step(
    mu: &mut [f64],
    sigma: &mut [f64],
    noise: &[f64],
    utilities: &[f64],
    eta_mu: f64,
    eta_sigma: f64,
    floor: f64,
) {
    let n = mu.len();
    assert_eq!(sigma.len(), n, "one σ per parameter");
    assert_eq!(noise.len(), utilities.len() * n, "λ rows of n normals");
    for i in 0..n {
        let (mut g_mu, mut g_sigma) = (0.0, 0.0);
        for (k, &u) in utilities.iter().enumerate() {
            let s = noise[k * n + i];
            g_mu += u * s;
            g_sigma += u * (s * s - 1.0);
        }
        mu[i] += eta_mu * sigma[i] * g_mu;
        sigma[i] = (sigma[i] * (0.5 * eta_sigma * g_sigma).exp()).max(floor);
    }
}

/// Separable NES (see the module docs). Its whole state serialises: the normals of the
/// last `ask` are kept, so a strategy saved between `ask` and `tell` tells the same.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Snes {
    config: SnesConfig,
    mu: Vec<f64>,
    sigma: Vec<f64>,
    popsize: usize,
    eta_sigma: f64,
    /// The λ × n normals sₖ of the last ask, row-major.
    noise: Vec<f64>,
    /// The candidate count of the last ask, until its tell.
    pending: Option<usize>,
    /// Scratch of tell (written in full before it is read).
    #[serde(skip)]
    utilities: Vec<f64>,
    #[serde(skip)]
    ranks: Ranks,
}

impl Snes {
    /// SNES starting at μ = `init` with σ = σ_init.
    pub fn new(config: SnesConfig, init: Vec<f64>) -> Result<Self> {
        config.validate()?;
        let dim = init.len();
        let popsize = config.popsize_for(dim);
        let eta_sigma = config.sigma_learning_rate_for(dim);
        Ok(Snes {
            sigma: vec![config.sigma_init; dim],
            mu: init,
            popsize,
            eta_sigma,
            noise: vec![0.0; popsize * dim],
            pending: None,
            utilities: Vec::new(),
            ranks: Default::default(),
            config,
        })
    }

    /// The settings.
    pub fn config(&self) -> &SnesConfig {
        &self.config
    }

    /// The step sizes σ.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// η_σ in use (the setting or the default for this dimension).
    pub fn sigma_learning_rate(&self) -> f64 {
        self.eta_sigma
    }
}

impl Strategy for Snes {
    fn save(&self) -> super::SavedStrategy {
        super::SavedStrategy::Snes(self.clone())
    }
    fn name(&self) -> &'static str {
        "snes"
    }

    fn dim(&self) -> usize {
        self.mu.len()
    }

    fn popsize(&self) -> usize {
        self.popsize
    }

    fn ask(&mut self, rng: &mut dyn rand::Rng, pop: &mut Population) {
        let (n, lambda) = (self.mu.len(), self.popsize);
        self.noise.resize(lambda * n, 0.0);
        fill_standard_normal(rng, &mut self.noise);
        pop.resize(lambda, n);
        for k in 0..lambda {
            let s = &self.noise[k * n..(k + 1) * n];
            for (((x, m), sd), z) in pop
                .row_mut(k)
                .iter_mut()
                .zip(&self.mu)
                .zip(&self.sigma)
                .zip(s)
            {
                *x = m + sd * z;
            }
        }
        self.pending = Some(lambda);
    }

    fn tell(&mut self, returns: &[f64]) -> Result<()> {
        check_returns(self.pending, returns)?;
        self.utilities.resize(returns.len(), 0.0);
        nes_utilities(returns, &mut self.ranks, &mut self.utilities);
        snes_step(
            &mut self.mu,
            &mut self.sigma,
            &self.noise,
            &self.utilities,
            self.config.center_learning_rate,
            self.eta_sigma,
            self.config.min_sigma,
        );
        self.pending = None;
        Ok(())
    }

    fn center(&self) -> &[f64] {
        &self.mu
    }

    fn stats(&self) -> StrategyStats {
        let mean_sigma = (!self.sigma.is_empty())
            .then(|| self.sigma.iter().sum::<f64>() / self.sigma.len() as f64);
        StrategyStats {
            mean_sigma,
            ..StrategyStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng_from_seed;

    #[test]
    fn defaults_by_hand() {
        // 4 + ⌊3 ln n⌋: ln 1 = 0, 3 ln 2 = 2.08, 3 ln 10 = 6.91, 3 ln 40 = 11.07
        assert_eq!(default_popsize(0), 4);
        assert_eq!(default_popsize(1), 4);
        assert_eq!(default_popsize(2), 6);
        assert_eq!(default_popsize(10), 10);
        assert_eq!(default_popsize(40), 15);
        // 0.2 (3 + ln n)/√n: n = 1 → 0.6; n = 100 → 0.2 · 7.60517 / 10 = 0.152103
        assert!((default_sigma_learning_rate(1) - 0.6).abs() < 1e-15);
        assert!((default_sigma_learning_rate(100) - 0.152_103).abs() < 1e-6);
        let c = SnesConfig {
            popsize: Some(7),
            sigma_learning_rate: Some(0.05),
            ..SnesConfig::default()
        };
        assert_eq!(
            (c.popsize_for(10), c.sigma_learning_rate_for(10)),
            (7, 0.05)
        );
    }

    #[test]
    fn step_by_hand() {
        // λ = 2: utilities +½ (best), −½. n = 2, μ = 0, σ = (1, 2).
        // s₁ = (1, 0.5) best, s₂ = (−1, 2):
        // ∇_μ = ½ s₁ − ½ s₂ = (1, −0.75); μ' = σ ⊙ ∇_μ = (1, −1.5)
        // ∇_σ = ½ (0, −0.75) − ½ (0, 3) = (0, −1.875); σ' = σ ⊙ exp(0.4/2 · ∇_σ)
        let (mut mu, mut sigma) = ([0.0, 0.0], [1.0, 2.0]);
        let noise = [1.0, 0.5, -1.0, 2.0];
        let (mut order, mut u) = (Ranks::default(), [0.0; 2]);
        nes_utilities(&[3.0, -1.0], &mut order, &mut u);
        assert_eq!(u, [0.5, -0.5]);
        snes_step(&mut mu, &mut sigma, &noise, &u, 1.0, 0.4, 0.0);
        assert_eq!(mu, [1.0, -1.5]);
        assert_eq!(sigma[0], 1.0);
        assert!((sigma[1] - 2.0 * (-0.375f64).exp()).abs() < 1e-15);
        // η_μ scales the μ step; the floor holds σ
        let (mut mu, mut sigma) = ([0.0, 0.0], [1.0, 2.0]);
        snes_step(&mut mu, &mut sigma, &noise, &u, 0.5, 0.4, 1.9);
        assert_eq!(mu, [0.5, -0.75]);
        assert_eq!(sigma, [1.9, 1.9]);
    }

    #[test]
    fn ask_and_tell_follow_the_equations() {
        let mut s = Snes::new(SnesConfig::default(), vec![1.0, -1.0, 0.5]).unwrap();
        assert_eq!(s.popsize(), 7); // 4 + ⌊3 ln 3⌋ = 4 + 3
        let (mut rng, mut pop) = (rng_from_seed(5), Population::new());
        s.ask(&mut rng, &mut pop);
        // the candidates are μ + σ ⊙ s with the draws of one generator, row by row
        let mut again = rng_from_seed(5);
        let mut z = vec![0.0; 21];
        fill_standard_normal(&mut again, &mut z);
        for k in 0..7 {
            for i in 0..3 {
                assert_eq!(pop.row(k)[i], [1.0, -1.0, 0.5][i] + z[k * 3 + i]);
            }
        }
        let returns: Vec<f64> = pop
            .rows()
            .map(|x| -x.iter().map(|v| v * v).sum::<f64>())
            .collect();
        // the expected state, through the pure pieces
        let (mut order, mut u) = (Ranks::default(), vec![0.0; 7]);
        nes_utilities(&returns, &mut order, &mut u);
        let (mut mu, mut sigma) = (vec![1.0, -1.0, 0.5], vec![1.0; 3]);
        snes_step(
            &mut mu,
            &mut sigma,
            &z,
            &u,
            1.0,
            default_sigma_learning_rate(3),
            0.0,
        );
        // a copy saved between ask and tell tells the same
        let json = serde_json::to_string(&s).unwrap();
        let mut restored: Snes = serde_json::from_str(&json).unwrap();
        s.tell(&returns).unwrap();
        restored.tell(&returns).unwrap();
        assert_eq!(s.center(), &mu[..]);
        assert_eq!(s.sigma(), &sigma[..]);
        assert_eq!(restored.center(), s.center());
        assert_eq!(restored.sigma(), s.sigma());
        assert!(s.tell(&returns).is_err(), "tell twice");
    }

    #[test]
    fn converges_on_the_sphere() {
        let mut s = Snes::new(SnesConfig::default(), vec![3.0; 5]).unwrap();
        let (mut rng, mut pop) = (rng_from_seed(9), Population::new());
        for _ in 0..400 {
            s.ask(&mut rng, &mut pop);
            let r: Vec<f64> = pop
                .rows()
                .map(|x| -x.iter().map(|v| v * v).sum::<f64>())
                .collect();
            s.tell(&r).unwrap();
        }
        let f: f64 = s.center().iter().map(|v| v * v).sum();
        assert!(f < 1e-12, "f(μ) = {f}");
    }

    #[test]
    fn validate_names_the_field() {
        let field = |c: SnesConfig| match c.validate() {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let d = SnesConfig::default;
        assert_eq!(
            field(SnesConfig {
                popsize: Some(1),
                ..d()
            }),
            "popsize"
        );
        assert_eq!(
            field(SnesConfig {
                sigma_init: 0.0,
                ..d()
            }),
            "sigma_init"
        );
        assert_eq!(
            field(SnesConfig {
                center_learning_rate: f64::NAN,
                ..d()
            }),
            "center_learning_rate"
        );
        assert_eq!(
            field(SnesConfig {
                sigma_learning_rate: Some(-1.0),
                ..d()
            }),
            "sigma_learning_rate"
        );
        assert_eq!(
            field(SnesConfig {
                min_sigma: 2.0,
                ..d()
            }),
            "min_sigma"
        );
        assert!(d().validate().is_ok());
    }
}
