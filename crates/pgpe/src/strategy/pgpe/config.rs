//! # The settings of the one PGPE: every device a field, `Default` the paper
//!
//! [`PgpeConfig`] selects each device of [`Pgpe`](super::Pgpe) with a plain enum or number.
//! `Default` is the paper's configuration (α_μ = 0.2, α_σ = 0.1, σ_init = 2.0, one symmetric
//! pair per update, Eq. 15, the authors' moving-average baseline and positive-only σ rule).
//! Three [`Preset`]s can be named in one word and overridden field by field
//! (`strategy = { kind = "pgpe", preset = "clipup", max_speed = 0.3 }`):
//!
//! | preset | what |
//! |---|---|
//! | `paper` | the defaults: Algorithm 1 with Eq. 15, details the paper leaves open as the authors' code |
//! | `pybrain` | the authors' code as it runs today (PyBrain `pgpe.py`): as `paper`, but no σ floor |
//! | `clipup` | the EvoTorch / pgpelib recipe: 10 symmetric pairs, centred ranks, batch-mean baseline, per-pair means, ClipUp (α = 0.075, v_max = 2α = 0.15, momentum 0.9), σ from a search radius 15·v_max = 2.25 (σ_init = radius/√P), σ changes ≤ 20 % per step |
//!
//! A preset is applied when the settings are read; what is written back (`experiment.json`,
//! `pgpe list`) is the resolved field values. The older spellings `symmetric = true|false`,
//! `normalization` and `min_sigma` are still read.

use serde::{Deserialize, Serialize};

use crate::error::{check_non_negative, check_positive, check_range};
use crate::fast::table::{self, MAX_TABLE_SIZE};
use crate::strategy::MAX_POPSIZE;
use crate::{Error, Result};

/// How candidates are drawn around μ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Symmetric pairs θ± = μ ± ε (Eq. 12–15; default).
    #[default]
    Symmetric,
    /// Independent samples θ = μ + ε (Algorithm 1, left; Eq. 11).
    Plain,
    /// Super-symmetric quadruples μ ± ε, μ ± ε* (Sehnke 2013), σ updated baseline-free.
    SuperSymmetric,
}

/// How a batch of returns becomes the signals of the update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shaping {
    /// Eq. 15 with m = the best return seen so far (default).
    #[default]
    Adaptive,
    /// Divide by the environment's known maximum return r_max (Table 1, version 4).
    KnownMax,
    /// The returns as they are (Eqs. 11, 13, 14 as printed).
    None,
    /// Centred ranks in [−½, ½] (Salimans et al. 2017).
    CentredRanks,
    /// (r − mean)/std of the batch.
    ZScore,
    /// NES utilities (Wierstra et al. 2014), summing to 0.
    NesUtilities,
}

impl Shaping {
    /// Whether the returns are replaced by utilities of the batch (ranks, z-scores, NES
    /// utilities) rather than scaled as in the paper.
    pub fn is_utility(self) -> bool {
        matches!(
            self,
            Shaping::CentredRanks | Shaping::ZScore | Shaping::NesUtilities
        )
    }
}

/// The baseline b of the σ step (and of the μ step without symmetric sampling).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// b ← decay·b + (1 − decay)·r̄ after each batch; the first batch only seeds b (the
    /// authors' code; default).
    #[default]
    MovingAverage,
    /// The mean of the current batch.
    BatchMean,
    /// The variance-minimising baseline of Zhao et al. (2011) on the current batch.
    Optimal,
}

/// Whether a step sums or averages over the batch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reduction {
    /// Σ over the samples (or pairs), as Algorithm 1 (default).
    #[default]
    Sum,
    /// The mean over the samples (or pairs), as pgpelib and EvoTorch.
    Mean,
}

/// The optimiser that turns the μ gradient into a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Optimizer {
    /// μ ← μ + α·g, the paper's σ²-scaled step as printed (default).
    #[default]
    Plain,
    /// ClipUp (Toklu et al. 2020): v ← m·v + α·g/‖g‖, ‖v‖ ≤ v_max, μ ← μ + v.
    #[serde(rename = "clipup")]
    ClipUp,
    /// Adam (Kingma & Ba 2015) on the ascent direction, bias-corrected.
    Adam,
}

/// What ClipUp's and Adam's step sizes (α, v_max) are measured in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepScale {
    /// Distances in parameter space, as ClipUp and Adam are published (default): the
    /// centre never moves less than about α per step, so it settles only to within
    /// about α of an optimum.
    #[default]
    Absolute,
    /// Multiples of the search distribution's width: α and v_max are multiplied by
    /// mean(σ)/σ_init before each step, so the steps shrink as σ does and the centre
    /// can settle to any precision (the plain step is σ-relative already: Δμ ∝ ε).
    Sigma,
}

impl StepScale {
    /// True for the default (not written to files, so older files keep their bytes).
    pub fn is_absolute(&self) -> bool {
        *self == StepScale::Absolute
    }
}

/// How σ is updated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SigmaUpdate {
    /// The additive step of Eq. 14/15, only when the sample's (or pair's) baseline signal is
    /// positive, as the authors' code does (default).
    #[default]
    PositiveOnly,
    /// The additive step always, as Eq. 14/15 are printed.
    Always,
    /// The multiplicative (log-σ, SNES-style) step σ ← σ·exp(½ Σ c·(z² − 1)), z = ε/σ.
    Multiplicative,
}

/// The arithmetic of the search distribution and the candidates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Numbers {
    /// f64 everywhere (default).
    #[default]
    F64,
    /// μ, σ and the candidates in f32 (the peers' dtype: half the memory traffic); needs
    /// `noise = "counter"` or `"table"`.
    F32,
}

/// Where the normals of the perturbations come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Noise {
    /// The caller's seeded generator, one draw per coordinate (default).
    #[default]
    Stream,
    /// Philox4x32-10 counters keyed by one draw of the caller's generator per generation:
    /// every normal is a pure function of (key, pair, coordinate), so a candidate can be
    /// regenerated anywhere from a few numbers.
    Counter,
    /// Slices of one shared table of `table_size` normals (OpenAI-ES), drawn with the
    /// counter sampler from the key of the first generation; each pair reads the table at
    /// an offset keyed by the generation's draw (see [`crate::fast::table`]: a memory read
    /// per coordinate instead of a normal, the candidates of a generation overlapping in
    /// about K·N/T of their entries). Needs `numbers = "f32"`.
    Table,
}

/// How the candidates of `numbers = "f32"` reach the evaluator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PopulationMode {
    /// A popsize × dim matrix (default).
    #[default]
    Materialised,
    /// A generator (μ, σ, the noise key): each evaluator writes the candidate it plays,
    /// memory O(dim) per worker; the update regenerates the pairs.
    Streamed,
}

/// A named starting point for the settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The paper (the defaults).
    #[default]
    Paper,
    /// The authors' PyBrain code as it runs today.
    #[serde(rename = "pybrain")]
    PyBrain,
    /// The EvoTorch / pgpelib recipe with ClipUp.
    #[serde(rename = "clipup")]
    ClipUp,
}

impl Preset {
    /// Every preset, in the order `pgpe list` shows them.
    pub const ALL: [Preset; 3] = [Preset::Paper, Preset::PyBrain, Preset::ClipUp];

    /// The preset's name as spelled in files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::PyBrain => "pybrain",
            Preset::ClipUp => "clipup",
        }
    }

    /// The preset's settings.
    pub fn config(self) -> PgpeConfig {
        match self {
            Preset::Paper => PgpeConfig::default(),
            Preset::PyBrain => PgpeConfig {
                sigma_min: 0.0,
                ..PgpeConfig::default()
            },
            Preset::ClipUp => PgpeConfig {
                learning_rate: 0.075,
                sigma_learning_rate: 0.1,
                search_radius: Some(2.25),
                samples: 20,
                shaping: Shaping::CentredRanks,
                baseline: Baseline::BatchMean,
                reduction: Reduction::Mean,
                optimizer: Optimizer::ClipUp,
                sigma_update: SigmaUpdate::Always,
                sigma_max_change: Some(0.2),
                ..PgpeConfig::default()
            },
        }
    }
}

/// Settings of [`Pgpe`](super::Pgpe). `Default` is the paper's configuration; see the
/// module doc for the presets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Wire")]
pub struct PgpeConfig {
    /// α_μ, step size of the mean: the plain step's α, ClipUp's α, Adam's step size
    /// (default: 0.2).
    pub learning_rate: f64,
    /// α_σ, step size of the standard deviations (default: 0.1).
    pub sigma_learning_rate: f64,
    /// σ_init, the initial standard deviation of every parameter (default: 2.0).
    pub sigma_init: f64,
    /// A search radius ‖σ_init‖ instead of `sigma_init`: σ_init = radius/√P for P
    /// parameters, as ClipUp's recipe (default: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub search_radius: Option<f64>,
    /// How candidates are drawn (default: symmetric).
    pub sampling: Sampling,
    /// Episodes per update N: even with symmetric sampling (N/2 pairs), a multiple of 4
    /// with super-symmetric sampling (default: 2, one pair).
    pub samples: usize,
    /// How returns become signals (default: adaptive, Eq. 15).
    pub shaping: Shaping,
    /// The baseline (default: moving_average).
    pub baseline: Baseline,
    /// Decay of the moving-average baseline, b ← decay·b + (1 − decay)·r̄ (default: 0.9).
    pub baseline_decay: f64,
    /// Sum or mean over the batch (default: sum, Algorithm 1).
    pub reduction: Reduction,
    /// The optimiser of μ (default: plain).
    pub optimizer: Optimizer,
    /// ClipUp's maximum speed v_max (default: 2·`learning_rate`, as pgpelib and EvoTorch).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    /// ClipUp's heavy-ball momentum (default: 0.9).
    pub momentum: f64,
    /// What ClipUp's and Adam's α and v_max are measured in (default: absolute).
    #[serde(skip_serializing_if = "StepScale::is_absolute")]
    pub step_scale: StepScale,
    /// Adam's β₁ (default: 0.9).
    pub adam_beta1: f64,
    /// Adam's β₂ (default: 0.999).
    pub adam_beta2: f64,
    /// Adam's ϵ (default: 1e-8).
    pub adam_epsilon: f64,
    /// L2 weight decay λ: the μ gradient becomes g − λ·μ (default: 0, off).
    pub weight_decay: f64,
    /// The σ rule (default: positive_only, the authors' code).
    pub sigma_update: SigmaUpdate,
    /// Floor of every σᵢ after each update (default: 1e-6).
    pub sigma_min: f64,
    /// Ceiling of every σᵢ after each update (default: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_max: Option<f64>,
    /// Largest relative change of each σᵢ per update, σ' ∈ [(1 − c)σ, (1 + c)σ] (default:
    /// none; the peers use 0.2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_max_change: Option<f64>,
    /// IW-PGPE: generations whose samples each update reuses, the current one included
    /// (default: 1, no reuse).
    pub reuse_window: usize,
    /// Flattening ν ∈ [0, 1] of the importance weights, w ← wᵛ (default: 1, plain weights).
    pub reuse_power: f64,
    /// Truncation of the importance weights, w ← min(w, max) (default: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reuse_max_weight: Option<f64>,
    /// f64 or f32 (default: f64).
    pub numbers: Numbers,
    /// The source of the normals (default: stream, the caller's generator).
    pub noise: Noise,
    /// Normals in the shared table of `noise = "table"` (default: 64·K·N rounded up to a
    /// power of two within [2²⁰, 2²⁵], see [`table::default_size`]; at least
    /// dim − 1 + 1024·pairs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub table_size: Option<usize>,
    /// Materialised or streamed candidates (default: materialised; streamed needs
    /// `numbers = "f32"`).
    pub population: PopulationMode,
}

impl Default for PgpeConfig {
    fn default() -> Self {
        PgpeConfig {
            learning_rate: 0.2,
            sigma_learning_rate: 0.1,
            sigma_init: 2.0,
            search_radius: None,
            sampling: Sampling::Symmetric,
            samples: 2,
            shaping: Shaping::Adaptive,
            baseline: Baseline::MovingAverage,
            baseline_decay: 0.9,
            reduction: Reduction::Sum,
            optimizer: Optimizer::Plain,
            max_speed: None,
            momentum: 0.9,
            step_scale: StepScale::Absolute,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_epsilon: 1e-8,
            weight_decay: 0.0,
            sigma_update: SigmaUpdate::PositiveOnly,
            sigma_min: 1e-6,
            sigma_max: None,
            sigma_max_change: None,
            reuse_window: 1,
            reuse_power: 1.0,
            reuse_max_weight: None,
            numbers: Numbers::F64,
            noise: Noise::Stream,
            table_size: None,
            population: PopulationMode::Materialised,
        }
    }
}

/// The largest `reuse_window`.
pub const MAX_REUSE_WINDOW: usize = 1000;

impl PgpeConfig {
    /// Whether the pairs are symmetric (symmetric or super-symmetric sampling).
    pub fn symmetric(&self) -> bool {
        self.sampling != Sampling::Plain
    }

    /// Candidates drawn from one perturbation ε: 2 for a pair, 4 for a super-symmetric
    /// quadruple (μ ± ε, μ ± ε*), 1 without symmetry.
    pub fn group(&self) -> usize {
        match self.sampling {
            Sampling::Symmetric => 2,
            Sampling::Plain => 1,
            Sampling::SuperSymmetric => 4,
        }
    }

    /// ClipUp's v_max: `max_speed`, or 2·`learning_rate`.
    pub fn clipup_max_speed(&self) -> f64 {
        self.max_speed.unwrap_or(2.0 * self.learning_rate)
    }

    /// The size of the shared table of `noise = "table"` for `dim` parameters:
    /// `table_size` or [`table::default_size`].
    pub fn table_size_for(&self, dim: usize) -> usize {
        self.table_size
            .unwrap_or_else(|| table::default_size(dim.max(1), self.samples / 2))
    }

    /// σ_init for `dim` parameters: `search_radius`/√dim, or `sigma_init`.
    pub fn sigma_init_for(&self, dim: usize) -> f64 {
        match self.search_radius {
            Some(r) => r / (dim.max(1) as f64).sqrt(),
            None => self.sigma_init,
        }
    }

    /// Checks every field and their combinations; errors name the field (`samples`).
    pub fn validate(&self) -> Result<()> {
        check_positive("learning_rate", self.learning_rate)?;
        check_positive("sigma_learning_rate", self.sigma_learning_rate)?;
        check_positive("sigma_init", self.sigma_init)?;
        if let Some(r) = self.search_radius {
            check_positive("search_radius", r)?;
        }
        check_non_negative("sigma_min", self.sigma_min)?;
        if self.search_radius.is_none() && self.sigma_min > self.sigma_init {
            return Err(Error::invalid(
                "sigma_min",
                format!("must not exceed sigma_init = {}", self.sigma_init),
            ));
        }
        if let Some(max) = self.sigma_max {
            check_positive("sigma_max", max)?;
            if self.sigma_min > max {
                return Err(Error::invalid(
                    "sigma_min",
                    format!("must not exceed sigma_max = {max}"),
                ));
            }
        }
        if let Some(c) = self.sigma_max_change
            && !(c > 0.0 && c < 1.0)
        {
            return Err(Error::invalid(
                "sigma_max_change",
                format!("must lie in (0, 1) (σ must stay positive), got {c}"),
            ));
        }
        if self.sigma_update == SigmaUpdate::PositiveOnly
            && self.sigma_min == 0.0
            && self.sigma_learning_rate >= 1.0
        {
            return Err(Error::invalid(
                "sigma_learning_rate",
                "must be < 1 with sigma_update = \"positive_only\" and no σ floor (σ could reach 0)",
            ));
        }
        check_range("baseline_decay", self.baseline_decay, 0.0, 1.0)?;
        if self.samples == 0 || self.samples > MAX_POPSIZE {
            return Err(Error::invalid(
                "samples",
                format!("must lie in [1, {MAX_POPSIZE}], got {}", self.samples),
            ));
        }
        let group = self.group();
        if !self.samples.is_multiple_of(group) {
            let what = match self.sampling {
                Sampling::SuperSymmetric => {
                    "a multiple of 4 with super-symmetric sampling (μ ± ε, μ ± ε*)"
                }
                _ => "even with symmetric sampling (pairs μ ± ε)",
            };
            return Err(Error::invalid(
                "samples",
                format!("must be {what}, got {}", self.samples),
            ));
        }
        if let Some(v) = self.max_speed {
            check_positive("max_speed", v)?;
        }
        check_range("momentum", self.momentum, 0.0, 1.0)?;
        if self.momentum >= 1.0 {
            return Err(Error::invalid("momentum", "must be < 1"));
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
        check_non_negative("weight_decay", self.weight_decay)?;
        if self.reuse_window == 0 || self.reuse_window > MAX_REUSE_WINDOW {
            return Err(Error::invalid(
                "reuse_window",
                format!(
                    "must lie in [1, {MAX_REUSE_WINDOW}] (1: no reuse), got {}",
                    self.reuse_window
                ),
            ));
        }
        check_range("reuse_power", self.reuse_power, 0.0, 1.0)?;
        if let Some(w) = self.reuse_max_weight
            && !(w.is_finite() && w >= 1.0)
        {
            return Err(Error::invalid(
                "reuse_max_weight",
                format!("must be finite and ≥ 1, got {w}"),
            ));
        }
        self.check_combinations()
    }

    /// The combinations of devices that do not go together.
    fn check_combinations(&self) -> Result<()> {
        if self.step_scale == StepScale::Sigma {
            if self.optimizer == Optimizer::Plain {
                return Err(Error::invalid(
                    "step_scale",
                    "sigma applies to optimizer = \"clipup\" or \"adam\" (the plain step is σ-relative already)",
                ));
            }
            if self.numbers == Numbers::F32 {
                return Err(Error::invalid(
                    "step_scale",
                    "sigma needs numbers = \"f64\"",
                ));
            }
        }
        if self.reuse_window > 1 && self.sampling != Sampling::Plain {
            return Err(Error::invalid(
                "reuse_window",
                "sample reuse (IW-PGPE) needs sampling = \"plain\": reused pairs are no longer symmetric about the current μ",
            ));
        }
        if self.reuse_window > 1 && self.numbers == Numbers::F32 {
            return Err(Error::invalid(
                "reuse_window",
                "sample reuse needs numbers = \"f64\"",
            ));
        }
        if self.population == PopulationMode::Streamed && self.numbers != Numbers::F32 {
            return Err(Error::invalid(
                "population",
                "streamed needs numbers = \"f32\" (the f32 engine regenerates its candidates)",
            ));
        }
        if let Some(size) = self.table_size {
            if self.noise != Noise::Table {
                return Err(Error::invalid(
                    "table_size",
                    "is only used with noise = \"table\"",
                ));
            }
            if size == 0 || size > MAX_TABLE_SIZE {
                return Err(Error::invalid(
                    "table_size",
                    format!("must lie in [1, 2³¹], got {size}"),
                ));
            }
        }
        if self.noise == Noise::Table && self.numbers != Numbers::F32 {
            return Err(Error::invalid("noise", "table needs numbers = \"f32\""));
        }
        if self.numbers == Numbers::F32 {
            if self.noise == Noise::Stream {
                return Err(Error::invalid(
                    "numbers",
                    "f32 needs noise = \"counter\" or \"table\" (the f32 engine regenerates its noise)",
                ));
            }
            if self.sampling != Sampling::Symmetric {
                return Err(Error::invalid(
                    "numbers",
                    "f32 needs sampling = \"symmetric\"",
                ));
            }
            if self.baseline == Baseline::Optimal {
                return Err(Error::invalid(
                    "baseline",
                    "optimal needs numbers = \"f64\"",
                ));
            }
        }
        Ok(())
    }
}

/// What a file may say: every field optional, a preset to start from, and the older
/// spellings.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Wire {
    preset: Option<Preset>,
    learning_rate: Option<f64>,
    sigma_learning_rate: Option<f64>,
    sigma_init: Option<f64>,
    search_radius: Option<f64>,
    sampling: Option<Sampling>,
    /// Older spelling of `sampling`: true = symmetric, false = plain.
    symmetric: Option<bool>,
    samples: Option<usize>,
    #[serde(alias = "normalization")]
    shaping: Option<Shaping>,
    baseline: Option<Baseline>,
    baseline_decay: Option<f64>,
    reduction: Option<Reduction>,
    optimizer: Option<Optimizer>,
    max_speed: Option<f64>,
    momentum: Option<f64>,
    step_scale: Option<StepScale>,
    adam_beta1: Option<f64>,
    adam_beta2: Option<f64>,
    adam_epsilon: Option<f64>,
    weight_decay: Option<f64>,
    sigma_update: Option<SigmaUpdate>,
    #[serde(alias = "min_sigma")]
    sigma_min: Option<f64>,
    sigma_max: Option<f64>,
    sigma_max_change: Option<f64>,
    reuse_window: Option<usize>,
    reuse_power: Option<f64>,
    reuse_max_weight: Option<f64>,
    numbers: Option<Numbers>,
    noise: Option<Noise>,
    table_size: Option<usize>,
    population: Option<PopulationMode>,
}

impl TryFrom<Wire> for PgpeConfig {
    type Error = String;

    fn try_from(w: Wire) -> std::result::Result<Self, String> {
        let mut c = w.preset.unwrap_or_default().config();
        let legacy = w.symmetric.map(|s| {
            if s {
                Sampling::Symmetric
            } else {
                Sampling::Plain
            }
        });
        match (w.sampling, legacy) {
            (Some(s), Some(l)) if s != l => {
                return Err(format!(
                    "symmetric = {} contradicts sampling = {:?}: give only `sampling`",
                    w.symmetric.unwrap_or_default(),
                    s
                ));
            }
            (s, l) => {
                if let Some(s) = s.or(l) {
                    c.sampling = s;
                }
            }
        }
        macro_rules! take {
            ($($field:ident),*) => { $( if let Some(v) = w.$field { c.$field = v; } )* };
        }
        macro_rules! take_opt {
            ($($field:ident),*) => { $( if let Some(v) = w.$field { c.$field = Some(v); } )* };
        }
        take!(
            learning_rate,
            sigma_learning_rate,
            sigma_init,
            samples,
            shaping,
            baseline,
            baseline_decay,
            reduction,
            optimizer,
            momentum,
            step_scale,
            adam_beta1,
            adam_beta2,
            adam_epsilon,
            weight_decay,
            sigma_update,
            sigma_min,
            reuse_window,
            reuse_power,
            numbers,
            noise,
            population
        );
        take_opt!(
            search_radius,
            max_speed,
            sigma_max,
            sigma_max_change,
            reuse_max_weight,
            table_size
        );
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> std::result::Result<PgpeConfig, String> {
        toml::from_str::<PgpeConfig>(s).map_err(|e| e.to_string())
    }

    #[test]
    fn step_scale_is_read_checked_and_not_written_by_default() {
        let c = parse("preset = \"clipup\"\nstep_scale = \"sigma\"").unwrap();
        assert_eq!(c.step_scale, StepScale::Sigma);
        c.validate().unwrap();
        assert!(
            toml::to_string(&c)
                .unwrap()
                .contains("step_scale = \"sigma\"")
        );
        assert!(
            !toml::to_string(&Preset::ClipUp.config())
                .unwrap()
                .contains("step_scale")
        );
        for bad in [
            "step_scale = \"sigma\"",
            "preset = \"clipup\"\nstep_scale = \"sigma\"\nnumbers = \"f32\"\nnoise = \"counter\"",
        ] {
            let err = parse(bad).unwrap().validate().unwrap_err().to_string();
            assert!(err.contains("step_scale"), "{bad}: {err}");
        }
    }

    #[test]
    fn empty_is_the_paper_and_round_trips() {
        assert_eq!(parse("").unwrap(), PgpeConfig::default());
        for preset in Preset::ALL {
            let c = preset.config();
            c.validate().unwrap();
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(serde_json::from_str::<PgpeConfig>(&json).unwrap(), c);
            let toml = toml::to_string(&c).unwrap();
            assert_eq!(parse(&toml).unwrap(), c, "{toml}");
        }
    }

    #[test]
    fn presets_are_overridden_field_by_field() {
        let c = parse("preset = \"clipup\"\nlearning_rate = 0.15").unwrap();
        assert_eq!(c.learning_rate, 0.15);
        assert_eq!(c.clipup_max_speed(), 0.3);
        assert_eq!(c.optimizer, Optimizer::ClipUp);
        assert_eq!(c.sigma_max_change, Some(0.2));
        assert_eq!(parse("preset = \"pybrain\"").unwrap().sigma_min, 0.0);
    }

    #[test]
    fn older_spellings_are_read() {
        let c =
            parse("symmetric = false\nsamples = 1\nnormalization = \"known_max\"\nmin_sigma = 0.5")
                .unwrap();
        assert_eq!(c.sampling, Sampling::Plain);
        assert_eq!(c.shaping, Shaping::KnownMax);
        assert_eq!(c.sigma_min, 0.5);
        assert!(
            parse("symmetric = false\nsampling = \"symmetric\"")
                .unwrap_err()
                .contains("symmetric")
        );
        assert!(parse("bogus = 1").unwrap_err().contains("bogus"));
    }

    #[test]
    fn bad_values_name_their_field() {
        let cases: Vec<(PgpeConfig, &str)> = vec![
            (
                PgpeConfig {
                    max_speed: Some(-1.0),
                    ..PgpeConfig::default()
                },
                "max_speed",
            ),
            (
                PgpeConfig {
                    sigma_min: 3.0,
                    sigma_max: Some(2.0),
                    search_radius: Some(1.0),
                    ..PgpeConfig::default()
                },
                "sigma_min",
            ),
            (
                PgpeConfig {
                    reuse_window: 0,
                    ..PgpeConfig::default()
                },
                "reuse_window",
            ),
            (
                PgpeConfig {
                    reuse_window: 3,
                    ..PgpeConfig::default()
                },
                "reuse_window",
            ),
            (
                PgpeConfig {
                    sampling: Sampling::SuperSymmetric,
                    samples: 2,
                    ..PgpeConfig::default()
                },
                "samples",
            ),
            (
                PgpeConfig {
                    numbers: Numbers::F32,
                    ..PgpeConfig::default()
                },
                "numbers",
            ),
            (
                PgpeConfig {
                    samples: MAX_POPSIZE + 2,
                    ..PgpeConfig::default()
                },
                "samples",
            ),
            (
                PgpeConfig {
                    reuse_power: 1.5,
                    ..PgpeConfig::default()
                },
                "reuse_power",
            ),
            (
                PgpeConfig {
                    momentum: 1.0,
                    ..PgpeConfig::default()
                },
                "momentum",
            ),
            (
                PgpeConfig {
                    noise: Noise::Table,
                    ..PgpeConfig::default()
                },
                "noise",
            ),
            (
                PgpeConfig {
                    table_size: Some(1 << 20),
                    numbers: Numbers::F32,
                    noise: Noise::Counter,
                    ..PgpeConfig::default()
                },
                "table_size",
            ),
            (
                PgpeConfig {
                    table_size: Some(0),
                    numbers: Numbers::F32,
                    noise: Noise::Table,
                    ..PgpeConfig::default()
                },
                "table_size",
            ),
        ];
        for (c, field) in cases {
            match c.validate() {
                Err(Error::InvalidConfig { field: f, .. }) => assert_eq!(f, field, "{c:?}"),
                other => panic!("{c:?}: {other:?}"),
            }
        }
    }
}
