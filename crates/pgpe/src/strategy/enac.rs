//! # eNAC: episodic Natural Actor-Critic
//!
//! Peters & Schaal's (2008) episodic Natural Actor-Critic with Gaussian action
//! exploration, the paper's comparison method (§3): the same policy, expln
//! parametrisation, perturbation probability p and scores as REINFORCE
//! ([`explore`](super::explore)). Per batch of N episodes with returns Rₙ and scores
//! Gₙ = Σ_t ∇_θ log π(a_t|s_t), θ = [w, s] (K = P + A components), the returns are
//! regressed on the scores and a constant (the critic):
//!
//! ```text
//! Rₙ ≈ Gₙ·β + c,   [β; c] = (ΨᵀΨ + λ D)⁻¹ ΨᵀR,   Ψ = [G, 1] (N × (K+1))
//! D = diag(1, …, 1, 0)                          (the constant c is not shrunk)
//! λ = ridge·tr(GᵀG)/K   when N < K + 1 or ΨᵀΨ is singular, else 0
//! θ ← θ + α β   (default)   or   θ ← θ + α β/‖β‖   (normalize = true)
//! ```
//!
//! β is the natural gradient (the Fisher matrix cancels in the compatible-function
//! regression); c, the baseline, is discarded. A batch without any perturbed step
//! (G = 0, possible for small p) makes no step. The (K+1)² system is solved by Cholesky
//! factorisation (ΨᵀΨ + λD is positive definite for λ > 0). Defaults (from the
//! pole-balancing grid `experiments/tuning/cartpole_enac.toml`): α = 0.1, N = 40, σ_init
//! = 2 (PyBrain 2008's e^{−2} ≈ 0.135 explores too little there), p = 1, ridge = 1e-3,
//! plain steps (normalised natural-gradient steps were worse: the natural gradient is
//! large along weakly excited directions, and normalising hides its magnitude).
//!
//! Candidate order of [`Strategy::ask`]: `batch_size` copies of w (the centre), every one
//! played with the population's [`ActionNoise`](super::ActionNoise).
//!
//! ## References
//! 1. J. Peters, S. Schaal, "Natural actor-critic", Neurocomputing 71(7–9):1180–1190,
//!    2008 (Table 1, episodic NAC).
//! 2. J. Peters, S. Schaal, "Reinforcement learning of motor skills with policy
//!    gradients", Neural Networks 21(4):682–697, 2008.
//! 3. F. Sehnke et al., "Parameter-exploring policy gradients", Neural Networks
//!    23(4):551–559, 2010, §3.
//! 4. PyBrain, `pybrain/rl/learners/directsearch/enac.py` (least squares via the
//!    pseudo-inverse).

use serde::{Deserialize, Serialize};

use super::explore::{ActionSearch, validate_common};
use super::{Population, SearchSpace, Strategy, StrategyStats};
use crate::error::check_positive;

use crate::{Error, Result};

/// Settings of [`Enac`]. `Default` is the tuned pole-balancing configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnacConfig {
    /// α, the step size (default: 0.1; the step length in θ-space when `normalize`).
    pub learning_rate: f64,
    /// N, episodes per update (default: 40).
    pub batch_size: usize,
    /// Initial exploration standard deviation σ of every action dimension (default: 2;
    /// PyBrain 2008 used e^{−2} ≈ 0.135).
    pub sigma_init: f64,
    /// p ∈ (0, 1], the probability that a step is perturbed (default: 1).
    pub perturb_prob: f64,
    /// Normalise the natural gradient to unit length before the step (default: false).
    pub normalize: bool,
    /// Relative ridge, λ = ridge·tr(GᵀG)/K, used when the batch is smaller than K + 1 or
    /// the normal equations are singular (default: 1e-3).
    pub ridge: f64,
}

impl Default for EnacConfig {
    fn default() -> Self {
        EnacConfig {
            learning_rate: 0.1,
            batch_size: 40,
            sigma_init: 2.0,
            perturb_prob: 1.0,
            normalize: false,
            ridge: 1e-3,
        }
    }
}

impl EnacConfig {
    /// Checks every field; errors name the field (`ridge`).
    pub fn validate(&self) -> Result<()> {
        validate_common(
            self.learning_rate,
            self.batch_size,
            self.sigma_init,
            self.perturb_prob,
        )?;
        check_positive("ridge", self.ridge)
    }
}

/// eNAC state: θ = [w, s] and the least-squares buffers.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Enac {
    config: EnacConfig,
    search: ActionSearch,
    scores: Vec<f64>,
    /// ΨᵀΨ, (K+1)², then its factor.
    normal: Vec<f64>,
    /// ΨᵀR, then [β; c].
    rhs: Vec<f64>,
}

impl Enac {
    /// eNAC starting at w = `init` with `act_dim` action dimensions (one
    /// exploration parameter each); errors name the field.
    pub fn new(config: EnacConfig, init: Vec<f64>, act_dim: usize) -> Result<Self> {
        config.validate()?;
        if act_dim == 0 {
            return Err(Error::invalid(
                "act_dim",
                "action-space exploration needs at least one action",
            ));
        }
        let search = ActionSearch::new(
            init,
            act_dim,
            config.sigma_init,
            config.perturb_prob,
            config.batch_size,
        );
        let m = search.num_params() + 1;
        Ok(Enac {
            search,
            scores: Vec::new(),
            normal: vec![0.0; m * m],
            rhs: vec![0.0; m],
            config,
        })
    }

    /// The exploration standard deviations σ = expln(s).
    pub fn sigma(&self) -> &[f64] {
        self.search.sigma()
    }

    /// The settings.
    pub fn config(&self) -> &EnacConfig {
        &self.config
    }
}

/// In-place Cholesky solve of the symmetric m × m system `a x = b` (`a` row-major, only
/// its lower triangle read; overwritten by the factor, `b` by x). False, with `a` and `b`
/// then unspecified, when a pivot is ≤ `tol` (not positive definite to working accuracy).
fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize, tol: f64) -> bool {
    for j in 0..m {
        let d = a[j * m + j] - (0..j).map(|k| a[j * m + k] * a[j * m + k]).sum::<f64>();
        if d <= tol {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let s = a[i * m + j] - (0..j).map(|k| a[i * m + k] * a[j * m + k]).sum::<f64>();
            a[i * m + j] = s / d;
        }
    }
    for i in 0..m {
        let s = b[i] - (0..i).map(|k| a[i * m + k] * b[k]).sum::<f64>();
        b[i] = s / a[i * m + i];
    }
    for i in (0..m).rev() {
        let s = b[i] - (i + 1..m).map(|k| a[k * m + i] * b[k]).sum::<f64>();
        b[i] = s / a[i * m + i];
    }
    true
}

/// The eNAC least squares (module doc): writes [β; c] into `solution` (K + 1 entries)
/// for returns R (N) and scores G (N × K, row-major), using `normal` ((K+1)² entries) as
/// scratch. All zeros when G = 0.
pub fn enac_solve(
    returns: &[f64],
    scores: &[f64],
    ridge: f64,
    normal: &mut [f64],
    solution: &mut [f64],
) {
    let m = solution.len();
    let k = m - 1;
    let n = returns.len();
    let fill = |normal: &mut [f64], solution: &mut [f64]| {
        normal.fill(0.0);
        solution.fill(0.0);
        for (row, &r) in scores.chunks_exact(k.max(1)).zip(returns) {
            let psi = |i: usize| if i < k { row[i] } else { 1.0 };
            for i in 0..m {
                let pi = psi(i);
                solution[i] += pi * r;
                for j in 0..=i {
                    normal[i * m + j] += pi * psi(j);
                }
            }
        }
    };
    fill(normal, solution);
    let trace: f64 = (0..k).map(|i| normal[i * m + i]).sum();
    if trace <= 0.0 {
        solution.fill(0.0);
        return;
    }
    let tol = 1e-12
        * normal
            .iter()
            .step_by(m + 1)
            .fold(0.0, |a: f64, &d| a.max(d));
    if n >= m && cholesky_solve(normal, solution, m, tol) {
        return;
    }
    fill(normal, solution);
    let lambda = ridge * trace / k as f64;
    for i in 0..k {
        normal[i * m + i] += lambda;
    }
    if !cholesky_solve(normal, solution, m, tol) {
        solution.fill(0.0);
    }
}

impl Strategy for Enac {
    fn save(&self) -> super::SavedStrategy {
        super::SavedStrategy::Enac(self.clone())
    }
    fn name(&self) -> &'static str {
        "enac"
    }

    fn dim(&self) -> usize {
        self.search.center().len()
    }

    fn popsize(&self) -> usize {
        self.config.batch_size
    }

    fn ask(&mut self, _rng: &mut dyn rand::Rng, pop: &mut Population) {
        self.search.ask(pop);
    }

    fn tell(&mut self, returns: &[f64]) -> Result<()> {
        self.tell_scored(returns, &[])
    }

    fn tell_scored(&mut self, returns: &[f64], scores: &[f64]) -> Result<()> {
        self.search.take_scores(returns, scores, &mut self.scores)?;
        enac_solve(
            returns,
            &self.scores,
            self.config.ridge,
            &mut self.normal,
            &mut self.rhs,
        );
        let k = self.search.num_params();
        self.search.step(
            &self.rhs[..k],
            self.config.learning_rate,
            self.config.normalize,
        );
        Ok(())
    }

    fn search_space(&self) -> SearchSpace {
        SearchSpace::Actions
    }

    fn center(&self) -> &[f64] {
        self.search.center()
    }

    fn stats(&self) -> StrategyStats {
        let sigma = self.search.sigma();
        StrategyStats {
            mean_sigma: Some(sigma.iter().sum::<f64>() / sigma.len().max(1) as f64),
            ..StrategyStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_fit_by_hand() {
        // K = 2, N = 4 > K + 1: R = 2·G₀ − G₁ + 5 exactly ⇒ β = [2, −1], c = 5.
        let scores = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, -1.0];
        let returns: Vec<f64> = scores.chunks(2).map(|g| 2.0 * g[0] - g[1] + 5.0).collect();
        let mut normal = [0.0; 9];
        let mut sol = [0.0; 3];
        enac_solve(&returns, &scores, 1e-3, &mut normal, &mut sol);
        for (x, want) in sol.iter().zip([2.0, -1.0, 5.0]) {
            assert!((x - want).abs() < 1e-12, "{sol:?}");
        }
    }

    #[test]
    fn small_batch_uses_the_ridge() {
        // K = 2, N = 2 < K + 1: G = [[1, 0], [0, 1]], R = [1, −1]. tr(GᵀG) = 2, λ = ridge.
        // Normal equations [[1+λ, 0, 1], [0, 1+λ, 1], [1, 1, 2]]·[β₀, β₁, c] = [1, −1, 0]:
        // by symmetry c = 0, β = [1, −1]/(1 + λ).
        let mut normal = [0.0; 9];
        let mut sol = [0.0; 3];
        enac_solve(
            &[1.0, -1.0],
            &[1.0, 0.0, 0.0, 1.0],
            0.5,
            &mut normal,
            &mut sol,
        );
        let want = [1.0 / 1.5, -1.0 / 1.5, 0.0];
        for (x, w) in sol.iter().zip(want) {
            assert!((x - w).abs() < 1e-12, "{sol:?}");
        }
        // no perturbed step at all: no gradient
        enac_solve(&[1.0, -1.0], &[0.0; 4], 0.5, &mut normal, &mut sol);
        assert_eq!(sol, [0.0; 3]);
    }
}
