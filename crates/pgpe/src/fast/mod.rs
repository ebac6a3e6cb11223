//! # The f32 PGPE engine: counter noise, materialised or streamed, parallel, deterministic
//!
//! [`Engine`] holds μ, σ and the optimiser state of PGPE with symmetric sampling in f32
//! and does the O(P·N) and O(N) work of a generation: writing the candidates and, given
//! one pair of coefficients per symmetric pair, the centre and σ updates. Turning the
//! fitness values into those coefficients (ranks, baselines, normalisation: O(P)) is the
//! caller's business — a strategy, or [`shaping::RankShaping`] for the peers' flavour.
//! With K pairs, zₖ ~ N(0, I) from the counter noise of [`noise`], and the caller's
//! coefficients aₖ (`coef_mu`) and bₖ (`coef_sigma`):
//!
//! ```text
//! ask:    θ₂ₖ = μ + σ⊙zₖ,  θ₂ₖ₊₁ = μ − σ⊙zₖ                    k = 0 … K−1
//! tell:   ε̃ₖ = (θ₂ₖ − θ₂ₖ₊₁)/2               (the perturbation actually evaluated, f32)
//!         g  = Σₖ aₖ ε̃ₖ − λμ                  (λ = weight_decay; the term is skipped at 0)
//!         s  = Σₖ bₖ (ε̃ₖ² − σ²)
//!         μ  ← μ + g                           Plain
//!              ClipUp(μ, g)                    (α, v_max, momentum), see [`shaping`]
//!              Adam(μ, g)                      (α, β₁, β₂, ϵ), ascent, bias-corrected
//!         σ' = σ + s/σ                         Additive:        Σₖ bₖ (ε̃ₖ² − σ²)/σ
//!              σ·exp(½ s/σ²)                   Multiplicative:  σ·exp(½ Σₖ bₖ (ε̃ₖ²/σ² − 1))
//!         σ' ← clip(σ', (1 − c)σ, (1 + c)σ)    if sigma_max_change = Some(c)
//!         σ  ← clip(σ', σ_min, σ_max)
//! ```
//!
//! every operation per coordinate. Additive is PGPE's σ step on the σ²-scaled likelihood
//! gradient (Sehnke et al. 2010, Eqs. 11 and 14, the step size folded into bₖ); Multiplicative is the
//! natural-gradient step on log σ of separable NES (SNES, Schaul et al. 2011), positive by
//! construction. With the peers' flavour (pgpelib, EvoTorch, evosax, EvoJAX: centred
//! ranks w, the batch-mean baseline) aₖ = (w₂ₖ − w₂ₖ₊₁)/(2K) and
//! bₖ = α_σ((w₂ₖ + w₂ₖ₊₁)/2 − mean w)/K, see [`shaping::pair_coefficients`].
//!
//! **The noise key.** Each `ask` takes a `key` (one u64 the caller draws per generation
//! from its own seeded generator); the normals of that generation are a pure function of
//! (key, generation, pair, coordinate), the generation being the number of `tell`s so far
//! (see [`noise`]). `tell` uses the key of the last `ask`. Keeping the generation in the
//! counter costs nothing and keeps generations apart even when a caller passes the same
//! key every time (a fixed key reproduces the former seeded streams bit for bit).
//! With [`EngineNoise::Table`] zₖ is instead a slice of one shared table of normals,
//! drawn at the first `ask` from its key, at an offset keyed by (key, generation, k)
//! (see [`table`]: a memory read per coordinate instead of a normal draw).
//!
//! **Two ways to hold the population**, the same numbers bit for bit:
//! - *materialised*: [`Engine::ask`] fills a caller-owned contiguous `popsize × dim`
//!   f32 matrix, rows in the order above;
//! - *streamed*: [`Engine::ask_streamed`] returns [`Candidates`], which writes any
//!   candidate ([`Candidates::fill`]) or pair ([`Candidates::fill_pair`], one noise
//!   draw for both) on demand into the caller's buffers; memory stays O(dim).
//!
//! No P × N noise buffer exists: ε̃ₖ is half the difference of the two candidates of pair
//! k, which [`Engine::tell`] reads from the materialised matrix (`Some(pop)`) or
//! recomputes from the noise counters (`None`) — the same arithmetic, so the two modes
//! stay bitwise identical. With table noise `tell` reads each slice zₖ once and takes
//! ε̃ₖ = σ⊙zₖ exactly (see [`table`]), in both modes.
//!
//! **Numbers are f32** (parameters, σ, optimiser state, noise), the dtype of the peers'
//! benchmark: half the memory traffic of f64 and twice the SIMD width; the estimator's
//! noise (√K relative error) dwarfs f32 rounding. Norms are summed in f64.
//!
//! **Deterministic for any thread count**: the work is split into fixed chunks of
//! [`noise::CHUNK`] coordinates; per-coordinate sums run over pairs in order and the
//! norms add per-chunk partial sums in chunk order (a test compares the bits with 1 and
//! 2 threads). Neither `ask` nor `tell` allocates: every buffer is sized in
//! [`Engine::new`] (the per-chunk scratch lives on the stack).
//!
//! ```
//! use pgpe::fast::shaping::RankShaping;
//! use pgpe::fast::{Engine, EngineSettings};
//!
//! // Maximise −‖θ‖² from θ = 1: the peers' flavour, 10 pairs, materialised.
//! let mut es = Engine::new(EngineSettings::default(), &[1.0; 5], 0.1, 10)?;
//! let mut shaping = RankShaping::new(es.pairs(), 0.1)?;
//! let mut pop = es.new_population();
//! let mut fitness = vec![0.0; es.popsize()];
//! for key in 0..200 {
//!     es.ask(key, &mut pop)?;
//!     for (f, row) in fitness.iter_mut().zip(pop.chunks_exact(es.dim())) {
//!         *f = -row.iter().map(|x| f64::from(x * x)).sum::<f64>();
//!     }
//!     let (coef_mu, coef_sigma) = shaping.shape(&fitness)?;
//!     es.tell(Some(&pop), coef_mu, coef_sigma)?;
//! }
//! assert!(es.center().iter().all(|m| m.abs() < 0.2));
//! # Ok::<(), pgpe::Error>(())
//! ```
//!
//! ## References
//! 1. F. Sehnke et al., "Parameter-exploring policy gradients", Neural Networks 23(4),
//!    2010 (symmetric sampling, the σ gradient).
//! 2. T. Schaul, T. Glasmachers, J. Schmidhuber, "High dimensions and heavy tails for
//!    natural evolution strategies", GECCO 2011 (SNES: the multiplicative σ step).
//! 3. T. Salimans et al., "Evolution strategies as a scalable alternative to
//!    reinforcement learning", arXiv:1703.03864, 2017 (centred ranks).
//! 4. N. E. Toklu, P. Liskowski, R. K. Srivastava, "ClipUp", PPSN XVI, 2020.
//! 5. D. P. Kingma, J. Ba, "Adam: a method for stochastic optimization", ICLR 2015.
//! 6. nnaisense/pgpelib, `pgpelib/pgpe.py` (the peers' update convention and defaults).

pub mod noise;
pub mod shaping;
pub mod table;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{check_non_negative, check_positive, check_range};
use crate::{Error, Result};
use noise::{CHUNK, NoiseStream};
use shaping::{clip_factor, gradient_step};
use table::NoiseTable;

/// Below this many population entries (popsize × dim) a generation runs on the calling
/// thread: a rayon hand-off costs more than the work. Results do not depend on it.
pub const PARALLEL_MIN: usize = 1 << 15;

/// How the centre follows the step direction g.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum CenterStep {
    /// μ ← μ + g: the step size lives in the caller's `coef_mu`.
    Plain,
    /// ClipUp (Toklu et al. 2020), see [`shaping`]: v ← m·v + α·g/‖g‖, ‖v‖ ≤ v_max,
    /// μ ← μ + v.
    ClipUp {
        /// Step α of the normalised gradient (> 0).
        learning_rate: f64,
        /// Maximum speed v_max, the bound on ‖v‖ (> 0).
        max_speed: f64,
        /// Heavy-ball momentum m ∈ [0, 1].
        momentum: f64,
    },
    /// Adam (Kingma & Ba 2015) on the ascent direction, bias-corrected with t the
    /// generation + 1: m ← β₁m + (1 − β₁)g, v ← β₂v + (1 − β₂)g²,
    /// μ ← μ + α·m̂/(√v̂ + ϵ).
    Adam {
        /// Step size α (> 0).
        learning_rate: f64,
        /// β₁ ∈ [0, 1).
        beta1: f64,
        /// β₂ ∈ [0, 1).
        beta2: f64,
        /// ϵ (> 0).
        epsilon: f64,
    },
}

/// How σ follows its coefficients (see the module's equations).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SigmaStep {
    /// σ ← σ + Σₖ bₖ (ε̃ₖ² − σ²)/σ (PGPE, pgpelib).
    #[default]
    Additive,
    /// σ ← σ·exp(½ Σₖ bₖ (ε̃ₖ²/σ² − 1)) (SNES, the natural gradient on log σ).
    Multiplicative,
}

/// Where the normals zₖ of an [`Engine`] come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum EngineNoise {
    /// Philox normals of (key, generation, pair, coordinate), see [`noise`] (default).
    #[default]
    Counter,
    /// Slices of one shared table of `size` normals drawn at the first `ask`, see
    /// [`table`].
    Table {
        /// Normals in the table T (see [`table::check_size`]).
        size: usize,
    },
}

impl EngineNoise {
    /// Whether this is the counter noise (the default, not written when serialised).
    pub fn is_counter(&self) -> bool {
        *self == EngineNoise::Counter
    }
}

/// The update rules of an [`Engine`]; `Default` is the peers' benchmark flavour
/// (pgpelib): ClipUp with α = 0.075, v_max = 0.15, momentum 0.9, no weight decay,
/// additive σ steps clipped to ±20 %, no bounds on σ, counter noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EngineSettings {
    /// The centre's step.
    pub center: CenterStep,
    /// λ ≥ 0: g ← g − λμ before the centre's step (skipped when 0).
    pub weight_decay: f64,
    /// The σ step.
    pub sigma: SigmaStep,
    /// Lower bound of every σᵢ (≥ 0; > 0 unless `sigma_max_change` keeps σ positive).
    pub sigma_min: f64,
    /// Upper bound of every σᵢ (`f64::INFINITY`: none).
    #[serde(with = "crate::serde_float")]
    pub sigma_max: f64,
    /// `Some(c)`, c ∈ [0, 1): each σᵢ changes by at most the fraction c per generation.
    pub sigma_max_change: Option<f64>,
    /// The source of the normals.
    #[serde(default, skip_serializing_if = "EngineNoise::is_counter")]
    pub noise: EngineNoise,
}

impl Default for EngineSettings {
    fn default() -> Self {
        EngineSettings {
            center: CenterStep::ClipUp {
                learning_rate: 0.075,
                max_speed: 0.15,
                momentum: 0.9,
            },
            weight_decay: 0.0,
            sigma: SigmaStep::Additive,
            sigma_min: 0.0,
            sigma_max: f64::INFINITY,
            sigma_max_change: Some(0.2),
            noise: EngineNoise::Counter,
        }
    }
}

impl EngineSettings {
    /// Checks every field; errors name it as spelled here (`max_speed`, `sigma_min`).
    pub fn validate(&self) -> Result<()> {
        match self.center {
            CenterStep::Plain => {}
            CenterStep::ClipUp {
                learning_rate,
                max_speed,
                momentum,
            } => {
                check_positive("learning_rate", learning_rate)?;
                check_positive("max_speed", max_speed)?;
                check_range("momentum", momentum, 0.0, 1.0)?;
            }
            CenterStep::Adam {
                learning_rate,
                beta1,
                beta2,
                epsilon,
            } => {
                check_positive("learning_rate", learning_rate)?;
                for (field, beta) in [("beta1", beta1), ("beta2", beta2)] {
                    if !(0.0..1.0).contains(&beta) {
                        return Err(Error::invalid(
                            field,
                            format!("must lie in [0, 1), got {beta}"),
                        ));
                    }
                }
                check_positive("epsilon", epsilon)?;
            }
        }
        check_non_negative("weight_decay", self.weight_decay)?;
        check_non_negative("sigma_min", self.sigma_min)?;
        if !(self.sigma_max > 0.0 && self.sigma_max >= self.sigma_min) {
            return Err(Error::invalid(
                "sigma_max",
                format!(
                    "must be > 0 and ≥ sigma_min = {}, got {}",
                    self.sigma_min, self.sigma_max
                ),
            ));
        }
        match self.sigma_max_change {
            Some(c) if !(0.0..1.0).contains(&c) => Err(Error::invalid(
                "sigma_max_change",
                format!("must lie in [0, 1) (σ must stay positive), got {c}"),
            )),
            None if self.sigma_min as f32 <= 0.0 => Err(Error::invalid(
                "sigma_min",
                "must be > 0 (in f32) when sigma_max_change is none: σ must stay positive",
            )),
            _ => Ok(()),
        }
    }
}

/// The engine's state: μ, σ, the optimiser's moments, the pending key, and scratch.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Engine {
    settings: EngineSettings,
    pairs: usize,
    /// Generations told so far: the noise counter's generation and Adam's t − 1.
    generation: u64,
    /// The key of the last `ask` (None: no ask since the last tell).
    key: Option<u64>,
    mu: Vec<f32>,
    sigma: Vec<f32>,
    /// ClipUp's velocity v, or Adam's first moment m (empty with Plain).
    velocity: Vec<f32>,
    /// Adam's second moment (empty otherwise).
    second_moment: Vec<f32>,
    /// g of the last tell.
    grad: Vec<f32>,
    /// Per-chunk partial sums of squares (fixed chunks ⇒ fixed reduction order).
    partial: Vec<f64>,
    /// The shared table with [`EngineNoise::Table`], once the first `ask` has drawn it
    /// (serialised as its key and size, rebuilt when read back).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    table: Option<NoiseTable>,
    /// The table offsets oₖ of the last ask's pairs (recomputed when missing).
    #[serde(skip)]
    offsets: Vec<usize>,
}

impl Engine {
    /// Starts at μ = `init`, σ = `sigma_init` in every coordinate, zero moments, with
    /// `pairs` symmetric pairs (2·`pairs` candidates) per generation.
    ///
    /// Errors name the field: the settings' (see [`EngineSettings::validate`]), `init`
    /// (empty or not finite), `sigma_init` (not finite and > 0, or outside
    /// [sigma_min, sigma_max]), `pairs` (0 or above 2³² − 1), `table_size` (see
    /// [`table::check_size`]).
    pub fn new(
        settings: EngineSettings,
        init: &[f32],
        sigma_init: f32,
        pairs: usize,
    ) -> Result<Self> {
        settings.validate()?;
        if init.is_empty() {
            return Err(Error::invalid("init", "must have at least one parameter"));
        }
        if let Some(x) = init.iter().find(|x| !x.is_finite()) {
            return Err(Error::invalid("init", format!("must be finite, got {x}")));
        }
        check_positive("sigma_init", f64::from(sigma_init))?;
        let s = f64::from(sigma_init);
        if s < f64::from(settings.sigma_min as f32) || s > settings.sigma_max {
            return Err(Error::invalid(
                "sigma_init",
                format!(
                    "must lie in [sigma_min, sigma_max] = [{}, {}], got {sigma_init}",
                    settings.sigma_min, settings.sigma_max
                ),
            ));
        }
        if pairs == 0 || pairs > u32::MAX as usize {
            return Err(Error::invalid(
                "pairs",
                format!("must lie in [1, 2³² − 1], got {pairs}"),
            ));
        }
        let dim = init.len();
        if let EngineNoise::Table { size } = settings.noise {
            table::check_size(size, dim, pairs)?;
        }
        let (velocity, second_moment) = match settings.center {
            CenterStep::Plain => (Vec::new(), Vec::new()),
            CenterStep::ClipUp { .. } => (vec![0.0; dim], Vec::new()),
            CenterStep::Adam { .. } => (vec![0.0; dim], vec![0.0; dim]),
        };
        Ok(Engine {
            settings,
            pairs,
            generation: 0,
            key: None,
            mu: init.to_vec(),
            sigma: vec![sigma_init; dim],
            velocity,
            second_moment,
            grad: vec![0.0; dim],
            partial: vec![0.0; dim.div_ceil(CHUNK)],
            table: None,
            offsets: Vec::with_capacity(pairs),
        })
    }

    /// Length of the parameter vectors N.
    pub fn dim(&self) -> usize {
        self.mu.len()
    }

    /// Symmetric pairs per generation K.
    pub fn pairs(&self) -> usize {
        self.pairs
    }

    /// Candidates per generation P = 2K.
    pub fn popsize(&self) -> usize {
        2 * self.pairs
    }

    /// Generations told so far (the generation counter of the next `ask`'s noise).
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

    /// ClipUp's velocity v, Adam's first moment m (empty with [`CenterStep::Plain`]).
    pub fn velocity(&self) -> &[f32] {
        &self.velocity
    }

    /// The update rules.
    pub fn settings(&self) -> &EngineSettings {
        &self.settings
    }

    /// A zeroed `popsize × dim` matrix for [`Engine::ask`].
    pub fn new_population(&self) -> Vec<f32> {
        vec![0.0; self.popsize() * self.dim()]
    }

    fn parallel(&self) -> bool {
        self.popsize() * self.dim() >= PARALLEL_MIN
    }

    /// Materialised mode: writes this generation's candidates, drawn with `key`, to
    /// `pop` (row-major `popsize × dim`; rows μ+ε₀, μ−ε₀, μ+ε₁, …). Asking again before
    /// `tell` with the same key gives the same candidates; the next `tell` uses the key
    /// of the last ask. Errors: [`Error::BatchMismatch`] if `pop` has the wrong length.
    pub fn ask(&mut self, key: u64, pop: &mut [f32]) -> Result<()> {
        let (dim, p) = (self.dim(), self.popsize());
        if pop.len() != p * dim {
            return Err(Error::BatchMismatch {
                expected: p * dim,
                got: pop.len(),
            });
        }
        self.prepare(key);
        let source = self.source(key);
        let (mu, sigma) = (&self.mu[..], &self.sigma[..]);
        let pair = |(k, rows): (usize, &mut [f32])| {
            let (plus, minus) = rows.split_at_mut(dim);
            let chunk = |(c, (plus, minus)): (usize, (&mut [f32], &mut [f32]))| {
                let r = c * CHUNK..c * CHUNK + plus.len();
                write_pair(
                    &source,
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
        self.key = Some(key);
        Ok(())
    }

    /// Streamed mode: starts the generation with `key` and returns the candidates as a
    /// generator (nothing is stored), bit for bit the rows [`Engine::ask`] writes with
    /// that key.
    pub fn ask_streamed(&mut self, key: u64) -> Candidates<'_> {
        self.prepare(key);
        self.key = Some(key);
        Candidates {
            engine: self,
            stream: NoiseStream::new(key, self.generation),
            source: self.source(key),
        }
    }

    /// With table noise: draws the table from `key` if there is none yet (the first ask)
    /// and computes the offsets of this generation's pairs.
    fn prepare(&mut self, key: u64) {
        let EngineNoise::Table { size } = self.settings.noise else {
            return;
        };
        let table = self.table.get_or_insert_with(|| NoiseTable::new(key, size));
        let stream = NoiseStream::new(key, self.generation);
        self.offsets.clear();
        self.offsets
            .extend(table.offsets(&stream, self.mu.len(), self.pairs));
        if self.pairs * self.mu.len() <= table::TOUCH_MAX {
            std::hint::black_box(table::touch(table.values(), &self.offsets, self.mu.len()));
        }
    }

    /// The noise of the generation drawn with `key` (after [`Engine::prepare`]).
    fn source(&self, key: u64) -> Source<'_> {
        Source::new(
            self.table.as_ref(),
            &self.offsets,
            NoiseStream::new(key, self.generation),
        )
    }

    /// Updates μ, σ and the moments from one coefficient pair per symmetric pair of the
    /// last ask (either mode): aₖ = `coef_mu[k]`, bₖ = `coef_sigma[k]` in the module's
    /// equations. With `Some(pop)` the pairs are read from `pop`, which must be the
    /// unmodified matrix of the last [`Engine::ask`]; with `None` they are regenerated
    /// from the noise counters — the same bits either way (reading is cheaper). With
    /// table noise the update reads the table's slices instead (one read instead of two,
    /// ε̃ₖ = σ⊙zₖ), `pop` only checked for its length.
    ///
    /// Errors (the state is then unchanged): [`Error::TellBeforeAsk`];
    /// [`Error::BatchMismatch`] if `pop` has the wrong length; [`Error::InvalidConfig`]
    /// naming `coef_mu` or `coef_sigma` if one has not one value per pair or holds a
    /// non-finite value.
    pub fn tell(&mut self, pop: Option<&[f32]>, coef_mu: &[f32], coef_sigma: &[f32]) -> Result<()> {
        let key = self.key.ok_or(Error::TellBeforeAsk)?;
        let (dim, pairs) = (self.dim(), self.pairs);
        if let Some(pop) = pop
            && pop.len() != 2 * pairs * dim
        {
            return Err(Error::BatchMismatch {
                expected: 2 * pairs * dim,
                got: pop.len(),
            });
        }
        for (field, coef) in [("coef_mu", coef_mu), ("coef_sigma", coef_sigma)] {
            if coef.len() != pairs {
                return Err(Error::invalid(
                    field,
                    format!("must hold one value per pair ({pairs}), got {}", coef.len()),
                ));
            }
            if let Some((k, c)) = coef.iter().enumerate().find(|(_, c)| !c.is_finite()) {
                return Err(Error::invalid(
                    field,
                    format!("must be finite, got {c} for pair {k}"),
                ));
            }
        }
        if self.offsets.len() != pairs {
            self.prepare(key);
        }
        let parallel = self.parallel();
        let decay = self.settings.weight_decay as f32;
        let multiplicative = self.settings.sigma == SigmaStep::Multiplicative;
        let max_change = self
            .settings
            .sigma_max_change
            .map(|c| (1.0 - c as f32, 1.0 + c as f32));
        let (sigma_min, sigma_max) = (
            self.settings.sigma_min as f32,
            self.settings.sigma_max as f32,
        );
        // Pass 1: g and the σ step, one chunk of coordinates at a time; ε̃ₖ is half the
        // difference of the pair, read from `pop` or regenerated (the same bits).
        let mu = &self.mu[..];
        let stream = NoiseStream::new(key, self.generation);
        let source = Source::new(self.table.as_ref(), &self.offsets, stream);
        let gradient = |(c, ((g, s), part)): GradChunk<'_>| {
            let (n, r0) = (g.len(), c * CHUNK);
            let mu = &mu[r0..r0 + n];
            // g collects Σₖ aₖ·ε and `spread` Σₖ bₖ·(ε² − σ²) before the step below.
            let mut spread = [0f32; CHUNK];
            let spread = &mut spread[..n];
            match source {
                Source::Table { values, offsets } => {
                    // ε = σ⊙zₖ exactly: σ⊙Σₖ aₖzₖ and σ²⊙Σₖ bₖ(zₖ² − 1), one pass over
                    // the slices.
                    let z = table::Slices {
                        values,
                        offsets,
                        start: r0,
                    };
                    table::sums(z, coef_mu, coef_sigma, g, spread);
                    for ((g, t), &s) in g.iter_mut().zip(spread.iter_mut()).zip(&*s) {
                        *g *= s;
                        *t *= s * s;
                    }
                }
                Source::Counter(_) => {
                    g.fill(0.0);
                    let mut buf = [[0f32; CHUNK]; 2];
                    let [plus, minus] = &mut buf;
                    for (k, (&cm, &cs)) in coef_mu.iter().zip(coef_sigma).enumerate() {
                        let (p, m): (&[f32], &[f32]) = match pop {
                            Some(pop) => (
                                &pop[2 * k * dim + r0..][..n],
                                &pop[(2 * k + 1) * dim + r0..][..n],
                            ),
                            None => {
                                let (p, m) = (&mut plus[..n], &mut minus[..n]);
                                write_pair(&source, k as u32, r0, mu, s, p, m);
                                (p, m)
                            }
                        };
                        for ((((am, asg), &p), &m), &s) in
                            g.iter_mut().zip(spread.iter_mut()).zip(p).zip(m).zip(&*s)
                        {
                            let e = (p - m) * 0.5;
                            *am += cm * e;
                            *asg += cs * (e * e - s * s);
                        }
                    }
                }
            }
            let mut sq = 0.0f64;
            for (((g, s), &asg), &mu) in g.iter_mut().zip(s.iter_mut()).zip(&*spread).zip(mu) {
                if decay > 0.0 {
                    *g -= decay * mu;
                }
                sq += f64::from(*g) * f64::from(*g);
                let s2 = *s * *s;
                let mut next = if multiplicative {
                    *s * libm::expf(0.5 * (asg / s2))
                } else {
                    *s + asg / *s
                };
                if let Some((lo, hi)) = max_change {
                    next = clip(next, lo * *s, hi * *s);
                }
                *s = clip(next, sigma_min, sigma_max);
            }
            *part = sq;
        };
        let chunks = dim.div_ceil(CHUNK);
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
        match self.settings.center {
            CenterStep::Plain => self.plain_step(parallel),
            CenterStep::ClipUp {
                learning_rate,
                max_speed,
                momentum,
            } => self.clipup_step(grad_sq, learning_rate, max_speed, momentum, parallel),
            CenterStep::Adam {
                learning_rate,
                beta1,
                beta2,
                epsilon,
            } => self.adam_step(learning_rate, beta1, beta2, epsilon, parallel),
        }
        self.generation += 1;
        self.key = None;
        Ok(())
    }

    /// μ ← μ + g.
    fn plain_step(&mut self, parallel: bool) {
        let step = |(mu, g): (&mut [f32], &[f32])| {
            for (mu, &g) in mu.iter_mut().zip(g) {
                *mu += g;
            }
        };
        if parallel {
            self.mu
                .par_chunks_mut(CHUNK)
                .zip(self.grad.par_chunks(CHUNK))
                .for_each(step);
        } else {
            self.mu
                .chunks_mut(CHUNK)
                .zip(self.grad.chunks(CHUNK))
                .for_each(step);
        }
    }

    /// ClipUp on the centre given ‖g‖² (passes 2 and 3 of `tell`).
    fn clipup_step(
        &mut self,
        grad_sq: f64,
        learning_rate: f64,
        max_speed: f64,
        momentum: f64,
        parallel: bool,
    ) {
        let partial = &mut self.partial[..self.grad.len().div_ceil(CHUNK)];
        // Pass 2: v ← m·v + (α/‖g‖)·g.
        let a = gradient_step(grad_sq.sqrt(), learning_rate) as f32;
        let m = momentum as f32;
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
        let clip = clip_factor(partial.iter().sum::<f64>().sqrt(), max_speed) as f32;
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
    fn adam_step(&mut self, learning_rate: f64, b1: f64, b2: f64, epsilon: f64, parallel: bool) {
        let t = (self.generation + 1) as i32;
        let (c1, c2) = (1.0 / (1.0 - b1.powi(t)), 1.0 / (1.0 - b2.powi(t)));
        let (b1, b2, c1, c2) = (b1 as f32, b2 as f32, c1 as f32, c2 as f32);
        let (lr, eps) = (learning_rate as f32, epsilon as f32);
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

/// `x` limited to [lo, hi] (lo ≤ hi): like `f32::clamp` on numbers, but a NaN passes
/// through instead of panicking when a bound is NaN.
#[inline(always)]
fn clip(x: f32, lo: f32, hi: f32) -> f32 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// One chunk of Adam's step: (((μ, m), v), g).
type AdamChunk<'a> = (((&'a mut [f32], &'a mut [f32]), &'a mut [f32]), &'a [f32]);

/// One chunk of pass 1 of `tell`: (chunk index, ((g, σ), partial sum of squares)).
type GradChunk<'a> = (usize, ((&'a mut [f32], &'a mut [f32]), &'a mut f64));

/// The normals of one generation: counters, or slices of the shared table.
#[derive(Clone, Copy, Debug)]
enum Source<'a> {
    /// Philox normals of the generation's stream.
    Counter(NoiseStream),
    /// zₖᵢ = `values[offsets[k] + i]`.
    Table {
        values: &'a [f32],
        offsets: &'a [usize],
    },
}

impl<'a> Source<'a> {
    /// Slices of `table` at `offsets` if there is a table, else the counters of `stream`.
    fn new(table: Option<&'a NoiseTable>, offsets: &'a [usize], stream: NoiseStream) -> Self {
        match table {
            Some(table) => Source::Table {
                values: table.values(),
                offsets,
            },
            None => Source::Counter(stream),
        }
    }
}

/// μ + σ⊙z and μ − σ⊙z for one chunk of one pair (counter noise: z written to `plus`
/// first).
#[inline]
fn write_pair(
    source: &Source<'_>,
    pair: u32,
    start: usize,
    mu: &[f32],
    sigma: &[f32],
    plus: &mut [f32],
    minus: &mut [f32],
) {
    match *source {
        Source::Counter(stream) => {
            stream.fill(pair, start, plus);
            for (((p, m), &mu), &s) in plus.iter_mut().zip(minus.iter_mut()).zip(mu).zip(sigma) {
                let e = s * *p;
                *p = mu + e;
                *m = mu - e;
            }
        }
        Source::Table { values, offsets } => {
            let z = &values[offsets[pair as usize] + start..][..plus.len()];
            table::write_pair(z, mu, sigma, plus, minus);
        }
    }
}

/// The candidates of one generation in streamed mode (see [`Engine::ask_streamed`]):
/// `Sync`, so candidates may be generated from many threads at once.
#[derive(Clone, Copy, Debug)]
pub struct Candidates<'a> {
    engine: &'a Engine,
    stream: NoiseStream,
    source: Source<'a>,
}

impl Candidates<'_> {
    /// Number of candidates P.
    pub fn len(&self) -> usize {
        self.engine.popsize()
    }

    /// Always false (P ≥ 2).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Length of each candidate.
    pub fn dim(&self) -> usize {
        self.engine.dim()
    }

    /// Writes candidate `index` (μ + εₖ for index 2k, μ − εₖ for 2k + 1) to `out`,
    /// bit for bit row `index` of the materialised population.
    ///
    /// # Panics
    /// If `index ≥ len()` or `out.len() != dim()`.
    pub fn fill(&self, index: usize, out: &mut [f32]) {
        assert!(index < self.len(), "candidate {index} of {}", self.len());
        assert_eq!(out.len(), self.dim(), "candidate buffer length");
        fill_candidate(
            &self.source,
            &self.engine.mu,
            &self.engine.sigma,
            index,
            0,
            out,
        );
    }

    /// The generation's candidates as owned data ([`StreamedCandidates`]): μ, σ, the
    /// noise stream and the shared table (if any, shared, not copied), from which any
    /// candidate can be regenerated elsewhere.
    pub fn to_owned(&self) -> StreamedCandidates {
        let e = self.engine;
        StreamedCandidates {
            mu: e.mu.clone(),
            sigma: e.sigma.clone(),
            stream: self.stream,
            len: self.len(),
            table: e.table.clone(),
            offsets: e.offsets.clone(),
        }
    }
}

/// Writes coordinates `start`, `start` + 1, … of candidate `index` (μ + σ⊙zₖ for index
/// 2k, μ − σ⊙zₖ for 2k + 1, z of pair k of `stream`) to `out`, chunk by chunk; `mu` and
/// `sigma` are the same window, `start` a multiple of [`CHUNK`]: the arithmetic of every
/// streamed candidate.
fn fill_candidate(
    source: &Source<'_>,
    mu: &[f32],
    sigma: &[f32],
    index: usize,
    start: usize,
    out: &mut [f32],
) {
    let pair = (index / 2) as u32;
    let minus = index % 2 == 1;
    let sign = |mu: f32, e: f32| if minus { mu - e } else { mu + e };
    match *source {
        Source::Counter(stream) => {
            for (c, out) in out.chunks_mut(CHUNK).enumerate() {
                let r = c * CHUNK..c * CHUNK + out.len();
                stream.fill(pair, start + r.start, out);
                for ((x, &mu), &s) in out.iter_mut().zip(&mu[r.clone()]).zip(&sigma[r]) {
                    *x = sign(mu, s * *x);
                }
            }
        }
        Source::Table { values, offsets } => {
            let z = &values[offsets[pair as usize] + start..][..out.len()];
            for (((x, &mu), &s), &z) in out.iter_mut().zip(mu).zip(sigma).zip(z) {
                *x = sign(mu, s * z);
            }
        }
    }
}

/// The candidates of one streamed generation as plain data: μ and σ (f32), the noise
/// stream (key and generation) and the number of candidates. Any candidate is a pure
/// function of these; [`fill`](StreamedCandidates::fill) writes the same numbers as the
/// materialised population, widened to f64.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StreamedWire")]
pub struct StreamedCandidates {
    mu: Vec<f32>,
    sigma: Vec<f32>,
    stream: NoiseStream,
    len: usize,
    /// The shared table with table noise: written as its key and size, rebuilt when read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    table: Option<NoiseTable>,
    /// The table offsets of the pairs (derived from `stream` and the table).
    #[serde(skip)]
    offsets: Vec<usize>,
}

/// The serde form of [`StreamedCandidates`], checked when read back.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StreamedWire {
    mu: Vec<f32>,
    sigma: Vec<f32>,
    stream: NoiseStream,
    len: usize,
    #[serde(default)]
    table: Option<NoiseTable>,
}

impl TryFrom<StreamedWire> for StreamedCandidates {
    type Error = String;

    fn try_from(w: StreamedWire) -> std::result::Result<Self, String> {
        if w.mu.len() != w.sigma.len() || w.mu.is_empty() {
            return Err("streamed: mu and sigma must be non-empty and of one length".into());
        }
        if !w.len.is_multiple_of(2) || w.len / 2 > u32::MAX as usize {
            return Err(format!("streamed: len must be even (pairs), got {}", w.len));
        }
        let pairs = w.len / 2;
        let offsets = match &w.table {
            Some(t) => {
                let dim = w.mu.len();
                table::check_size(t.len(), dim, pairs).map_err(|e| format!("streamed: {e}"))?;
                t.offsets(&w.stream, dim, pairs).collect()
            }
            None => Vec::new(),
        };
        Ok(StreamedCandidates {
            mu: w.mu,
            sigma: w.sigma,
            stream: w.stream,
            len: w.len,
            table: w.table,
            offsets,
        })
    }
}

impl StreamedCandidates {
    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Length of each candidate.
    pub fn dim(&self) -> usize {
        self.mu.len()
    }

    /// Writes candidate `index` to `out` (f64, of length [`dim`](StreamedCandidates::dim)).
    ///
    /// # Panics
    /// If `index ≥ len()` or `out.len() != dim()`.
    pub fn fill(&self, index: usize, out: &mut [f64]) {
        assert!(index < self.len, "candidate {index} of {}", self.len);
        assert_eq!(out.len(), self.dim(), "candidate buffer length");
        let source = Source::new(self.table.as_ref(), &self.offsets, self.stream);
        let mut buf = [0f32; CHUNK];
        for (c, out) in out.chunks_mut(CHUNK).enumerate() {
            let r = c * CHUNK..c * CHUNK + out.len();
            let part = &mut buf[..out.len()];
            let (mu, sigma) = (&self.mu[r.clone()], &self.sigma[r.clone()]);
            fill_candidate(&source, mu, sigma, index, r.start, part);
            for (o, &x) in out.iter_mut().zip(part.iter()) {
                *o = f64::from(x);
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
        let (mu, sigma) = (&self.engine.mu, &self.engine.sigma);
        for (c, (p, m)) in plus
            .chunks_mut(CHUNK)
            .zip(minus.chunks_mut(CHUNK))
            .enumerate()
        {
            let r = c * CHUNK..c * CHUNK + p.len();
            write_pair(
                &self.source,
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
