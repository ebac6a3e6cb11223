//! # Fitness shaping and the optimal baseline
//!
//! Small pure functions over one batch of N returns, unit-tested with hand-computed
//! numbers. The caller owns every buffer: `out` has one entry per return, [`Ranks`] is
//! scratch that grows to N once and is reused afterwards.
//!
//! ## Shaping (the weight each candidate's return is replaced by)
//!
//! Ranks go from the worst candidate (0) to the best (N − 1), compared with
//! `f64::total_cmp`; among equal returns the earlier candidate ranks lower, so the
//! weights never depend on the sort's internals.
//!
//! ```text
//! centred ranks   wⱼ = rankⱼ/(N − 1) − ½ ∈ [−½, ½]          (wⱼ = 0 when N = 1)
//! z-scores        wⱼ = (Rⱼ − R̄)/s,  s² = (1/N) Σ (Rⱼ − R̄)²  (all 0 when s = 0)
//! NES utilities   uₖ = max(0, ln(λ/2 + 1) − ln k) / Σⱼ₌₁..λ max(0, ln(λ/2 + 1) − ln j) − 1/λ
//!                 λ = N, k = N − rank ∈ 1..N (k = 1 is the best); Σ uₖ = 0
//! ```
//!
//! ## Optimal baseline
//!
//! A batch step is Σₙ (Rₙ − b) dₙ with dₙ the direction sample n moves the search
//! parameters (for PGPE's σ²-scaled steps: Δμ ∝ ε, Δσ ∝ (ε² − σ²)/σ), and d has mean 0.
//! The constant b that minimises the trace of the covariance of one term:
//!
//! ```text
//! tr Cov[(R − b) d] = E[(R − b)² ‖d‖²] − ‖E[R d]‖²          (E[d] = 0: the mean is free of b)
//! d/db E[(R − b)² ‖d‖²] = −2 E[(R − b) ‖d‖²] = 0
//! ⇒ b* = E[R ‖d‖²] / E[‖d‖²],   estimated as  b̂ = Σₙ Rₙ gₙ / Σₙ gₙ,  gₙ = ‖dₙ‖²
//! ```
//!
//! With symmetric sampling only the σ part needs it (the μ part of a pair μ ± ε is
//! (R⁺ − R⁻)ε, free of b): use the pairs' mean returns r̄ₖ and gₖ = ‖sₖ‖² with
//! sᵢ = (εᵢ² − σᵢ²)/σᵢ. With importance weights wₙ (sample reuse, see
//! [`reuse`](super::reuse)) the step is Σₙ wₙ (Rₙ − b) dₙ and the same derivation gives
//! gₙ·wₙ² in place of gₙ, the importance-weighted optimal baseline of Zhao et al. (2013):
//! the caller multiplies before calling [`optimal_baseline`].
//!
//! ## References
//! 1. T. Salimans, J. Ho, X. Chen, S. Sidor, I. Sutskever, "Evolution strategies as a
//!    scalable alternative to reinforcement learning", arXiv:1703.03864, 2017 (centred
//!    ranks).
//! 2. D. Wierstra, T. Schaul, T. Glasmachers, Y. Sun, J. Peters, J. Schmidhuber, "Natural
//!    evolution strategies", JMLR 15, 2014 (utilities).
//! 3. N. E. Toklu et al., "EvoTorch: scalable evolutionary computation in Python",
//!    arXiv:2302.12600, 2023: the z-score ranking it calls `normalized` (it divides by
//!    the sample std, ÷(N − 1); ours divides by the population std, ÷N).
//! 4. T. Zhao, H. Hachiya, G. Niu, M. Sugiyama, "Analysis and improvement of policy
//!    gradient estimation", NIPS 2011 (the optimal baseline for PGPE).
//! 5. T. Zhao, H. Hachiya, V. Tangkaratt, J. Morimoto, M. Sugiyama, "Efficient sample
//!    reuse in policy gradients with parameter-based exploration", Neural Computation
//!    25(6), 2013 (its importance-weighted form).

/// The ranks of a batch of returns, 0 for the worst to N − 1 for the best, compared with
/// `f64::total_cmp` and equal returns by index (the earlier one lower): the ranking of
/// every rank-type shaping. Each return becomes an integer key (its ordered bits, then
/// its index) and the keys are sorted as integers: first as one u64 each, the ordered
/// bits' low ⌈log₂ N⌉ bits replaced by the index, which is exact unless two different
/// returns agree in all the other bits (then, rarely, the full 128-bit keys are
/// sorted). 2–3× cheaper than sorting indices with a comparison closure (`cargo bench
/// -p pgpe --bench kernels -- ranks`). Its buffers are scratch, grown to N once and
/// reused.
#[derive(Clone, Debug, Default)]
pub struct Ranks {
    packed: Vec<u64>,
    keys: Vec<u128>,
    ranks: Vec<u32>,
}

impl Ranks {
    /// Scratch for batches of up to `n` returns, allocated now: ranking such a batch
    /// allocates nothing.
    pub fn with_capacity(n: usize) -> Self {
        Ranks {
            packed: Vec::with_capacity(n),
            keys: Vec::with_capacity(n),
            ranks: Vec::with_capacity(n),
        }
    }

    /// The rank of every return (in candidate order).
    pub fn of(&mut self, returns: &[f64]) -> &[u32] {
        let n = returns.len();
        debug_assert!(u32::try_from(n).is_ok());
        self.ranks.clear();
        self.ranks.resize(n, 0);
        // Bits for the indices 0 … N − 1 (at most 32).
        let index_bits = u64::BITS - (n.saturating_sub(1) as u64).leading_zeros();
        let low = (1u64 << index_bits) - 1;
        self.packed.clear();
        self.packed.extend(
            returns
                .iter()
                .enumerate()
                .map(|(i, &r)| (ordered_bits(r) & !low) | i as u64),
        );
        self.packed.sort_unstable();
        // Truncation keeps the order of different high parts; within equal high parts
        // the index decides, which is right only if those returns are equal.
        let full = |key: u64| ordered_bits(returns[(key & low) as usize]);
        let exact = self
            .packed
            .windows(2)
            .all(|w| (w[0] ^ w[1]) & !low != 0 || full(w[0]) == full(w[1]));
        if exact {
            for (rank, &key) in self.packed.iter().enumerate() {
                self.ranks[(key & low) as usize] = rank as u32;
            }
        } else {
            self.keys.clear();
            self.keys
                .extend(returns.iter().enumerate().map(|(i, &r)| rank_key(r, i)));
            self.keys.sort_unstable();
            for (rank, &key) in self.keys.iter().enumerate() {
                self.ranks[key as u64 as usize] = rank as u32;
            }
        }
        &self.ranks
    }
}

/// `r`'s bits as an integer that compares the way `f64::total_cmp` compares: every bit
/// flipped for a negative value (a larger magnitude is smaller), the sign bit set for a
/// positive one.
fn ordered_bits(r: f64) -> u64 {
    let bits = r.to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | 1 << 63
    }
}

/// The full key of return `r` at index `i`: its [ordered bits](ordered_bits), then the
/// index.
fn rank_key(r: f64, i: usize) -> u128 {
    (u128::from(ordered_bits(r)) << 64) | i as u128
}

/// Writes the centred rank wⱼ = rankⱼ/(N − 1) − ½ of every return to `out` (worst −½,
/// best ½; 0 for a single candidate), ranked with `ranks`. Equal returns: the
/// earlier candidate ranks lower.
///
/// # Panics
/// If `out` and `returns` differ in length.
pub fn centred_ranks(returns: &[f64], ranks: &mut Ranks, out: &mut [f64]) {
    assert_eq!(out.len(), returns.len(), "one weight per return");
    if returns.len() < 2 {
        out.fill(0.0);
        return;
    }
    let denom = (returns.len() - 1) as f64;
    for (o, &rank) in out.iter_mut().zip(ranks.of(returns)) {
        *o = f64::from(rank) / denom - 0.5;
    }
}

/// Writes the z-score (Rⱼ − R̄)/s of every return to `out`, s the population standard
/// deviation (÷N); all zeros when s = 0 (in particular for a batch of equal returns,
/// whatever rounding does to R̄).
///
/// # Panics
/// If `out` and `returns` differ in length.
pub fn z_scores(returns: &[f64], out: &mut [f64]) {
    assert_eq!(out.len(), returns.len(), "one weight per return");
    let Some(&first) = returns.first() else {
        return;
    };
    let n = returns.len() as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let std = (returns.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / n).sqrt();
    if std == 0.0 || returns.iter().all(|&r| r == first) {
        out.fill(0.0);
        return;
    }
    for (o, r) in out.iter_mut().zip(returns) {
        *o = (r - mean) / std;
    }
}

/// Writes the NES utility of every return to `out`, ranked with `ranks`: with
/// λ = N and k = 1 for the best candidate,
/// uₖ = max(0, ln(λ/2 + 1) − ln k) / Σⱼ max(0, ln(λ/2 + 1) − ln j) − 1/λ.
/// The utilities sum to 0; the worse half of the batch gets −1/λ. Equal returns: the
/// earlier candidate ranks lower (gets the larger k).
///
/// # Panics
/// If `out` and `returns` differ in length.
pub fn nes_utilities(returns: &[f64], ranks: &mut Ranks, out: &mut [f64]) {
    assert_eq!(out.len(), returns.len(), "one weight per return");
    let n = returns.len();
    if n == 0 {
        return;
    }
    let lambda = n as f64;
    let top = (lambda / 2.0 + 1.0).ln();
    let raw = |k: usize| (top - (k as f64).ln()).max(0.0);
    let total: f64 = (1..=n).map(raw).sum();
    for (o, &rank) in out.iter_mut().zip(ranks.of(returns)) {
        *o = raw(n - rank as usize) / total - 1.0 / lambda;
    }
}

/// The optimal constant baseline b̂ = Σₙ Rₙ gₙ / Σₙ gₙ for per-sample weights gₙ ≥ 0
/// (see the module documentation; [`step_norm_sq`] gives gₙ for PGPE, times wₙ² with
/// importance weights). `None` when Σ gₙ is 0 or not finite, or the quotient is not
/// finite.
///
/// # Panics
/// If `returns` and `weights` differ in length.
pub fn optimal_baseline(returns: &[f64], weights: &[f64]) -> Option<f64> {
    assert_eq!(returns.len(), weights.len(), "one weight per return");
    let total: f64 = weights.iter().sum();
    if total == 0.0 || !total.is_finite() {
        return None;
    }
    let weighted: f64 = returns.iter().zip(weights).map(|(r, g)| r * g).sum();
    let b = weighted / total;
    b.is_finite().then_some(b)
}

/// gₙ of one sample for [`optimal_baseline`]: the squared norm of the direction PGPE's
/// σ²-scaled step takes for perturbation ε at σ,
/// Σᵢ ((εᵢ² − σᵢ²)/σᵢ)², plus Σᵢ εᵢ² when `with_mu` (the μ part; leave it out with
/// symmetric sampling, where a pair's μ step needs no baseline).
///
/// # Panics
/// If `eps` and `sigma` differ in length.
pub fn step_norm_sq(eps: &[f64], sigma: &[f64], with_mu: bool) -> f64 {
    assert_eq!(eps.len(), sigma.len(), "one perturbation per σ");
    eps.iter()
        .zip(sigma)
        .map(|(e, s)| {
            let ds = (e * e - s * s) / s;
            let sigma_part = ds * ds;
            if with_mu {
                sigma_part + e * e
            } else {
                sigma_part
            }
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centred_ranks_by_hand() {
        let r = [3.0, -1.0, 10.0, 3.0];
        let (mut order, mut w) = (Ranks::default(), [9.0; 4]);
        centred_ranks(&r, &mut order, &mut w);
        // -1 → 0, 3 (index 0) → 1, 3 (index 3) → 2, 10 → 3; then /3 − ½
        assert_eq!(w, [1.0 / 3.0 - 0.5, -0.5, 0.5, 2.0 / 3.0 - 0.5]);
        let mut one = [9.0];
        centred_ranks(&[-4.0], &mut order, &mut one);
        assert_eq!(one, [0.0]);
        centred_ranks(&[], &mut order, &mut []);
        // two equal returns: the earlier is the worse
        let mut two = [9.0; 2];
        centred_ranks(&[5.0, 5.0], &mut order, &mut two);
        assert_eq!(two, [-0.5, 0.5]);
    }

    #[test]
    fn ranks_order_returns_as_total_cmp_then_index() {
        // every kind of f64 and many ties: the ranks of the comparison sort
        let kinds = [
            f64::NEG_INFINITY,
            -1e300,
            -2.5,
            -f64::MIN_POSITIVE / 4.0,
            -0.0,
            0.0,
            f64::MIN_POSITIVE / 4.0,
            1.0,
            3.0,
            1e300,
            f64::INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        // returns one ulp apart share their high bits: the full keys decide
        let close = |i: usize| f64::from_bits(1.0f64.to_bits() + (i as u64 * 5) % 3);
        let mut ranks = Ranks::default();
        for (n, close_ones) in [(0, false), (1, false), (2, false), (5, false)]
            .into_iter()
            .chain([
                (13, false),
                (100, false),
                (700, false),
                (2, true),
                (9, true),
            ])
            .chain([(100, true), (700, true)])
        {
            let r: Vec<f64> = (0..n)
                .map(|i| match close_ones && i % 2 == 0 {
                    true => close(i),
                    false => kinds[(i * 7 + i / 13) % kinds.len()],
                })
                .collect();
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&a, &b| r[a].total_cmp(&r[b]).then(a.cmp(&b)));
            let mut want = vec![0u32; n];
            for (rank, &i) in order.iter().enumerate() {
                want[i] = rank as u32;
            }
            assert_eq!(ranks.of(&r), want, "n = {n}, close ones {close_ones}");
        }
    }

    #[test]
    fn ranks_with_capacity_rank_a_batch_without_growing() {
        // the packed path and the 128-bit fallback (returns one ulp apart) alike
        let mut ranks = Ranks::with_capacity(64);
        let ptrs = |r: &Ranks| (r.packed.as_ptr(), r.keys.as_ptr(), r.ranks.as_ptr());
        let before = ptrs(&ranks);
        let spread: Vec<f64> = (0..64).map(|i| ((i * 37) % 64) as f64).collect();
        let close: Vec<f64> = (0..64u64)
            .map(|i| f64::from_bits(1.0f64.to_bits() + i % 3))
            .collect();
        for r in [&spread, &close] {
            ranks.of(r);
            assert_eq!(ptrs(&ranks), before);
        }
    }

    #[test]
    fn centred_ranks_agree_with_fast_after_rounding() {
        // N ≥ 2 (the fast one gives −½ to a lone candidate, this one 0)
        for n in [2usize, 3, 7, 16, 33] {
            let r: Vec<f64> = (0..n)
                .map(|i| ((i * 7) % 5) as f64 - 0.5 * i as f64)
                .collect();
            let mut order = Ranks::default();
            let mut w = vec![0.0; n];
            centred_ranks(&r, &mut order, &mut w);
            let (mut ranks, mut w32) = (Ranks::default(), vec![0f32; n]);
            crate::fast::shaping::centred_ranks(&r, &mut ranks, &mut w32);
            let rounded: Vec<f32> = w.iter().map(|&x| x as f32).collect();
            assert_eq!(rounded, w32, "n = {n}");
        }
        // ties too: every value appears several times
        let r: Vec<f64> = (0..12).map(|i| (i % 3) as f64).collect();
        let (mut order, mut w) = (Ranks::default(), vec![0.0; 12]);
        centred_ranks(&r, &mut order, &mut w);
        let (mut ranks, mut w32) = (Ranks::default(), vec![0f32; 12]);
        crate::fast::shaping::centred_ranks(&r, &mut ranks, &mut w32);
        assert_eq!(w.iter().map(|&x| x as f32).collect::<Vec<_>>(), w32);
    }

    #[test]
    fn z_scores_by_hand() {
        // mean 3, deviations −2, −1, 0, 3, variance 14/4 = 3.5
        let mut z = [9.0; 4];
        z_scores(&[1.0, 2.0, 3.0, 6.0], &mut z);
        let s = 3.5f64.sqrt();
        assert_eq!(z, [-2.0 / s, -1.0 / s, 0.0, 3.0 / s]);
        // 0.1 + 0.1 + 0.1 ≠ 0.3 in floating point: still all zeros
        let mut c = [9.0; 3];
        z_scores(&[0.1; 3], &mut c);
        assert_eq!(c, [0.0; 3]);
        let mut one = [9.0];
        z_scores(&[7.0], &mut one);
        assert_eq!(one, [0.0]);
        z_scores(&[], &mut []);
    }

    #[test]
    fn nes_utilities_by_hand() {
        // λ = 4: ln 3 − ln k is ln 3, ln 1.5, 0, < 0 for k = 1..4; total ln 4.5
        let r = [2.0, 8.0, -1.0, 5.0];
        let (mut order, mut u) = (Ranks::default(), [9.0; 4]);
        nes_utilities(&r, &mut order, &mut u);
        let total = 3f64.ln() + 1.5f64.ln();
        let expect = [
            -0.25,                      // k = 3
            3f64.ln() / total - 0.25,   // best, k = 1
            -0.25,                      // worst, k = 4
            1.5f64.ln() / total - 0.25, // k = 2
        ];
        for (a, b) in u.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15, "{u:?} vs {expect:?}");
        }
        assert!(u.iter().sum::<f64>().abs() < 1e-15);
        // a single candidate: ln 1.5 / ln 1.5 − 1 = 0
        let mut one = [9.0];
        nes_utilities(&[3.0], &mut order, &mut one);
        assert_eq!(one, [0.0]);
        // ties: the later of two equal returns is the better one (k = 1)
        let mut two = [9.0; 2];
        nes_utilities(&[1.0, 1.0], &mut order, &mut two);
        assert_eq!(two, [-0.5, 0.5]);
        // larger batches still sum to zero and are ordered like the returns
        let r: Vec<f64> = (0..25).map(|i| ((i * 11) % 25) as f64).collect();
        let mut u = vec![0.0; 25];
        nes_utilities(&r, &mut order, &mut u);
        assert!(u.iter().sum::<f64>().abs() < 1e-14);
        let best = r.iter().position(|&x| x == 24.0).unwrap_or(usize::MAX);
        assert!(u.iter().all(|&x| x <= u[best]));
    }

    #[test]
    fn optimal_baseline_two_samples_by_hand() {
        let sigma = [1.0, 2.0];
        // ε₁ = (1, 2): σ part (1−1)/1 = 0, (4−4)/2 = 0; μ part 1 + 4 = 5
        // ε₂ = (2, 0): σ part (4−1)/1 = 3, (0−4)/2 = −2 → 9 + 4 = 13; μ part 4
        let (e1, e2) = ([1.0, 2.0], [2.0, 0.0]);
        assert_eq!(step_norm_sq(&e1, &sigma, false), 0.0);
        assert_eq!(step_norm_sq(&e1, &sigma, true), 5.0);
        assert_eq!(step_norm_sq(&e2, &sigma, false), 13.0);
        assert_eq!(step_norm_sq(&e2, &sigma, true), 17.0);
        let returns = [10.0, -2.0];
        // (10·5 − 2·17)/(5 + 17) = 16/22
        let g = [5.0, 17.0];
        assert_eq!(optimal_baseline(&returns, &g), Some(8.0 / 11.0));
        // σ part only: only the second sample counts
        assert_eq!(optimal_baseline(&returns, &[0.0, 13.0]), Some(-2.0));
        // importance weights w = (2, 1): g·w² = (20, 17), (200 − 34)/37
        assert_eq!(
            optimal_baseline(&returns, &[20.0, 17.0]),
            Some(166.0 / 37.0)
        );
    }

    #[test]
    fn optimal_baseline_minimises_the_batch_spread() {
        // b̂ minimises Σ (Rₙ − b)² gₙ, the batch estimate of E[(R − b)²‖d‖²]
        let r = [3.0, -1.0, 7.5, 0.25];
        let g = [0.5, 2.0, 1.25, 4.0];
        let b = optimal_baseline(&r, &g).unwrap_or(f64::NAN);
        let spread = |b: f64| {
            r.iter()
                .zip(&g)
                .map(|(r, g)| (r - b) * (r - b) * g)
                .sum::<f64>()
        };
        for db in [1e-3, -1e-3, 0.5, -0.5] {
            assert!(spread(b) < spread(b + db), "b̂ = {b}, δ = {db}");
        }
    }

    #[test]
    fn optimal_baseline_none() {
        assert_eq!(optimal_baseline(&[1.0, 2.0], &[0.0, 0.0]), None);
        assert_eq!(optimal_baseline(&[], &[]), None);
        assert_eq!(optimal_baseline(&[1.0], &[f64::INFINITY]), None);
        assert_eq!(optimal_baseline(&[f64::MAX, f64::MAX], &[2.0, 2.0]), None);
    }
}
