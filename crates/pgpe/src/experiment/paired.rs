//! Paired comparison of arms, run by run.
//!
//! Run r of every arm starts from the same seed (`derive_seed(seed, Run, r)`: the same
//! initial parameters and the same episode seeds), so the arms' curve values at one grid
//! point pair up by run and their differences d_r = x_r(reference arm) − x_r(other arm)
//! can be tested directly. The paper plots mean ± ½ std only; the pairing is ours.
//!
//! The test is Wilcoxon's signed-rank test, two-sided and exact: zero differences are
//! dropped, tied |d_r| share the mean of their ranks, W⁺ is the sum of the ranks of the
//! positive d_r, and under the null hypothesis (each d_r as likely positive as negative)
//! every sign pattern has probability 2⁻ⁿ, so
//!
//! p = min(1, 2 · min(P(W⁺ ≤ w), P(W⁺ ≥ w)))
//!
//! computed by counting sign patterns over the (doubled, hence integer) ranks. Above
//! [`EXACT_MAX`] pairs the normal approximation with the tie correction replaces the count.
//!
//! Reference: F. Wilcoxon, "Individual comparisons by ranking methods", Biometrics
//! Bulletin 1(6):80–83, 1945.

use serde::{Deserialize, Serialize};

use super::ExperimentResult;
use crate::history::{CurveKind, RunHistory};

/// The largest number of non-zero differences whose p-value is counted exactly.
pub const EXACT_MAX: usize = 300;

/// One arm against another, over the runs both finished, at one grid point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    /// The reference arm's label.
    pub label: String,
    /// The other arm's label.
    pub against: String,
    /// Runs that both arms finished (and that reach the grid point).
    pub pairs: usize,
    /// Pairs in which the reference arm ended higher.
    pub ahead: usize,
    /// Pairs in which it ended lower.
    pub behind: usize,
    /// Mean over pairs of (reference arm − other arm); `None` (JSON `null`) without pairs.
    pub mean_difference: Option<f64>,
    /// Two-sided p-value of Wilcoxon's signed-rank test (1 without non-zero differences).
    pub p_value: f64,
}

impl ExperimentResult {
    /// The first arm against each other arm at the last grid point, in config order
    /// (empty with one arm).
    pub fn paired(&self) -> Vec<Paired> {
        self.paired_at(0, None)
    }

    /// Arm `reference` against each other arm, in config order, at the first grid point
    /// at or after `episode` (the last one when `None`); a run whose curve ends before it
    /// is left out. Empty when `reference` is not an arm.
    pub fn paired_at(&self, reference: usize, episode: Option<u64>) -> Vec<Paired> {
        self.paired_on(CurveKind::Sampled, reference, episode)
    }

    /// [`paired_at`](ExperimentResult::paired_at) on the runs' curves of `kind`: with
    /// [`CurveKind::Evaluated`] the values of the centre on the held-out starts (every
    /// arm of run r plays the same starts), at the first evaluation point at or after
    /// `episode`.
    pub fn paired_on(
        &self,
        kind: CurveKind,
        reference: usize,
        episode: Option<u64>,
    ) -> Vec<Paired> {
        let at = |h: &RunHistory| {
            let (grid, values) = h.curve(kind);
            match episode {
                None => values.last().copied(),
                Some(e) => grid.iter().position(|&g| g >= e).map(|i| values[i]),
            }
        };
        let values = |arm: usize| {
            let mut v: Vec<(usize, f64)> = self
                .runs
                .iter()
                .filter(|r| r.arm == arm)
                .filter_map(|r| Some((r.history.run, at(&r.history)?)))
                .collect();
            v.sort_by_key(|&(run, _)| run);
            v
        };
        let Some(label) = self.labels.get(reference) else {
            return Vec::new();
        };
        let first = values(reference);
        (0..self.labels.len())
            .filter(|&arm| arm != reference)
            .map(|arm| {
                let other = values(arm);
                let diffs: Vec<f64> = first
                    .iter()
                    .filter_map(|&(run, a)| {
                        let i = other.binary_search_by_key(&run, |&(r, _)| r).ok()?;
                        Some(a - other[i].1)
                    })
                    .collect();
                let n = diffs.len();
                Paired {
                    label: label.clone(),
                    against: self.labels[arm].clone(),
                    pairs: n,
                    ahead: diffs.iter().filter(|&&d| d > 0.0).count(),
                    behind: diffs.iter().filter(|&&d| d < 0.0).count(),
                    mean_difference: (n > 0).then(|| diffs.iter().sum::<f64>() / n as f64),
                    p_value: signed_rank_p(&diffs),
                }
            })
            .collect()
    }
}

/// Two-sided p-value of Wilcoxon's signed-rank test of the paired differences `diffs`
/// (see the module doc): exact up to [`EXACT_MAX`] non-zero differences, the normal
/// approximation above; 1 when no difference is non-zero. NaN differences count as zero.
pub fn signed_rank_p(diffs: &[f64]) -> f64 {
    let mut d: Vec<f64> = diffs
        .iter()
        .copied()
        .filter(|&x| x != 0.0 && !x.is_nan())
        .collect();
    let n = d.len();
    if n == 0 {
        return 1.0;
    }
    d.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    // doubled mid-ranks: a tie group occupying ranks i+1..=j gets (i+1+j) each
    let mut ranks = vec![0usize; n];
    let mut ties = Vec::new();
    let mut i = 0;
    while i < n {
        let j = (i..n).find(|&k| d[k].abs() != d[i].abs()).unwrap_or(n);
        ranks[i..j].fill(i + 1 + j);
        ties.push(j - i);
        i = j;
    }
    let w2: usize = (0..n).filter(|&k| d[k] > 0.0).map(|k| ranks[k]).sum();
    let (below, above) = if n <= EXACT_MAX {
        exact_tails(&ranks, w2)
    } else {
        normal_tails(n, &ties, w2)
    };
    (2.0 * below.min(above)).min(1.0)
}

/// P(W ≤ w) and P(W ≥ w) for W the sum of a random half-chance subset of `ranks`.
fn exact_tails(ranks: &[usize], w: usize) -> (f64, f64) {
    let total: usize = ranks.iter().sum();
    // prob[s] = P(sum of the chosen ranks so far = s); halving keeps it a probability
    let mut prob = vec![0.0f64; total + 1];
    prob[0] = 1.0;
    let mut reach = 0;
    for &r in ranks {
        for s in (0..=reach).rev() {
            let half = 0.5 * prob[s];
            prob[s] = half;
            prob[s + r] += half;
        }
        reach += r;
    }
    let below = prob[..=w].iter().sum();
    let above = prob[w..].iter().sum();
    (below, above)
}

/// The normal approximation of [`exact_tails`] for doubled mid-ranks with tie groups of
/// sizes `ties`, with a continuity correction of half a rank.
fn normal_tails(n: usize, ties: &[usize], w2: usize) -> (f64, f64) {
    let n = n as f64;
    let mean = n * (n + 1.0) / 4.0;
    let tie: f64 = ties.iter().map(|&t| (t * t * t - t) as f64).sum();
    let sd = ((n * (n + 1.0) * (2.0 * n + 1.0) - tie / 2.0) / 24.0).sqrt();
    let w = w2 as f64 / 2.0;
    let z_below = (w + 0.5 - mean) / sd;
    let z_above = (w - 0.5 - mean) / sd;
    (normal_cdf(z_below), 1.0 - normal_cdf(z_above))
}

/// Φ(z), the standard normal distribution function, through `libm`'s erfc (accurate to
/// about one unit in the last place, also far out in the tails).
pub(crate) fn normal_cdf(z: f64) -> f64 {
    0.5 * libm::erfc(-z / std::f64::consts::SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::{Curve, RunResult};

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }

    #[test]
    fn exact_p_values_by_hand() {
        // all three positive: W⁺ = 6 only for one of 8 sign patterns → p = 2/8
        close(signed_rank_p(&[1.0, 2.0, 3.0]), 0.25);
        close(signed_rank_p(&[-1.0, -2.0, -3.0]), 0.25);
        // ranks 1..5, W⁻ = 2: subsets of {1..5} with sum ≤ 2 are {}, {1}, {2} → 2·3/32
        close(signed_rank_p(&[1.0, -2.0, 3.0, 4.0, 5.0]), 0.1875);
        // zeros are dropped: same as the three positives alone
        close(signed_rank_p(&[0.0, 1.0, 0.0, 2.0, 3.0]), 0.25);
        // one tie group of three (mid-rank 2 each), W⁺ = 4 of 6: P(W ≥ 4) = 4/8 → p = 1
        close(signed_rank_p(&[1.0, 1.0, -1.0]), 1.0);
        // ranks 1.5, 1.5, 3, W⁺ = 4.5: sums of subsets are 0, 1.5, 1.5, 3, 3, 4.5, 4.5, 6,
        // so P(W⁺ ≥ 4.5) = 3/8 → p = 6/8
        close(signed_rank_p(&[1.0, -1.0, 2.0]), 0.75);
        close(signed_rank_p(&[]), 1.0);
        close(signed_rank_p(&[0.0, f64::NAN]), 1.0);
    }

    #[test]
    fn the_count_equals_enumerating_every_sign_pattern() {
        // 11 differences with two tie groups; mid-ranks by hand:
        // |d| sorted 0.5 1 1 1 2 3 3 4 5 6 7 → ranks 1, 3, 3, 3, 5, 6.5, 6.5, 8, 9, 10, 11
        let d = [1.0, -3.0, 6.0, 0.5, -1.0, 7.0, 3.0, 2.0, 5.0, 1.0, -4.0];
        let rank = [3.0, 6.5, 10.0, 1.0, 3.0, 11.0, 6.5, 5.0, 9.0, 3.0, 8.0];
        let w: f64 = (0..11).filter(|&k| d[k] > 0.0).map(|k| rank[k]).sum();
        let (mut below, mut above) = (0u32, 0u32);
        for signs in 0u32..1 << 11 {
            let s: f64 = (0..11)
                .filter(|k| signs >> k & 1 == 1)
                .map(|k| rank[k])
                .sum();
            below += u32::from(s <= w);
            above += u32::from(s >= w);
        }
        let p = (2.0 * f64::from(below.min(above)) / 2048.0).min(1.0);
        assert!(p < 0.5, "{p}");
        close(signed_rank_p(&d), p);
        let flipped: Vec<f64> = d.iter().map(|x| -x).collect();
        close(signed_rank_p(&flipped), p);
    }

    #[test]
    fn the_normal_approximation_agrees_with_the_count_at_the_switch() {
        // |d| = 1..300 (distinct ranks), 4 in 9 negative: a mild shift, p about 0.1
        let n = EXACT_MAX;
        let d: Vec<f64> = (1..=n)
            .map(|k| if k % 9 < 4 { -(k as f64) } else { k as f64 })
            .collect();
        let exact = signed_rank_p(&d);
        let w2: usize = (1..=n).filter(|k| k % 9 >= 4).map(|k| 2 * k).sum();
        let (below, above) = normal_tails(n, &vec![1; n], w2);
        let approx = (2.0 * below.min(above)).min(1.0);
        assert!(exact > 0.01 && exact < 0.5, "{exact}");
        assert!((exact - approx).abs() < 0.002, "{exact} vs {approx}");
        // one more difference, the largest and positive: approximated, and smaller
        let mut more = d.clone();
        more.push(1e6);
        let p = signed_rank_p(&more);
        assert!(p < exact && p > 0.5 * exact, "{p} vs {exact}");
    }

    fn run(arm: usize, run: usize, last: f64) -> RunResult {
        RunResult {
            arm,
            history: RunHistory {
                run,
                seed: 0,
                grid: vec![10, 20],
                values: vec![0.0, last],
                best_return: last,
                episodes: 20,
                final_center: vec![],
                eval_grid: vec![0, 20],
                eval_values: vec![0.0, -last],
            },
        }
    }

    #[test]
    fn arms_pair_by_run_over_the_runs_both_finished() {
        let runs = vec![
            run(0, 0, 5.0),
            run(0, 1, 6.0),
            run(0, 3, 9.0),
            run(1, 0, 4.0),
            run(1, 1, 7.0),
            run(1, 2, 1.0),
            run(1, 3, 5.0),
        ];
        let labels = vec!["a".to_string(), "b".to_string(), "c".to_string()];
        let curves = (0..3).map(|_| Curve::from_runs("x", &[])).collect();
        let result = ExperimentResult {
            labels,
            runs,
            curves,
            evaluated: Vec::new(),
        };
        let p = result.paired();
        assert_eq!(p.len(), 2);
        // runs 0, 1, 3: differences 1, −1, 4
        assert_eq!((p[0].label.as_str(), p[0].against.as_str()), ("a", "b"));
        assert_eq!((p[0].pairs, p[0].ahead, p[0].behind), (3, 2, 1));
        close(p[0].mean_difference.unwrap(), 4.0 / 3.0);
        close(p[0].p_value, signed_rank_p(&[1.0, -1.0, 4.0]));
        // no runs of "c": no pairs
        assert_eq!((p[1].pairs, p[1].ahead, p[1].behind), (0, 0, 0));
        assert_eq!(p[1].mean_difference, None);
        close(p[1].p_value, 1.0);
        // "b" as the reference, at episode 5 (the first point, 0 for every run): all ties
        let p = result.paired_at(1, Some(5));
        assert_eq!((p[0].label.as_str(), p[0].against.as_str()), ("b", "a"));
        assert_eq!((p[0].pairs, p[0].ahead, p[0].behind), (3, 0, 0));
        close(p[0].p_value, 1.0);
        // at episode 20 (the last point) as at the end, reversed; past it no run counts
        let p = result.paired_at(1, Some(20));
        assert_eq!((p[0].ahead, p[0].behind), (1, 2));
        close(p[0].mean_difference.unwrap(), -4.0 / 3.0);
        assert_eq!(result.paired_at(1, Some(21))[0].pairs, 0);
        assert!(result.paired_at(3, None).is_empty());
        // the evaluated values (−last) pair the other way round
        let p = result.paired_on(CurveKind::Evaluated, 0, None);
        assert_eq!((p[0].pairs, p[0].ahead, p[0].behind), (3, 1, 2));
        close(p[0].mean_difference.unwrap(), -4.0 / 3.0);
        let p = result.paired_on(CurveKind::Evaluated, 0, Some(1));
        close(p[0].mean_difference.unwrap(), -4.0 / 3.0);
    }
}
