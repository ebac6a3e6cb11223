//! # PGPE: Parameter-exploring Policy Gradients (Algorithm 1 of the paper)
//!
//! The controller parameters are drawn from a diagonal Gaussian θ ~ N(μ, diag σ²); each
//! sample is evaluated with one deterministic episode, and μ, σ follow the likelihood
//! gradient (Eq. 9–10) with Williams' step sizes α·σ².
//!
//! **Without symmetric sampling** (Algorithm 1, left; Eq. 11), N samples θₙ = μ + εₙ:
//!
//! ```text
//! Δμᵢ = α_μ Σₙ fₙ εₙᵢ,   Δσᵢ = α_σ Σₙ fₙ (εₙᵢ² − σᵢ²)/σᵢ,   fₙ = (rₙ − b)/(m − b)
//! ```
//!
//! **With symmetric sampling** (Algorithm 1, right; Eq. 13–15), N/2 pairs θ± = μ ± εₖ:
//!
//! ```text
//! Δμᵢ = α_μ Σₖ εₖᵢ (rₖ⁺ − rₖ⁻)/(2m − rₖ⁺ − rₖ⁻)
//! Δσᵢ = α_σ Σₖ (r̄ₖ − b)/(m − b) · (εₖᵢ² − σᵢ²)/σᵢ,     r̄ₖ = (rₖ⁺ + rₖ⁻)/2
//! ```
//!
//! m is the best single return seen so far, including the current batch (Eq. 15,
//! [`Shaping::Adaptive`]); [`Normalization::KnownMax`] divides by the known
//! maximum return instead (Table 1, version 4) and [`Normalization::None`] uses the
//! plain Eqs. 11, 13, 14. The baseline is the moving average b ← 0.9·b + 0.1·r̄ over
//! batches (r̄ = mean return of the batch), computed after the batch's signals.
//!
//! Details the paper leaves open follow the authors' code (PyBrain `pgpe.py`), each a
//! named field: the first batch only seeds b (no parameter change); the divisions are
//! guarded (r⁺ = r⁻ ⇒ f_μ = 0, m = b ⇒ f = 0); σ follows only positive signals
//! ([`SigmaUpdate::PositiveOnly`]; [`SigmaUpdate::Always`] is the literal Eq. 14/15);
//! σ is kept above `sigma_min`, which the literal variant needs (σ can otherwise reach 0
//! or below). Defaults: α_μ = 0.2, α_σ = 0.1, σ_init = 2.0 (paper §3, "in all tasks").
//!
//! **Every later device is a field of the same strategy** ([`PgpeConfig`], see
//! [`config`] for the presets `paper`, `pybrain` and `clipup`): super-symmetric sampling
//! ([`supersym`]); fitness shaping by centred ranks, z-scores or NES
//! utilities ([`shaping`](crate::strategy::shaping)); the batch-mean and the optimal baseline;
//! ClipUp and Adam for μ, their steps in units of σ (`step_scale = "sigma"`: α and v_max
//! times mean(σ)/σ_init), L2 weight decay ([`kernels`](crate::strategy::kernels)); the multiplicative σ rule and σ
//! bounds; IW-PGPE sample reuse ([`reuse`](crate::strategy::reuse)); f64 or f32 numbers and
//! normals from the caller's generator or from counters ([`crate::fast`]). The order of one
//! update is in `update.rs`. The defaults run exactly the arithmetic above.
//!
//! Candidate order of [`Strategy::ask`]:
//!
//! ```text
//! symmetric:        [ μ+ε₁, μ−ε₁, μ+ε₂, μ−ε₂, … ]            (samples/2 pairs)
//! plain:            [ μ+ε₁, μ+ε₂, … ]                        (samples)
//! super-symmetric:  [ μ+ε₁, μ−ε₁, μ+ε₁*, μ−ε₁*, μ+ε₂, … ]    (samples/4 quadruples)
//! ```
//!
//! With `noise = "counter"` each generation draws one 64-bit key from the caller's
//! generator, and zₖᵢ is the Philox normal of (key, generation, direction k, coordinate i)
//! ([`NoiseStream`]), in f64 as in f32: a candidate is then a pure function of (μ, σ, key,
//! generation, index).
//! With `noise = "table"` (f32 only) zₖ is a slice of one shared table of normals drawn
//! from the first generation's key, at an offset keyed by (key, generation, k)
//! ([`crate::fast::table`]).
//!
//! ## References
//! 1. F. Sehnke, C. Osendorfer, T. Rückstieß, A. Graves, J. Peters, J. Schmidhuber,
//!    "Parameter-exploring policy gradients", Neural Networks 23(4):551–559, 2010.
//! 2. R. J. Williams, "Simple statistical gradient-following algorithms for
//!    connectionist reinforcement learning", Machine Learning 8:229–256, 1992.
//! 3. PyBrain, `pybrain/optimization/finitedifference/pgpe.py` (the authors' code).

pub mod config;
mod update;

use serde::{Deserialize, Serialize};

pub use config::{
    Baseline, Noise, Numbers, Optimizer, PgpeConfig, PopulationMode, Preset, Reduction, Sampling,
    Shaping, SigmaUpdate, StepScale,
};
pub(crate) use update::LikelihoodUpdate;

use super::kernels::Scale;
use super::{Population, Strategy, StrategyStats, check_returns, supersym};
use crate::fast::noise::{CHUNK, NoiseStream};
use crate::fast::{Candidates, CenterStep, Engine, EngineNoise, EngineSettings, SigmaStep};
use crate::rng::standard_normal;
use crate::{Error, Result};

/// The return normalisation of the strategies that learn with PGPE's likelihood gradient
/// (SPSA's likelihood variants): Eq. 15, Table 1 version 4, or none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalization {
    /// Eq. 15 with m = the best return seen so far (default).
    #[default]
    Adaptive,
    /// Divide by the environment's known maximum return r_max (Table 1, version 4).
    KnownMax,
    /// No normalisation (Eqs. 11, 13, 14 as printed).
    None,
}

impl From<Normalization> for Shaping {
    fn from(n: Normalization) -> Self {
        match n {
            Normalization::Adaptive => Shaping::Adaptive,
            Normalization::KnownMax => Shaping::KnownMax,
            Normalization::None => Shaping::None,
        }
    }
}

/// PGPE state: the search distribution N(μ, diag σ²), the perturbations of the last ask
/// and the update's state (b, m, the optimiser).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Pgpe {
    config: PgpeConfig,
    mu: Vec<f64>,
    sigma: Vec<f64>,
    /// The perturbations of the last ask: one row of length P per sample or pair, two
    /// (ε, ε*) per super-symmetric quadruple.
    eps: Vec<f64>,
    /// f32 scratch of the counter-based normals.
    normals: Vec<f32>,
    /// Candidates of the last ask not yet told.
    pending: Option<usize>,
    /// Updates told so far: with counter noise the stream of a generation is
    /// (key, generation), as in the f32 engine.
    generation: u64,
    /// b, m and the update of Algorithm 1.
    learner: LikelihoodUpdate,
    /// The f32 engine with `numbers = "f32"` (μ and σ above then mirror its values).
    fast: Option<Box<F32>>,
}

/// The state of `numbers = "f32"`: the counter-noise engine, its f32 population and the
/// per-pair coefficients handed to it.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct F32 {
    engine: Engine,
    /// The f32 candidates of the last [`Strategy::ask`].
    pop: Vec<f32>,
    /// How the last generation was asked (what `tell` reads the pairs from).
    asked: Asked,
    coef_mu: Vec<f32>,
    coef_sigma: Vec<f32>,
}

/// How the f32 engine's last generation was asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
enum Asked {
    /// Into the strategy's own f32 matrix ([`Strategy::ask`]).
    Own,
    /// Into the caller's matrix ([`Pgpe::ask_f32`]) or streamed ([`Pgpe::ask_streamed`]):
    /// `tell` regenerates the pairs, or reads them with [`Pgpe::tell_f32`].
    Outside,
}

impl Pgpe {
    /// PGPE starting at μ = `init`, σ = σ_init (or `search_radius`/√P). `max_return` is
    /// required (and must be > 0) for [`Shaping::KnownMax`]; errors name the field.
    pub fn new(config: PgpeConfig, init: Vec<f64>, max_return: Option<f64>) -> Result<Self> {
        config.validate()?;
        let scale = scale_for(config.shaping, max_return, "shaping")?;
        let dim = init.len();
        // one row of ε per pair or sample, two (ε, ε*) per quadruple
        let rows = match config.sampling {
            Sampling::Plain => config.samples,
            Sampling::Symmetric | Sampling::SuperSymmetric => config.samples / 2,
        };
        let sigma_init = config.sigma_init_for(dim);
        if config.sigma_min > sigma_init {
            return Err(Error::invalid(
                "sigma_min",
                format!("must not exceed the initial σ = {sigma_init}"),
            ));
        }
        let fast = match config.numbers {
            Numbers::F64 => None,
            Numbers::F32 => Some(Box::new(F32::new(&config, &init, sigma_init)?)),
        };
        let mut pgpe = Pgpe {
            sigma: vec![sigma_init; dim],
            eps: if fast.is_some() {
                Vec::new()
            } else {
                vec![0.0; rows * dim]
            },
            normals: Vec::new(),
            learner: LikelihoodUpdate::new(dim, scale, true),
            mu: init,
            pending: None,
            generation: 0,
            fast,
            config,
        };
        pgpe.mirror_f32();
        Ok(pgpe)
    }

    /// With `numbers = "f32"`: copies the engine's μ and σ into the f64 views.
    fn mirror_f32(&mut self) {
        if let Some(f) = &self.fast {
            for (m, &x) in self.mu.iter_mut().zip(f.engine.center()) {
                *m = f64::from(x);
            }
            for (s, &x) in self.sigma.iter_mut().zip(f.engine.sigma()) {
                *s = f64::from(x);
            }
        }
    }

    /// The f32 engine, or an error naming `numbers`.
    fn engine(&mut self) -> Result<&mut F32> {
        self.fast.as_deref_mut().ok_or_else(needs_f32)
    }

    /// `numbers = "f32"`, materialised: writes the generation's candidates to the caller's
    /// row-major `popsize × dim` f32 matrix (pairs μ + εₖ, μ − εₖ), the noise keyed by one
    /// draw of `rng`. Learn with [`tell_f32`](Pgpe::tell_f32) (reads the pairs back) or
    /// [`Strategy::tell`] (regenerates them; the same bits).
    pub fn ask_f32(&mut self, rng: &mut dyn rand::Rng, pop: &mut [f32]) -> Result<()> {
        let key = rng.next_u64();
        let f = self.engine()?;
        f.engine.ask(key, pop)?;
        f.asked = Asked::Outside;
        self.pending = Some(self.config.samples);
        Ok(())
    }

    /// `numbers = "f32"`, streamed: starts the generation and returns its candidates as a
    /// generator (memory O(dim); any candidate or pair on demand, from any thread). Learn
    /// with [`Strategy::tell`].
    pub fn ask_streamed(&mut self, rng: &mut dyn rand::Rng) -> Result<Candidates<'_>> {
        let key = rng.next_u64();
        self.pending = Some(self.config.samples);
        let f = self.engine()?;
        f.asked = Asked::Outside;
        Ok(f.engine.ask_streamed(key))
    }

    /// `numbers = "f32"`: [`Strategy::tell`] reading the pairs from `pop`, the unmodified
    /// matrix of the last [`ask_f32`](Pgpe::ask_f32).
    pub fn tell_f32(&mut self, pop: &[f32], returns: &[f64]) -> Result<()> {
        self.tell_engine(Some(pop), returns)
    }

    /// The f32 update: the coefficients in f64, the O(P·N) work in the engine.
    fn tell_engine(&mut self, outside: Option<&[f32]>, returns: &[f64]) -> Result<()> {
        check_returns(self.pending, returns)?;
        let config = &self.config;
        let Some(f) = self.fast.as_deref_mut() else {
            return Err(needs_f32());
        };
        let stepped = self.learner.coefficients(config, None, returns, &[]);
        if stepped {
            f.coef_mu.clear();
            f.coef_sigma.clear();
            for c in self.learner.coefs() {
                f.coef_mu.push(c.mu as f32);
                f.coef_sigma.push(c.sigma.unwrap_or(0.0) as f32);
            }
        } else {
            // The first batch only seeded the baseline: a step of zero.
            f.coef_mu.iter_mut().for_each(|c| *c = 0.0);
            f.coef_sigma.iter_mut().for_each(|c| *c = 0.0);
        }
        let pop = match (outside, f.asked) {
            (Some(pop), _) => Some(pop),
            (None, Asked::Own) => Some(&f.pop[..]),
            (None, Asked::Outside) => None,
        };
        f.engine.tell(pop, &f.coef_mu, &f.coef_sigma)?;
        self.pending = None;
        self.mirror_f32();
        Ok(())
    }

    /// The standard deviations σ.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// The settings.
    pub fn config(&self) -> &PgpeConfig {
        &self.config
    }
}

/// The error of an f32 call on an f64 strategy.
fn needs_f32() -> Error {
    Error::invalid("numbers", "this call needs numbers = \"f32\"")
}

/// The return scaling of a [`Shaping`] (the rank-type shapings scale nothing);
/// `max_return` is the environment's known maximum return, required (and > 0) for
/// [`Shaping::KnownMax`]; errors name `field`.
pub(crate) fn scale_for(shaping: Shaping, max_return: Option<f64>, field: &str) -> Result<Scale> {
    Ok(match shaping {
        Shaping::Adaptive => Scale::Adaptive,
        Shaping::None | Shaping::CentredRanks | Shaping::ZScore | Shaping::NesUtilities => {
            Scale::None
        }
        Shaping::KnownMax => match max_return {
            Some(r) if r.is_finite() && r > 0.0 => Scale::KnownMax(r),
            Some(r) => {
                return Err(Error::invalid(
                    field,
                    format!("known_max needs a maximum return > 0, the environment reports {r}"),
                ));
            }
            None => {
                return Err(Error::invalid(
                    field,
                    "known_max needs an environment with a known maximum return",
                ));
            }
        },
    })
}

/// Draws the perturbations εₖ = σ ⊙ zₖ, z ~ N(0, I), one row of `eps` per sample (or
/// pair), and writes the candidates to `pop` in PGPE's order (μ+ε₁, μ−ε₁, … with
/// symmetric sampling, μ+ε₁, μ+ε₂, … without). Shared with SPSA's Gaussian variants
/// and ES Gradient, so that their draws are PGPE's draws.
pub(crate) fn ask_gaussian(
    rng: &mut dyn rand::Rng,
    mu: &[f64],
    sigma: &[f64],
    symmetric: bool,
    eps: &mut [f64],
    pop: &mut Population,
) {
    let dim = mu.len();
    let directions = eps.len().checked_div(dim).unwrap_or(0);
    pop.resize(
        if symmetric {
            2 * directions
        } else {
            directions
        },
        dim,
    );
    for (k, eps) in eps.chunks_exact_mut(dim.max(1)).enumerate() {
        for (e, s) in eps.iter_mut().zip(sigma) {
            *e = s * standard_normal(rng);
        }
        if symmetric {
            plus(pop.row_mut(2 * k), mu, eps);
            minus(pop.row_mut(2 * k + 1), mu, eps);
        } else {
            plus(pop.row_mut(k), mu, eps);
        }
    }
}

/// Fills `out` with the counter-based normals zₖᵢ of direction `k` (f32, widened), using
/// `scratch` as the f32 buffer.
fn counter_normals(stream: &NoiseStream, k: usize, scratch: &mut Vec<f32>, out: &mut [f64]) {
    scratch.resize(out.len(), 0.0);
    for (c, part) in scratch.chunks_mut(CHUNK).enumerate() {
        stream.fill(k as u32, c * CHUNK, part);
    }
    for (o, &z) in out.iter_mut().zip(scratch.iter()) {
        *o = f64::from(z);
    }
}

/// Writes ε = σ ⊙ z to `eps`.
fn scaled(eps: &mut [f64], sigma: &[f64], z: &[f64]) {
    for ((e, s), z) in eps.iter_mut().zip(sigma).zip(z) {
        *e = s * z;
    }
}

/// Writes μ + ε to `row`.
fn plus(row: &mut [f64], mu: &[f64], eps: &[f64]) {
    for ((p, m), e) in row.iter_mut().zip(mu).zip(eps) {
        *p = m + e;
    }
}

/// Writes μ − ε to `row`.
fn minus(row: &mut [f64], mu: &[f64], eps: &[f64]) {
    for ((p, m), e) in row.iter_mut().zip(mu).zip(eps) {
        *p = m - e;
    }
}

impl Pgpe {
    /// The ask of every sampling except the paper's stream draws: fills the rows of `eps`
    /// (normals from the caller's generator or from counters) and the candidates.
    fn ask_general(&mut self, rng: &mut dyn rand::Rng, pop: &mut Population) {
        let dim = self.mu.len();
        let stream = match self.config.noise {
            Noise::Counter => Some(NoiseStream::new(rng.next_u64(), self.generation)),
            // The table is f32 only (refused by the validation).
            Noise::Stream | Noise::Table => None,
        };
        let group = self.config.group();
        pop.resize(self.config.samples, dim);
        let (mu, sigma) = (&self.mu, &self.sigma);
        let per_direction = if group == 4 { 2 } else { 1 };
        let mut z = vec![0.0; dim];
        for k in 0..self.config.samples / group {
            match &stream {
                Some(stream) => counter_normals(stream, k, &mut self.normals, &mut z),
                None => z.iter_mut().for_each(|z| *z = standard_normal(rng)),
            }
            let rows = &mut self.eps[per_direction * k * dim..][..per_direction * dim];
            let (e, e_star) = rows.split_at_mut(dim);
            match self.config.sampling {
                Sampling::Plain => {
                    scaled(e, sigma, &z);
                    plus(pop.row_mut(k), mu, e);
                }
                Sampling::Symmetric => {
                    scaled(e, sigma, &z);
                    plus(pop.row_mut(2 * k), mu, e);
                    minus(pop.row_mut(2 * k + 1), mu, e);
                }
                Sampling::SuperSymmetric => {
                    supersym::perturbations(sigma, &z, e, e_star);
                    let quad = &mut pop.as_mut_slice()[4 * k * dim..(4 * k + 4) * dim];
                    supersym::write_quad(mu, e, e_star, quad);
                }
            }
        }
    }
}

impl F32 {
    fn new(config: &PgpeConfig, init: &[f64], sigma_init: f64) -> Result<Self> {
        let center = match config.optimizer {
            Optimizer::Plain => CenterStep::Plain,
            Optimizer::ClipUp => CenterStep::ClipUp {
                learning_rate: config.learning_rate,
                max_speed: config.clipup_max_speed(),
                momentum: config.momentum,
            },
            Optimizer::Adam => CenterStep::Adam {
                learning_rate: config.learning_rate,
                beta1: config.adam_beta1,
                beta2: config.adam_beta2,
                epsilon: config.adam_epsilon,
            },
        };
        let settings = EngineSettings {
            center,
            // the plain step's decay is −α·λ·μ, as in f64 (ClipUp and Adam decay g by λμ)
            weight_decay: match config.optimizer {
                Optimizer::Plain => config.learning_rate * config.weight_decay,
                Optimizer::ClipUp | Optimizer::Adam => config.weight_decay,
            },
            sigma: match config.sigma_update {
                SigmaUpdate::Multiplicative => SigmaStep::Multiplicative,
                SigmaUpdate::PositiveOnly | SigmaUpdate::Always => SigmaStep::Additive,
            },
            sigma_min: config.sigma_min,
            sigma_max: config.sigma_max.unwrap_or(f64::INFINITY),
            sigma_max_change: config.sigma_max_change,
            noise: match config.noise {
                Noise::Table => EngineNoise::Table {
                    size: config.table_size_for(init.len()),
                },
                Noise::Stream | Noise::Counter => EngineNoise::Counter,
            },
        };
        let init: Vec<f32> = init.iter().map(|&x| x as f32).collect();
        let pairs = config.samples / 2;
        let engine = Engine::new(settings, &init, sigma_init as f32, pairs)?;
        Ok(F32 {
            pop: Vec::new(),
            asked: Asked::Own,
            coef_mu: vec![0.0; pairs],
            coef_sigma: vec![0.0; pairs],
            engine,
        })
    }
}

impl Strategy for Pgpe {
    fn save(&self) -> super::SavedStrategy {
        super::SavedStrategy::Pgpe(self.clone())
    }
    fn name(&self) -> &'static str {
        "pgpe"
    }

    fn dim(&self) -> usize {
        self.mu.len()
    }

    fn popsize(&self) -> usize {
        self.config.samples
    }

    fn ask(&mut self, rng: &mut dyn rand::Rng, pop: &mut Population) {
        if let Some(f) = self.fast.as_deref_mut() {
            let key = rng.next_u64();
            let dim = self.mu.len();
            self.pending = Some(self.config.samples);
            if self.config.population == PopulationMode::Streamed {
                pop.set_streamed(f.engine.ask_streamed(key).to_owned());
                f.asked = Asked::Outside;
                return;
            }
            f.pop.resize(self.config.samples * dim, 0.0);
            f.engine
                .ask(key, &mut f.pop)
                .expect("the population is sized for the engine");
            f.asked = Asked::Own;
            pop.resize(self.config.samples, dim);
            for (p, &x) in pop.as_mut_slice().iter_mut().zip(&f.pop) {
                *p = f64::from(x);
            }
            return;
        }
        let c = &self.config;
        if c.noise == Noise::Stream && c.sampling != Sampling::SuperSymmetric {
            let symmetric = c.sampling == Sampling::Symmetric;
            ask_gaussian(rng, &self.mu, &self.sigma, symmetric, &mut self.eps, pop);
        } else {
            self.ask_general(rng, pop);
        }
        self.pending = Some(self.config.samples);
    }

    fn tell(&mut self, returns: &[f64]) -> Result<()> {
        if self.fast.is_some() {
            return self.tell_engine(None, returns);
        }
        check_returns(self.pending, returns)?;
        self.pending = None;
        self.generation += 1;
        let (mu, sigma) = (&mut self.mu, &mut self.sigma);
        self.learner
            .tell(&self.config, &self.eps, returns, mu, sigma);
        Ok(())
    }

    fn center(&self) -> &[f64] {
        &self.mu
    }

    fn stats(&self) -> StrategyStats {
        StrategyStats {
            mean_sigma: Some(self.sigma.iter().sum::<f64>() / self.sigma.len().max(1) as f64),
            baseline: self.learner.baseline(),
            best: self.learner.best(),
            ess: self.learner.ess(),
        }
    }
}
