//! # Update kernels shared by the strategies
//!
//! Small pure functions over slices, each one equation of the paper, unit-tested with
//! hand-computed numbers and reused by PGPE (and by the SPSA and ES variants that morph
//! into it, Section 4).
//!
//! Notation: μ, σ ∈ ℝᴾ; ε the perturbation; r⁺, r⁻ the returns of a symmetric pair;
//! r̄ = (r⁺ + r⁻)/2; b the baseline; m the best return so far; α the step size.

/// How returns are scaled before they drive an update (Eq. 15 or Table 1, version 4).
#[derive(Clone, Copy, Debug, PartialEq)]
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
}
