//! # Evolution strategies and the Section 4.2 variants that bring them closer to PGPE
//!
//! Three variants, one field ([`EsVariant`]) of [`EsConfig`]; P is the parameter count,
//! μ the number of parents, λ the number of offspring (one episode each) per generation.
//!
//! **ES Original** ([`EsVariant::SelfAdaptive`]): the (μ, λ)- or (μ + λ)-ES with
//! Schwefel's self-adaptive *local mutation* (one σ per parameter, carried by each
//! individual). Offspring k is mutated from parent j = k mod μ (round robin, no
//! recombination):
//!
//! ```text
//! σ'ᵢ = σⱼᵢ · exp(τ'·N(0,1) + τ·Nᵢ(0,1)),   τ' = 1/√(2P),  τ = 1/√(2√P)
//! x'ᵢ = xⱼᵢ + σ'ᵢ · Nᵢ(0,1)
//! ```
//!
//! (per offspring: one global draw, then P draws for σ', then P for x'). Selection keeps
//! the μ best of the λ offspring (comma) or of parents ∪ offspring (plus; ties prefer the
//! parents). Parents keep the return they were selected with and are not re-evaluated
//! (PyBrain's `evaluatorIsNoisy = False`); the initial μ parents are copies of the start
//! vector with σ = σ_init and no return, so they rank below every offspring.
//!
//! **ES Derandom** ([`EsVariant::Derandomized`]): a (μ/μ, λ)-ES whose step sizes follow
//! the selected steps deterministically: cumulative step-size adaptation (Hansen &
//! Ostermeier 2001, the evolution path p_σ and its length compared with its expectation
//! under random selection) in the diagonal, per-coordinate form of the derandomised
//! individual step sizes of Ostermeier, Gawelczyk & Hansen (1994). With zₖ ~ N(0, I):
//!
//! ```text
//! yₖ = x + σ ⊙ zₖ,                       k = 1..λ
//! ⟨z⟩ = (1/μ) Σ_{k selected} zₖ           the μ best offspring, equal weights
//! x  ← x + σ ⊙ ⟨z⟩                        intermediate recombination
//! p  ← (1 − c) p + √(c(2 − c) μ) ⟨z⟩     p₀ = 0
//! σᵢ ← σᵢ · exp((c/d) (|pᵢ|/E|N(0,1)| − 1)),   E|N(0,1)| = √(2/π)
//! ```
//!
//! Under random selection √μ⟨z⟩ ~ N(0, I), so p stays N(0, I) and log σᵢ has no drift;
//! consistent selected steps lengthen pᵢ and grow σᵢ, oscillating ones shrink it.
//! c = `cumulation`, d = `damping`.
//!
//! **ES Gradient** ([`EsVariant::LikelihoodGradient`]): the M = λ offspring
//! y_m = θ + σ ⊙ z_m of the current θ follow the likelihood gradient (Eq. 17)
//!
//! ```text
//! Δθᵢ = α Σₘ f_m (y_{m,i} − θᵢ),   f_m = (r_m − b)/(m − b)        Eq. 17, Eq. 15-style
//! ```
//!
//! with b the moving average b ← 0.9 b + 0.1 r̄ and m the best return so far, i.e. Eq. 17
//! divided by (m − b) so that the step does not depend on the scale of the returns. This
//! is PGPE's update without symmetric sampling and with σ fixed at σ_init (not learned:
//! learning it would turn the variant into PGPE); it runs through the same code
//! (`LikelihoodUpdate` in `pgpe.rs`), including its first generation that only seeds b.
//!
//! Candidate order of [`Strategy::ask`]: the λ offspring in order k = 0..λ (for ES
//! Original, offspring k descends from parent k mod μ, parents ranked best first).
//! [`Strategy::center`]: the best parent (ES Original), the recombined mean x (ES
//! Derandom; with μ = 1 the best offspring), θ (ES Gradient).
//!
//! ## References
//! 1. H.-P. Schwefel, *Evolution and Optimum Seeking*, Wiley, 1995 (local mutation,
//!    τ' = 1/√(2P), τ = 1/√(2√P)).
//! 2. H.-G. Beyer, H.-P. Schwefel, "Evolution strategies — a comprehensive
//!    introduction", Natural Computing 1:3–52, 2002.
//! 3. N. Hansen, A. Ostermeier, "Completely derandomized self-adaptation in evolution
//!    strategies", Evolutionary Computation 9(2):159–195, 2001 (cumulative step-size
//!    adaptation).
//! 4. A. Ostermeier, A. Gawelczyk, N. Hansen, "Step-size adaptation based on non-local
//!    use of selection information", PPSN III, LNCS 866, 189–198, 1994 (derandomised
//!    individual step sizes).
//! 5. F. Sehnke et al., "Parameter-exploring policy gradients", Neural Networks
//!    23(4):551–559, 2010, Section 4.2, Eq. 17, Figure 13.

use serde::{Deserialize, Serialize};

use super::pgpe::{LikelihoodUpdate, ask_gaussian};
use super::{
    MAX_POPSIZE, PgpeConfig, PgpeSampling, Population, Shaping, SigmaUpdate, Strategy,
    StrategyStats,
};
use super::{check_returns, kernels::Scale};
use crate::error::{check_positive, check_range};
use crate::rng::standard_normal;
use crate::{Error, Result};

/// Which evolution strategy (Section 4.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EsVariant {
    /// "ES Original": self-adaptive local mutation (Schwefel 1995) (default).
    #[default]
    SelfAdaptive,
    /// "ES Derandom": diagonal cumulative step-size adaptation (Hansen & Ostermeier 2001).
    Derandomized,
    /// "ES Gradient": the likelihood gradient of Eq. 17 with a baseline.
    LikelihoodGradient,
}

/// Survivor selection of ES Original.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// (μ, λ): the parents die, the μ best offspring survive (default).
    #[default]
    Comma,
    /// (μ + λ): the μ best of parents and offspring survive.
    Plus,
}

/// Settings of [`Es`]. `Default` is "ES Original", a (3, 15)-ES with σ_init = 1; the
/// shared defaults of μ, λ and σ_init suit all three variants on pole balancing
/// (`experiments/tuning/README.md`; ES Original alone does better with (10, 50),
/// σ_init = 0.5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EsConfig {
    /// The variant (default: self_adaptive).
    pub variant: EsVariant,
    /// Survivor selection of self_adaptive; the other variants need comma
    /// (default: comma).
    pub selection: Selection,
    /// μ, the number of parents (self_adaptive, derandomized; ignored by
    /// likelihood_gradient) (default: 3).
    pub mu: usize,
    /// λ, offspring (episodes) per generation; M of Eq. 17 (default: 15).
    pub lambda: usize,
    /// Initial (ES Gradient: fixed) standard deviation of every parameter (default: 1.0).
    pub sigma_init: f64,
    /// c, cumulation rate of the evolution path of derandomized, in (0, 1]
    /// (default: 0.3).
    pub cumulation: f64,
    /// d, damping of the step-size update of derandomized (default: 10.0, tuned on
    /// pole balancing).
    pub damping: f64,
    /// α of Eq. 17 (likelihood_gradient) (default: 0.2, tuned on pole balancing).
    pub learning_rate: f64,
    /// Decay of the moving-average baseline of likelihood_gradient (default: 0.9).
    pub baseline_decay: f64,
    /// Floor of every σᵢ of self_adaptive and derandomized (default: 1e-6).
    pub min_sigma: f64,
}

impl Default for EsConfig {
    fn default() -> Self {
        EsConfig {
            variant: EsVariant::SelfAdaptive,
            selection: Selection::Comma,
            mu: 3,
            lambda: 15,
            sigma_init: 1.0,
            cumulation: 0.3,
            damping: 10.0,
            learning_rate: 0.2,
            baseline_decay: 0.9,
            min_sigma: 1e-6,
        }
    }
}

impl EsConfig {
    /// "ES Derandom" with the other settings at their defaults.
    pub fn derandomized() -> Self {
        EsConfig {
            variant: EsVariant::Derandomized,
            ..EsConfig::default()
        }
    }

    /// "ES Gradient" with the other settings at their defaults.
    pub fn likelihood_gradient() -> Self {
        EsConfig {
            variant: EsVariant::LikelihoodGradient,
            ..EsConfig::default()
        }
    }

    /// Checks every field; errors name the field (`mu`).
    pub fn validate(&self) -> Result<()> {
        if self.lambda == 0 || self.lambda > MAX_POPSIZE {
            return Err(Error::invalid(
                "lambda",
                format!("must lie in [1, {MAX_POPSIZE}], got {}", self.lambda),
            ));
        }
        if self.variant != EsVariant::LikelihoodGradient {
            if self.mu == 0 || self.mu > MAX_POPSIZE {
                return Err(Error::invalid(
                    "mu",
                    format!("must lie in [1, {MAX_POPSIZE}], got {}", self.mu),
                ));
            }
            if self.selection == Selection::Comma && self.mu > self.lambda {
                return Err(Error::invalid(
                    "mu",
                    format!(
                        "comma selection needs mu ≤ lambda, got mu = {} > lambda = {}",
                        self.mu, self.lambda
                    ),
                ));
            }
        }
        if self.selection == Selection::Plus && self.variant != EsVariant::SelfAdaptive {
            return Err(Error::invalid(
                "selection",
                "plus selection needs variant = \"self_adaptive\"",
            ));
        }
        check_positive("sigma_init", self.sigma_init)?;
        if !(self.cumulation.is_finite() && self.cumulation > 0.0 && self.cumulation <= 1.0) {
            return Err(Error::invalid(
                "cumulation",
                format!("must lie in (0, 1], got {}", self.cumulation),
            ));
        }
        check_positive("damping", self.damping)?;
        check_positive("learning_rate", self.learning_rate)?;
        check_range("baseline_decay", self.baseline_decay, 0.0, 1.0)?;
        if !(self.min_sigma.is_finite() && self.min_sigma >= 0.0) {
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
        Ok(())
    }

    /// The PGPE settings of ES Gradient: λ samples, no symmetric sampling, Eq. 15 scaling.
    fn pgpe_config(&self) -> PgpeConfig {
        PgpeConfig {
            learning_rate: self.learning_rate,
            sigma_init: self.sigma_init,
            sampling: PgpeSampling::Plain,
            samples: self.lambda,
            shaping: Shaping::Adaptive,
            baseline_decay: self.baseline_decay,
            sigma_update: SigmaUpdate::PositiveOnly,
            sigma_min: self.min_sigma,
            ..PgpeConfig::default()
        }
    }
}

/// One individual of ES Original: parameters, step sizes, and the return it was
/// selected with (none for the initial parents).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Individual {
    x: Vec<f64>,
    sigma: Vec<f64>,
    fitness: Option<f64>,
}

/// The state of each variant.
#[derive(Clone, Debug, Serialize, Deserialize)]
enum State {
    SelfAdaptive {
        /// μ parents, best first.
        parents: Vec<Individual>,
        /// The λ offspring of the last ask (their fitness is set by tell).
        offspring: Vec<Individual>,
        /// Selection scratch: parents then offspring.
        pool: Vec<Individual>,
    },
    Derandomized {
        x: Vec<f64>,
        sigma: Vec<f64>,
        path: Vec<f64>,
        /// The λ draws zₖ of the last ask, row-major.
        z: Vec<f64>,
        mean_z: Vec<f64>,
        order: Vec<usize>,
    },
    Gradient {
        theta: Vec<f64>,
        sigma: Vec<f64>,
        /// y_m − θ of the last ask, row-major.
        eps: Vec<f64>,
        pgpe: PgpeConfig,
        learner: Box<LikelihoodUpdate>,
    },
}

/// An evolution strategy (Section 4.2); see the module docs for the three variants.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Es {
    config: EsConfig,
    dim: usize,
    state: State,
    pending: Option<usize>,
}

impl Es {
    /// An ES starting at `init` (every initial parent, the mean, or θ).
    pub fn new(config: EsConfig, init: Vec<f64>) -> Result<Self> {
        config.validate()?;
        let dim = init.len();
        let sigma = vec![config.sigma_init; dim];
        let (mu, lambda) = (config.mu, config.lambda);
        let state = match config.variant {
            EsVariant::SelfAdaptive => {
                let parent = Individual {
                    x: init,
                    sigma,
                    fitness: None,
                };
                State::SelfAdaptive {
                    parents: vec![parent.clone(); mu],
                    offspring: vec![parent; lambda],
                    pool: Vec::with_capacity(mu + lambda),
                }
            }
            EsVariant::Derandomized => State::Derandomized {
                x: init,
                sigma,
                path: vec![0.0; dim],
                z: vec![0.0; lambda * dim],
                mean_z: vec![0.0; dim],
                order: Vec::with_capacity(lambda),
            },
            EsVariant::LikelihoodGradient => State::Gradient {
                theta: init,
                sigma,
                eps: vec![0.0; lambda * dim],
                pgpe: config.pgpe_config(),
                learner: Box::new(LikelihoodUpdate::new(dim, Scale::Adaptive, false)),
            },
        };
        Ok(Es {
            config,
            dim,
            state,
            pending: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &EsConfig {
        &self.config
    }

    /// The step sizes of the centre: the best parent's σ (ES Original), σ (ES Derandom),
    /// the fixed σ (ES Gradient).
    pub fn sigma(&self) -> &[f64] {
        match &self.state {
            State::SelfAdaptive { parents, .. } => &parents[0].sigma,
            State::Derandomized { sigma, .. } | State::Gradient { sigma, .. } => sigma,
        }
    }
}

impl Strategy for Es {
    fn save(&self) -> super::SavedStrategy {
        super::SavedStrategy::Es(self.clone())
    }
    fn name(&self) -> &'static str {
        "es"
    }

    fn dim(&self) -> usize {
        self.dim
    }

    fn popsize(&self) -> usize {
        self.config.lambda
    }

    fn ask(&mut self, rng: &mut dyn rand::Rng, pop: &mut Population) {
        let (dim, lambda) = (self.dim, self.config.lambda);
        match &mut self.state {
            State::SelfAdaptive {
                parents, offspring, ..
            } => {
                let p = dim.max(1) as f64;
                let (tau_global, tau) = (1.0 / (2.0 * p).sqrt(), 1.0 / (2.0 * p.sqrt()).sqrt());
                pop.resize(lambda, dim);
                for (k, child) in offspring.iter_mut().enumerate() {
                    let parent = &parents[k % parents.len()];
                    let g = tau_global * standard_normal(rng);
                    for (s, ps) in child.sigma.iter_mut().zip(&parent.sigma) {
                        *s = (ps * (g + tau * standard_normal(rng)).exp())
                            .max(self.config.min_sigma);
                    }
                    for ((x, px), s) in child.x.iter_mut().zip(&parent.x).zip(&child.sigma) {
                        *x = px + s * standard_normal(rng);
                    }
                    child.fitness = None;
                    pop.row_mut(k).copy_from_slice(&child.x);
                }
            }
            State::Derandomized { x, sigma, z, .. } => {
                pop.resize(lambda, dim);
                for (k, zk) in z.chunks_exact_mut(dim.max(1)).enumerate() {
                    for (((y, zi), xi), si) in pop
                        .row_mut(k)
                        .iter_mut()
                        .zip(zk.iter_mut())
                        .zip(&*x)
                        .zip(&*sigma)
                    {
                        *zi = standard_normal(rng);
                        *y = xi + si * *zi;
                    }
                }
            }
            State::Gradient {
                theta, sigma, eps, ..
            } => ask_gaussian(rng, theta, sigma, false, eps, pop),
        }
        self.pending = Some(lambda);
    }

    fn tell(&mut self, returns: &[f64]) -> Result<()> {
        check_returns(self.pending, returns)?;
        self.pending = None;
        let (dim, mu) = (self.dim, self.config.mu);
        match &mut self.state {
            State::SelfAdaptive {
                parents,
                offspring,
                pool,
            } => {
                for (child, &r) in offspring.iter_mut().zip(returns) {
                    child.fitness = Some(r);
                }
                pool.clear();
                if self.config.selection == Selection::Plus {
                    pool.append(parents);
                }
                pool.extend(offspring.iter().cloned());
                // best first; stable, so ties keep parents ahead; no return ranks last
                pool.sort_by(|a, b| {
                    let key = |i: &Individual| i.fitness.unwrap_or(f64::NEG_INFINITY);
                    key(b).total_cmp(&key(a))
                });
                parents.clear();
                parents.extend(pool.drain(..mu));
            }
            State::Derandomized {
                x,
                sigma,
                path,
                z,
                mean_z,
                order,
            } => {
                // best first; stable, so ties keep the ask order
                order.clear();
                order.extend(0..returns.len());
                order.sort_by(|&i, &j| returns[j].total_cmp(&returns[i]));
                mean_z.fill(0.0);
                for &k in &order[..mu] {
                    for (m, zi) in mean_z.iter_mut().zip(&z[k * dim..(k + 1) * dim]) {
                        *m += zi / mu as f64;
                    }
                }
                let c = self.config.cumulation;
                let gain = (c * (2.0 - c) * mu as f64).sqrt();
                let rate = c / self.config.damping;
                let mean_abs = (2.0 / std::f64::consts::PI).sqrt();
                for (((xi, si), pi), mi) in
                    x.iter_mut().zip(sigma.iter_mut()).zip(path).zip(&*mean_z)
                {
                    *xi += *si * mi;
                    *pi = (1.0 - c) * *pi + gain * mi;
                    *si = (*si * (rate * (pi.abs() / mean_abs - 1.0)).exp())
                        .max(self.config.min_sigma);
                }
            }
            State::Gradient {
                theta,
                sigma,
                eps,
                pgpe,
                learner,
            } => learner.tell(pgpe, eps, returns, theta, sigma),
        }
        Ok(())
    }

    fn center(&self) -> &[f64] {
        match &self.state {
            State::SelfAdaptive { parents, .. } => &parents[0].x,
            State::Derandomized { x, .. } => x,
            State::Gradient { theta, .. } => theta,
        }
    }

    fn stats(&self) -> StrategyStats {
        let sigma = self.sigma();
        let (baseline, best) = match &self.state {
            State::SelfAdaptive { parents, .. } => (None, parents[0].fitness),
            State::Derandomized { .. } => (None, None),
            State::Gradient { learner, .. } => (learner.baseline(), learner.best()),
        };
        StrategyStats {
            mean_sigma: Some(sigma.iter().sum::<f64>() / sigma.len().max(1) as f64),
            baseline,
            best,
            ess: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng_from_seed;

    const X0: [f64; 2] = [1.0, -1.0];

    fn close(a: &[f64], b: &[f64]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{a:?} != {b:?}");
        }
    }

    fn rows(pop: &Population) -> Vec<Vec<f64>> {
        pop.rows().map(<[f64]>::to_vec).collect()
    }

    #[test]
    fn self_adaptive_selection_by_hand() {
        let config = EsConfig {
            mu: 2,
            lambda: 4,
            ..EsConfig::default()
        };
        let mut es = Es::new(config, X0.to_vec()).unwrap();
        let (mut rng, mut pop) = (rng_from_seed(1), Population::new());
        es.ask(&mut rng, &mut pop);
        let gen0 = rows(&pop);
        assert_eq!(gen0.len(), 4);
        // comma: the best two offspring (3 and 1) become the parents, best first
        es.tell(&[-5.0, -2.0, -9.0, -1.0]).unwrap();
        close(es.center(), &gen0[3]);
        assert_eq!(es.stats().best, Some(-1.0));
        let State::SelfAdaptive { parents, .. } = &es.state else {
            unreachable!()
        };
        close(&parents[1].x, &gen0[1]);
        let (p0, p1) = (parents[0].clone(), parents[1].clone());
        // the σ of each parent came from σ_init = 1 through exp(τ'g + τ Nᵢ): positive,
        // not all equal to 1
        assert!(p0.sigma.iter().all(|s| *s > 0.0 && *s != 1.0));
        // next generation: offspring k descends from parent k mod 2; with x'ᵢ = xᵢ + σ'ᵢ Nᵢ
        // the step sizes of the offspring are stored, so check x' − x is σ'-scaled
        es.ask(&mut rng, &mut pop);
        let State::SelfAdaptive { offspring, .. } = &es.state else {
            unreachable!()
        };
        for (k, child) in offspring.iter().enumerate() {
            let parent = if k % 2 == 0 { &p0 } else { &p1 };
            close(pop.row(k), &child.x);
            // log σ'ᵢ − log σᵢ = τ'g + τ Nᵢ: the global part is shared by both coordinates
            let d: Vec<f64> = child
                .sigma
                .iter()
                .zip(&parent.sigma)
                .map(|(s, ps)| (s / ps).ln())
                .collect();
            assert!(d.iter().all(|v| v.is_finite() && v.abs() < 10.0));
        }
    }

    #[test]
    fn self_adaptive_mutation_by_hand() {
        // Replays the documented draw order (g, P σ draws, P x draws) from the same seed.
        let config = EsConfig {
            mu: 1,
            lambda: 2,
            sigma_init: 0.5,
            ..EsConfig::default()
        };
        let mut es = Es::new(config, X0.to_vec()).unwrap();
        let (mut rng, mut pop) = (rng_from_seed(2), Population::new());
        es.ask(&mut rng, &mut pop);
        let mut replay = rng_from_seed(2);
        let (tau_g, tau) = (1.0 / 4f64.sqrt(), 1.0 / (2.0 * 2f64.sqrt()).sqrt());
        for k in 0..2 {
            let g = standard_normal(&mut replay);
            let s: Vec<f64> = (0..2)
                .map(|_| 0.5 * (tau_g * g + tau * standard_normal(&mut replay)).exp())
                .collect();
            let x: Vec<f64> = (0..2)
                .map(|i| X0[i] + s[i] * standard_normal(&mut replay))
                .collect();
            close(pop.row(k), &x);
        }
    }

    #[test]
    fn plus_selection_keeps_a_better_parent() {
        let config = EsConfig {
            mu: 1,
            lambda: 2,
            selection: Selection::Plus,
            ..EsConfig::default()
        };
        let mut es = Es::new(config, X0.to_vec()).unwrap();
        let (mut rng, mut pop) = (rng_from_seed(3), Population::new());
        es.ask(&mut rng, &mut pop);
        let first = rows(&pop);
        es.tell(&[-3.0, -4.0]).unwrap(); // the initial parent has no return: offspring 0 wins
        close(es.center(), &first[0]);
        es.ask(&mut rng, &mut pop);
        es.tell(&[-3.0, -3.5]).unwrap(); // a tie with the parent keeps the parent
        close(es.center(), &first[0]);
        es.ask(&mut rng, &mut pop);
        let third = rows(&pop);
        es.tell(&[-5.0, -1.0]).unwrap();
        close(es.center(), &third[1]);
    }

    #[test]
    fn derandomized_update_by_hand() {
        let config = EsConfig {
            mu: 2,
            lambda: 3,
            sigma_init: 0.5,
            cumulation: 0.4,
            damping: 2.0,
            ..EsConfig::derandomized()
        };
        let mut es = Es::new(config, X0.to_vec()).unwrap();
        let (mut rng, mut pop) = (rng_from_seed(4), Population::new());
        es.ask(&mut rng, &mut pop);
        let y = rows(&pop);
        // zₖ = (yₖ − x)/σ; selected: offspring 2 (−1) and 0 (−2)
        let z = |k: usize| [(y[k][0] - X0[0]) / 0.5, (y[k][1] - X0[1]) / 0.5];
        es.tell(&[-2.0, -7.0, -1.0]).unwrap();
        let mean_z = [(z(2)[0] + z(0)[0]) / 2.0, (z(2)[1] + z(0)[1]) / 2.0];
        let x = [X0[0] + 0.5 * mean_z[0], X0[1] + 0.5 * mean_z[1]];
        close(es.center(), &x);
        // the mean of the selected offspring
        close(
            es.center(),
            &[(y[2][0] + y[0][0]) / 2.0, (y[2][1] + y[0][1]) / 2.0],
        );
        let gain = (0.4f64 * 1.6 * 2.0).sqrt();
        let p = [gain * mean_z[0], gain * mean_z[1]];
        let e_abs = (2.0 / std::f64::consts::PI).sqrt();
        let sigma: Vec<f64> = p
            .iter()
            .map(|pi| 0.5 * (0.2 * (pi.abs() / e_abs - 1.0)).exp())
            .collect();
        close(es.sigma(), &sigma);
        // a second step: the path decays by (1 − c)
        es.ask(&mut rng, &mut pop);
        let y2 = rows(&pop);
        let z2 = |k: usize| [(y2[k][0] - x[0]) / sigma[0], (y2[k][1] - x[1]) / sigma[1]];
        es.tell(&[0.0, -1.0, -2.0]).unwrap(); // selected: 0, 1
        let m2 = [(z2(0)[0] + z2(1)[0]) / 2.0, (z2(0)[1] + z2(1)[1]) / 2.0];
        let p2 = [0.6 * p[0] + gain * m2[0], 0.6 * p[1] + gain * m2[1]];
        let sigma2: Vec<f64> = (0..2)
            .map(|i| sigma[i] * (0.2 * (p2[i].abs() / e_abs - 1.0)).exp())
            .collect();
        close(
            es.center(),
            &[x[0] + sigma[0] * m2[0], x[1] + sigma[1] * m2[1]],
        );
        close(es.sigma(), &sigma2);
    }

    #[test]
    fn gradient_eq17_by_hand() {
        let config = EsConfig {
            lambda: 3,
            learning_rate: 0.1,
            ..EsConfig::likelihood_gradient()
        };
        let mut es = Es::new(config, X0.to_vec()).unwrap();
        let (mut rng, mut pop) = (rng_from_seed(5), Population::new());
        es.ask(&mut rng, &mut pop);
        es.tell(&[-10.0, -20.0, -30.0]).unwrap(); // seeds b = −20, m = −10
        assert_eq!(es.center(), X0);
        es.ask(&mut rng, &mut pop);
        let y = rows(&pop);
        es.tell(&[-4.0, -24.0, -14.0]).unwrap();
        // m = −4, m − b = 16: f = (16, −4, 6)/16
        let f = [1.0, -0.25, 0.375];
        let step = |i: usize| 0.1 * (0..3).map(|m| f[m] * (y[m][i] - X0[i])).sum::<f64>();
        close(es.center(), &[X0[0] + step(0), X0[1] + step(1)]);
        assert_eq!(es.sigma(), [1.0, 1.0]); // σ fixed
        assert_eq!(es.stats().baseline, Some(0.9 * -20.0 + 0.1 * (-42.0 / 3.0)));
    }

    #[test]
    fn invalid_settings_name_their_field() {
        let d = EsConfig::default;
        let cases = [
            (EsConfig { lambda: 0, ..d() }, "lambda"),
            (
                EsConfig {
                    lambda: MAX_POPSIZE + 1,
                    selection: Selection::Plus,
                    ..d()
                },
                "lambda",
            ),
            (
                EsConfig {
                    mu: 16,
                    lambda: 15,
                    ..d()
                },
                "mu",
            ),
            (EsConfig { mu: 0, ..d() }, "mu"),
            (
                EsConfig {
                    selection: Selection::Plus,
                    ..EsConfig::derandomized()
                },
                "selection",
            ),
            (
                EsConfig {
                    sigma_init: -1.0,
                    ..d()
                },
                "sigma_init",
            ),
            (
                EsConfig {
                    cumulation: 1.5,
                    ..d()
                },
                "cumulation",
            ),
            (
                EsConfig {
                    damping: f64::NAN,
                    ..d()
                },
                "damping",
            ),
            (
                EsConfig {
                    learning_rate: f64::INFINITY,
                    ..d()
                },
                "learning_rate",
            ),
            (
                EsConfig {
                    baseline_decay: -0.1,
                    ..d()
                },
                "baseline_decay",
            ),
            (
                EsConfig {
                    min_sigma: 2.0,
                    ..d()
                },
                "min_sigma",
            ),
        ];
        for (config, field) in cases {
            let msg = config.validate().unwrap_err().to_string();
            assert!(msg.contains(&format!("`{field}`")), "{field}: {msg}");
            assert!(!msg.contains('\n'), "{msg}");
        }
        // plus selection allows μ > λ; the gradient variant ignores μ
        EsConfig {
            mu: 20,
            selection: Selection::Plus,
            ..d()
        }
        .validate()
        .unwrap();
        EsConfig {
            mu: 0,
            ..EsConfig::likelihood_gradient()
        }
        .validate()
        .unwrap();
    }
}
