//! # Centred ranks and ClipUp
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

/// Writes the centred-rank weight of every fitness value to `weights`, using `order`
/// (same length) as scratch: no allocation. Larger fitness ⇒ larger weight.
pub fn centred_ranks(fitness: &[f64], order: &mut [u32], weights: &mut [f32]) {
    let p = fitness.len();
    debug_assert!(order.len() == p && weights.len() == p);
    for (i, o) in order.iter_mut().enumerate() {
        *o = i as u32;
    }
    order.sort_unstable_by(|&a, &b| {
        fitness[a as usize]
            .total_cmp(&fitness[b as usize])
            .then(a.cmp(&b))
    });
    let denom = (p.max(2) - 1) as f64;
    for (rank, &i) in order.iter().enumerate() {
        weights[i as usize] = (rank as f64 / denom - 0.5) as f32;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centred_ranks_by_hand() {
        let f = [3.0, -1.0, 10.0, 3.0];
        let (mut o, mut w) = ([0u32; 4], [0f32; 4]);
        centred_ranks(&f, &mut o, &mut w);
        // ranks: -1 → 0, 3 (index 0) → 1, 3 (index 3) → 2, 10 → 3; /3 − ½
        assert_eq!(
            w,
            [1.0 / 3.0 - 0.5, -0.5, 0.5, 2.0 / 3.0 - 0.5].map(|x| x as f32)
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
