//! # SPSA and the Section 4.1 variants that morph it into PGPE
//!
//! Simultaneous perturbation stochastic approximation (Spall 1998), in the maximisation
//! form, one symmetric pair of evaluations per iteration k = 0, 1, 2, …:
//!
//! ```text
//! c_k = c/(k+1)^γ                         perturbation size (paper: ε(t) = ε(0)/t^γ)
//! a_k = a/(k+1+A)^α                       step size        (paper: α = a/(t+A)^E)
//! Δ = c_k·u,  uᵢ ∈ {−1, +1} equiprobable  (Bernoulli sampling)
//! y± = R(θ ± Δ)
//! θᵢ ← θᵢ + a_k (y⁺ − y⁻)/(2 c_k uᵢ)      Eq. 16 (Spall's form, with the uᵢ)
//! ```
//!
//! The paper's Eq. 16 is printed for minimisation and without the uᵢ, which for ±c_k
//! perturbations is only its sign; we implement Spall's form (spec §2.1.2). Spall's
//! recommended exponents α = 0.602, γ = 0.101 are the defaults.
//!
//! `schedule = fixed` keeps the perturbation size at c_k = c for every k (the default,
//! `decaying`, is the schedule above).
//!
//! Section 4.1 makes three changes, each a field of [`SpsaConfig`]:
//!
//! 1. `sampling = gaussian`: Δᵢ ~ N(0, c_k²) (the paper's N(0, ε(t)), read as a standard
//!    deviation); the paper words its LikeGrad as "Gaussian sampling … with fixed
//!    variance, just as the range of uniform sampling is fixed in SPSA", which
//!    `schedule = fixed` reads literally (σ = c throughout), the default reading keeping
//!    SPSA's decaying c_k;
//! 2. `gradient = likelihood`: the likelihood-gradient μ update of PGPE, Eq. 13 with the
//!    Eq. 15 normalisation, Δθ = α_μ·Δ·(y⁺ − y⁻)/(2m − y⁺ − y⁻) with m the best return so
//!    far and a constant α_μ = `learning_rate` ("SPSA LikeGrad": the exploration width
//!    stays on the c_k schedule, not learned);
//! 3. `adapt_sigma = true`: per-parameter σ, initialised to c and learned with Eq. 14/15,
//!    σᵢ ← σᵢ + α_σ (r̄ − b)/(m − b)·(Δᵢ² − σᵢ²)/σᵢ ("SPSA LocExp").
//!
//! The likelihood variants learn through the same code as [`Pgpe`](super::Pgpe)
//! (`LikelihoodUpdate` and `ask_gaussian` in `pgpe.rs`) with one symmetric pair per
//! iteration: SPSA LocExp *is* PGPE with `sigma_init = c` (bitwise, checked by
//! `tests/spsa_locexp_is_pgpe.rs`). As in PGPE, their first iteration only seeds the
//! baseline b. Bernoulli sampling with the likelihood gradient (σ fixed) is also
//! accepted: it is PyBrain's `SimpleSPSA` with Spall's c_k schedule.
//!
//! Rejected combinations (by [`SpsaConfig::validate`]): the finite-difference gradient
//! with Gaussian sampling (Spall's gradient needs bounded inverse moments E|1/Δᵢ|, which
//! a Gaussian lacks), and `adapt_sigma` without Gaussian sampling and the likelihood
//! gradient (with ±c perturbations Δᵢ² − σᵢ² is always 0).
//!
//! Candidate order of [`Strategy::ask`]: `[θ + Δ, θ − Δ]`.
//!
//! ## References
//! 1. J. C. Spall, "Implementation of the simultaneous perturbation algorithm for
//!    stochastic optimization", IEEE Trans. Aerospace and Electronic Systems
//!    34(3):817–823, 1998 (the gain sequences and α = 0.602, γ = 0.101).
//! 2. J. C. Spall, "An overview of the simultaneous perturbation method for efficient
//!    optimization", Johns Hopkins APL Technical Digest 19(4):482–492, 1998.
//! 3. F. Sehnke et al., "Parameter-exploring policy gradients", Neural Networks
//!    23(4):551–559, 2010, Section 4.1, Eq. 16, Figure 12.
//! 4. PyBrain, `pybrain/optimization/finitedifference/spsa.py` (`SimpleSPSA`).

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::pgpe::{LikelihoodUpdate, ask_gaussian, scale_for};
use super::{Normalization, PgpeConfig, Population, SigmaUpdate, Strategy, StrategyStats};
use super::{check_returns, kernels::Scale};
use crate::error::{check_positive, check_range};

use crate::{Error, Result};

/// How the perturbation Δ is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Δᵢ = c_k·uᵢ, uᵢ = ±1 equiprobable (Spall; default).
    #[default]
    Bernoulli,
    /// Δᵢ ~ N(0, σᵢ²) with σᵢ = c_k, or the learned σᵢ with `adapt_sigma`.
    Gaussian,
}

/// Which gradient estimate drives the θ update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gradient {
    /// Eq. 16: a_k (y⁺ − y⁻)/(2 c_k uᵢ) (default).
    #[default]
    FiniteDifference,
    /// PGPE's Eq. 13 with the Eq. 15 normalisation (or the chosen `normalization`).
    Likelihood,
}

/// How the perturbation size c_k changes with the iteration k.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    /// c_k = c/(k+1)^γ (Spall; default).
    #[default]
    Decaying,
    /// c_k = c for every k (§4.1's "fixed variance").
    Fixed,
}

impl Schedule {
    /// Whether this is the default schedule (left out of written settings, so that the
    /// files of experiments that do not set it keep their bytes and older folders resume).
    fn is_decaying(&self) -> bool {
        *self == Schedule::Decaying
    }
}

/// Settings of [`Spsa`]. `Default` is "SPSA Original" (Bernoulli, Eq. 16).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpsaConfig {
    /// Perturbation distribution (default: bernoulli).
    pub sampling: Sampling,
    /// Gradient estimate (default: finite_difference, Eq. 16).
    pub gradient: Gradient,
    /// Learn a per-parameter σ with Eq. 14/15, σ_init = `c` ("SPSA LocExp"; needs
    /// gaussian sampling and the likelihood gradient) (default: false).
    pub adapt_sigma: bool,
    /// a, numerator of the step a_k = a/(k+1+A)^α of Eq. 16; with A = 100, a₀ ≈ 0.006,
    /// so the first steps on pole balancing (return differences of order 10²) are of
    /// order 1, the parameter scale; best of the grid in `experiments/tuning/`
    /// (default: 0.1).
    pub a: f64,
    /// A, stability constant of the step schedule (Spall: about 10 % of the planned
    /// iterations) (default: 100.0).
    pub stability: f64,
    /// α, decay exponent of the step a_k (default: 0.602).
    pub alpha: f64,
    /// c, initial perturbation size: c_k = c/(k+1)^γ; σ_init with `adapt_sigma`
    /// (default: 1.0).
    pub c: f64,
    /// γ, decay exponent of the perturbation size c_k (default: 0.101).
    pub gamma: f64,
    /// Whether c_k follows c/(k+1)^γ or stays at c (default: decaying; `fixed` is not
    /// accepted with `adapt_sigma`, whose σ is learned).
    #[serde(skip_serializing_if = "Schedule::is_decaying")]
    pub schedule: Schedule,
    /// α_μ of the likelihood gradient (default: 0.2, PGPE's).
    pub learning_rate: f64,
    /// α_σ of the σ update with `adapt_sigma` (default: 0.1, PGPE's).
    pub sigma_learning_rate: f64,
    /// Return normalisation of the likelihood gradient (default: adaptive, Eq. 15).
    pub normalization: Normalization,
    /// Decay of the moving-average baseline of the likelihood gradient (default: 0.9).
    pub baseline_decay: f64,
    /// When σ is updated with `adapt_sigma` (default: positive_only, as PGPE).
    pub sigma_update: SigmaUpdate,
    /// Floor of every σᵢ with `adapt_sigma` (default: 1e-6, as PGPE).
    pub min_sigma: f64,
}

impl Default for SpsaConfig {
    fn default() -> Self {
        SpsaConfig {
            sampling: Sampling::Bernoulli,
            gradient: Gradient::FiniteDifference,
            adapt_sigma: false,
            a: 0.1,
            stability: 100.0,
            alpha: 0.602,
            c: 1.0,
            gamma: 0.101,
            schedule: Schedule::Decaying,
            learning_rate: 0.2,
            sigma_learning_rate: 0.1,
            normalization: Normalization::Adaptive,
            baseline_decay: 0.9,
            sigma_update: SigmaUpdate::PositiveOnly,
            min_sigma: 1e-6,
        }
    }
}

impl SpsaConfig {
    /// "SPSA LikeGrad": Gaussian perturbations with the c_k schedule, PGPE's μ update.
    pub fn like_grad() -> Self {
        SpsaConfig {
            sampling: Sampling::Gaussian,
            gradient: Gradient::Likelihood,
            c: 2.0,
            ..SpsaConfig::default()
        }
    }

    /// "SPSA LikeGrad" with the fixed variance of §4.1's wording: σ = c throughout.
    pub fn like_grad_fixed() -> Self {
        SpsaConfig {
            schedule: Schedule::Fixed,
            ..SpsaConfig::like_grad()
        }
    }

    /// "SPSA LocExp": LikeGrad plus learned per-parameter σ; equals PGPE's default.
    pub fn loc_exp() -> Self {
        SpsaConfig {
            adapt_sigma: true,
            ..SpsaConfig::like_grad()
        }
    }

    /// Checks every field; errors name the field (`alpha`).
    pub fn validate(&self) -> Result<()> {
        check_positive("a", self.a)?;
        if !(self.stability.is_finite() && self.stability >= 0.0) {
            return Err(Error::invalid(
                "stability",
                format!("must be finite and ≥ 0, got {}", self.stability),
            ));
        }
        check_range("alpha", self.alpha, 0.0, 1.0)?;
        check_positive("c", self.c)?;
        check_range("gamma", self.gamma, 0.0, 1.0)?;
        if self.gradient == Gradient::FiniteDifference && self.sampling == Sampling::Gaussian {
            return Err(Error::invalid(
                "gradient",
                "finite_difference needs sampling = \"bernoulli\" (1/Δᵢ of a Gaussian has no mean); use gradient = \"likelihood\"",
            ));
        }
        if self.adapt_sigma
            && (self.sampling != Sampling::Gaussian || self.gradient != Gradient::Likelihood)
        {
            return Err(Error::invalid(
                "adapt_sigma",
                "needs sampling = \"gaussian\" and gradient = \"likelihood\"",
            ));
        }
        if self.adapt_sigma && self.schedule == Schedule::Fixed {
            return Err(Error::invalid(
                "schedule",
                "\"fixed\" has no effect with adapt_sigma = true (σ is learned); leave it \"decaying\"",
            ));
        }
        self.pgpe_config().validate()
    }

    /// The PGPE settings the likelihood variants learn with (one symmetric pair).
    fn pgpe_config(&self) -> PgpeConfig {
        PgpeConfig {
            learning_rate: self.learning_rate,
            sigma_learning_rate: self.sigma_learning_rate,
            sigma_init: self.c,
            samples: 2,
            shaping: self.normalization.into(),
            baseline_decay: self.baseline_decay,
            sigma_update: self.sigma_update,
            sigma_min: self.min_sigma,
            ..PgpeConfig::default()
        }
    }
}

/// SPSA state: θ, the iteration counter k and the last perturbation Δ.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Spsa {
    config: SpsaConfig,
    pgpe: PgpeConfig,
    theta: Vec<f64>,
    /// σ of the Gaussian draws: c_k everywhere, or the learned σ with `adapt_sigma`.
    sigma: Vec<f64>,
    /// Δ of the last ask.
    delta: Vec<f64>,
    /// Iterations told so far.
    k: u64,
    pending: Option<usize>,
    learner: LikelihoodUpdate,
}

impl Spsa {
    /// SPSA starting at θ = `init`. `max_return` is needed by
    /// `normalization = "known_max"` with the likelihood gradient.
    pub fn new(config: SpsaConfig, init: Vec<f64>, max_return: Option<f64>) -> Result<Self> {
        config.validate()?;
        let scale = match config.gradient {
            Gradient::Likelihood => {
                scale_for(config.normalization.into(), max_return, "normalization")?
            }
            Gradient::FiniteDifference => Scale::None,
        };
        let dim = init.len();
        Ok(Spsa {
            pgpe: config.pgpe_config(),
            sigma: vec![config.c; dim],
            delta: vec![0.0; dim],
            learner: LikelihoodUpdate::new(dim, scale, config.adapt_sigma),
            theta: init,
            k: 0,
            pending: None,
            config,
        })
    }

    /// The settings.
    pub fn config(&self) -> &SpsaConfig {
        &self.config
    }

    /// The Gaussian standard deviations of the next (or last) ask: c_k, or the learned σ.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// c_k of iteration `k`: c/(k+1)^γ, or c with `schedule = fixed`.
    pub fn perturbation_size(&self, k: u64) -> f64 {
        match self.config.schedule {
            Schedule::Decaying => self.config.c / ((k + 1) as f64).powf(self.config.gamma),
            Schedule::Fixed => self.config.c,
        }
    }

    /// a_k = a/(k+1+A)^α of iteration `k`.
    pub fn step_size(&self, k: u64) -> f64 {
        self.config.a / ((k + 1) as f64 + self.config.stability).powf(self.config.alpha)
    }

    /// Iterations completed (tells).
    pub fn iteration(&self) -> u64 {
        self.k
    }
}

impl Strategy for Spsa {
    fn save(&self) -> super::SavedStrategy {
        super::SavedStrategy::Spsa(self.clone())
    }
    fn name(&self) -> &'static str {
        "spsa"
    }

    fn dim(&self) -> usize {
        self.theta.len()
    }

    fn popsize(&self) -> usize {
        2
    }

    fn ask(&mut self, rng: &mut dyn rand::Rng, pop: &mut Population) {
        let c_k = self.perturbation_size(self.k);
        match self.config.sampling {
            Sampling::Gaussian => {
                if !self.config.adapt_sigma {
                    self.sigma.fill(c_k);
                }
                ask_gaussian(rng, &self.theta, &self.sigma, true, &mut self.delta, pop);
            }
            Sampling::Bernoulli => {
                for d in &mut self.delta {
                    *d = if rng.random::<bool>() { c_k } else { -c_k };
                }
                let dim = self.theta.len();
                pop.resize(2, dim);
                for ((p, t), d) in pop.row_mut(0).iter_mut().zip(&self.theta).zip(&self.delta) {
                    *p = t + d;
                }
                for ((p, t), d) in pop.row_mut(1).iter_mut().zip(&self.theta).zip(&self.delta) {
                    *p = t - d;
                }
            }
        }
        self.pending = Some(2);
    }

    fn tell(&mut self, returns: &[f64]) -> Result<()> {
        check_returns(self.pending, returns)?;
        self.pending = None;
        match self.config.gradient {
            Gradient::FiniteDifference => {
                // Eq. 16 with Δᵢ = c_k uᵢ: (y⁺ − y⁻)/(2 c_k uᵢ) = (y⁺ − y⁻)/(2 Δᵢ).
                let g = self.step_size(self.k) * (returns[0] - returns[1]);
                for (t, d) in self.theta.iter_mut().zip(&self.delta) {
                    *t += g / (2.0 * d);
                }
            }
            Gradient::Likelihood => {
                let (theta, sigma) = (&mut self.theta, &mut self.sigma);
                self.learner
                    .tell(&self.pgpe, &self.delta, returns, theta, sigma);
            }
        }
        self.k += 1;
        Ok(())
    }

    fn center(&self) -> &[f64] {
        &self.theta
    }

    fn stats(&self) -> StrategyStats {
        let mean_sigma = match self.config.sampling {
            Sampling::Gaussian if self.config.adapt_sigma => {
                self.sigma.iter().sum::<f64>() / self.sigma.len().max(1) as f64
            }
            _ => self.perturbation_size(self.k),
        };
        StrategyStats {
            mean_sigma: Some(mean_sigma),
            baseline: self.learner.baseline(),
            best: self.learner.best(),
            ess: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng_from_seed;

    const THETA0: [f64; 2] = [1.0, -1.0];

    fn close(a: &[f64], b: &[f64]) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{a:?} != {b:?}");
        }
    }

    fn spsa(config: SpsaConfig) -> Spsa {
        Spsa::new(config, THETA0.to_vec(), None).unwrap()
    }

    /// Asks once; returns Δ = θ₀ − θ after checking the pair layout θ ± Δ.
    fn ask_delta(s: &mut Spsa, rng: &mut dyn rand::Rng, pop: &mut Population) -> [f64; 2] {
        let theta = s.center().to_vec();
        s.ask(rng, pop);
        assert_eq!(pop.len(), 2);
        let d = [pop.row(0)[0] - theta[0], pop.row(0)[1] - theta[1]];
        close(pop.row(1), &[theta[0] - d[0], theta[1] - d[1]]);
        d
    }

    #[test]
    fn original_eq16_by_hand() {
        let config = SpsaConfig {
            a: 0.5,
            stability: 3.0,
            c: 0.8,
            ..SpsaConfig::default()
        };
        let mut s = spsa(config);
        let (mut rng, mut pop) = (rng_from_seed(1), Population::new());
        // k = 0: c₀ = 0.8, a₀ = 0.5/(1 + 3)^0.602
        let d = ask_delta(&mut s, &mut rng, &mut pop);
        for x in d {
            assert!((x.abs() - 0.8).abs() < 1e-15, "Bernoulli ±c₀: {d:?}");
        }
        s.tell(&[-2.0, -5.0]).unwrap();
        let a0 = 0.5 / 4f64.powf(0.602);
        let u = [d[0].signum(), d[1].signum()];
        let expect = [
            1.0 + a0 * 3.0 / (2.0 * 0.8 * u[0]),
            -1.0 + a0 * 3.0 / (2.0 * 0.8 * u[1]),
        ];
        close(s.center(), &expect);
        // k = 1: c₁ = 0.8/2^0.101, a₁ = 0.5/5^0.602
        let d = ask_delta(&mut s, &mut rng, &mut pop);
        let c1 = 0.8 / 2f64.powf(0.101);
        assert!((d[0].abs() - c1).abs() < 1e-12 && (d[1].abs() - c1).abs() < 1e-12);
        s.tell(&[1.0, 3.0]).unwrap();
        let a1 = 0.5 / 5f64.powf(0.602);
        let u = [d[0].signum(), d[1].signum()];
        let expect = [
            expect[0] + a1 * -2.0 / (2.0 * c1 * u[0]),
            expect[1] + a1 * -2.0 / (2.0 * c1 * u[1]),
        ];
        close(s.center(), &expect);
        assert_eq!(s.iteration(), 2);
    }

    #[test]
    fn bernoulli_signs_are_balanced() {
        let mut s = spsa(SpsaConfig::default());
        let (mut rng, mut pop) = (rng_from_seed(2), Population::new());
        let mut plus = 0;
        for _ in 0..2000 {
            let d = ask_delta(&mut s, &mut rng, &mut pop);
            plus += d.iter().filter(|x| **x > 0.0).count();
            s.tell(&[0.0, 0.0]).unwrap();
        }
        assert!((1850..2150).contains(&plus), "{plus} of 4000");
        // equal returns: Eq. 16 moves nothing
        assert_eq!(s.center(), THETA0);
    }

    #[test]
    fn like_grad_eq13_eq15_by_hand() {
        let mut s = spsa(SpsaConfig::like_grad());
        let (mut rng, mut pop) = (rng_from_seed(3), Population::new());
        ask_delta(&mut s, &mut rng, &mut pop);
        assert_eq!(s.sigma(), [2.0, 2.0]);
        s.tell(&[-10.0, -30.0]).unwrap(); // first iteration seeds b = −20, m = −10
        assert_eq!(s.center(), THETA0);
        let d = ask_delta(&mut s, &mut rng, &mut pop);
        let c1 = 2.0 / 2f64.powf(0.101);
        close(s.sigma(), &[c1, c1]); // fixed schedule, not learned
        s.tell(&[-5.0, -25.0]).unwrap();
        // m = −5: f_μ = 20/(−10 + 30) = 1, Δθ = 0.2·Δ
        close(s.center(), &[1.0 + 0.2 * d[0], -1.0 + 0.2 * d[1]]);
        let d2 = ask_delta(&mut s, &mut rng, &mut pop);
        let c2 = 2.0 / 3f64.powf(0.101);
        close(s.sigma(), &[c2, c2]);
        let theta = s.center().to_vec();
        s.tell(&[-40.0, -30.0]).unwrap();
        let f = -10.0 / (2.0 * -5.0 + 40.0 + 30.0);
        close(
            s.center(),
            &[theta[0] + 0.2 * f * d2[0], theta[1] + 0.2 * f * d2[1]],
        );
    }

    #[test]
    fn like_grad_fixed_keeps_sigma_at_c_by_hand() {
        // The same returns as above; σ = c = 2 at every iteration (the decaying schedule
        // would give 2/2^0.101 ≈ 1.866 and 2/3^0.101 ≈ 1.790), the μ rule unchanged.
        let mut s = spsa(SpsaConfig::like_grad_fixed());
        let (mut rng, mut pop) = (rng_from_seed(3), Population::new());
        ask_delta(&mut s, &mut rng, &mut pop);
        s.tell(&[-10.0, -30.0]).unwrap();
        let d = ask_delta(&mut s, &mut rng, &mut pop);
        assert_eq!(s.sigma(), [2.0, 2.0]);
        assert_eq!(s.perturbation_size(1), 2.0);
        s.tell(&[-5.0, -25.0]).unwrap();
        close(s.center(), &[1.0 + 0.2 * d[0], -1.0 + 0.2 * d[1]]);
        ask_delta(&mut s, &mut rng, &mut pop);
        assert_eq!(s.sigma(), [2.0, 2.0]);
        assert_eq!(s.stats().mean_sigma, Some(2.0));
        // Bernoulli ±c as well: c_k = c after any number of iterations
        let fixed = SpsaConfig {
            schedule: Schedule::Fixed,
            c: 0.8,
            ..SpsaConfig::default()
        };
        assert_eq!(spsa(fixed).perturbation_size(1000), 0.8);
    }

    #[test]
    fn the_default_schedule_is_not_written() {
        // settings files of experiments without `schedule` keep their bytes
        let text = serde_json::to_string(&SpsaConfig::like_grad()).unwrap();
        assert!(!text.contains("schedule"), "{text}");
        let fixed = serde_json::to_string(&SpsaConfig::like_grad_fixed()).unwrap();
        assert!(fixed.contains(r#""schedule":"fixed""#), "{fixed}");
        let back: SpsaConfig = serde_json::from_str(&fixed).unwrap();
        assert_eq!(back, SpsaConfig::like_grad_fixed());
        let back: SpsaConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(back, SpsaConfig::like_grad());
    }

    #[test]
    fn loc_exp_learns_sigma_by_hand() {
        let mut s = spsa(SpsaConfig::loc_exp());
        let (mut rng, mut pop) = (rng_from_seed(4), Population::new());
        ask_delta(&mut s, &mut rng, &mut pop);
        s.tell(&[-10.0, -30.0]).unwrap(); // b = −20, m = −10
        let d = ask_delta(&mut s, &mut rng, &mut pop);
        s.tell(&[-5.0, -25.0]).unwrap();
        // f_μ = 1; r̄ = −15, f_σ = (−15 + 20)/(−5 + 20) = 1/3; σ_init = c = 2
        close(s.center(), &[1.0 + 0.2 * d[0], -1.0 + 0.2 * d[1]]);
        let f = 1.0 / 3.0;
        let expect: Vec<f64> = d
            .iter()
            .map(|e| 2.0 + 0.1 * f * (e * e - 4.0) / 2.0)
            .collect();
        close(s.sigma(), &expect);
    }

    #[test]
    fn bernoulli_with_likelihood_is_simple_spsa() {
        let config = SpsaConfig {
            gradient: Gradient::Likelihood,
            ..SpsaConfig::default()
        };
        let mut s = spsa(config);
        let (mut rng, mut pop) = (rng_from_seed(5), Population::new());
        ask_delta(&mut s, &mut rng, &mut pop);
        s.tell(&[-10.0, -30.0]).unwrap();
        let d = ask_delta(&mut s, &mut rng, &mut pop);
        s.tell(&[-5.0, -25.0]).unwrap();
        close(s.center(), &[1.0 + 0.2 * d[0], -1.0 + 0.2 * d[1]]);
    }

    #[test]
    fn invalid_settings_name_their_field() {
        let d = SpsaConfig::default;
        let cases = [
            (SpsaConfig { a: 0.0, ..d() }, "a"),
            (
                SpsaConfig {
                    stability: -1.0,
                    ..d()
                },
                "stability",
            ),
            (SpsaConfig { alpha: 1.5, ..d() }, "alpha"),
            (SpsaConfig { c: f64::NAN, ..d() }, "c"),
            (SpsaConfig { gamma: -0.1, ..d() }, "gamma"),
            (
                SpsaConfig {
                    sampling: Sampling::Gaussian,
                    ..d()
                },
                "gradient",
            ),
            (
                SpsaConfig {
                    adapt_sigma: true,
                    ..d()
                },
                "adapt_sigma",
            ),
            (
                SpsaConfig {
                    learning_rate: -0.2,
                    ..SpsaConfig::like_grad()
                },
                "learning_rate",
            ),
            (
                SpsaConfig {
                    schedule: Schedule::Fixed,
                    ..SpsaConfig::loc_exp()
                },
                "schedule",
            ),
            (
                SpsaConfig {
                    baseline_decay: 2.0,
                    ..d()
                },
                "baseline_decay",
            ),
        ];
        for (config, field) in cases {
            let err = config.validate().unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains(&format!("`{field}`")), "{field}: {msg}");
            assert!(!msg.contains('\n'), "{msg}");
        }
        SpsaConfig::like_grad().validate().unwrap();
        SpsaConfig::like_grad_fixed().validate().unwrap();
        SpsaConfig::loc_exp().validate().unwrap();
    }
}
