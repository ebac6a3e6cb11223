//! # Randomness
//!
//! Every random draw comes from a [`Rng`] (ChaCha8) that the caller seeds; nothing is
//! ever seeded from the operating system. Independent streams are derived from one
//! experiment seed with [`derive_seed`], so results depend only on
//! (experiment seed, run, episode index) and never on thread count or scheduling.
//!
//! Streams used by the experiment runner (see [`Stream`]):
//!
//! | stream | index | what it seeds |
//! |---|---|---|
//! | `Run` | run r | the run's seed (the same for every arm: a paired comparison) |
//! | `Init` | 0 | μ_init of the run |
//! | `Strategy` | 0 | the strategy's draws (ε, mutations, …) |
//! | `Episode` | global episode index | the environment's reset |
//! | `ActionNoise` | 0, from the episode's seed | REINFORCE/eNAC action perturbations |
//! | `Eval` | evaluation episode j | the held-out start j of the centre's noise-free evaluations |

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// The one generator type of the project: ChaCha8, reproducible across platforms and
/// versions (unlike `StdRng`).
pub type Rng = rand_chacha::ChaCha8Rng;

/// Named streams for [`derive_seed`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// One seed per run, from the experiment seed.
    Run = 1,
    /// The initial parameter vector of a run.
    Init = 2,
    /// The strategy's own draws.
    Strategy = 3,
    /// One seed per episode, indexed by the global episode index of the run.
    Episode = 4,
    /// The action perturbations of one episode (REINFORCE, eNAC), derived from the
    /// episode's seed with index 0.
    ActionNoise = 5,
    /// One seed per held-out evaluation episode of a run (`eval_every`), indexed by the
    /// episode's place j in the evaluation: the same starts at every evaluation point and
    /// for every arm.
    Eval = 6,
}

/// SplitMix64 finaliser: a bijective 64-bit mix.
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Derives an independent seed from a parent seed, a stream and an index
/// (SplitMix64-style mixing of all three).
pub fn derive_seed(parent: u64, stream: Stream, index: u64) -> u64 {
    let a = mix64(parent ^ 0x9e37_79b9_7f4a_7c15);
    let b = mix64(a ^ (stream as u64).wrapping_mul(0xd1b5_4a32_d192_ed03));
    mix64(b ^ index.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7))
}

/// A generator seeded from `seed`.
pub fn rng_from_seed(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// One standard normal draw (rand_distr's Ziggurat sampler).
#[inline]
pub fn standard_normal<R: rand::Rng + ?Sized>(rng: &mut R) -> f64 {
    StandardNormal.sample(rng)
}

/// Fills `out` with independent standard normal draws.
pub fn fill_standard_normal<R: rand::Rng + ?Sized>(rng: &mut R, out: &mut [f64]) {
    for x in out {
        *x = StandardNormal.sample(rng);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_differ_by_stream_and_index() {
        let s = 2010;
        let a = derive_seed(s, Stream::Run, 0);
        assert_ne!(a, derive_seed(s, Stream::Run, 1));
        assert_ne!(a, derive_seed(s, Stream::Episode, 0));
        assert_ne!(
            derive_seed(s, Stream::Eval, 0),
            derive_seed(s, Stream::Episode, 0)
        );
        assert_ne!(a, derive_seed(s + 1, Stream::Run, 0));
        assert_eq!(a, derive_seed(s, Stream::Run, 0));
    }

    #[test]
    fn same_seed_same_normals() {
        let mut a = rng_from_seed(7);
        let mut b = rng_from_seed(7);
        for _ in 0..100 {
            assert_eq!(
                standard_normal(&mut a).to_bits(),
                standard_normal(&mut b).to_bits()
            );
        }
    }
}
