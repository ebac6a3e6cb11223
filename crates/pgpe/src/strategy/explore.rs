//! # Gaussian action exploration (REINFORCE, eNAC)
//!
//! The action-space strategies keep the controller parameters w (the population's
//! candidates, all equal) and one exploration parameter s_j per action dimension; the
//! evaluators play every candidate with a Gaussian policy on top of the controller
//! output μ(s_t; w):
//!
//! ```text
//! with probability p:   a_t = μ(s_t; w) + n_t,   n_t,j ~ N(0, σ_j²),   σ_j = expln(s_j)
//! otherwise:            a_t = μ(s_t; w)          (adds nothing to the score)
//!   or, unperturbed = "hold":  a_t = μ(s_t; w) + n_k  (k the last perturbed step; 0 before)
//! expln(x) = eˣ (x < 0),  1 + ln(1 + x) (x ≥ 0);   expln′(x) = eˣ resp. 1/(1 + x)
//! ```
//!
//! and write the episode's score G = Σ_t ∇ log π(a_t|s_t) over the perturbed steps, with
//! the exact derivatives of the 2008 PyBrain agent (not HEAD's "auto-alpha" form):
//!
//! ```text
//! ∂ log π/∂μ_j = (a_j − μ_j)/σ_j²   (back-propagated to w through the controller)
//! ∂ log π/∂σ_j = ((a_j − μ_j)² − σ_j²)/σ_j³
//! ```
//!
//! σ is kept ≥ [`MIN_SIGMA`]. The evaluators report the score with respect to (w, σ); `ActionSearch` applies the
//! chain rule ∂/∂s_j = expln′(s_j)·∂/∂σ_j before the strategies use it. The parameter
//! vector the strategies move is θ = [w, s].
//!
//! ## References
//! 1. R. J. Williams, "Simple statistical gradient-following algorithms for
//!    connectionist reinforcement learning", Machine Learning 8:229–256, 1992.
//! 2. PyBrain 0.2 (2008–2009): `GaussianLayer`, `PolicyGradientAgent`, the expln
//!    parametrisation (`pybrain/tools/functions.py`).
//! 3. F. Sehnke et al., "Parameter-exploring policy gradients", Neural Networks
//!    23(4):551–559, 2010, §3 and §4.3 (perturbation probability).

use super::{Population, Unperturbed, check_returns};
use crate::error::check_positive;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// The smallest exploration standard deviation: s is kept ≥ ln 1e-6, so that a
/// divergent step cannot make σ = 0 and the scores (a − μ)/σ² non-finite.
pub const MIN_SIGMA: f64 = 1e-6;

/// expln(x) = eˣ for x < 0, 1 + ln(1 + x) for x ≥ 0: positive, smooth, and only
/// logarithmically growing.
pub fn expln(x: f64) -> f64 {
    if x < 0.0 { x.exp() } else { 1.0 + x.ln_1p() }
}

/// The derivative of [`expln`]: eˣ for x < 0, 1/(1 + x) for x ≥ 0.
pub fn expln_prime(x: f64) -> f64 {
    if x < 0.0 { x.exp() } else { 1.0 / (1.0 + x) }
}

/// The inverse of [`expln`] (σ > 0): ln σ for σ < 1, e^{σ−1} − 1 for σ ≥ 1.
pub fn expln_inverse(sigma: f64) -> f64 {
    if sigma < 1.0 {
        sigma.ln()
    } else {
        (sigma - 1.0).exp_m1()
    }
}

/// Checks the settings common to REINFORCE and eNAC; errors name the field.
pub(crate) fn validate_common(
    learning_rate: f64,
    batch_size: usize,
    sigma_init: f64,
    perturb_prob: f64,
) -> Result<()> {
    check_positive("learning_rate", learning_rate)?;
    if batch_size == 0 || batch_size > super::MAX_POPSIZE {
        return Err(Error::invalid(
            "batch_size",
            format!("must lie in [1, {}], got {batch_size}", super::MAX_POPSIZE),
        ));
    }
    check_positive("sigma_init", sigma_init)?;
    if !(perturb_prob > 0.0 && perturb_prob <= 1.0) {
        return Err(Error::invalid(
            "perturb_prob",
            format!("must lie in (0, 1], got {perturb_prob}"),
        ));
    }
    Ok(())
}

/// The state shared by REINFORCE and eNAC: θ = [w, s], the batch bookkeeping and the
/// chain rule from the evaluators' (w, σ) scores to (w, s).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct ActionSearch {
    /// θ = [w (controller, `dim` entries), s (one per action dimension)].
    theta: Vec<f64>,
    dim: usize,
    sigma: Vec<f64>,
    prob: f64,
    #[serde(default, skip_serializing_if = "Unperturbed::is_mean")]
    unperturbed: Unperturbed,
    batch: usize,
    pending: Option<usize>,
}

impl ActionSearch {
    /// w = `init`, `act_dim` action dimensions, each with s = expln⁻¹(`sigma_init`),
    /// perturbed with probability `prob` (the other steps as `unperturbed` says).
    pub(crate) fn new(
        init: Vec<f64>,
        act_dim: usize,
        sigma_init: f64,
        (prob, unperturbed): (f64, Unperturbed),
        batch: usize,
    ) -> Self {
        let dim = init.len();
        let s_init = expln_inverse(sigma_init);
        let mut theta = init;
        theta.resize(dim + act_dim, s_init);
        ActionSearch {
            theta,
            dim,
            sigma: vec![expln(s_init); act_dim],
            prob,
            unperturbed,
            batch,
            pending: None,
        }
    }

    /// K = P + A, the length of θ and of a score row.
    pub(crate) fn num_params(&self) -> usize {
        self.theta.len()
    }

    /// The controller parameters w.
    pub(crate) fn center(&self) -> &[f64] {
        &self.theta[..self.dim]
    }

    /// The exploration standard deviations σ = expln(s).
    pub(crate) fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// `batch` copies of w, played with the current action noise.
    pub(crate) fn ask(&mut self, pop: &mut Population) {
        pop.resize(self.batch, self.dim);
        for i in 0..self.batch {
            pop.row_mut(i).copy_from_slice(&self.theta[..self.dim]);
        }
        pop.set_action_noise(&self.sigma, self.prob, self.unperturbed);
        self.pending = Some(self.batch);
    }

    /// Checks `returns` and `scores` against the last ask and writes the scores with
    /// respect to θ = [w, s] into `out` (N × K, row-major): the σ columns times
    /// expln′(s_j). On error the state is unchanged.
    pub(crate) fn take_scores(
        &mut self,
        returns: &[f64],
        scores: &[f64],
        out: &mut Vec<f64>,
    ) -> Result<()> {
        check_returns(self.pending, returns)?;
        let k = self.num_params();
        if scores.len() != returns.len() * k {
            return Err(Error::ScoreMismatch {
                expected: returns.len() * k,
                got: scores.len(),
                row: k,
            });
        }
        if let Some((i, &value)) = scores.iter().enumerate().find(|(_, g)| !g.is_finite()) {
            return Err(Error::NonFiniteScore {
                index: i / k,
                value,
            });
        }
        self.pending = None;
        out.clear();
        out.extend_from_slice(scores);
        for row in out.chunks_exact_mut(k) {
            for (g, s) in row[self.dim..].iter_mut().zip(&self.theta[self.dim..]) {
                *g *= expln_prime(*s);
            }
        }
        Ok(())
    }

    /// θ ← θ + α·g, or θ ← θ + α·g/‖g‖ with `normalize` (no step when g = 0); then
    /// s ≥ ln [`MIN_SIGMA`] and σ = expln(s).
    pub(crate) fn step(&mut self, grad: &[f64], alpha: f64, normalize: bool) {
        let scale = if normalize {
            let norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
            if norm > 0.0 { alpha / norm } else { 0.0 }
        } else {
            alpha
        };
        for (t, g) in self.theta.iter_mut().zip(grad) {
            *t += scale * g;
        }
        let s_min = MIN_SIGMA.ln();
        for (sig, s) in self.sigma.iter_mut().zip(&mut self.theta[self.dim..]) {
            *s = s.max(s_min);
            *sig = expln(*s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expln_pieces_and_inverse() {
        assert_eq!(expln(-2.0), (-2.0f64).exp());
        assert_eq!(expln(0.0), 1.0);
        assert_eq!(expln(1.0), 1.0 + 2.0f64.ln());
        assert_eq!(expln_prime(-1.0), (-1.0f64).exp());
        assert_eq!(expln_prime(1.0), 0.5);
        for s in [-3.0, -0.5, 0.0, 0.7, 4.0] {
            assert!((expln_inverse(expln(s)) - s).abs() < 1e-12, "{s}");
            let h = 1e-6;
            let fd = (expln(s + h) - expln(s - h)) / (2.0 * h);
            assert!((fd - expln_prime(s)).abs() < 1e-6, "{s}");
        }
    }
}
