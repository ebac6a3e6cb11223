//! # Fast PGPE: the modern flavour, allocation-free, parallel and deterministic
//!
//! [`FastPgpe`] is PGPE as the peer libraries run it today (pgpelib, EvoTorch, evosax,
//! EvoJAX): symmetric sampling, centred ranks, the batch-mean baseline, σ steps clipped
//! to ±`sigma_max_change`, and ClipUp on the centre. It is separate from the paper's
//! [`Pgpe`](crate::strategy::Pgpe), whose curves it leaves untouched. With P candidates
//! (K = P/2 pairs), centred-rank weights w (see [`shaping`]), zₖ ~ N(0, I), εₖ = σ ⊙ zₖ:
//!
//! ```text
//! ask:    θ₂ₖ = μ + εₖ,  θ₂ₖ₊₁ = μ − εₖ                        k = 0 … K−1
//! tell:   cₖ = (w₂ₖ − w₂ₖ₊₁)/2,   dₖ = (w₂ₖ + w₂ₖ₊₁)/2 − mean(w)
//!         ε̃ₖ  = (θ₂ₖ − θ₂ₖ₊₁)/2                (the perturbation actually evaluated)
//!         g_μ = (1/K) Σₖ cₖ ε̃ₖ
//!         g_σ = (1/K) Σₖ dₖ (ε̃ₖ² − σ²)/σ
//!         σ  ← clip(σ + α_σ g_σ, (1 − c)σ, (1 + c)σ)          c = sigma_max_change
//!         μ  ← ClipUp(μ, g_μ)                                  (α, v_max, momentum)
//!              or Adam(μ, g_μ)                                 (α, β₁, β₂, ϵ; optional)
//! ```
//!
//! (pgpelib's convention, spec §3.7: the σ²-scaled gradient with the batch mean as
//! baseline; fitness is maximised.)
//!
//! **Two ways to hold the population**, the same numbers bit for bit:
//! - *materialised*: [`FastPgpe::ask`] fills a caller-owned contiguous `popsize × dim`
//!   f32 matrix, rows in the order above;
//! - *streamed*: [`FastPgpe::ask_streamed`] returns [`Candidates`], which writes any
//!   candidate ([`Candidates::fill`]) or pair ([`Candidates::fill_pair`], one noise
//!   draw for both) on demand into the caller's buffers; memory stays O(dim).
//!
//! No P × N noise buffer exists: ε̃ₖ is half the difference of the two candidates of pair
//! k (in f32, the perturbation the evaluator actually saw), which
//! [`FastPgpe::tell_population`] reads from the materialised matrix and
//! [`FastPgpe::tell`] recomputes from the noise counters (see [`noise`]) — the same
//! arithmetic, so the two modes stay bitwise identical.
//!
//! **Numbers are f32** (parameters, σ, velocity, noise), the dtype of the peers'
//! benchmark: half the memory traffic of f64 and twice the SIMD width; the estimator's
//! noise (√K relative error) dwarfs f32 rounding. Norms and rank weights are formed in
//! f64.
//!
//! **Deterministic for any thread count**: every normal is a pure function of
//! (seed, generation, pair, coordinate); the work is split into fixed chunks of
//! [`noise::CHUNK`] coordinates; per-coordinate sums run over pairs in order and the
//! norms add per-chunk partial sums in chunk order (a test compares the bits with 1 and
//! 2 threads). Neither `ask` nor `tell` allocates: every buffer is sized in
//! [`FastPgpe::new`] (the per-chunk scratch lives on the stack).
//!
//! ```
//! use pgpe::fast::{FastPgpe, FastPgpeConfig};
//!
//! // Maximise −‖θ‖² from θ = 1 with the materialised population.
//! let cfg = FastPgpeConfig { popsize: 20, ..FastPgpeConfig::default() };
//! let mut es = FastPgpe::new(cfg, &[1.0; 5], 7)?;
//! let mut pop = es.new_population();
//! let mut fitness = vec![0.0; es.popsize()];
//! for _ in 0..200 {
//!     es.ask(&mut pop)?;
//!     for (f, row) in fitness.iter_mut().zip(pop.chunks_exact(es.dim())) {
//!         *f = -row.iter().map(|x| f64::from(x * x)).sum::<f64>();
//!     }
//!     es.tell_population(&pop, &fitness)?;
//! }
//! assert!(es.center().iter().all(|m| m.abs() < 0.2));
//! # Ok::<(), pgpe::Error>(())
//! ```
//!
//! ## References
//! 1. F. Sehnke et al., "Parameter-exploring policy gradients", Neural Networks 23(4),
//!    2010 (symmetric sampling, the σ gradient).
//! 2. T. Salimans et al., "Evolution strategies as a scalable alternative to
//!    reinforcement learning", arXiv:1703.03864, 2017 (centred ranks).
//! 3. N. E. Toklu, P. Liskowski, R. K. Srivastava, "ClipUp", PPSN XVI, 2020.
//! 4. nnaisense/pgpelib, `pgpelib/pgpe.py` (the update convention and defaults).

pub mod noise;
pub mod shaping;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{check_positive, check_range};
use crate::strategy::check_returns;
use crate::{Error, Result};
use noise::{CHUNK, NoiseStream};
use shaping::{centred_ranks, clip_factor, gradient_step};

/// Below this many population entries (popsize × dim) a generation runs on the calling
/// thread: a rayon hand-off costs more than the work. Results do not depend on it.
pub const PARALLEL_MIN: usize = 1 << 15;

/// The optimiser that turns g_μ into a step of the centre.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CenterOptimizer {
    /// ClipUp (Toklu et al. 2020), see [`shaping`] (default).
    #[default]
    ClipUp,
    /// Adam (Kingma & Ba 2015) on the ascent direction, with bias correction:
    /// m ← β₁m + (1 − β₁)g, v ← β₂v + (1 − β₂)g², μ ← μ + α·m̂/(√v̂ + ϵ).
    Adam,
}

/// Settings of [`FastPgpe`]; `Default` is the peers' benchmark flavour (pgpelib/ClipUp).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FastPgpeConfig {
    /// Candidates per generation P, even: P/2 symmetric pairs (default: 100).
    pub popsize: usize,
    /// The centre's optimiser (default: clip_up).
    pub optimizer: CenterOptimizer,
    /// Step α of the centre: ClipUp's α, or Adam's step size (default: 0.075).
    pub center_learning_rate: f64,
    /// ClipUp maximum speed v_max, the bound on ‖v‖ (default: 0.15).
    pub max_speed: f64,
    /// ClipUp heavy-ball momentum m (default: 0.9).
    pub momentum: f64,
    /// σ_init, the initial standard deviation of every parameter (default: 0.1).
    pub sigma_init: f64,
    /// α_σ, step size of σ (default: 0.1).
    pub sigma_learning_rate: f64,
    /// Largest relative change of each σᵢ per generation (default: 0.2, i.e. ±20 %).
    pub sigma_max_change: f64,
    /// Adam's β₁ (default: 0.9; unused by ClipUp).
    pub adam_beta1: f64,
    /// Adam's β₂ (default: 0.999; unused by ClipUp).
    pub adam_beta2: f64,
    /// Adam's ϵ (default: 1e-8; unused by ClipUp).
    pub adam_epsilon: f64,
}

impl Default for FastPgpeConfig {
    fn default() -> Self {
        FastPgpeConfig {
            popsize: 100,
            optimizer: CenterOptimizer::ClipUp,
            center_learning_rate: 0.075,
            max_speed: 0.15,
            momentum: 0.9,
            sigma_init: 0.1,
            sigma_learning_rate: 0.1,
            sigma_max_change: 0.2,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_epsilon: 1e-8,
        }
    }
}

impl FastPgpeConfig {
    /// Checks every field; errors name the field (`popsize`).
    pub fn validate(&self) -> Result<()> {
        if self.popsize < 2 || !self.popsize.is_multiple_of(2) {
            return Err(Error::invalid(
                "popsize",
                format!("must be even and ≥ 2 (pairs μ ± ε), got {}", self.popsize),
            ));
        }
        if self.popsize / 2 > u32::MAX as usize {
            return Err(Error::invalid("popsize", "must be below 2³³"));
        }
        check_positive("center_learning_rate", self.center_learning_rate)?;
        check_positive("max_speed", self.max_speed)?;
        check_range("momentum", self.momentum, 0.0, 1.0)?;
        check_positive("sigma_init", self.sigma_init)?;
        if !(self.sigma_learning_rate.is_finite() && self.sigma_learning_rate >= 0.0) {
            return Err(Error::invalid(
                "sigma_learning_rate",
                format!("must be finite and ≥ 0, got {}", self.sigma_learning_rate),
            ));
        }
        check_range("sigma_max_change", self.sigma_max_change, 0.0, 1.0)?;
        if self.sigma_max_change >= 1.0 {
            return Err(Error::invalid(
                "sigma_max_change",
                "must be < 1 (σ must stay positive)",
            ));
        }
        for (field, beta) in [
            ("adam_beta1", self.adam_beta1),
            ("adam_beta2", self.adam_beta2),
        ] {
            if !(0.0..1.0).contains(&beta) {
                return Err(Error::invalid(
                    field,
                    format!("must lie in [0, 1), got {beta}"),
                ));
            }
        }
        check_positive("adam_epsilon", self.adam_epsilon)?;
        Ok(())
    }
}

/// The fast PGPE state: μ, σ, the ClipUp velocity, and preallocated scratch.
#[derive(Clone, Debug)]
pub struct FastPgpe {
    config: FastPgpeConfig,
    seed: u64,
    generation: u64,
    pending: bool,
    mu: Vec<f32>,
    sigma: Vec<f32>,
    /// ClipUp's velocity v, or Adam's first moment m.
    velocity: Vec<f32>,
    /// Adam's second moment (empty with ClipUp).
    second_moment: Vec<f32>,
    /// g_μ of the last tell.
    grad: Vec<f32>,
    /// Per-chunk partial sums of squares (fixed chunks ⇒ fixed reduction order).
    partial: Vec<f64>,
    order: Vec<u32>,
    weights: Vec<f32>,
    /// cₖ/K and dₖ/K of the pairs.
    coef_mu: Vec<f32>,
    coef_sigma: Vec<f32>,
}

impl FastPgpe {
    /// Starts at μ = `init`, σ = σ_init, v = 0; the noise of every generation derives
    /// from `seed` (see [`noise`]). Errors name the config field; `init` must be
    /// non-empty and finite.
    pub fn new(config: FastPgpeConfig, init: &[f32], seed: u64) -> Result<Self> {
        config.validate()?;
        if init.is_empty() {
            return Err(Error::invalid("init", "must have at least one parameter"));
        }
        if let Some(x) = init.iter().find(|x| !x.is_finite()) {
            return Err(Error::invalid("init", format!("must be finite, got {x}")));
        }
        let (dim, p) = (init.len(), config.popsize);
        Ok(FastPgpe {
            sigma: vec![config.sigma_init as f32; dim],
            velocity: vec![0.0; dim],
            second_moment: match config.optimizer {
                CenterOptimizer::ClipUp => Vec::new(),
                CenterOptimizer::Adam => vec![0.0; dim],
            },
            grad: vec![0.0; dim],
            partial: vec![0.0; dim.div_ceil(CHUNK)],
            order: vec![0; p],
            weights: vec![0.0; p],
            coef_mu: vec![0.0; p / 2],
            coef_sigma: vec![0.0; p / 2],
            mu: init.to_vec(),
            seed,
            generation: 0,
            pending: false,
            config,
        })
    }

    /// Length of the parameter vectors N.
    pub fn dim(&self) -> usize {
        self.mu.len()
    }

    /// Candidates per generation P.
    pub fn popsize(&self) -> usize {
        self.config.popsize
    }

    /// Generations told so far (the noise counter of the next `ask`).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The centre μ.
    pub fn center(&self) -> &[f32] {
        &self.mu
    }

    /// The standard deviations σ.
    pub fn sigma(&self) -> &[f32] {
        &self.sigma
    }

    /// The ClipUp velocity v (Adam: the first moment m).
    pub fn velocity(&self) -> &[f32] {
        &self.velocity
    }

    /// The settings.
    pub fn config(&self) -> &FastPgpeConfig {
        &self.config
    }

    /// A zeroed `popsize × dim` matrix for [`FastPgpe::ask`].
    pub fn new_population(&self) -> Vec<f32> {
        vec![0.0; self.popsize() * self.dim()]
    }

    fn parallel(&self) -> bool {
        self.popsize() * self.dim() >= PARALLEL_MIN
    }

    /// Materialised mode: writes this generation's candidates to `pop` (row-major
    /// `popsize × dim`; rows μ+ε₀, μ−ε₀, μ+ε₁, …). Asking again before `tell` gives the
    /// same candidates. Errors: [`Error::BatchMismatch`] if `pop` has the wrong length.
    pub fn ask(&mut self, pop: &mut [f32]) -> Result<()> {
        let (dim, p) = (self.dim(), self.popsize());
        if pop.len() != p * dim {
            return Err(Error::BatchMismatch {
                expected: p * dim,
                got: pop.len(),
            });
        }
        let stream = NoiseStream::new(self.seed, self.generation);
        let (mu, sigma) = (&self.mu[..], &self.sigma[..]);
        let pair = |(k, rows): (usize, &mut [f32])| {
            let (plus, minus) = rows.split_at_mut(dim);
            let chunk = |(c, (plus, minus)): (usize, (&mut [f32], &mut [f32]))| {
                let r = c * CHUNK..c * CHUNK + plus.len();
                write_pair(
                    &stream,
                    k as u32,
                    r.start,
                    &mu[r.clone()],
                    &sigma[r],
                    plus,
                    minus,
                );
            };
            if dim >= 4 * CHUNK && self.parallel() {
                plus.par_chunks_mut(CHUNK)
                    .zip(minus.par_chunks_mut(CHUNK))
                    .enumerate()
                    .for_each(chunk);
            } else {
                plus.chunks_mut(CHUNK)
                    .zip(minus.chunks_mut(CHUNK))
                    .enumerate()
                    .for_each(chunk);
            }
        };
        if self.parallel() {
            pop.par_chunks_mut(2 * dim).enumerate().for_each(pair);
        } else {
            pop.chunks_mut(2 * dim).enumerate().for_each(pair);
        }
        self.pending = true;
        Ok(())
    }

    /// Streamed mode: starts the generation and returns the candidates as a generator
    /// (nothing is stored). Asking again before `tell` gives the same candidates.
    pub fn ask_streamed(&mut self) -> Candidates<'_> {
        self.pending = true;
        Candidates {
            strategy: self,
            stream: NoiseStream::new(self.seed, self.generation),
        }
    }

    /// Learns from one fitness value per candidate of the last ask (either mode), in
    /// candidate order; larger is better. The pairs are regenerated from their counters.
    /// Errors: [`Error::TellBeforeAsk`], [`Error::BatchMismatch`],
    /// [`Error::NonFiniteReturn`] (the state is then unchanged).
    pub fn tell(&mut self, fitness: &[f64]) -> Result<()> {
        self.tell_impl(None, fitness)
    }

    /// Materialised mode: the same as [`FastPgpe::tell`], bit for bit, but the pairs are
    /// read from `pop`, which must be the unmodified matrix of the last
    /// [`FastPgpe::ask`] (reading is cheaper than regenerating). Errors as `tell`, and
    /// [`Error::BatchMismatch`] if `pop` has the wrong length.
    pub fn tell_population(&mut self, pop: &[f32], fitness: &[f64]) -> Result<()> {
        let expected = self.popsize() * self.dim();
        if pop.len() != expected {
            return Err(Error::BatchMismatch {
                expected,
                got: pop.len(),
            });
        }
        self.tell_impl(Some(pop), fitness)
    }

    fn tell_impl(&mut self, pop: Option<&[f32]>, fitness: &[f64]) -> Result<()> {
        check_returns(self.pending.then_some(self.popsize()), fitness)?;
        centred_ranks(fitness, &mut self.order, &mut self.weights);
        let pairs = self.popsize() / 2;
        let mean_w =
            self.weights.iter().map(|&w| f64::from(w)).sum::<f64>() / self.popsize() as f64;
        for (k, w) in self.weights.chunks_exact(2).enumerate() {
            let (wp, wm) = (f64::from(w[0]), f64::from(w[1]));
            self.coef_mu[k] = ((wp - wm) / 2.0 / pairs as f64) as f32;
            self.coef_sigma[k] = (((wp + wm) / 2.0 - mean_w) / pairs as f64) as f32;
        }
        let stream = NoiseStream::new(self.seed, self.generation);
        let parallel = self.parallel();
        let lr_sigma = self.config.sigma_learning_rate as f32;
        let (lo, hi) = (
            1.0 - self.config.sigma_max_change as f32,
            1.0 + self.config.sigma_max_change as f32,
        );
        let (coef_mu, coef_sigma) = (&self.coef_mu[..], &self.coef_sigma[..]);
        // Pass 1: g_μ and the σ step, one chunk of coordinates at a time; ε̃ₖ is half the
        // difference of the pair, read from `pop` or regenerated (the same bits).
        let (mu, dim) = (&self.mu[..], self.mu.len());
        let gradient = |(c, ((g, s), part)): GradChunk<'_>| {
            let (n, r0) = (g.len(), c * CHUNK);
            let mut buf = [[0f32; CHUNK]; 5];
            let [acc_mu, acc_sigma, plus, minus, s2] = &mut buf;
            let (acc_mu, acc_sigma, s2) = (&mut acc_mu[..n], &mut acc_sigma[..n], &mut s2[..n]);
            for (s2, &s) in s2.iter_mut().zip(&*s) {
                *s2 = s * s;
            }
            for (k, (&cm, &cs)) in coef_mu.iter().zip(coef_sigma).enumerate() {
                let (p, m): (&[f32], &[f32]) = match pop {
                    Some(pop) => (
                        &pop[2 * k * dim + r0..][..n],
                        &pop[(2 * k + 1) * dim + r0..][..n],
                    ),
                    None => {
                        let (p, m) = (&mut plus[..n], &mut minus[..n]);
                        write_pair(&stream, k as u32, r0, &mu[r0..r0 + n], s, p, m);
                        (p, m)
                    }
                };
                for ((((am, asg), &p), &m), &s2) in acc_mu
                    .iter_mut()
                    .zip(acc_sigma.iter_mut())
                    .zip(p)
                    .zip(m)
                    .zip(&*s2)
                {
                    let e = (p - m) * 0.5;
                    *am += cm * e;
                    *asg += cs * (e * e - s2);
                }
            }
            let mut sq = 0.0f64;
            for (((g, s), &am), &asg) in g
                .iter_mut()
                .zip(s.iter_mut())
                .zip(&*acc_mu)
                .zip(&*acc_sigma)
            {
                *g = am;
                sq += f64::from(am) * f64::from(am);
                let stepped = *s + lr_sigma * (asg / *s);
                *s = stepped.clamp(lo * *s, hi * *s);
            }
            *part = sq;
        };
        let chunks = self.grad.len().div_ceil(CHUNK);
        let partial = &mut self.partial[..chunks];
        if parallel {
            self.grad
                .par_chunks_mut(CHUNK)
                .zip(self.sigma.par_chunks_mut(CHUNK))
                .zip(partial.par_iter_mut())
                .enumerate()
                .for_each(gradient);
        } else {
            self.grad
                .chunks_mut(CHUNK)
                .zip(self.sigma.chunks_mut(CHUNK))
                .zip(partial.iter_mut())
                .enumerate()
                .for_each(gradient);
        }
        let grad_sq = partial.iter().sum::<f64>();
        match self.config.optimizer {
            CenterOptimizer::ClipUp => self.clipup_step(grad_sq, parallel),
            CenterOptimizer::Adam => self.adam_step(parallel),
        }
        self.generation += 1;
        self.pending = false;
        Ok(())
    }

    /// ClipUp on the centre given ‖g_μ‖² (passes 2 and 3 of `tell`).
    fn clipup_step(&mut self, grad_sq: f64, parallel: bool) {
        let partial = &mut self.partial[..self.grad.len().div_ceil(CHUNK)];
        // Pass 2: v ← m·v + (α/‖g‖)·g.
        let a = gradient_step(grad_sq.sqrt(), self.config.center_learning_rate) as f32;
        let m = self.config.momentum as f32;
        let momentum = |((v, g), part): ((&mut [f32], &[f32]), &mut f64)| {
            let mut sq = 0.0f64;
            for (v, &g) in v.iter_mut().zip(g) {
                *v = m * *v + a * g;
                sq += f64::from(*v) * f64::from(*v);
            }
            *part = sq;
        };
        if parallel {
            self.velocity
                .par_chunks_mut(CHUNK)
                .zip(self.grad.par_chunks(CHUNK))
                .zip(partial.par_iter_mut())
                .for_each(momentum);
        } else {
            self.velocity
                .chunks_mut(CHUNK)
                .zip(self.grad.chunks(CHUNK))
                .zip(partial.iter_mut())
                .for_each(momentum);
        }
        // Pass 3: clip the speed, μ ← μ + v.
        let clip = clip_factor(partial.iter().sum::<f64>().sqrt(), self.config.max_speed) as f32;
        let step = |(mu, v): (&mut [f32], &mut [f32])| {
            for (mu, v) in mu.iter_mut().zip(v) {
                if clip < 1.0 {
                    *v *= clip;
                }
                *mu += *v;
            }
        };
        if parallel {
            self.mu
                .par_chunks_mut(CHUNK)
                .zip(self.velocity.par_chunks_mut(CHUNK))
                .for_each(step);
        } else {
            self.mu
                .chunks_mut(CHUNK)
                .zip(self.velocity.chunks_mut(CHUNK))
                .for_each(step);
        }
    }

    /// Adam on the centre (ascent), bias-corrected with t = generation + 1.
    fn adam_step(&mut self, parallel: bool) {
        let t = (self.generation + 1) as i32;
        let (b1, b2) = (self.config.adam_beta1, self.config.adam_beta2);
        let (c1, c2) = (1.0 / (1.0 - b1.powi(t)), 1.0 / (1.0 - b2.powi(t)));
        let (b1, b2, c1, c2) = (b1 as f32, b2 as f32, c1 as f32, c2 as f32);
        let (lr, eps) = (
            self.config.center_learning_rate as f32,
            self.config.adam_epsilon as f32,
        );
        let step = |(((mu, m), v), g): AdamChunk<'_>| {
            for (((mu, m), v), &g) in mu.iter_mut().zip(m).zip(v).zip(g) {
                *m = b1 * *m + (1.0 - b1) * g;
                *v = b2 * *v + (1.0 - b2) * (g * g);
                *mu += lr * (*m * c1) / ((*v * c2).sqrt() + eps);
            }
        };
        if parallel {
            self.mu
                .par_chunks_mut(CHUNK)
                .zip(self.velocity.par_chunks_mut(CHUNK))
                .zip(self.second_moment.par_chunks_mut(CHUNK))
                .zip(self.grad.par_chunks(CHUNK))
                .for_each(step);
        } else {
            self.mu
                .chunks_mut(CHUNK)
                .zip(self.velocity.chunks_mut(CHUNK))
                .zip(self.second_moment.chunks_mut(CHUNK))
                .zip(self.grad.chunks(CHUNK))
                .for_each(step);
        }
    }
}

/// One chunk of Adam's step: (((μ, m), v), g_μ).
type AdamChunk<'a> = (((&'a mut [f32], &'a mut [f32]), &'a mut [f32]), &'a [f32]);

/// One chunk of pass 1 of `tell`: (chunk index, ((g_μ, σ), partial sum of squares)).
type GradChunk<'a> = (usize, ((&'a mut [f32], &'a mut [f32]), &'a mut f64));

/// μ + σ⊙z and μ − σ⊙z for one chunk of one pair (z written to `plus` first).
#[inline]
fn write_pair(
    stream: &NoiseStream,
    pair: u32,
    start: usize,
    mu: &[f32],
    sigma: &[f32],
    plus: &mut [f32],
    minus: &mut [f32],
) {
    stream.fill(pair, start, plus);
    for (((p, m), &mu), &s) in plus.iter_mut().zip(minus.iter_mut()).zip(mu).zip(sigma) {
        let e = s * *p;
        *p = mu + e;
        *m = mu - e;
    }
}

/// The candidates of one generation in streamed mode (see [`FastPgpe::ask_streamed`]):
/// `Sync`, so candidates may be generated from many threads at once.
#[derive(Clone, Copy, Debug)]
pub struct Candidates<'a> {
    strategy: &'a FastPgpe,
    stream: NoiseStream,
}

impl Candidates<'_> {
    /// Number of candidates P.
    pub fn len(&self) -> usize {
        self.strategy.popsize()
    }

    /// Always false (P ≥ 2).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Length of each candidate.
    pub fn dim(&self) -> usize {
        self.strategy.dim()
    }

    /// Writes candidate `index` (μ + εₖ for index 2k, μ − εₖ for 2k + 1) to `out`,
    /// bit for bit row `index` of the materialised population.
    ///
    /// # Panics
    /// If `index ≥ len()` or `out.len() != dim()`.
    pub fn fill(&self, index: usize, out: &mut [f32]) {
        assert!(index < self.len(), "candidate {index} of {}", self.len());
        assert_eq!(out.len(), self.dim(), "candidate buffer length");
        let (mu, sigma) = (&self.strategy.mu, &self.strategy.sigma);
        let pair = (index / 2) as u32;
        let minus = index % 2 == 1;
        for (c, out) in out.chunks_mut(CHUNK).enumerate() {
            let r = c * CHUNK..c * CHUNK + out.len();
            self.stream.fill(pair, r.start, out);
            for ((x, &mu), &s) in out.iter_mut().zip(&mu[r.clone()]).zip(&sigma[r]) {
                let e = s * *x;
                *x = if minus { mu - e } else { mu + e };
            }
        }
    }
}

impl Candidates<'_> {
    /// Writes both candidates of pair `pair` (indices 2k and 2k + 1) at once, from one
    /// draw of the noise: half the sampling work of two [`Candidates::fill`] calls.
    ///
    /// # Panics
    /// If `pair ≥ len()/2` or a buffer's length is not `dim()`.
    pub fn fill_pair(&self, pair: usize, plus: &mut [f32], minus: &mut [f32]) {
        assert!(pair < self.len() / 2, "pair {pair} of {}", self.len() / 2);
        assert!(
            plus.len() == self.dim() && minus.len() == self.dim(),
            "candidate buffer length"
        );
        let (mu, sigma) = (&self.strategy.mu, &self.strategy.sigma);
        for (c, (p, m)) in plus
            .chunks_mut(CHUNK)
            .zip(minus.chunks_mut(CHUNK))
            .enumerate()
        {
            let r = c * CHUNK..c * CHUNK + p.len();
            write_pair(
                &self.stream,
                pair as u32,
                r.start,
                &mu[r.clone()],
                &sigma[r],
                p,
                m,
            );
        }
    }
}

#[cfg(test)]
mod tests;
