//! # Counter-based Gaussian noise: Philox4x32-10 and an f32 inverse-CDF normal
//!
//! Every standard normal of the [`Engine`](super::Engine) is a pure function of
//! (key, generation, pair k, coordinate i), the key being the u64 the caller passes to
//! `ask`:
//!
//! ```text
//! (b₀, b₁, b₂, b₃) = Philox4x32-10(counter = (16⌊i/64⌋ + i mod 16, k, gen_lo, gen_hi),
//!                                  key = (key_lo, key_hi))
//! u   = b_{⌊(i mod 64)/16⌋}                           32 random bits
//! s   = top bit of u,   t = (u mod 2³¹)·2⁻³¹ + 2⁻³²    t ∈ (0, 1], t = 1 − |x|
//! w   = −ln(t·(2 − t))                                = −ln(1 − x²)
//! z   = (−1)ˢ · √2 · erfinv(1 − t)                    erfinv: Giles (2010), single precision
//! ```
//!
//! so a value never depends on which thread computes it, on the work partition, or on
//! the order in which candidates are generated: the streamed and the materialised
//! population are the same numbers, and `tell` regenerates the noise instead of storing
//! it. The arithmetic is plain IEEE f32 (no fused multiply-add, our own `ln`), so the
//! stream is also the same on every platform.
//!
//! The AVX2 / AVX-512 copies of the kernel are chosen at run time; calling them after
//! `is_x86_feature_detected!` is the crate's only `unsafe` (measured: 2.5 against 6.2 ns
//! per normal for the portable build). This mapping is version 1 of the fast noise
//! stream: changing it changes every [`Engine`](super::Engine) result for a key.
//!
//! Only 0.34 % of draws need the tail branch: the kernel computes the central branch for
//! every lane and patches the (rare) tail lanes afterwards.
//!
//! **Why this sampler** (measured on this machine, `cargo bench -p pgpe --bench
//! kernels`, see `docs/performance.md`): rand_distr's Ziggurat on ChaCha8 is sequential
//! per stream and costs ≈ 4.2 ns per f32 normal; the branch-free inverse CDF below
//! vectorises and, with Philox, costs ≈ 2.5 ns (AVX-512 copy; the portable SSE2 build
//! ≈ 6 ns). Accuracy: |Φ(z) − u| ≤ 3·10⁻⁷ over the whole range, tails
//! reach |z| ≈ 6.34 (32-bit resolution); the moments and a Kolmogorov–Smirnov check on
//! 10⁶ draws are tests of this module.
//!
//! ## References
//! 1. J. K. Salmon, M. A. Moraes, R. O. Dror, D. E. Shaw, "Parallel random numbers: as
//!    easy as 1, 2, 3", SC 2011 (Philox4x32-10).
//! 2. M. Giles, "Approximating the erfinv function", GPU Computing Gems Jade, 2011
//!    (the single-precision erfinv).
//! 3. S. L. Moshier, Cephes Math Library, `logf.c` (the logarithm polynomial).

/// Coordinates generated per call of the inner kernels (a multiple of [`GROUP`]); the
/// unit of parallel work and of the deterministic partial sums of `tell`.
pub const CHUNK: usize = 1024;

const PHILOX_M0: u32 = 0xD251_1F53;
const PHILOX_M1: u32 = 0xCD9E_8D57;
const PHILOX_W0: u32 = 0x9E37_79B9;
const PHILOX_W1: u32 = 0xBB67_AE85;

/// Philox4x32 with 10 rounds (Salmon et al. 2011): four 32-bit outputs per counter.
#[inline(always)]
pub fn philox4x32_10(ctr: [u32; 4], key: [u32; 2]) -> [u32; 4] {
    let [mut c0, mut c1, mut c2, mut c3] = ctr;
    let [mut k0, mut k1] = key;
    for _ in 0..10 {
        let p0 = u64::from(PHILOX_M0) * u64::from(c0);
        let p1 = u64::from(PHILOX_M1) * u64::from(c2);
        let (hi0, lo0) = ((p0 >> 32) as u32, p0 as u32);
        let (hi1, lo1) = ((p1 >> 32) as u32, p1 as u32);
        (c0, c1, c2, c3) = (hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0);
        k0 = k0.wrapping_add(PHILOX_W0);
        k1 = k1.wrapping_add(PHILOX_W1);
    }
    [c0, c1, c2, c3]
}

/// Natural logarithm of a positive, normal f32 (Cephes `logf`, branch-free; ≈ 1 ulp).
// The coefficients as published (Cephes, Giles); f32 rounds them.
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn ln_f32(x: f32) -> f32 {
    const SQRT_HALF: f32 = std::f32::consts::FRAC_1_SQRT_2;
    let bits = x.to_bits();
    let mut e = ((bits >> 23) & 0xff) as i32 - 126;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f00_0000); // [0.5, 1)
    let small = m < SQRT_HALF;
    e -= i32::from(small);
    m = if small { m + m - 1.0 } else { m - 1.0 };
    let z = m * m;
    let mut y = 7.037_683_6e-2_f32;
    y = y * m - 1.151_461e-1;
    y = y * m + 1.167_699_9e-1;
    y = y * m - 1.242_014_1e-1;
    y = y * m + 1.424_932_3e-1;
    y = y * m - 1.666_805_8e-1;
    y = y * m + 2.000_071_4e-1;
    y = y * m - 2.499_999_4e-1;
    y = y * m + 3.333_333_1e-1;
    y = y * m * z;
    let ef = e as f32;
    y += -2.121_944_4e-4 * ef;
    y += -0.5 * z;
    m + y + 0.693_359_4 * ef
}

/// Bits whose low 31 bits lie below this use the tail branch (w ≥ 5, i.e.
/// t·(2 − t) ≤ e⁻⁵): 0.34 % of draws.
const TAIL_BELOW: u32 = 7_247_044;

/// t = 1 − |x| ∈ (0, 1] and w = −ln(t·(2 − t)) of 32 random bits.
#[inline(always)]
fn t_and_w(u: u32) -> (f32, f32) {
    const TWO_M31: f32 = 1.0 / 2_147_483_648.0;
    const TWO_M32: f32 = 1.0 / 4_294_967_296.0;
    let t = ((u & 0x7fff_ffff) as i32) as f32 * TWO_M31 + TWO_M32;
    (t, -ln_f32(t * (2.0 - t)))
}

/// √2·p·(1 − t) with the sign bit of `u`.
#[inline(always)]
fn finish(u: u32, t: f32, p: f32) -> f32 {
    let z = std::f32::consts::SQRT_2 * p * (1.0 - t);
    f32::from_bits(z.to_bits() ^ (u & 0x8000_0000))
}

/// Giles' central polynomial in w − 2.5 (valid for w < 5).
// The coefficients as published (Cephes, Giles); f32 rounds them.
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn central(u: u32) -> f32 {
    let (t, w) = t_and_w(u);
    let a = w - 2.5;
    let mut p = 2.810_226_4e-8_f32;
    p = 3.432_739_4e-7 + p * a;
    p = -3.523_387_7e-6 + p * a;
    p = -4.391_506_5e-6 + p * a;
    p = 2.185_808_7e-4 + p * a;
    p = -1.253_725e-3 + p * a;
    p = -4.177_681_6e-3 + p * a;
    p = 2.466_407_3e-1 + p * a;
    p = 1.501_409_4 + p * a;
    finish(u, t, p)
}

/// Giles' tail polynomial in √w − 3 (for w ≥ 5).
// The coefficients as published (Cephes, Giles); f32 rounds them.
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn tail(u: u32) -> f32 {
    let (t, w) = t_and_w(u);
    let b = w.sqrt() - 3.0;
    let mut p = -2.002_142_6e-4_f32;
    p = 1.009_505_6e-4 + p * b;
    p = 1.349_343_2e-3 + p * b;
    p = -3.673_428_4e-3 + p * b;
    p = 5.739_507_7e-3 + p * b;
    p = -7.622_461_3e-3 + p * b;
    p = 9.438_870_5e-3 + p * b;
    p = 1.001_674_1 + p * b;
    p = 2.832_976_8 + p * b;
    finish(u, t, p)
}

/// A standard normal from 32 random bits (the inverse-CDF map of the module docs).
#[inline(always)]
pub fn normal_from_bits(u: u32) -> f32 {
    if u & 0x7fff_ffff < TAIL_BELOW {
        tail(u)
    } else {
        central(u)
    }
}

/// Philox counters evaluated side by side (structure of arrays, so the rounds vectorise).
const LANES: usize = 16;
/// Coordinates per group of 16 Philox calls (4 words each).
pub const GROUP: usize = 4 * LANES;

/// The 64 words of one group: coordinate `i` of the group is word ⌊i/16⌋ of the Philox
/// call with counter (`ctr0` + i mod 16, `c1`, `c2`, `c3`).
#[inline(always)]
fn philox_group(ctr0: u32, c: [u32; 3], key: [u32; 2], out: &mut [u32; GROUP]) {
    let mut c0: [u32; LANES] = std::array::from_fn(|l| ctr0.wrapping_add(l as u32));
    let (mut c1, mut c2, mut c3) = ([c[0]; LANES], [c[1]; LANES], [c[2]; LANES]);
    let [mut k0, mut k1] = key;
    for _ in 0..10 {
        for l in 0..LANES {
            let p0 = u64::from(PHILOX_M0) * u64::from(c0[l]);
            let p1 = u64::from(PHILOX_M1) * u64::from(c2[l]);
            let n0 = (p1 >> 32) as u32 ^ c1[l] ^ k0;
            let n2 = (p0 >> 32) as u32 ^ c3[l] ^ k1;
            (c0[l], c1[l], c2[l], c3[l]) = (n0, p1 as u32, n2, p0 as u32);
        }
        k0 = k0.wrapping_add(PHILOX_W0);
        k1 = k1.wrapping_add(PHILOX_W1);
    }
    out[..LANES].copy_from_slice(&c0);
    out[LANES..2 * LANES].copy_from_slice(&c1);
    out[2 * LANES..3 * LANES].copy_from_slice(&c2);
    out[3 * LANES..].copy_from_slice(&c3);
}

/// Normals of the first `out.len()` (≤ [`GROUP`]) words of the group at counter offset
/// `ctr0`. Called with full groups the loops have a fixed length and vectorise fully.
#[inline(always)]
fn fill_group(key: [u32; 2], c: [u32; 3], ctr0: u32, out: &mut [f32]) {
    let mut bits = [0u32; GROUP];
    philox_group(ctr0, c, key, &mut bits);
    let bits = &bits[..out.len()];
    // The central branch for every lane (vectorised), then the rare tail lanes.
    for (z, &u) in out.iter_mut().zip(bits) {
        *z = central(u);
    }
    if bits
        .iter()
        .fold(false, |any, &u| any | (u & 0x7fff_ffff < TAIL_BELOW))
    {
        for (z, &u) in out.iter_mut().zip(bits) {
            if u & 0x7fff_ffff < TAIL_BELOW {
                *z = tail(u);
            }
        }
    }
}

/// The portable kernel behind [`NoiseStream::fill`]; `#[inline(always)]` so that the
/// CPU-specific copies below compile it with their instruction sets.
#[inline(always)]
fn fill_kernel(key: [u32; 2], c: [u32; 3], start: usize, out: &mut [f32]) {
    let first = start / GROUP;
    let full = out.len() / GROUP;
    let mut groups = out.chunks_exact_mut(GROUP);
    for (g, out) in (&mut groups).enumerate() {
        let out: &mut [f32; GROUP] = out.try_into().expect("chunks_exact");
        fill_group(key, c, ((first + g) * LANES) as u32, out);
    }
    let rest = groups.into_remainder();
    if !rest.is_empty() {
        fill_group(key, c, ((first + full) * LANES) as u32, rest);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn fill_avx2(key: [u32; 2], c: [u32; 3], start: usize, out: &mut [f32]) {
    fill_kernel(key, c, start, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn fill_avx512(key: [u32; 2], c: [u32; 3], start: usize, out: &mut [f32]) {
    fill_kernel(key, c, start, out);
}

/// The noise stream of one generation: a Philox key (the caller's u64) and the generation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct NoiseStream {
    key: [u32; 2],
    generation: u64,
}

impl NoiseStream {
    /// The stream of generation `generation` drawn with `key`.
    pub fn new(key: u64, generation: u64) -> Self {
        NoiseStream {
            key: [key as u32, (key >> 32) as u32],
            generation,
        }
    }

    /// The key and the generation.
    pub fn parts(&self) -> (u64, u64) {
        (
            u64::from(self.key[0]) | (u64::from(self.key[1]) << 32),
            self.generation,
        )
    }

    /// Fills `out` with zₖᵢ of pair k = `pair` for i = `start`, `start`+1, …; `start`
    /// must be a multiple of [`GROUP`].
    ///
    /// The same numbers on every CPU: the AVX2 / AVX-512 copies run the same IEEE f32
    /// operations (Rust never fuses a·b + c), only more lanes at a time.
    #[inline]
    pub fn fill(&self, pair: u32, start: usize, out: &mut [f32]) {
        debug_assert!(start.is_multiple_of(GROUP));
        let c = [pair, self.generation as u32, (self.generation >> 32) as u32];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F (checked just above).
                return unsafe { fill_avx512(self.key, c, start, out) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { fill_avx2(self.key, c, start, out) };
            }
        }
        fill_kernel(self.key, c, start, out);
    }

    /// The portable (baseline instruction set) kernel, for the tests and benches that
    /// compare it with [`NoiseStream::fill`].
    pub fn fill_portable(&self, pair: u32, start: usize, out: &mut [f32]) {
        let c = [pair, self.generation as u32, (self.generation >> 32) as u32];
        fill_kernel(self.key, c, start, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::normal_cdf as phi;

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let s = NoiseStream::new(u64::MAX - 3, 1 << 40);
        let (mut a, mut b) = ([0f32; CHUNK], [0f32; CHUNK]);
        for pair in [0, 1, 77] {
            s.fill(pair, 3 * CHUNK, &mut a);
            s.fill_portable(pair, 3 * CHUNK, &mut b);
            assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
        }
    }

    #[test]
    fn philox_known_answer() {
        // Random123 known-answer test vectors for philox4x32-10.
        assert_eq!(
            philox4x32_10([0, 0, 0, 0], [0, 0]),
            [0x6627_e8d5, 0xe169_c58d, 0xbc57_ac4c, 0x9b00_dbd8]
        );
        assert_eq!(
            philox4x32_10([u32::MAX; 4], [u32::MAX; 2]),
            [0x408f_276d, 0x41c8_3b0e, 0xa20b_c7c6, 0x6d54_51fd]
        );
    }

    #[test]
    fn inverse_cdf_is_accurate() {
        let mut worst = 0.0f64;
        for k in 0..200_000u32 {
            let u = k.wrapping_mul(21_473) ^ (k << 16);
            let z = f64::from(normal_from_bits(u));
            // The uniform the bits stand for: sign ⇒ half, t = 1 − |x|.
            let t = f64::from(u & 0x7fff_ffff) * 2f64.powi(-31) + 2f64.powi(-32);
            let target = if u >> 31 == 0 { 1.0 - t / 2.0 } else { t / 2.0 };
            worst = worst.max((phi(z) - target).abs());
        }
        assert!(worst < 3e-7, "max |Φ(z) − u| = {worst}");
        assert!(normal_from_bits(0x7fff_ffff).abs() < 1e-6);
        let extreme = normal_from_bits(0);
        assert!(extreme > 6.0 && extreme < 6.5, "{extreme}");
        assert_eq!(normal_from_bits(0x8000_0000), -extreme);
    }

    #[test]
    fn moments_and_ks_on_a_million_draws() {
        let s = NoiseStream::new(2010, 3);
        let n = 1 << 20;
        let mut z = vec![0.0f32; n];
        for (c, out) in z.chunks_mut(CHUNK).enumerate() {
            s.fill(7, c * CHUNK, out);
        }
        let nf = n as f64;
        let mean = z.iter().map(|&v| f64::from(v)).sum::<f64>() / nf;
        let var = z
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / nf;
        let m4 = z
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(4))
            .sum::<f64>()
            / nf;
        let kurt = m4 / (var * var);
        // Standard errors: 1e-3 (mean), 1.4e-3 (variance), 4.8e-3 (kurtosis).
        assert!(mean.abs() < 5e-3, "mean {mean}");
        assert!((var - 1.0).abs() < 7e-3, "variance {var}");
        assert!((kurt - 3.0).abs() < 0.025, "kurtosis {kurt}");
        let tail = z.iter().filter(|v| v.abs() > 3.0).count() as f64 / nf;
        assert!((tail - 2.6998e-3).abs() < 2.5e-4, "P(|z| > 3) = {tail}");
        let mut sorted = z;
        sorted.sort_unstable_by(f32::total_cmp);
        let d = sorted
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let f = phi(f64::from(v));
                (f - i as f64 / nf)
                    .abs()
                    .max((f - (i + 1) as f64 / nf).abs())
            })
            .fold(0.0, f64::max);
        // KS critical value at α = 0.001: 1.95/√n ≈ 1.9e-3.
        assert!(d < 1.9e-3, "KS D = {d}");
    }

    #[test]
    fn streams_are_uncorrelated_and_offset_independent() {
        let s = NoiseStream::new(1, 0);
        let (mut a, mut b) = ([0.0f32; CHUNK], [0.0f32; CHUNK]);
        let mut dot = 0.0f64;
        for c in 0..256 {
            s.fill(0, c * CHUNK, &mut a);
            s.fill(1, c * CHUNK, &mut b);
            dot += a.iter().zip(&b).map(|(x, y)| f64::from(x * y)).sum::<f64>();
        }
        let corr = dot / (256 * CHUNK) as f64;
        assert!(corr.abs() < 5e-3, "correlation of pairs 0 and 1: {corr}");
        // A partial fill at an offset gives the same values as the whole chunk.
        let mut part = [0.0f32; 12];
        s.fill(1, 255 * CHUNK + 64, &mut part);
        assert_eq!(part.map(f32::to_bits), {
            let mut w = [0u32; 12];
            for (w, v) in w.iter_mut().zip(&b[64..76]) {
                *w = v.to_bits();
            }
            w
        });
        assert_ne!(NoiseStream::new(1, 1), s);
    }
}
