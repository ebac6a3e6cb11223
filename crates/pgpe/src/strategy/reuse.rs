//! # Importance-weighted sample reuse (IW-PGPE)
//!
//! PGPE can learn from the samples of the last K generations, not only the current one,
//! by reweighting each old sample θₙ, drawn from N(μ', diag σ'²), to the current
//! distribution N(μ, diag σ²):
//!
//! ```text
//! log p(θ | μ, σ) = −Σᵢ ln σᵢ − ½ Σᵢ ((θᵢ − μᵢ)/σᵢ)²      (+ the constant −(P/2) ln 2π,
//!                                                           dropped: it cancels in ratios)
//! log wₙ = log p(θₙ | μ, σ) − log p(θₙ | μ', σ')
//! wₙ     = min(exp(ν · log wₙ), w_max)                 flattening ν ∈ [0, 1], truncation w_max ≥ 1
//! ESS    = (Σ wₙ)² / Σ wₙ²                             the effective sample size
//! ∇J     ≈ (1/N) Σₙ wₙ (Rₙ − b) ∇ log p(θₙ | μ, σ)
//! ```
//!
//! The weight depends only on the parameter density, not on the actions of the
//! episode, so unlike importance-weighted REINFORCE it does not grow with episode length.
//! A sample of the current generation has log w = 0 exactly and so w = 1 exactly. The
//! matching baseline is [`optimal_baseline`](super::shaping::optimal_baseline) with
//! gₙ·wₙ².
//!
//! [`ReplayWindow`] holds the plain (not symmetric) samples of the last K generations
//! with the log-density each had under the generation that drew it;
//! [`ReplayWindow::log_weights`] turns them into log wₙ for the current μ, σ.
//!
//! ## References
//! 1. T. Zhao, H. Hachiya, V. Tangkaratt, J. Morimoto, M. Sugiyama, "Efficient sample
//!    reuse in policy gradients with parameter-based exploration", Neural Computation
//!    25(6), 2013 (arXiv:1301.3966).
//! 2. L. Kish, "Survey sampling", Wiley, 1965 (the effective sample size).

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

use crate::{Error, Result};

/// log N(θ; μ, diag σ²) without the constant −(P/2) ln 2π:
/// −Σᵢ ln σᵢ − ½ Σᵢ ((θᵢ − μᵢ)/σᵢ)².
///
/// # Panics
/// If the three slices differ in length.
pub fn log_density(theta: &[f64], mu: &[f64], sigma: &[f64]) -> f64 {
    assert!(
        theta.len() == mu.len() && mu.len() == sigma.len(),
        "θ, μ and σ of one length"
    );
    let mut log_p = 0.0;
    for ((t, m), s) in theta.iter().zip(mu).zip(sigma) {
        let z = (t - m) / s;
        log_p -= s.ln() + 0.5 * z * z;
    }
    log_p
}

/// Writes wₙ = min(exp(ν·log wₙ), max) for every log-weight to `out`: flattening with
/// ν = `power` ∈ [0, 1] (0: every weight 1, 1: the plain ratio) and truncation at
/// `max` ≥ 1 (`None`: none). log w = 0 gives w = 1 exactly. The caller checks `power`
/// and `max` when it reads its settings.
///
/// # Panics
/// If `out` and `log_w` differ in length.
pub fn importance_weights(log_w: &[f64], power: f64, max: Option<f64>, out: &mut [f64]) {
    assert_eq!(out.len(), log_w.len(), "one weight per log-weight");
    debug_assert!((0.0..=1.0).contains(&power));
    debug_assert!(max.is_none_or(|m| m >= 1.0));
    for (w, &l) in out.iter_mut().zip(log_w) {
        let x = (power * l).exp();
        *w = match max {
            Some(m) if x > m => m,
            _ => x,
        };
    }
}

/// The effective sample size (Σw)²/Σw² of weights w ≥ 0: N for N equal weights, 1 when
/// one weight dominates; 0 when every weight is 0 (or there are none).
pub fn effective_sample_size(w: &[f64]) -> f64 {
    let sum: f64 = w.iter().sum();
    let sum_sq: f64 = w.iter().map(|x| x * x).sum();
    if sum_sq == 0.0 {
        0.0
    } else {
        sum * sum / sum_sq
    }
}

/// One held sample: its parameter vector, its return, and its log-density under the
/// generation that drew it (log p(θ | μ', σ'), as [`log_density`] computes it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<'a> {
    /// θ, one row of the generation's candidates.
    pub theta: &'a [f64],
    /// The episode return of θ.
    pub ret: f64,
    /// log p(θ | μ', σ') under its own generation.
    pub log_density: f64,
}

/// One generation's distribution, samples and returns.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Generation {
    mu: Vec<f64>,
    sigma: Vec<f64>,
    /// Row-major, `returns.len() × dim`.
    thetas: Vec<f64>,
    returns: Vec<f64>,
    /// log p(θₙ | mu, sigma) for every row.
    log_density: Vec<f64>,
}

/// The samples of the last `capacity` generations, oldest first. Once full, a push
/// reuses the buffers of the generation it drops (no allocation when generations keep
/// their size).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReplayWindow {
    capacity: usize,
    generations: VecDeque<Generation>,
}

impl ReplayWindow {
    /// An empty window for the last `capacity` generations. Errors: `capacity` is 0.
    pub fn new(capacity: usize) -> Result<Self> {
        if capacity == 0 {
            return Err(Error::invalid(
                "capacity",
                "must hold at least 1 generation",
            ));
        }
        Ok(ReplayWindow {
            capacity,
            generations: VecDeque::with_capacity(capacity),
        })
    }

    /// How many generations the window keeps.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// How many generations it holds now (≤ capacity).
    pub fn generations(&self) -> usize {
        self.generations.len()
    }

    /// How many samples it holds, over all its generations.
    pub fn len(&self) -> usize {
        self.generations.iter().map(|g| g.returns.len()).sum()
    }

    /// Whether it holds no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds a generation drawn from N(`mu`, diag `sigma`²): its candidates `thetas`
    /// (row-major, one row per return) and their `returns`; drops the oldest generation
    /// beyond the capacity and reuses its buffers.
    ///
    /// Errors (the window is then unchanged): `sigma` not of the length of `mu`, or not
    /// finite and > 0; `mu` of another length than the generations held; `thetas` not
    /// `returns.len() × mu.len()`, or not finite; `returns` not finite.
    pub fn push(
        &mut self,
        mu: &[f64],
        sigma: &[f64],
        thetas: &[f64],
        returns: &[f64],
    ) -> Result<()> {
        let dim = mu.len();
        if sigma.len() != dim {
            return Err(Error::invalid(
                "sigma",
                format!("has {} entries, mu has {dim}", sigma.len()),
            ));
        }
        if let Some(held) = self.generations.front()
            && held.mu.len() != dim
        {
            return Err(Error::invalid(
                "mu",
                format!("has {dim} entries, the held generations {}", held.mu.len()),
            ));
        }
        if !mu.iter().all(|m| m.is_finite()) {
            return Err(Error::invalid("mu", "must be finite"));
        }
        if !sigma.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(Error::invalid("sigma", "must be finite and > 0"));
        }
        if thetas.len() != returns.len() * dim {
            return Err(Error::invalid(
                "thetas",
                format!(
                    "has {} entries, {} returns × {dim} parameters need {}",
                    thetas.len(),
                    returns.len(),
                    returns.len() * dim
                ),
            ));
        }
        if !thetas.iter().all(|t| t.is_finite()) {
            return Err(Error::invalid("thetas", "must be finite"));
        }
        if !returns.iter().all(|r| r.is_finite()) {
            return Err(Error::invalid("returns", "must be finite"));
        }

        let mut g = if self.generations.len() == self.capacity {
            self.generations.pop_front()
        } else {
            None
        }
        .unwrap_or(Generation {
            mu: Vec::new(),
            sigma: Vec::new(),
            thetas: Vec::new(),
            returns: Vec::new(),
            log_density: Vec::new(),
        });
        copy_into(&mut g.mu, mu);
        copy_into(&mut g.sigma, sigma);
        copy_into(&mut g.thetas, thetas);
        copy_into(&mut g.returns, returns);
        g.log_density.clear();
        if dim == 0 {
            g.log_density.resize(returns.len(), 0.0);
        } else {
            g.log_density
                .extend(thetas.chunks_exact(dim).map(|t| log_density(t, mu, sigma)));
        }
        self.generations.push_back(g);
        Ok(())
    }

    /// Every held sample, oldest generation first, in each generation's row order.
    pub fn samples(&self) -> impl Iterator<Item = Sample<'_>> + '_ {
        self.generations.iter().flat_map(|g| {
            let dim = g.mu.len();
            (0..g.returns.len()).map(move |n| Sample {
                theta: &g.thetas[n * dim..(n + 1) * dim],
                ret: g.returns[n],
                log_density: g.log_density[n],
            })
        })
    }

    /// Writes log wₙ = log p(θₙ | μ, σ) − log p(θₙ | μ', σ') for every held sample (in
    /// [`samples`](ReplayWindow::samples) order) to `out`, for the current `mu`, `sigma`.
    /// Exactly 0 for the samples of a generation pushed with these `mu` and `sigma`.
    ///
    /// # Panics
    /// If `out` is not [`len`](ReplayWindow::len) long, or `mu`, `sigma` are not of the
    /// held generations' length.
    pub fn log_weights(&self, mu: &[f64], sigma: &[f64], out: &mut [f64]) {
        assert_eq!(out.len(), self.len(), "one log-weight per held sample");
        for (o, s) in out.iter_mut().zip(self.samples()) {
            *o = log_density(s.theta, mu, sigma) - s.log_density;
        }
    }
}

/// Overwrites `dst` with `src`, keeping its allocation when it is large enough.
fn copy_into(dst: &mut Vec<f64>, src: &[f64]) {
    dst.clear();
    dst.extend_from_slice(src);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_density_by_hand() {
        // σ = (1, 2): −ln 2 − ½(0.5² + (−1/2)²)
        let l = log_density(&[0.5, 0.0], &[0.0, 1.0], &[1.0, 2.0]);
        assert!((l - (-(2f64.ln()) - 0.25)).abs() < 1e-15, "{l}");
        assert_eq!(log_density(&[], &[], &[]), 0.0);
    }

    #[test]
    fn one_dimensional_weights_by_hand() {
        let mut window = ReplayWindow::new(2).expect("capacity 2");
        window.push(&[0.0], &[1.0], &[0.5], &[3.0]).expect("valid");
        let mut log_w = [9.0];
        // μ' = 0, σ' = 1 → μ = 1, σ = 1 at θ = 0.5: −½(0.25) + ½(0.25) = 0
        window.log_weights(&[1.0], &[1.0], &mut log_w);
        assert_eq!(log_w, [0.0]);
        // μ = 1, σ = 2: (−ln 2 − ½(−0.5/2)²) − (−½·0.5²) = 0.09375 − ln 2
        window.log_weights(&[1.0], &[2.0], &mut log_w);
        assert_eq!(log_w, [-(2f64.ln()) - 0.03125 + 0.125]);
        // the density ratio itself: N(0.5; 1, 2²)/N(0.5; 0, 1) = ½ e^(−1/32) / e^(−1/8)
        let mut w = [0.0];
        importance_weights(&log_w, 1.0, None, &mut w);
        let ratio = 0.5 * (-1.0f64 / 32.0).exp() / (-0.125f64).exp();
        assert!((w[0] - ratio).abs() < 1e-15 * ratio, "{} vs {ratio}", w[0]);
    }

    #[test]
    fn current_generation_weighs_exactly_one() {
        let mu = [0.3, -1.7, 2.0];
        let sigma = [0.7, 1.3, 0.01];
        let thetas = [
            0.1, -2.0, 2.003, //
            1.9, 0.4, 1.99, //
            -0.2, -1.1, 2.0, //
            0.3, -1.7, 2.02,
        ];
        let returns = [1.0, -3.0, 0.5, 8.0];
        let mut window = ReplayWindow::new(3).expect("capacity 3");
        window.push(&mu, &sigma, &thetas, &returns).expect("valid");
        assert_eq!(window.len(), 4);
        let mut log_w = [9.0; 4];
        window.log_weights(&mu, &sigma, &mut log_w);
        assert_eq!(log_w, [0.0; 4]);
        let mut w = [9.0; 4];
        importance_weights(&log_w, 0.5, Some(1.0), &mut w);
        assert_eq!(w, [1.0; 4]);
        importance_weights(&log_w, 1.0, None, &mut w);
        assert_eq!(w, [1.0; 4]);
        assert_eq!(effective_sample_size(&w), 4.0);
        let held: Vec<f64> = window.samples().map(|s| s.ret).collect();
        assert_eq!(held, returns);
        let rows: Vec<&[f64]> = window.samples().map(|s| s.theta).collect();
        assert_eq!(rows[3], &[0.3, -1.7, 2.02]);
    }

    #[test]
    fn flattening_and_truncation_by_hand() {
        let log_w = [4f64.ln(), 0.25f64.ln(), 0.0];
        let mut w = [0.0; 3];
        // ν = ½: √4, √0.25, 1
        importance_weights(&log_w, 0.5, None, &mut w);
        for (a, b) in w.iter().zip([2.0, 0.5, 1.0]) {
            assert!((a - b).abs() < 1e-15, "{w:?}");
        }
        assert!((effective_sample_size(&w) - 12.25 / 5.25).abs() < 1e-14);
        // truncated at 1.5: (1.5, 0.5, 1), ESS 3²/3.5 = 18/7
        importance_weights(&log_w, 0.5, Some(1.5), &mut w);
        assert_eq!(w[0], 1.5);
        assert!((w[1] - 0.5).abs() < 1e-15);
        assert_eq!(w[2], 1.0);
        assert!((effective_sample_size(&w) - 18.0 / 7.0).abs() < 1e-14);
        // ν = 1, truncated at 2: (2, 0.25, 1); ν = 0: all 1
        importance_weights(&log_w, 1.0, Some(2.0), &mut w);
        assert_eq!(w[0], 2.0);
        assert!((w[1] - 0.25).abs() < 1e-15);
        importance_weights(&log_w, 0.0, None, &mut w);
        assert_eq!(w, [1.0; 3]);
        assert_eq!(effective_sample_size(&[0.0, 0.0]), 0.0);
        assert_eq!(effective_sample_size(&[5.0, 0.0, 0.0]), 1.0);
    }

    #[test]
    fn capacity_drops_the_oldest_and_reuses_its_buffers() {
        let mut window = ReplayWindow::new(2).expect("capacity 2");
        window
            .push(&[0.0], &[1.0], &[0.1, 0.2], &[1.0, 2.0])
            .expect("A");
        let a_thetas = window.generations[0].thetas.as_ptr();
        let a_returns = window.generations[0].returns.as_ptr();
        window
            .push(&[1.0], &[1.0], &[1.1, 1.2], &[3.0, 4.0])
            .expect("B");
        assert_eq!((window.generations(), window.len()), (2, 4));
        window
            .push(&[2.0], &[0.5], &[2.1, 2.2], &[5.0, 6.0])
            .expect("C");
        assert_eq!((window.generations(), window.len()), (2, 4));
        let held: Vec<f64> = window.samples().map(|s| s.ret).collect();
        assert_eq!(held, [3.0, 4.0, 5.0, 6.0]);
        // C lives in A's buffers
        let c = &window.generations[1];
        assert_eq!(
            (c.thetas.as_ptr(), c.returns.as_ptr()),
            (a_thetas, a_returns)
        );
        // and carries its own log-density: −ln 0.5 − ½(0.1/0.5)²
        let own: Vec<f64> = window.samples().map(|s| s.log_density).collect();
        let expect = -(0.5f64.ln()) - 0.5 * 0.2 * 0.2;
        assert!((own[2] - expect).abs() < 1e-14, "{} vs {expect}", own[2]);
        // weights for the current generation C: B's samples differ, C's are exactly 1
        let mut log_w = [9.0; 4];
        window.log_weights(&[2.0], &[0.5], &mut log_w);
        assert_eq!(&log_w[2..], &[0.0, 0.0]);
        assert!(log_w[..2].iter().all(|&l| l != 0.0));
    }

    #[test]
    fn bad_input_is_refused_and_changes_nothing() {
        assert!(matches!(
            ReplayWindow::new(0),
            Err(Error::InvalidConfig { ref field, .. }) if field == "capacity"
        ));
        let mut window = ReplayWindow::new(1).expect("capacity 1");
        window
            .push(&[0.0, 0.0], &[1.0, 1.0], &[0.0; 2], &[1.0])
            .expect("valid");
        let field = |r: Result<()>| match r {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => format!("{other:?}"),
        };
        assert_eq!(field(window.push(&[0.0], &[1.0], &[0.0], &[1.0])), "mu");
        assert_eq!(
            field(window.push(&[0.0; 2], &[1.0], &[0.0; 2], &[1.0])),
            "sigma"
        );
        assert_eq!(
            field(window.push(&[0.0; 2], &[1.0, 0.0], &[0.0; 2], &[1.0])),
            "sigma"
        );
        assert_eq!(
            field(window.push(&[0.0; 2], &[1.0; 2], &[0.0; 3], &[1.0])),
            "thetas"
        );
        assert_eq!(
            field(window.push(&[0.0; 2], &[1.0; 2], &[0.0, f64::NAN], &[1.0])),
            "thetas"
        );
        assert_eq!(
            field(window.push(&[0.0; 2], &[1.0; 2], &[0.0; 2], &[f64::INFINITY])),
            "returns"
        );
        assert_eq!((window.generations(), window.len()), (1, 1));
    }
}
