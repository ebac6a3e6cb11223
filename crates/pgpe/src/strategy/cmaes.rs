//! # CMA-ES: the covariance matrix adaptation evolution strategy
//!
//! The (μ/μ_w, λ)-CMA-ES of Hansen's tutorial (2016), with positive recombination weights
//! and the covariance's eigendecomposition after every update. With n parameters:
//!
//! ```text
//! ask   zₖ ~ N(0, I),  yₖ = B D zₖ,  xₖ = m + σ yₖ               k = 1..λ (row by row)
//! tell  sort by return, best first: y_{1:λ}, z_{1:λ}
//!       ⟨y⟩ = Σᵢ₌₁..μ wᵢ y_{i:λ},  ⟨z⟩ = Σ wᵢ z_{i:λ}
//!       m  ← m + σ ⟨y⟩
//!       p_σ ← (1 − c_σ) p_σ + √(c_σ (2 − c_σ) μ_eff) B ⟨z⟩                (= C^{-1/2} ⟨y⟩)
//!       σ  ← σ exp((c_σ/d_σ)(‖p_σ‖/E‖N(0,I)‖ − 1))
//!       h_σ = [‖p_σ‖/√(1 − (1 − c_σ)^{2(g+1)}) < (1.4 + 2/(n + 1)) E‖N(0,I)‖]
//!       p_c ← (1 − c_c) p_c + h_σ √(c_c (2 − c_c) μ_eff) ⟨y⟩
//!       C  ← (1 − c₁ − c_μ) C + c₁ (p_c p_cᵀ + (1 − h_σ) c_c (2 − c_c) C) + c_μ Σ wᵢ y_{i:λ} y_{i:λ}ᵀ
//!       C = B D² Bᵀ (symmetric eigendecomposition, nalgebra)
//! ```
//!
//! Defaults: λ = 4 + ⌊3 ln n⌋, μ = ⌊λ/2⌋, wᵢ ∝ ln((λ + 1)/2) − ln i (Σ wᵢ = 1),
//! μ_eff = 1/Σ wᵢ², c_σ = (μ_eff + 2)/(n + μ_eff + 5),
//! d_σ = 1 + 2 max(0, √((μ_eff − 1)/(n + 1)) − 1) + c_σ, c_c = (4 + μ_eff/n)/(n + 4 + 2μ_eff/n),
//! c₁ = 2/((n + 1.3)² + μ_eff), c_μ = min(1 − c₁, 2(μ_eff − 2 + 1/μ_eff)/((n + 2)² + μ_eff)),
//! E‖N(0,I)‖ ≈ √n (1 − 1/(4n) + 1/(21n²)).
//!
//! Every draw comes from the caller's generator; the whole state (m, σ, C, B, D, the
//! paths, the generation, the draws of the last ask) serialises. Eigenvalues are kept
//! ≥ 10⁻³⁰⁰ (a collapsed direction stays a direction).
//!
//! ## References
//! 1. N. Hansen, "The CMA evolution strategy: a tutorial", arXiv:1604.00772, 2016
//!    (Table 1 and the algorithm summary, positive weights).
//! 2. N. Hansen, A. Ostermeier, "Completely derandomized self-adaptation in evolution
//!    strategies", Evolutionary Computation 9(2):159–195, 2001.

use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

use super::{MAX_POPSIZE, Population, Strategy, StrategyStats, check_returns};
use crate::error::check_positive;
use crate::rng::fill_standard_normal;
use crate::{Error, Result};

/// Settings of [`CmaEs`]. `Default`: λ from the dimension, σ_init = 1; the learning rates
/// are always the tutorial's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CmaEsConfig {
    /// λ, candidates (episodes) per generation; none: 4 + ⌊3 ln n⌋ (default: none).
    pub popsize: Option<usize>,
    /// σ₀, the initial step size (default: 1.0).
    pub sigma_init: f64,
}

impl Default for CmaEsConfig {
    fn default() -> Self {
        CmaEsConfig {
            popsize: None,
            sigma_init: 1.0,
        }
    }
}

impl CmaEsConfig {
    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<()> {
        if let Some(p) = self.popsize
            && !(2..=MAX_POPSIZE).contains(&p)
        {
            return Err(Error::invalid(
                "popsize",
                format!("must lie in [2, {MAX_POPSIZE}], got {p}"),
            ));
        }
        check_positive("sigma_init", self.sigma_init)
    }
}

/// The constants of one (n, λ).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CmaConstants {
    /// μ, the parents.
    pub mu: usize,
    /// w₁ … w_μ, summing to 1.
    pub weights: Vec<f64>,
    /// μ_eff = 1/Σ wᵢ².
    pub mu_eff: f64,
    /// c_σ.
    pub c_sigma: f64,
    /// d_σ.
    pub d_sigma: f64,
    /// c_c.
    pub c_c: f64,
    /// c₁.
    pub c_1: f64,
    /// c_μ.
    pub c_mu: f64,
    /// E‖N(0, I)‖.
    pub chi_n: f64,
}

impl CmaConstants {
    /// The tutorial's constants for `n` parameters (n ≥ 1) and `lambda` ≥ 2 candidates.
    pub fn new(n: usize, lambda: usize) -> Self {
        let nf = n.max(1) as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        CmaConstants {
            mu,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
        }
    }
}

/// CMA-ES (see the module docs).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CmaEs {
    config: CmaEsConfig,
    consts: CmaConstants,
    popsize: usize,
    mean: Vec<f64>,
    sigma: f64,
    /// C, n × n row-major.
    cov: Vec<f64>,
    /// B (eigenvectors in columns), n × n row-major.
    basis: Vec<f64>,
    /// D, the square roots of C's eigenvalues.
    scales: Vec<f64>,
    path_sigma: Vec<f64>,
    path_c: Vec<f64>,
    generation: u64,
    /// zₖ of the last ask, λ × n row-major.
    z: Vec<f64>,
    pending: Option<usize>,
    /// Scratch of tell (written in full before it is read).
    #[serde(skip)]
    order: Vec<usize>,
}

/// `out = B v` for an n × n row-major `b`.
fn mat_vec(b: &[f64], v: &[f64], out: &mut [f64]) {
    let n = v.len();
    for (i, o) in out.iter_mut().enumerate() {
        *o = (0..n).map(|j| b[i * n + j] * v[j]).sum();
    }
}

impl CmaEs {
    /// CMA-ES at m = `init`, σ = σ_init, C = I.
    pub fn new(config: CmaEsConfig, init: Vec<f64>) -> Result<Self> {
        config.validate()?;
        let n = init.len();
        let popsize = config
            .popsize
            .unwrap_or_else(|| 4 + (3.0 * (n.max(1) as f64).ln()).floor() as usize);
        let mut identity = vec![0.0; n * n];
        for i in 0..n {
            identity[i * n + i] = 1.0;
        }
        Ok(CmaEs {
            consts: CmaConstants::new(n, popsize),
            popsize,
            sigma: config.sigma_init,
            cov: identity.clone(),
            basis: identity,
            scales: vec![1.0; n],
            path_sigma: vec![0.0; n],
            path_c: vec![0.0; n],
            generation: 0,
            z: vec![0.0; popsize * n],
            pending: None,
            order: Vec::new(),
            mean: init,
            config,
        })
    }

    /// The settings.
    pub fn config(&self) -> &CmaEsConfig {
        &self.config
    }

    /// The step size σ.
    pub fn step_size(&self) -> f64 {
        self.sigma
    }

    /// The covariance C, n × n row-major.
    pub fn covariance(&self) -> &[f64] {
        &self.cov
    }

    /// The constants in use.
    pub fn constants(&self) -> &CmaConstants {
        &self.consts
    }

    /// yₖ = B D zₖ of row `k` of the last ask.
    fn y_of(&self, k: usize, out: &mut [f64]) {
        let n = self.mean.len();
        let dz: Vec<f64> = self.z[k * n..(k + 1) * n]
            .iter()
            .zip(&self.scales)
            .map(|(z, d)| z * d)
            .collect();
        mat_vec(&self.basis, &dz, out);
    }

    /// C = B D² Bᵀ after symmetrising C.
    fn decompose(&mut self) {
        let n = self.mean.len();
        let c = DMatrix::from_fn(n, n, |i, j| {
            0.5 * (self.cov[i * n + j] + self.cov[j * n + i])
        });
        let eig = SymmetricEigen::new(c);
        for i in 0..n {
            self.scales[i] = eig.eigenvalues[i].max(1e-300).sqrt();
            for j in 0..n {
                self.basis[i * n + j] = eig.eigenvectors[(i, j)];
            }
        }
    }
}

impl Strategy for CmaEs {
    fn save(&self) -> super::SavedStrategy {
        super::SavedStrategy::Cmaes(self.clone())
    }
    fn name(&self) -> &'static str {
        "cmaes"
    }

    fn dim(&self) -> usize {
        self.mean.len()
    }

    fn popsize(&self) -> usize {
        self.popsize
    }

    fn ask(&mut self, rng: &mut dyn rand::Rng, pop: &mut Population) {
        let (n, lambda) = (self.mean.len(), self.popsize);
        self.z.resize(lambda * n, 0.0);
        fill_standard_normal(rng, &mut self.z);
        pop.resize(lambda, n);
        let mut y = vec![0.0; n];
        for k in 0..lambda {
            self.y_of(k, &mut y);
            for ((x, m), yi) in pop.row_mut(k).iter_mut().zip(&self.mean).zip(&y) {
                *x = m + self.sigma * yi;
            }
        }
        self.pending = Some(lambda);
    }

    fn tell(&mut self, returns: &[f64]) -> Result<()> {
        check_returns(self.pending, returns)?;
        let n = self.mean.len();
        let c = self.consts.clone();
        // best first; equal returns keep ask order
        self.order.clear();
        self.order.extend(0..returns.len());
        self.order
            .sort_by(|&a, &b| returns[b].total_cmp(&returns[a]).then(a.cmp(&b)));
        let mut ys = vec![0.0; c.mu * n];
        let (mut y_w, mut z_w) = (vec![0.0; n], vec![0.0; n]);
        for (i, &w) in c.weights.iter().enumerate() {
            let k = self.order[i];
            let (row, zk) = (&mut ys[i * n..(i + 1) * n], &self.z[k * n..(k + 1) * n]);
            self.y_of(k, row);
            for j in 0..n {
                y_w[j] += w * row[j];
                z_w[j] += w * zk[j];
            }
        }
        for (m, y) in self.mean.iter_mut().zip(&y_w) {
            *m += self.sigma * y;
        }
        let mut bz = vec![0.0; n];
        mat_vec(&self.basis, &z_w, &mut bz);
        let ps_rate = (c.c_sigma * (2.0 - c.c_sigma) * c.mu_eff).sqrt();
        for (p, v) in self.path_sigma.iter_mut().zip(&bz) {
            *p = (1.0 - c.c_sigma) * *p + ps_rate * v;
        }
        let ps_norm = self.path_sigma.iter().map(|p| p * p).sum::<f64>().sqrt();
        self.sigma *= ((c.c_sigma / c.d_sigma) * (ps_norm / c.chi_n - 1.0)).exp();
        let g = self.generation as f64 + 1.0;
        let denom = (1.0 - (1.0 - c.c_sigma).powf(2.0 * g)).sqrt();
        let h = ps_norm / denom < (1.4 + 2.0 / (n as f64 + 1.0)) * c.chi_n;
        let pc_rate = if h {
            (c.c_c * (2.0 - c.c_c) * c.mu_eff).sqrt()
        } else {
            0.0
        };
        for (p, y) in self.path_c.iter_mut().zip(&y_w) {
            *p = (1.0 - c.c_c) * *p + pc_rate * y;
        }
        let delta = if h { 0.0 } else { c.c_c * (2.0 - c.c_c) };
        let keep = 1.0 - c.c_1 - c.c_mu + c.c_1 * delta;
        for i in 0..n {
            for j in 0..n {
                let rank_mu: f64 = c
                    .weights
                    .iter()
                    .enumerate()
                    .map(|(k, w)| w * ys[k * n + i] * ys[k * n + j])
                    .sum();
                let cij = &mut self.cov[i * n + j];
                *cij = keep * *cij + c.c_1 * self.path_c[i] * self.path_c[j] + c.c_mu * rank_mu;
            }
        }
        self.decompose();
        self.generation += 1;
        self.pending = None;
        Ok(())
    }

    fn center(&self) -> &[f64] {
        &self.mean
    }

    fn stats(&self) -> StrategyStats {
        let n = self.mean.len().max(1);
        let mean_sd = (0..self.mean.len())
            .map(|i| self.cov[i * self.mean.len() + i].sqrt())
            .sum::<f64>()
            / n as f64;
        StrategyStats {
            mean_sigma: Some(self.sigma * mean_sd),
            ..StrategyStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng_from_seed;

    #[test]
    fn constants_by_hand() {
        // n = 2, λ = 6: μ = 3, w' = ln 3.5 − ln i = (1.25276, 0.55962, 0.15415), Σ = 1.96653
        let c = CmaConstants::new(2, 6);
        assert_eq!(c.mu, 3);
        let expect = [0.637_043, 0.284_573, 0.078_385];
        for (w, e) in c.weights.iter().zip(expect) {
            assert!((w - e).abs() < 1e-5, "{w} vs {e}");
        }
        // μ_eff = 1/(0.405824 + 0.080982 + 0.006144) = 2.02860
        assert!((c.mu_eff - 2.028_60).abs() < 1e-4, "{}", c.mu_eff);
        // c_σ = 4.0286/9.0286 = 0.44620; d_σ = 1 + 0 + c_σ (√(1.0286/3) − 1 < 0)
        assert!((c.c_sigma - 0.446_20).abs() < 1e-4);
        assert!((c.d_sigma - 1.446_20).abs() < 1e-4);
        // c₁ = 2/(3.3² + 2.0286) = 2/12.9186 = 0.154816
        assert!((c.c_1 - 0.154_816).abs() < 1e-5);
        // c_μ = 2(2.0286 − 2 + 0.49295)/(16 + 2.0286) = 1.04310/18.0286 = 0.057858
        assert!((c.c_mu - 0.057_858).abs() < 1e-5, "{}", c.c_mu);
        // χ_n = √2 (1 − 1/8 + 1/84) = 1.25427
        assert!((c.chi_n - 1.254_27).abs() < 1e-5);
    }

    #[test]
    fn one_generation_in_one_dimension_by_hand() {
        // n = 1, λ = 2: μ = 1, w = 1, μ_eff = 1; C = 1, B = 1, D = 1 at the start
        let mut s = CmaEs::new(
            CmaEsConfig {
                popsize: Some(2),
                sigma_init: 0.5,
            },
            vec![1.0],
        )
        .unwrap();
        let (mut rng, mut pop) = (rng_from_seed(3), Population::new());
        s.ask(&mut rng, &mut pop);
        let z = [s.z[0], s.z[1]];
        assert_eq!(pop.row(0)[0], 1.0 + 0.5 * z[0]);
        // the second candidate is the better one
        s.tell(&[-1.0, 0.0]).unwrap();
        let c = CmaConstants::new(1, 2);
        let zb = z[1];
        assert!((s.center()[0] - (1.0 + 0.5 * zb)).abs() < 1e-15);
        let ps = (c.c_sigma * (2.0 - c.c_sigma)).sqrt() * zb;
        let sigma = 0.5 * ((c.c_sigma / c.d_sigma) * (ps.abs() / c.chi_n - 1.0)).exp();
        assert!((s.step_size() - sigma).abs() < 1e-15);
        let h = ps.abs() / (1.0 - (1.0 - c.c_sigma).powi(2)).sqrt() < (1.4 + 1.0) * c.chi_n;
        let pc = if h {
            (c.c_c * (2.0 - c.c_c)).sqrt() * zb
        } else {
            0.0
        };
        let delta = if h { 0.0 } else { c.c_c * (2.0 - c.c_c) };
        let cov = (1.0 - c.c_1 - c.c_mu + c.c_1 * delta) + c.c_1 * pc * pc + c.c_mu * zb * zb;
        assert!((s.covariance()[0] - cov).abs() < 1e-14);
        assert!((s.scales[0] - cov.sqrt()).abs() < 1e-14);
    }

    #[test]
    fn learns_a_rotated_ill_conditioned_ellipsoid_and_round_trips() {
        // f(x) = Σ 10^(6 i/(n−1)) (Rx)ᵢ², R a rotation by 45° in each plane pair
        let n = 6;
        let f = |x: &[f64]| {
            let mut total = 0.0;
            for p in 0..n / 2 {
                let (a, b) = (x[2 * p], x[2 * p + 1]);
                let (u, v) = ((a + b) / 2f64.sqrt(), (a - b) / 2f64.sqrt());
                let (i, j) = (2 * p, 2 * p + 1);
                total += 10f64.powf(6.0 * i as f64 / 5.0) * u * u
                    + 10f64.powf(6.0 * j as f64 / 5.0) * v * v;
            }
            total
        };
        let mut s = CmaEs::new(CmaEsConfig::default(), vec![1.0; n]).unwrap();
        let (mut rng, mut pop) = (rng_from_seed(11), Population::new());
        for g in 0..1500 {
            s.ask(&mut rng, &mut pop);
            let r: Vec<f64> = pop.rows().map(|x| -f(x)).collect();
            if g == 700 {
                let json = serde_json::to_string(&s).unwrap();
                let mut copy: CmaEs = serde_json::from_str(&json).unwrap();
                let mut twin = s.clone();
                copy.tell(&r).unwrap();
                twin.tell(&r).unwrap();
                assert_eq!(copy.center(), twin.center());
                assert_eq!(copy.covariance(), twin.covariance());
            }
            s.tell(&r).unwrap();
        }
        let fx = f(s.center());
        assert!(fx < 1e-10, "f = {fx}");
        assert!(s.tell(&[0.0; 10]).is_err());
    }

    #[test]
    fn validate_names_the_field() {
        let e = CmaEsConfig {
            popsize: Some(1),
            ..CmaEsConfig::default()
        }
        .validate();
        assert!(matches!(e, Err(Error::InvalidConfig { ref field, .. }) if field == "popsize"));
        let e = CmaEsConfig {
            sigma_init: -1.0,
            ..CmaEsConfig::default()
        }
        .validate();
        assert!(matches!(e, Err(Error::InvalidConfig { ref field, .. }) if field == "sigma_init"));
    }
}
