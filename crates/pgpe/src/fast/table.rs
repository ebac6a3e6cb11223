//! # A shared noise table: candidates as slices of one precomputed table of normals
//!
//! OpenAI-ES (Salimans et al. 2017) and estool draw one large table of standard normals
//! once and take each perturbation as a slice of it at a random offset: a generation then
//! costs a memory read per coordinate instead of a normal draw. Here the table holds T
//! f32 normals of the counter sampler ([`noise`](super::noise)), a pure function of one
//! u64 (the key of the engine's first `ask`, so of the caller's seed), and pair k of a
//! generation with key `key` reads the slice that starts at a stratified offset:
//!
//! ```text
//! tⱼ  = z(key₀, generation 2⁶⁴ − 1, pair 0, coordinate j)        j = 0 … T − 1
//! W   = ⌊(T − N + 1)/K⌋                                          stratum width (≥ 1024)
//! oₖ  = k·W + ⌊bₖ·W / 2⁶⁴⌋                                        offset in stratum k
//! zₖᵢ = t[oₖ + i]                                                i = 0 … N − 1
//! ```
//!
//! where bₖ is the k-th output of SplitMix64 (Steele, Lea, Flood 2014) seeded with
//! mix(key ⊕ mix(generation ⊕ c)), mix its 64-bit finaliser: a few multiplies per pair
//! where a Philox block took ten rounds, and a multiply instead of a division. So the
//! candidates are μ ± σ⊙t[oₖ … oₖ + N − 1], and `tell` reads the same slices once, with
//! the perturbation σ⊙zₖ exactly (no pair to difference: g = σ⊙Σₖ aₖzₖ and
//! s = σ²⊙Σₖ bₖ(zₖ² − 1), the module equations of [`super`] with ε̃ₖ = σ⊙zₖ). The
//! offsets of one generation are distinct (pair k's lies in its own stratum), so no two
//! candidates of a generation share their noise exactly.
//!
//! **The statistical caveat.** The perturbations are slices of one finite table, not
//! fresh draws: two slices whose offsets differ by d < N hold N − d of the same normals,
//! shifted by d coordinates. Shifted slices are uncorrelated as vectors (for d ≥ 1,
//! Σᵢ t[o+i]·t[o+d+i] has mean 0 and variance N, as for independent vectors; a test
//! bounds the correlation), but an objective that is invariant to shifting the
//! coordinates (the sphere around a constant centre) sees two overlapping candidates as
//! alike. A candidate shares on average about K·N/T of its entries with the other
//! candidates of its generation (and as much with each earlier generation): negligible
//! for K·N ≪ T. The default T ([`default_size`]: 64·K·N within [2²⁰, 2²⁵]) keeps it at
//! or below 1/64 up to K·N = 2¹⁹, 3 % at 10⁴ × 200 (T = 2²⁵); at 10⁶ × 256
//! (K·N = 1.28·10⁸ > T) every candidate overlaps its neighbours, and T would have to be
//! raised (memory 4·T bytes) to make the overlap small. ⌊b·W / 2⁶⁴⌋ has a bias below
//! W/2⁶⁴.
//!
//! The per-coordinate loops over a table slice have AVX2 copies chosen at run time (the
//! same IEEE operations per lane, so the same bits; like the counter kernels, calling
//! them after `is_x86_feature_detected!` is `unsafe`).
//!
//! The table is not part of the serialised state: only its key and size are written,
//! and it is rebuilt when read back (a pure function of the key).
//!
//! ## References
//! 1. T. Salimans, J. Ho, X. Chen, S. Sidor, I. Sutskever, "Evolution strategies as a
//!    scalable alternative to reinforcement learning", arXiv:1703.03864, 2017 (the
//!    shared noise table).
//! 2. G. L. Steele, D. Lea, C. H. Flood, "Fast splittable pseudorandom number
//!    generators", OOPSLA 2014 (SplitMix64, the offsets' hash).

use std::fmt;
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::noise::{CHUNK, NoiseStream};
use crate::rng::mix64;
use crate::{Error, Result};

/// The largest default table size: 2²⁵ = 33,554,432 normals (128 MiB), built in ≈ 0.2 s
/// on one core.
pub const DEFAULT_TABLE_MAX: usize = 1 << 25;

/// The smallest default table size: 2²⁰ normals (4 MiB, cache-sized: a small problem's
/// slices are read from cache, not from memory).
pub const DEFAULT_TABLE_MIN: usize = 1 << 20;

/// The default table size for `pairs` pairs of `dim` coordinates: 64·K·N rounded up to a
/// power of two (so a candidate shares on average at most 1/64 of its entries with the
/// rest of its generation), within [2²⁰, 2²⁵], and at least the smallest size
/// [`check_size`] accepts.
pub fn default_size(dim: usize, pairs: usize) -> usize {
    let wanted = (64 * pairs)
        .saturating_mul(dim)
        .clamp(DEFAULT_TABLE_MIN, DEFAULT_TABLE_MAX)
        .next_power_of_two();
    wanted.max((dim - 1).saturating_add(pairs.saturating_mul(MIN_STRATUM)))
}

/// The largest table: 2³¹ normals (8 GiB).
pub const MAX_TABLE_SIZE: usize = 1 << 31;

/// The fewest offsets W each pair chooses from: a pair repeats its slice of the previous
/// generation with probability at most 1/1024.
pub const MIN_STRATUM: usize = 1024;

/// The generation counter of the table's own draws (never reached by counting
/// generations).
const TABLE_GENERATION: u64 = u64::MAX;

/// Checks that a table of `size` normals serves `pairs` pairs of `dim` coordinates with
/// at least [`MIN_STRATUM`] offsets per pair; errors name `table_size`.
pub fn check_size(size: usize, dim: usize, pairs: usize) -> Result<()> {
    if size > MAX_TABLE_SIZE {
        return Err(Error::invalid(
            "table_size",
            format!("must be at most 2³¹ = {MAX_TABLE_SIZE}, got {size}"),
        ));
    }
    let need = (dim - 1).saturating_add(pairs.saturating_mul(MIN_STRATUM));
    if size < need {
        return Err(Error::invalid(
            "table_size",
            format!(
                "must be at least dim − 1 + 1024·pairs = {need} ({dim} parameters, {pairs} pairs), got {size}"
            ),
        ));
    }
    Ok(())
}

/// The table of normals, shared (cheap to clone); serialised as its key and size only.
#[derive(Clone)]
pub struct NoiseTable {
    key: u64,
    values: Arc<Vec<f32>>,
}

impl NoiseTable {
    /// The `size` normals of `key` (see the module docs), built in parallel chunks on the
    /// current rayon pool (the same values for any thread count).
    pub fn new(key: u64, size: usize) -> Self {
        let stream = NoiseStream::new(key, TABLE_GENERATION);
        let mut values = vec![0f32; size];
        values
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| stream.fill(0, c * CHUNK, out));
        NoiseTable {
            key,
            values: Arc::new(values),
        }
    }

    /// The key the table was drawn with.
    pub fn key(&self) -> u64 {
        self.key
    }

    /// Number of normals T.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the table is empty.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The normals.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// The stratum width W for `pairs` pairs of `dim` coordinates (the size checked by
    /// [`check_size`]).
    pub fn stratum(&self, dim: usize, pairs: usize) -> usize {
        (self.len() + 1 - dim) / pairs
    }

    /// The offsets o₀ … o_{K−1} of the `pairs` pairs of `dim` coordinates of the
    /// generation of `stream` (see [`offset`]).
    pub fn offsets(
        &self,
        stream: &NoiseStream,
        dim: usize,
        pairs: usize,
    ) -> impl Iterator<Item = usize> {
        let stratum = self.stratum(dim, pairs);
        let seed = generation_seed(stream);
        (0..pairs as u32).map(move |k| in_stratum(k, offset_bits(seed, k), stratum))
    }
}

/// The largest generation (pairs × dim) whose slices [`touch`] loads ahead: 2¹⁶ normals
/// (256 KiB, within a core's L2); larger slices stream through the hardware prefetcher.
pub const TOUCH_MAX: usize = 1 << 16;

/// Reads one value per 64-byte line of every slice (`dim` values at each offset) and
/// returns their sum: independent loads, so the cache misses of a small generation
/// overlap instead of stalling pair after pair (measured at 100 × 100: see
/// docs/performance.md).
pub fn touch(values: &[f32], offsets: &[usize], dim: usize) -> f32 {
    offsets
        .iter()
        .flat_map(|&o| values[o..o + dim].iter().step_by(16))
        .sum()
}

/// The offset oₖ of pair `pair` in a generation's `stream`, given the stratum width W.
#[inline]
pub fn offset(stream: &NoiseStream, pair: u32, stratum: usize) -> usize {
    in_stratum(pair, offset_bits(generation_seed(stream), pair), stratum)
}

/// s = mix(key ⊕ mix(generation ⊕ c)): the seed of a generation's offsets (mix is the
/// SplitMix64 finaliser).
#[inline]
fn generation_seed(stream: &NoiseStream) -> u64 {
    let (key, generation) = stream.parts();
    mix64(key ^ mix64(generation ^ OFFSET_STREAM))
}

/// Keeps the offsets' hash apart from the other uses of the SplitMix64 finaliser.
const OFFSET_STREAM: u64 = 0x7ab1_e0ff_5e75_0001;

/// bₖ = mix(s + (k + 1)·γ): SplitMix64's k-th output from the generation's seed s
/// (γ = 2⁶⁴/φ, odd).
#[inline]
fn offset_bits(seed: u64, pair: u32) -> u64 {
    mix64(seed.wrapping_add((u64::from(pair) + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15)))
}

/// oₖ = k·W + ⌊bₖ·W / 2⁶⁴⌋: pair k's offset in its own stratum (a multiply, no division).
#[inline]
fn in_stratum(pair: u32, b: u64, stratum: usize) -> usize {
    let within = ((u128::from(b) * stratum as u128) >> 64) as usize;
    pair as usize * stratum + within
}

/// μ + σ⊙z to `plus` and μ − σ⊙z to `minus` (one chunk of one pair; all slices of one
/// length); the portable body of [`write_pair`].
#[inline(always)]
fn pair_kernel(z: &[f32], mu: &[f32], sigma: &[f32], plus: &mut [f32], minus: &mut [f32]) {
    let n = plus.len();
    let (z, mu, sigma, minus) = (&z[..n], &mu[..n], &sigma[..n], &mut minus[..n]);
    for i in 0..n {
        let e = sigma[i] * z[i];
        plus[i] = mu[i] + e;
        minus[i] = mu[i] - e;
    }
}

/// The slices of one generation seen from one chunk of coordinates:
/// zₖᵢ = `values[offsets[k] + start + i]`.
#[derive(Clone, Copy, Debug)]
pub struct Slices<'a> {
    /// The table's values.
    pub values: &'a [f32],
    /// The offsets oₖ, one per pair.
    pub offsets: &'a [usize],
    /// The chunk's first coordinate.
    pub start: usize,
}

/// The portable body of [`sums`]. Pair after pair, each slice read front to back (the
/// sums of a chunk stay in L1; a slice read in order is what the hardware prefetcher
/// follows when the table is not in cache).
#[inline(always)]
fn sums_kernel(z: Slices<'_>, a: &[f32], b: &[f32], sum_a: &mut [f32], sum_b: &mut [f32]) {
    let n = sum_a.len();
    let sum_b = &mut sum_b[..n];
    sum_a.fill(0.0);
    sum_b.fill(0.0);
    for ((&o, &ak), &bk) in z.offsets.iter().zip(a).zip(b) {
        let slice = &z.values[o + z.start..][..n];
        for ((sa, sb), &z) in sum_a.iter_mut().zip(sum_b.iter_mut()).zip(slice) {
            *sa += ak * z;
            *sb += bk * (z * z - 1.0);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pair_avx2(z: &[f32], mu: &[f32], sigma: &[f32], plus: &mut [f32], minus: &mut [f32]) {
    pair_kernel(z, mu, sigma, plus, minus);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sums_avx2(z: Slices<'_>, a: &[f32], b: &[f32], sum_a: &mut [f32], sum_b: &mut [f32]) {
    sums_kernel(z, a, b, sum_a, sum_b);
}

/// μ ± σ⊙z of one chunk of one pair (`plus`, `minus`; `z`, `mu`, `sigma` at least as
/// long). The AVX2 copy, chosen at run time, runs the same IEEE operations per lane: the
/// same bits on every CPU.
#[inline]
pub fn write_pair(z: &[f32], mu: &[f32], sigma: &[f32], plus: &mut [f32], minus: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { pair_avx2(z, mu, sigma, plus, minus) };
    }
    pair_kernel(z, mu, sigma, plus, minus);
}

/// `tell`'s sums over the slices `z` of one generation for one chunk of coordinates:
/// `sum_a[i]` = Σₖ aₖ·zₖᵢ and `sum_b[i]` = Σₖ bₖ·(zₖᵢ² − 1), k in order, one value per
/// coordinate; dispatched as [`write_pair`].
#[inline]
pub fn sums(z: Slices<'_>, a: &[f32], b: &[f32], sum_a: &mut [f32], sum_b: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { sums_avx2(z, a, b, sum_a, sum_b) };
    }
    sums_kernel(z, a, b, sum_a, sum_b);
}

impl fmt::Debug for NoiseTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("NoiseTable")
            .field("key", &self.key)
            .field("size", &self.len())
            .finish()
    }
}

/// Two tables are equal when they were drawn with the same key and size (so hold the
/// same values).
impl PartialEq for NoiseTable {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key && self.len() == other.len()
    }
}

/// The serde form of a [`NoiseTable`]: the key and the size.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableWire {
    key: u64,
    size: usize,
}

impl Serialize for NoiseTable {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        TableWire {
            key: self.key,
            size: self.len(),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for NoiseTable {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let w = TableWire::deserialize(d)?;
        if w.size == 0 || w.size > MAX_TABLE_SIZE {
            return Err(serde::de::Error::custom(format!(
                "table size must lie in [1, 2³¹], got {}",
                w.size
            )));
        }
        Ok(NoiseTable::new(w.key, w.size))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_the_counter_stream_and_round_trips_as_key_and_size() {
        let t = NoiseTable::new(42, 5000);
        let mut z = vec![0f32; 5000];
        for (c, out) in z.chunks_mut(CHUNK).enumerate() {
            NoiseStream::new(42, u64::MAX).fill(0, c * CHUNK, out);
        }
        assert_eq!(t.values(), &z[..]);
        let json = serde_json::to_string(&t).unwrap();
        assert_eq!(json, r#"{"key":42,"size":5000}"#);
        let back: NoiseTable = serde_json::from_str(&json).unwrap();
        assert_eq!(back.values(), t.values());
        assert!(serde_json::from_str::<NoiseTable>(r#"{"key":1,"size":0}"#).is_err());
        assert_ne!(NoiseTable::new(43, 5000), t);
    }

    #[test]
    fn one_thread_and_two_build_the_same_table() {
        let pool = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
        };
        let a = pool(1).install(|| NoiseTable::new(7, 10 * CHUNK + 3));
        let b = pool(2).install(|| NoiseTable::new(7, 10 * CHUNK + 3));
        let bits = |t: &NoiseTable| t.values().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
    }

    #[test]
    fn offsets_are_stratified_and_slices_fit() {
        let (dim, pairs) = (300, 20);
        let t = NoiseTable::new(1, 300 + 20 * 2000);
        let w = t.stratum(dim, pairs);
        assert!(w >= MIN_STRATUM);
        let mut seen = std::collections::HashSet::new();
        for generation in 0..50 {
            let s = NoiseStream::new(9, generation);
            for k in 0..pairs as u32 {
                let o = offset(&s, k, w);
                assert!(o / w == k as usize && o + dim <= t.len(), "{o}");
                seen.insert(o);
            }
        }
        // 1000 draws from 20 strata of ≥ 1024: nearly all distinct
        assert!(seen.len() > 950, "{}", seen.len());
    }

    #[test]
    fn the_pairs_have_the_same_bits_on_every_instruction_set() {
        let t = NoiseTable::new(5, 3000);
        let z = &t.values()[7..7 + 1000];
        let mu: Vec<f32> = (0..1000).map(|i| (i as f32 * 0.37).sin()).collect();
        let sigma: Vec<f32> = (0..1000).map(|i| 0.01 + (i % 13) as f32 * 0.1).collect();
        let bits = |x: &[f32]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let (mut p1, mut m1, mut p2, mut m2) =
            ([0f32; 1000], [0f32; 1000], [0f32; 1000], [0f32; 1000]);
        write_pair(z, &mu, &sigma, &mut p1, &mut m1);
        pair_kernel(z, &mu, &sigma, &mut p2, &mut m2);
        assert_eq!((bits(&p1), bits(&m1)), (bits(&p2), bits(&m2)));
    }

    #[test]
    fn the_sums_run_over_pairs_in_order_with_the_same_bits_on_every_instruction_set() {
        let t = NoiseTable::new(5, 6000);
        let offsets = [11, 1500, 2999, 4100, 777];
        let a = [0.3f32, -1.25, 0.007, 2.5, -0.4];
        let b = [-0.7f32, 0.05, 1.5, -0.02, 0.9];
        let bits = |x: &[f32]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        for (start, n) in [(0, 1000), (40, 37), (3, 9)] {
            let (mut a1, mut b1, mut a2, mut b2) =
                (vec![9f32; n], vec![9f32; n], vec![9f32; n], vec![9f32; n]);
            let z = Slices {
                values: t.values(),
                offsets: &offsets,
                start,
            };
            sums(z, &a, &b, &mut a1, &mut b1);
            sums_kernel(z, &a, &b, &mut a2, &mut b2);
            assert_eq!((bits(&a1), bits(&b1)), (bits(&a2), bits(&b2)), "{n}");
            // coordinate by coordinate, pair after pair
            for i in 0..n {
                let (mut sa, mut sb) = (0f32, 0f32);
                for k in 0..offsets.len() {
                    let z = t.values()[offsets[k] + start + i];
                    sa += a[k] * z;
                    sb += b[k] * (z * z - 1.0);
                }
                assert_eq!(
                    (a1[i].to_bits(), b1[i].to_bits()),
                    (sa.to_bits(), sb.to_bits())
                );
            }
        }
    }

    #[test]
    fn default_sizes() {
        assert_eq!(default_size(100, 50), 1 << 20);
        assert_eq!(default_size(10_000, 100), 1 << 25);
        assert_eq!(default_size(1000, 100), 1 << 23);
        // many pairs: at least 1024 offsets each
        assert_eq!(default_size(10, 5000), 9 + 5000 * 1024);
        for (dim, pairs) in [(1, 1), (100, 50), (1_000_000, 128), (10, 5000)] {
            let size = default_size(dim, pairs);
            assert!(check_size(size, dim, pairs).is_ok(), "{dim} {pairs}");
        }
    }

    #[test]
    fn sizes_are_checked_naming_the_field() {
        assert!(check_size(100 + 2 * 1024, 101, 2).is_ok());
        let err = check_size(100 + 2 * 1024 - 1, 101, 2)
            .unwrap_err()
            .to_string();
        assert!(err.contains("table_size"), "{err}");
        assert!(check_size(MAX_TABLE_SIZE + 1, 1, 1).is_err());
    }

    #[test]
    fn slices_of_one_generation_are_nearly_uncorrelated() {
        // Pearson correlation of every two slices of one generation: distinct offsets
        // ⇒ each ≈ N(0, 1/N); a shared offset would give 1.
        let (dim, pairs) = (2000, 64);
        let t = NoiseTable::new(3, dim + pairs * MIN_STRATUM);
        let w = t.stratum(dim, pairs);
        let s = NoiseStream::new(11, 5);
        let slices: Vec<&[f32]> = (0..pairs as u32)
            .map(|k| &t.values()[offset(&s, k, w)..][..dim])
            .collect();
        let (mut worst, mut sum_sq, mut count) = (0.0f64, 0.0f64, 0usize);
        for j in 0..pairs {
            for k in j + 1..pairs {
                let dot: f64 = slices[j]
                    .iter()
                    .zip(slices[k])
                    .map(|(&a, &b)| f64::from(a) * f64::from(b))
                    .sum();
                let c = dot / dim as f64;
                worst = worst.max(c.abs());
                sum_sq += c * c;
                count += 1;
            }
        }
        let n = dim as f64;
        // 2016 correlations of sd 1/√N: the largest below 5/√N, the mean square ≈ 1/N
        assert!(worst < 5.0 / n.sqrt(), "max |corr| = {worst}");
        let ms = sum_sq / count as f64 * n;
        assert!((ms - 1.0).abs() < 0.2, "N·mean corr² = {ms}");
    }
}
