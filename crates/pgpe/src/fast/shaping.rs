//! # Centred ranks, the peers' pair coefficients, and ClipUp
//!
//! **Centred ranks** (Salimans et al. 2017): the P fitness values are ranked from worst
//! (0) to best (P − 1) and mapped to
//!
//! ```text
//! wⱼ = rank(fⱼ)/(P − 1) − ½ ∈ [−½, ½]
//! ```
//!
//! ties broken by candidate index (the earlier candidate ranks lower), so the weights
//! never depend on the sort's internals.
//!
//! **The peers' pair coefficients** (pgpelib's convention: the batch mean as baseline,
//! fitness maximised), the O(P) part of a generation of the [`Engine`](super::Engine):
//! with K = P/2 pairs and α_σ the σ step size,
//!
//! ```text
//! aₖ = (w₂ₖ − w₂ₖ₊₁)/2 / K                          (coef_mu)
//! bₖ = α_σ·((w₂ₖ + w₂ₖ₊₁)/2 − mean w) / K            (coef_sigma)
//! ```
//!
//! formed in f64 and rounded to f32. [`RankShaping`] holds the scratch and does both.
//!
//! **ClipUp** (Toklu, Liskowski, Srivastava 2020): a normalised gradient step with
//! heavy-ball momentum whose *velocity* is clipped,
//!
//! ```text
//! v ← m·v + α·g/‖g‖        (v ← m·v when g = 0)
//! v ← v_max·v/‖v‖          if ‖v‖ > v_max
//! μ ← μ + v
//! ```
//!
//! ## References
//! 1. T. Salimans, J. Ho, X. Chen, S. Sidor, I. Sutskever, "Evolution strategies as a
//!    scalable alternative to reinforcement learning", arXiv:1703.03864, 2017.
//! 2. N. E. Toklu, P. Liskowski, R. K. Srivastava, "ClipUp: a simple and powerful
//!    optimizer for distribution-based policy evolution", PPSN XVI, LNCS 12270, 2020.

use crate::strategy::shaping::Ranks;
use crate::{Error, Result};

/// Writes the centred-rank weight of every fitness value to `weights`, ranked with
/// `ranks`. Larger fitness ⇒ larger weight.
pub fn centred_ranks(fitness: &[f64], ranks: &mut Ranks, weights: &mut [f32]) {
    let p = fitness.len();
    debug_assert!(weights.len() == p);
    let denom = (p.max(2) - 1) as f64;
    for (w, &rank) in weights.iter_mut().zip(ranks.of(fitness)) {
        *w = (f64::from(rank) / denom - 0.5) as f32;
    }
}

/// The velocity scale of one ClipUp step: given ‖g‖ and the norm ‖m·v + a·g‖ of the
/// unclipped new velocity (with a = α/‖g‖, or 0 when ‖g‖ = 0), returns the factor by
/// which that velocity is multiplied (1, or v_max/‖v‖ when it is too fast).
pub fn clip_factor(velocity_norm: f64, max_speed: f64) -> f64 {
    if velocity_norm > max_speed {
        max_speed / velocity_norm
    } else {
        1.0
    }
}

/// a = α/‖g‖, the gradient coefficient of ClipUp's velocity update (0 when g = 0).
pub fn gradient_step(grad_norm: f64, learning_rate: f64) -> f64 {
    if grad_norm > 0.0 {
        learning_rate / grad_norm
    } else {
        0.0
    }
}

/// The peers' per-pair coefficients (aₖ, bₖ) from per-candidate weights `w` (length 2K,
/// candidates in ask order), written to `coef_mu` and `coef_sigma` (length K each).
pub fn pair_coefficients(
    w: &[f32],
    sigma_learning_rate: f64,
    coef_mu: &mut [f32],
    coef_sigma: &mut [f32],
) {
    let pairs = coef_mu.len();
    debug_assert!(w.len() == 2 * pairs && coef_sigma.len() == pairs);
    let mean_w = w.iter().map(|&w| f64::from(w)).sum::<f64>() / w.len() as f64;
    for ((w, a), b) in w.chunks_exact(2).zip(coef_mu).zip(coef_sigma) {
        let (wp, wm) = (f64::from(w[0]), f64::from(w[1]));
        *a = ((wp - wm) / 2.0 / pairs as f64) as f32;
        *b = (sigma_learning_rate * ((wp + wm) / 2.0 - mean_w) / pairs as f64) as f32;
    }
}

/// Centred ranks turned into the peers' pair coefficients, with preallocated scratch:
/// [`RankShaping::shape`] allocates nothing.
#[derive(Clone, Debug)]
pub struct RankShaping {
    sigma_learning_rate: f64,
    ranks: Ranks,
    weights: Vec<f32>,
    coef_mu: Vec<f32>,
    coef_sigma: Vec<f32>,
}

impl RankShaping {
    /// Scratch for `pairs` pairs and the σ step size α_σ. Errors name
    /// `sigma_learning_rate` (not finite and ≥ 0) and `pairs` (0).
    pub fn new(pairs: usize, sigma_learning_rate: f64) -> Result<Self> {
        if !(sigma_learning_rate.is_finite() && sigma_learning_rate >= 0.0) {
            return Err(Error::invalid(
                "sigma_learning_rate",
                format!("must be finite and ≥ 0, got {sigma_learning_rate}"),
            ));
        }
        if pairs == 0 {
            return Err(Error::invalid("pairs", "must be at least 1"));
        }
        Ok(RankShaping {
            sigma_learning_rate,
            ranks: Ranks::with_capacity(2 * pairs),
            weights: vec![0.0; 2 * pairs],
            coef_mu: vec![0.0; pairs],
            coef_sigma: vec![0.0; pairs],
        })
    }

    /// (coef_mu, coef_sigma) of one fitness value per candidate, in ask order; larger is
    /// better. Errors: [`Error::BatchMismatch`] if `fitness` does not hold 2K values,
    /// [`Error::NonFiniteReturn`] for a NaN or infinite one.
    pub fn shape(&mut self, fitness: &[f64]) -> Result<(&[f32], &[f32])> {
        if fitness.len() != self.weights.len() {
            return Err(Error::BatchMismatch {
                expected: self.weights.len(),
                got: fitness.len(),
            });
        }
        if let Some((index, &value)) = fitness.iter().enumerate().find(|(_, f)| !f.is_finite()) {
            return Err(Error::NonFiniteReturn { index, value });
        }
        centred_ranks(fitness, &mut self.ranks, &mut self.weights);
        pair_coefficients(
            &self.weights,
            self.sigma_learning_rate,
            &mut self.coef_mu,
            &mut self.coef_sigma,
        );
        Ok((&self.coef_mu, &self.coef_sigma))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centred_ranks_by_hand() {
        let f = [3.0, -1.0, 10.0, 3.0];
        let (mut o, mut w) = (Ranks::default(), [0f32; 4]);
        centred_ranks(&f, &mut o, &mut w);
        // ranks: -1 → 0, 3 (index 0) → 1, 3 (index 3) → 2, 10 → 3; /3 − ½
        assert_eq!(
            w,
            [1.0 / 3.0 - 0.5, -0.5, 0.5, 2.0 / 3.0 - 0.5].map(|x| x as f32)
        );
    }

    #[test]
    fn pair_coefficients_by_hand() {
        // w = ½, 1/6, −½, −1/6 (mean 0), K = 2, α_σ = 0.1:
        // a = (½ − 1/6)/2/2 = 1/12, (−½ + 1/6)/2/2 = −1/12;
        // b = 0.1·(½ + 1/6)/2/2 = 1/60, 0.1·(−½ − 1/6)/2/2 = −1/60.
        let w = [0.5, 1.0 / 6.0, -0.5, -1.0 / 6.0].map(|x: f64| x as f32);
        let (mut a, mut b) = ([0f32; 2], [0f32; 2]);
        pair_coefficients(&w, 0.1, &mut a, &mut b);
        for (got, want) in
            a.iter()
                .chain(&b)
                .zip([1.0 / 12.0, -1.0 / 12.0, 1.0 / 60.0, -1.0 / 60.0])
        {
            assert!((f64::from(*got) - want).abs() < 1e-8, "{got} vs {want}");
        }
        // A non-zero mean: w = 0, 0, 0, 1 ⇒ mean ¼; b = (0 − ¼)/2, (½ − ¼)/2 with α_σ = 1.
        pair_coefficients(&[0.0, 0.0, 0.0, 1.0], 1.0, &mut a, &mut b);
        assert_eq!(a, [0.0, -0.25]);
        assert_eq!(b, [-0.125, 0.125]);
    }

    #[test]
    fn rank_shaping_checks_and_shapes() {
        let mut s = RankShaping::new(2, 0.1).unwrap();
        let (a, b) = s.shape(&[4.0, 3.0, 1.0, 2.0]).unwrap();
        // ranks 3, 2, 0, 1 → w = ½, 1/6, −½, −1/6: the numbers of the test above.
        assert!((a[0] - 1.0 / 12.0).abs() < 1e-8 && (b[1] + 1.0 / 60.0).abs() < 1e-8);
        assert!(matches!(
            s.shape(&[0.0; 3]),
            Err(Error::BatchMismatch {
                expected: 4,
                got: 3
            })
        ));
        assert!(matches!(
            s.shape(&[0.0, f64::NAN, 0.0, 0.0]),
            Err(Error::NonFiniteReturn { index: 1, .. })
        ));
        let err = RankShaping::new(2, -1.0).unwrap_err().to_string();
        assert!(err.contains("sigma_learning_rate"), "{err}");
        assert!(
            RankShaping::new(0, 0.1)
                .unwrap_err()
                .to_string()
                .contains("pairs")
        );
    }

    #[test]
    fn clipup_pieces() {
        assert_eq!(gradient_step(0.0, 0.1), 0.0);
        assert_eq!(gradient_step(2.0, 0.1), 0.05);
        assert_eq!(clip_factor(0.1, 0.15), 1.0);
        assert!((clip_factor(0.3, 0.15) - 0.5).abs() < 1e-15);
    }
}
