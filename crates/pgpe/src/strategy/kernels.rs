//! # Update kernels shared by the strategies
//!
//! Small pure functions over slices, each one equation of the paper, unit-tested with
//! hand-computed numbers and reused by PGPE (and by the SPSA and ES variants that morph
//! into it, Section 4).
//!
//! Notation: μ, σ ∈ ℝᴾ; ε the perturbation; r⁺, r⁻ the returns of a symmetric pair;
//! r̄ = (r⁺ + r⁻)/2; b the baseline; m the best return so far; α the step size.

use serde::{Deserialize, Serialize};

/// How returns are scaled before they drive an update (Eq. 15 or Table 1, version 4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Scale {
    /// Eq. 15: divide by the distance to m, the best return seen so far.
    Adaptive,
    /// Table 1, version 4: divide by the known maximum return r_max (> 0).
    KnownMax(f64),
    /// No normalisation: the plain Eqs. 11, 13 and 14.
    None,
}

/// The μ signal of a symmetric pair, so that Δμ = α·f_μ·ε:
///
/// * Eq. 15 (adaptive): f_μ = (r⁺ − r⁻)/(2m − r⁺ − r⁻), and 0 when r⁺ = r⁻ (the authors'
///   guard; it also covers the only 0/0 case r⁺ = r⁻ = m);
/// * known maximum: f_μ = (r⁺ − r⁻)/(2 r_max);
/// * none (Eq. 13): f_μ = (r⁺ − r⁻)/2.
pub fn pair_mu_signal(r_plus: f64, r_minus: f64, best: f64, scale: Scale) -> f64 {
    let diff = r_plus - r_minus;
    match scale {
        Scale::Adaptive => {
            if diff == 0.0 {
                0.0
            } else {
                diff / (2.0 * best - r_plus - r_minus)
            }
        }
        Scale::KnownMax(r_max) => diff / (2.0 * r_max),
        Scale::None => diff / 2.0,
    }
}

/// The baseline signal of a return `r` (r̄ for a pair, r for a single sample), so that
/// Δσ = α·f·(ε² − σ²)/σ and, without symmetric sampling, Δμ = α·f·ε:
///
/// * Eq. 15 (adaptive): f = (r − b)/(m − b), and 0 when m = b (the authors' guard);
/// * known maximum: f = (r − b)/r_max;
/// * none (Eqs. 11, 14): f = r − b.
pub fn baseline_signal(r: f64, baseline: f64, best: f64, scale: Scale) -> f64 {
    match scale {
        Scale::Adaptive => {
            if best == baseline {
                0.0
            } else {
                (r - baseline) / (best - baseline)
            }
        }
        Scale::KnownMax(r_max) => (r - baseline) / r_max,
        Scale::None => r - baseline,
    }
}

/// Exponential moving average: b ← decay·b + (1 − decay)·x (the authors use decay 0.9).
pub fn ema(baseline: f64, x: f64, decay: f64) -> f64 {
    decay * baseline + (1.0 - decay) * x
}

/// Accumulates the μ step of one sample: Δμ += α·f·ε (Eqs. 11, 13, 15 left).
pub fn add_mu_step(delta_mu: &mut [f64], eps: &[f64], alpha: f64, f: f64) {
    let c = alpha * f;
    for (d, e) in delta_mu.iter_mut().zip(eps) {
        *d += c * e;
    }
}

/// Accumulates the σ step of one sample: Δσ += α·f·(ε² − σ²)/σ (Eqs. 11, 14, 15 right).
pub fn add_sigma_step(delta_sigma: &mut [f64], eps: &[f64], sigma: &[f64], alpha: f64, f: f64) {
    let c = alpha * f;
    for ((d, e), s) in delta_sigma.iter_mut().zip(eps).zip(sigma) {
        *d += c * (e * e - s * s) / s;
    }
}

/// Applies an accumulated step: x ← x + Δ, then resets Δ to zero.
pub fn apply_step(x: &mut [f64], delta: &mut [f64]) {
    for (v, d) in x.iter_mut().zip(delta.iter_mut()) {
        *v += *d;
        *d = 0.0;
    }
}

/// Applies an accumulated σ step and the floor: σ ← max(σ + Δ, floor), Δ ← 0.
pub fn apply_sigma_step(sigma: &mut [f64], delta: &mut [f64], floor: f64) {
    for (s, d) in sigma.iter_mut().zip(delta.iter_mut()) {
        *s = (*s + *d).max(floor);
        *d = 0.0;
    }
}

/// Accumulates the multiplicative (log-σ) step of one sample:
/// Δlog σ += α·f·(ε²/σ² − 1)/2, the natural gradient in log-σ coordinates (SNES; half of the
/// additive step to first order).
pub fn add_log_sigma_step(delta: &mut [f64], eps: &[f64], sigma: &[f64], alpha: f64, f: f64) {
    let c = 0.5 * alpha * f;
    for ((d, e), s) in delta.iter_mut().zip(eps).zip(sigma) {
        let z = e / s;
        *d += c * (z * z - 1.0);
    }
}

/// Accumulates the baseline-free σ step of a super-symmetric quadruple (radius ε against
/// ε*): Δσ += α·f·(ε² − ε*²)/σ, or with `log` Δlog σ += α·f·(ε² − ε*²)/(2σ²).
pub fn add_radius_step(
    delta: &mut [f64],
    eps: &[f64],
    eps_star: &[f64],
    sigma: &[f64],
    (alpha, f): (f64, f64),
    log: bool,
) {
    let c = alpha * f;
    for (((d, e), es), s) in delta.iter_mut().zip(eps).zip(eps_star).zip(sigma) {
        let diff = e * e - es * es;
        *d += if log {
            0.5 * c * diff / (s * s)
        } else {
            c * diff / s
        };
    }
}

/// The limits of a σ update: floor, optional ceiling and optional relative change c.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SigmaBounds {
    /// σ ≥ min.
    pub min: f64,
    /// σ ≤ max (infinite: no ceiling).
    #[serde(with = "crate::serde_float")]
    pub max: f64,
    /// σ' ∈ [(1 − c)σ, (1 + c)σ].
    pub max_change: Option<f64>,
}

/// Applies an accumulated σ step within `bounds`: σ' = σ + Δ (or σ·exp(Δ) with `log`),
/// then the relative clip to [(1 − c)σ, (1 + c)σ], then [min, max]; Δ ← 0.
pub fn apply_sigma_bounded(sigma: &mut [f64], delta: &mut [f64], log: bool, bounds: SigmaBounds) {
    for (s, d) in sigma.iter_mut().zip(delta.iter_mut()) {
        let mut next = if log { *s * d.exp() } else { *s + *d };
        if let Some(c) = bounds.max_change {
            next = next.clamp((1.0 - c).max(0.0) * *s, (1.0 + c) * *s);
        }
        *s = next.max(bounds.min).min(bounds.max);
        *d = 0.0;
    }
}

/// Euclidean norm, summed in order.
fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The factor of a σ-relative step (`step_scale = "sigma"`): mean(σ)/σ_init, the search
/// distribution's current width in units of its initial one (summed in order).
pub fn sigma_scale(sigma: &[f64], sigma_init: f64) -> f64 {
    sigma.iter().sum::<f64>() / sigma.len() as f64 / sigma_init
}

/// One ClipUp step (Toklu et al. 2020) on x given the ascent direction g:
/// v ← m·v + α·g/‖g‖ (v ← m·v when g = 0); v ← v_max·v/‖v‖ if ‖v‖ > v_max; x ← x + v.
pub fn clipup_step(
    x: &mut [f64],
    v: &mut [f64],
    g: &[f64],
    alpha: f64,
    max_speed: f64,
    momentum: f64,
) {
    let g_norm = norm(g);
    let a = if g_norm > 0.0 { alpha / g_norm } else { 0.0 };
    for (v, g) in v.iter_mut().zip(g) {
        *v = momentum * *v + a * g;
    }
    let v_norm = norm(v);
    let clip = if v_norm > max_speed {
        max_speed / v_norm
    } else {
        1.0
    };
    for (x, v) in x.iter_mut().zip(v.iter_mut()) {
        if clip < 1.0 {
            *v *= clip;
        }
        *x += *v;
    }
}

/// Adam's settings: step α, β₁, β₂, ϵ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// Step size α.
    pub alpha: f64,
    /// Decay of the first moment β₁.
    pub beta1: f64,
    /// Decay of the second moment β₂.
    pub beta2: f64,
    /// ϵ of the denominator.
    pub epsilon: f64,
}

/// One Adam step (Kingma & Ba 2015) on x along the ascent direction g, the `t`-th (t ≥ 1):
/// m ← β₁m + (1 − β₁)g, v ← β₂v + (1 − β₂)g², x ← x + α·m̂/(√v̂ + ϵ) with
/// m̂ = m/(1 − β₁ᵗ), v̂ = v/(1 − β₂ᵗ).
pub fn adam_step(x: &mut [f64], m: &mut [f64], v: &mut [f64], g: &[f64], t: u64, adam: Adam) {
    let t = t.min(i32::MAX as u64) as i32;
    let (c1, c2) = (1.0 - adam.beta1.powi(t), 1.0 - adam.beta2.powi(t));
    for (((x, m), v), g) in x.iter_mut().zip(m).zip(v).zip(g) {
        *m = adam.beta1 * *m + (1.0 - adam.beta1) * g;
        *v = adam.beta2 * *v + (1.0 - adam.beta2) * g * g;
        *x += adam.alpha * (*m / c1) / ((*v / c2).sqrt() + adam.epsilon);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq15_mu_signal_by_hand() {
        // r⁺ = −10, r⁻ = −30, m = −5: (−10 + 30)/(−10 + 10 + 30) = 20/30.
        assert_eq!(
            pair_mu_signal(-10.0, -30.0, -5.0, Scale::Adaptive),
            20.0 / 30.0
        );
        // r⁺ is the new best: the step is exactly α·ε (f = 1).
        assert_eq!(pair_mu_signal(-10.0, -30.0, -10.0, Scale::Adaptive), 1.0);
        // guard: equal returns, including r⁺ = r⁻ = m
        assert_eq!(pair_mu_signal(-7.0, -7.0, -7.0, Scale::Adaptive), 0.0);
        assert_eq!(
            pair_mu_signal(4.0, 2.0, 0.0, Scale::KnownMax(100.0)),
            2.0 / 200.0
        );
        assert_eq!(pair_mu_signal(4.0, 2.0, 0.0, Scale::None), 1.0);
    }

    #[test]
    fn eq15_baseline_signal_by_hand() {
        // r̄ = −20, b = −25, m = −5: 5/20.
        assert_eq!(baseline_signal(-20.0, -25.0, -5.0, Scale::Adaptive), 0.25);
        assert_eq!(baseline_signal(-20.0, -5.0, -5.0, Scale::Adaptive), 0.0);
        assert_eq!(
            baseline_signal(30.0, 20.0, 0.0, Scale::KnownMax(100.0)),
            0.1
        );
        assert_eq!(baseline_signal(30.0, 20.0, 0.0, Scale::None), 10.0);
    }

    #[test]
    fn steps_by_hand() {
        let mut dmu = [0.0, 0.0];
        add_mu_step(&mut dmu, &[1.0, -2.0], 0.2, 0.5);
        assert_eq!(dmu, [0.1, -0.2]);
        let mut dsig = [0.0, 0.0];
        // (ε² − σ²)/σ = (1 − 4)/2 and (4 − 1)/1
        add_sigma_step(&mut dsig, &[1.0, -2.0], &[2.0, 1.0], 0.1, 0.5);
        assert_eq!(dsig, [0.05 * -1.5, 0.05 * 3.0]);
        let mut sigma = [2.0, 1.0];
        apply_sigma_step(&mut sigma, &mut [-3.0, 0.5], 1e-3);
        assert_eq!(sigma, [1e-3, 1.5]);
        assert_eq!(ema(10.0, 20.0, 0.9), 0.9 * 10.0 + 0.1 * 20.0);
    }

    #[test]
    fn log_sigma_and_radius_steps_by_hand() {
        // z = ε/σ = 2: α f (z² − 1)/2 = 0.1·0.5·3/2
        let mut d = [0.0];
        add_log_sigma_step(&mut d, &[2.0], &[1.0], 0.1, 0.5);
        assert_eq!(d, [0.1 * 0.5 * 0.5 * 3.0]);
        // (ε² − ε*²)/σ = (4 − 1)/2
        let mut d = [0.0];
        add_radius_step(&mut d, &[2.0], &[1.0], &[2.0], (0.1, 0.5), false);
        assert_eq!(d, [0.05 * 1.5]);
        let mut d = [0.0];
        add_radius_step(&mut d, &[2.0], &[1.0], &[2.0], (0.1, 0.5), true);
        assert_eq!(d, [0.5 * 0.05 * 3.0 / 4.0]);
    }

    #[test]
    fn sigma_bounds_by_hand() {
        let b = SigmaBounds {
            min: 0.5,
            max: 3.0,
            max_change: Some(0.2),
        };
        let mut s = [1.0, 1.0, 2.8, 1.0];
        apply_sigma_bounded(&mut s, &mut [1.0, -0.1, 0.5, -0.9], false, b);
        // +100 % clipped to +20 %; −10 % kept; 2.8 → 3.3 → clip 3.36 → ceiling 3; −90 % → 0.8
        assert_eq!(s, [1.2, 0.9, 3.0, 0.8]);
        let mut s = [1.0];
        apply_sigma_bounded(
            &mut s,
            &mut [0.1f64.ln()],
            true,
            SigmaBounds {
                max_change: None,
                ..b
            },
        );
        assert_eq!(s, [0.5]); // 0.1 → floor
    }

    #[test]
    fn sigma_scale_by_hand() {
        // mean(0.5, 1.0, 1.5) = 1, in units of σ_init = 2: ½
        assert_eq!(sigma_scale(&[0.5, 1.0, 1.5], 2.0), 0.5);
        assert_eq!(sigma_scale(&[0.25; 4], 0.25), 1.0);
    }

    #[test]
    fn clipup_by_hand_never_faster_than_v_max() {
        // g = (3, 4): v = 0.9·0 + 0.1·(0.6, 0.8); ‖v‖ = 0.1 < 0.15.
        let (mut x, mut v) = ([0.0, 0.0], [0.0, 0.0]);
        clipup_step(&mut x, &mut v, &[3.0, 4.0], 0.1, 0.15, 0.9);
        assert!((x[0] - 0.06).abs() < 1e-15 && (x[1] - 0.08).abs() < 1e-15);
        // Second step along the same g: v = 0.09·(0.6, 0.8)·… ‖v‖ = 0.19 > 0.15 → clipped.
        let before = x;
        clipup_step(&mut x, &mut v, &[3.0, 4.0], 0.1, 0.15, 0.9);
        let moved = ((x[0] - before[0]).powi(2) + (x[1] - before[1]).powi(2)).sqrt();
        assert!((moved - 0.15).abs() < 1e-12, "{moved}");
        // A zero gradient keeps coasting with momentum only.
        let v0 = v;
        clipup_step(&mut x, &mut v, &[0.0, 0.0], 0.1, 0.15, 0.9);
        assert_eq!(v, [0.9 * v0[0], 0.9 * v0[1]]);
    }

    #[test]
    fn adam_first_step_is_alpha_times_sign() {
        // t = 1: m̂ = g, v̂ = g², step = α·g/(|g| + ϵ).
        let adam = Adam {
            alpha: 0.01,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
        };
        let (mut x, mut m, mut v) = ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]);
        adam_step(&mut x, &mut m, &mut v, &[2.0, -0.5], 1, adam);
        assert!((x[0] - 0.01 * 2.0 / (2.0 + 1e-8)).abs() < 1e-15);
        assert!((x[1] + 0.01 * 0.5 / (0.5 + 1e-8)).abs() < 1e-15);
    }
}
