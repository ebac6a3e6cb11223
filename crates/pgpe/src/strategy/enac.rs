//! # eNAC: episodic Natural Actor-Critic
//!
//! Peters & Schaal's (2008) episodic Natural Actor-Critic with Gaussian action
//! exploration, the paper's comparison method (§3): the same policy, expln
//! parametrisation, perturbation probability p and scores as REINFORCE
//! ([`explore`](super::explore)). Per batch of N episodes with returns Rₙ and scores
//! Gₙ = Σ_t ∇_θ log π(a_t|s_t), θ = [w, s] (K = P + A components; σ = expln(s) is part
//! of θ and moves with the same natural gradient), the returns are regressed on the
//! scores and a constant (the critic):
//!
//! ```text
//! Rₙ ≈ Gₙ·β + c,   [β; c] = (ΨᵀΨ + D)⁻¹ ΨᵀR,   Ψ = [G, 1] (N × (K+1))
//! D = diag(δ v₁ + λ, …, δ v_K + λ, 0)          (the constant c is not shrunk)
//! v_k = Σₙ (G_{n,k} − Ḡ_k)²                    (N times the Fisher estimate's diagonal)
//! λ = ridge·tr(GᵀG)/K   when N < K + 1 or ΨᵀΨ + D is singular, else 0
//! Δθ = α β   (default)   or   α β/‖β‖   (normalize = true),
//!      shortened to length max_step when longer;   θ ← θ + Δθ
//! ```
//!
//! Eliminating c, β = (F̂ + δ diag F̂)⁻¹ ĝ with the centred Fisher estimate
//! F̂ = (1/N) Σₙ (Gₙ − Ḡ)(Gₙ − Ḡ)ᵀ and ĝ = (1/N) Σₙ (Gₙ − Ḡ) Rₙ: δ = 0 is Peters &
//! Schaal's natural gradient β = F̂⁻¹ĝ (the Fisher matrix cancels in the
//! compatible-function regression), δ > 0 damps it towards the diagonally scaled
//! vanilla gradient (Levenberg–Marquardt damping, invariant to rescaling any one
//! parameter). c, the baseline, is discarded. A batch without any perturbed step (G = 0,
//! possible for small p) makes no step. The (K+1)² system is solved by Cholesky
//! factorisation (ΨᵀΨ + D is positive definite for λ > 0).
//!
//! Why the damping and the capped step (pole balancing, `experiments/fig01_cartpole.toml`):
//! from a random start that pushes against θ̇ and ẋ the pole falls within ~30 steps,
//! while θ, θ̇ and ẋ grow together; F̂ is then nearly singular along "more θ gain, less
//! θ̇ gain", and the undamped natural gradient points there (cosine ≈ 0.09 with the
//! vanilla gradient, estimated from 20 000 episodes), driving about half of the runs to
//! a plateau near −340 where β ≈ 0 although the vanilla gradient still asks for more θ̇
//! gain. Smaller or normalised undamped steps only reach the same plateau more slowly.
//! Damping keeps every run on the balancing side; the cap keeps the first, large steps
//! bounded, and the plain α β below it lets the steps shrink near the optimum (a
//! normalised step of fixed length kept throwing converged runs out of balance).
//!
//! Defaults (10 and 40 runs × 4000 episodes of Fig. 1's task on several seeds):
//! α = 1, max_step = 0.5, δ = 3, N = 40, σ_init = 2 (PyBrain 2008's e^{−2} ≈ 0.135
//! explores too little there), p = 1, ridge = 1e-3, plain steps. `damping = 0` and
//! `max_step = inf` give the undamped, uncapped least squares of Peters & Schaal's
//! Table 1 (the settings of the grid `experiments/tuning/cartpole_enac.toml`).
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
//! 5. D. W. Marquardt, "An algorithm for least-squares estimation of nonlinear
//!    parameters", J. SIAM 11(2):431–441, 1963 (damping by the scaled diagonal).

use serde::{Deserialize, Serialize};

use super::explore::{ActionSearch, validate_common};
use super::{Population, SearchSpace, Strategy, StrategyStats, Unperturbed};
use crate::error::{check_non_negative, check_positive};

use crate::{Error, Result};

/// Settings of [`Enac`]. `Default` is the tuned pole-balancing configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnacConfig {
    /// α, the step size (default: 1; the step length in θ-space when `normalize`).
    pub learning_rate: f64,
    /// N, episodes per update (default: 40).
    pub batch_size: usize,
    /// Initial exploration standard deviation σ of every action dimension (default: 2;
    /// PyBrain 2008 used e^{−2} ≈ 0.135).
    pub sigma_init: f64,
    /// p ∈ (0, 1], the probability that a step is perturbed (default: 1).
    pub perturb_prob: f64,
    /// What the other steps play when p < 1: `"mean"`, the controller's action (default),
    /// or `"hold"`, the last perturbed step's noise held.
    #[serde(skip_serializing_if = "Unperturbed::is_mean")]
    pub unperturbed: Unperturbed,
    /// Normalise the natural gradient to unit length before the step (default: false).
    pub normalize: bool,
    /// Relative ridge, λ = ridge·tr(GᵀG)/K, used when the batch is smaller than K + 1 or
    /// the normal equations are singular (default: 1e-3).
    pub ridge: f64,
    /// δ ≥ 0, the damping: δ times the centred diagonal of GᵀG is added to the normal
    /// equations (default: 3; 0 = the undamped natural gradient).
    pub damping: f64,
    /// The longest step ‖Δθ‖; longer steps are shortened to it (default: 0.5; `inf` =
    /// no limit).
    #[serde(with = "crate::serde_float")]
    pub max_step: f64,
}

impl Default for EnacConfig {
    fn default() -> Self {
        EnacConfig {
            learning_rate: 1.0,
            batch_size: 40,
            sigma_init: 2.0,
            perturb_prob: 1.0,
            unperturbed: Unperturbed::Mean,
            normalize: false,
            ridge: 1e-3,
            damping: 3.0,
            max_step: 0.5,
        }
    }
}

impl EnacConfig {
    /// Checks every field; errors name the field (`ridge`, `damping`, `max_step`).
    pub fn validate(&self) -> Result<()> {
        validate_common(
            self.learning_rate,
            self.batch_size,
            self.sigma_init,
            self.perturb_prob,
        )?;
        check_positive("ridge", self.ridge)?;
        check_non_negative("damping", self.damping)?;
        if self.max_step.is_nan() || self.max_step <= 0.0 {
            return Err(Error::invalid(
                "max_step",
                format!("must be > 0 (inf: no limit), got {}", self.max_step),
            ));
        }
        Ok(())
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
            (config.perturb_prob, config.unperturbed),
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
/// for returns R (N) and scores G (N × K, row-major) with damping δ = `damping` and the
/// fallback ridge `ridge`, using `normal` ((K+1)² entries) as scratch. All zeros when
/// G = 0.
pub fn enac_solve(
    returns: &[f64],
    scores: &[f64],
    ridge: f64,
    damping: f64,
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
    // δ v_k: ΨᵀΨ holds Σ G_k² on its diagonal and Σ G_k in its last row
    let damp = |normal: &mut [f64]| {
        if damping > 0.0 {
            for i in 0..k {
                let sum = normal[k * m + i];
                normal[i * m + i] += damping * centred_square_sum(normal[i * m + i], sum, n);
            }
        }
    };
    fill(normal, solution);
    let trace: f64 = (0..k).map(|i| normal[i * m + i]).sum();
    if trace <= 0.0 {
        solution.fill(0.0);
        return;
    }
    damp(normal);
    let tol = 1e-12
        * normal
            .iter()
            .step_by(m + 1)
            .fold(0.0, |a: f64, &d| a.max(d));
    if n >= m && cholesky_solve(normal, solution, m, tol) {
        return;
    }
    fill(normal, solution);
    damp(normal);
    let lambda = ridge * trace / k as f64;
    for i in 0..k {
        normal[i * m + i] += lambda;
    }
    if !cholesky_solve(normal, solution, m, tol) {
        solution.fill(0.0);
    }
}

/// Σₙ (xₙ − x̄)² from Σₙ xₙ² = `square_sum` and Σₙ xₙ = `sum` over `n` values (never
/// below 0; 0 for n = 0).
pub fn centred_square_sum(square_sum: f64, sum: f64, n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    (square_sum - sum * sum / n as f64).max(0.0)
}

/// The factor s of the step Δθ = s·β (module doc): α, or α/‖β‖ with `normalize`, reduced
/// so that the step is no longer than `max_step`; 0 when ‖β‖ = 0. `norm` is ‖β‖.
pub fn step_factor(alpha: f64, norm: f64, max_step: f64, normalize: bool) -> f64 {
    if norm <= 0.0 {
        return 0.0;
    }
    let length = if normalize { alpha } else { alpha * norm };
    length.min(max_step) / norm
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
            self.config.damping,
            &mut self.normal,
            &mut self.rhs,
        );
        let beta = &self.rhs[..self.search.num_params()];
        let norm = beta.iter().map(|b| b * b).sum::<f64>().sqrt();
        let c = &self.config;
        let factor = step_factor(c.learning_rate, norm, c.max_step, c.normalize);
        self.search.step(beta, factor, false);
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
        enac_solve(&returns, &scores, 1e-3, 0.0, &mut normal, &mut sol);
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
            0.0,
            &mut normal,
            &mut sol,
        );
        let want = [1.0 / 1.5, -1.0 / 1.5, 0.0];
        for (x, w) in sol.iter().zip(want) {
            assert!((x - w).abs() < 1e-12, "{sol:?}");
        }
        // no perturbed step at all: no gradient
        enac_solve(&[1.0, -1.0], &[0.0; 4], 0.5, 1.0, &mut normal, &mut sol);
        assert_eq!(sol, [0.0; 3]);
    }

    #[test]
    fn damping_by_hand() {
        // K = 2, N = 4, G = [[1, 1], [−1, −1], [1, 0], [−1, 0]] (Ḡ = 0, so the centred
        // GᵀG is GᵀG = [[4, 2], [2, 2]]), R = [2, 0, 1, 1] (R̄ = 1, GᵀR = [2, 2]).
        // δ = 0: [[4, 2], [2, 2]]·β = [2, 2] ⇒ β = [0, 1]; c = R̄ = 1.
        // δ = 1: [[8, 2], [2, 4]]·β = [2, 2] ⇒ β = [4, 12]/28 = [1/7, 3/7]; c = 1.
        let scores = [1.0, 1.0, -1.0, -1.0, 1.0, 0.0, -1.0, 0.0];
        let returns = [2.0, 0.0, 1.0, 1.0];
        let mut normal = [0.0; 9];
        let mut sol = [0.0; 3];
        for (damping, want) in [(0.0, [0.0, 1.0, 1.0]), (1.0, [1.0 / 7.0, 3.0 / 7.0, 1.0])] {
            enac_solve(&returns, &scores, 1e-3, damping, &mut normal, &mut sol);
            for (x, w) in sol.iter().zip(want) {
                assert!((x - w).abs() < 1e-12, "δ = {damping}: {sol:?}");
            }
        }
        // Uncentred scores: G = [[2], [0]] (Ḡ = 1, v = (2−1)² + (0−1)² = 2), R = [3, 1].
        // ΨᵀΨ = [[4, 2], [2, 2]], ΨᵀR = [6, 4]; δ = 1 adds 2: [[6, 2], [2, 2]]·[β; c] =
        // [6, 4] ⇒ β = (12 − 8)/8 = 1/2, c = (24 − 12)/8 = 3/2 (undamped: β = 1, c = 1).
        let mut normal = [0.0; 4];
        let mut sol = [0.0; 2];
        enac_solve(&[3.0, 1.0], &[2.0, 0.0], 1e-3, 1.0, &mut normal, &mut sol);
        assert!(
            (sol[0] - 0.5).abs() < 1e-12 && (sol[1] - 1.5).abs() < 1e-12,
            "{sol:?}"
        );
    }

    #[test]
    fn centred_square_sums_by_hand() {
        // x = [2, 0]: Σx² = 4, Σx = 2, x̄ = 1 ⇒ Σ(x − x̄)² = 2
        assert_eq!(centred_square_sum(4.0, 2.0, 2), 2.0);
        // x = [3, 3, 3]: 27 − 81/3 = 0
        assert_eq!(centred_square_sum(27.0, 9.0, 3), 0.0);
        assert_eq!(centred_square_sum(0.0, 0.0, 0), 0.0);
    }

    #[test]
    fn steps_are_capped_by_hand() {
        // ‖β‖ = 2: α = 0.1 gives a step of length 0.2 ≤ 0.5, factor 0.1
        assert_eq!(step_factor(0.1, 2.0, 0.5, false), 0.1);
        // α = 1: length 2 > 0.5, shortened to 0.5: factor 0.5/2
        assert_eq!(step_factor(1.0, 2.0, 0.5, false), 0.25);
        // normalised: length α = 0.3 ≤ 0.5, factor 0.3/2; α = 1 is capped to 0.5/2
        assert_eq!(step_factor(0.3, 2.0, 0.5, true), 0.15);
        assert_eq!(step_factor(1.0, 2.0, 0.5, true), 0.25);
        // no limit, and no gradient
        assert_eq!(step_factor(1.0, 2.0, f64::INFINITY, false), 1.0);
        assert_eq!(step_factor(1.0, 0.0, 0.5, false), 0.0);
    }

    #[test]
    fn bad_damping_and_max_step_name_the_field() {
        let e = EnacConfig::default;
        for (cfg, field) in [
            (
                EnacConfig {
                    damping: -1.0,
                    ..e()
                },
                "damping",
            ),
            (
                EnacConfig {
                    damping: f64::NAN,
                    ..e()
                },
                "damping",
            ),
            (
                EnacConfig {
                    max_step: 0.0,
                    ..e()
                },
                "max_step",
            ),
            (
                EnacConfig {
                    max_step: f64::NAN,
                    ..e()
                },
                "max_step",
            ),
        ] {
            let err = cfg.validate().unwrap_err().to_string();
            assert!(err.contains(field), "{err}");
        }
        let no_limit = EnacConfig {
            max_step: f64::INFINITY,
            damping: 0.0,
            ..e()
        };
        assert!(no_limit.validate().is_ok());
    }
}
