//! # Ask/tell on NumPy arrays
//!
//! `PyStrategy` is one strategy of the library (PGPE, SPSA, ES) with its generator and
//! its candidates. The generator is the one a Rust [`Run`] with the same seed gives its
//! strategy, `rng_from_seed(derive_seed(seed, Strategy, 0))`, so the same seed and
//! settings give the same arrays as the Rust library, bit for bit.
//!
//! * `ask()` → a `(popsize, dim)` array: float64 (the strategy's matrix, copied once into
//!   a fresh array), or float32 with `numbers = "f32"` (the engine writes straight into
//!   the array's memory, no copy; the array is read-only, and `tell` reads the pairs back
//!   from it as the Rust bench does, or regenerates them, the same bits, if the caller
//!   made it writeable).
//! * `tell(fitness)` reads the float64 vector in place; with `minimize` the strategy is
//!   told −fitness (the library maximises, as the paper).
//!
//! REINFORCE and eNAC explore in action space: their update needs the score Σ∇log π of
//! each episode, which a plain ask/tell loop cannot supply, so they are refused here.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pgpe::checkpoint::{self, Checkpoint};
use pgpe::policy::ParamInit;
use pgpe::population::Population;
use pgpe::rng::{Rng, Stream, derive_seed};
use pgpe::strategy::{
    CmaEs, Es, Numbers, Pgpe, PopulationMode, SavedStrategy, Snes, Spsa, Strategy, StrategyConfig,
};
use pgpe::train::{EpisodeSeeds, Run};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::{detached, guard, to_py};

/// The strategy itself: PGPE kept as its own type for its f32 calls.
enum Inner {
    Pgpe(Box<Pgpe>),
    Other(Box<dyn Strategy>),
}

impl Inner {
    fn as_dyn(&self) -> &dyn Strategy {
        match self {
            Inner::Pgpe(p) => p.as_ref(),
            Inner::Other(s) => s.as_ref(),
        }
    }

    fn as_dyn_mut(&mut self) -> &mut dyn Strategy {
        match self {
            Inner::Pgpe(p) => p.as_mut(),
            Inner::Other(s) => s.as_mut(),
        }
    }
}

/// A parameter-space strategy with its generator: `Strategy(kind, center, seed,
/// fields_json, minimize)`.
#[pyclass(module = "pgpe._pgpe", name = "Strategy", unsendable)]
pub struct PyStrategy {
    inner: Inner,
    rng: Rng,
    pop: Population,
    minimize: bool,
    f32: bool,
    config: StrategyConfig,
    seed: u64,
    /// Fitness negated for `minimize` (reused).
    scratch: Vec<f64>,
    /// The f32 candidates of the last ask, handed out read-only: `tell` reads the pairs
    /// back from them (`tell_f32`) instead of regenerating the noise, unless the caller
    /// made the array writeable again.
    last_f32: Option<Py<PyArray2<f32>>>,
}

impl PyStrategy {
    /// Builds the strategy of `config` at `center`, drawing from the generator a
    /// [`Run`] with `seed` gives its strategy.
    fn build(
        config: StrategyConfig,
        center: Vec<f64>,
        seed: u64,
        minimize: bool,
    ) -> PyResult<Self> {
        if center.is_empty() {
            return Err(PyValueError::new_err(
                "invalid value for `center`: needs at least one parameter",
            ));
        }
        if center.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(
                "invalid value for `center`: has a non-finite value",
            ));
        }
        let mut f32 = false;
        let inner = match &config {
            StrategyConfig::Pgpe(c) => {
                if c.population == PopulationMode::Streamed {
                    return Err(PyValueError::new_err(
                        "invalid value for `population`: ask() returns a matrix; \
                         \"streamed\" is for the Rust evaluators",
                    ));
                }
                f32 = c.numbers == Numbers::F32;
                Inner::Pgpe(Box::new(Pgpe::new(c.clone(), center, None).map_err(to_py)?))
            }
            StrategyConfig::Spsa(c) => {
                Inner::Other(Box::new(Spsa::new(c.clone(), center, None).map_err(to_py)?))
            }
            StrategyConfig::Es(c) => {
                Inner::Other(Box::new(Es::new(c.clone(), center).map_err(to_py)?))
            }
            StrategyConfig::Snes(c) => {
                Inner::Other(Box::new(Snes::new(c.clone(), center).map_err(to_py)?))
            }
            StrategyConfig::Cmaes(c) => {
                Inner::Other(Box::new(CmaEs::new(c.clone(), center).map_err(to_py)?))
            }
            StrategyConfig::Reinforce(_) | StrategyConfig::Enac(_) => {
                return Err(PyValueError::new_err(format!(
                    "invalid value for `kind`: {} explores in action space (its update needs \
                     each episode's score Σ∇log π), which a plain ask/tell loop cannot supply",
                    config.kind()
                )));
            }
        };
        Ok(PyStrategy {
            inner,
            rng: Run::new(0, seed).strategy_rng(),
            pop: Population::new(),
            minimize,
            f32,
            config,
            seed,
            scratch: Vec::new(),
            last_f32: None,
        })
    }
}

#[pymethods]
impl PyStrategy {
    #[new]
    #[pyo3(signature = (kind, center, seed = 0, fields_json = "{}", minimize = false))]
    fn new(
        kind: &str,
        center: PyReadonlyArray1<'_, f64>,
        seed: u64,
        fields_json: &str,
        minimize: bool,
    ) -> PyResult<Self> {
        let center = center.as_slice()?.to_vec();
        guard(|| {
            let config = crate::config::strategy_config(kind, fields_json)?;
            Self::build(config, center, seed, minimize)
        })
    }

    /// The next generation's candidates, `(popsize, dim)`.
    fn ask<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (n, dim) = (self.inner.as_dyn().popsize(), self.inner.as_dyn().dim());
        if self.f32 {
            // SAFETY: a new array, uninitialised until the engine fills every entry below;
            // no other reference to it exists while it is written.
            let arr = unsafe { PyArray2::<f32>::new(py, [n, dim], false) };
            let out = unsafe { arr.as_slice_mut()? };
            let (inner, rng) = (&mut self.inner, &mut self.rng);
            detached(py, move || match inner {
                Inner::Pgpe(p) => p.ask_f32(rng, out).map_err(to_py),
                Inner::Other(_) => Err(PyRuntimeError::new_err("f32 needs PGPE")),
            })?;
            let kwargs = pyo3::types::PyDict::new(py);
            kwargs.set_item("write", false)?;
            arr.call_method("setflags", (), Some(&kwargs))?;
            self.last_f32 = Some(arr.clone().unbind());
            return Ok(arr.into_any());
        }
        let (inner, rng, pop) = (&mut self.inner, &mut self.rng, &mut self.pop);
        detached(py, move || {
            inner.as_dyn_mut().ask(rng, pop);
            Ok(())
        })?;
        let arr = unsafe { PyArray2::<f64>::new(py, [n, dim], false) };
        // SAFETY: as above; the copy writes every entry.
        unsafe { arr.as_slice_mut()? }.copy_from_slice(self.pop.as_slice());
        Ok(arr.into_any())
    }

    /// Learns from one fitness per candidate of the last `ask`, in ask order.
    fn tell(&mut self, py: Python<'_>, fitness: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        if fitness.ndim() != 1 {
            return Err(PyValueError::new_err("fitness must be one-dimensional"));
        }
        let f = fitness.as_slice()?;
        let returns: &[f64] = if self.minimize {
            self.scratch.clear();
            self.scratch.extend(f.iter().map(|x| -x));
            &self.scratch
        } else {
            f
        };
        let last = self.last_f32.take();
        let inner = &mut self.inner;
        if let (Some(arr), Inner::Pgpe(p)) = (&last, &mut *inner) {
            let arr = arr.bind(py);
            if !arr
                .getattr("flags")?
                .getattr("writeable")?
                .extract::<bool>()?
            {
                let pop = arr
                    .try_readonly()
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                let pop = pop.as_slice()?;
                return detached(py, move || p.tell_f32(pop, returns).map_err(to_py));
            }
        }
        detached(py, move || inner.as_dyn_mut().tell(returns).map_err(to_py))
    }

    /// The centre of the search (μ), a new float64 array.
    #[getter]
    fn center<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.as_dyn().center())
    }

    /// The standard deviations σ (PGPE, ES), or None.
    #[getter]
    fn stdev<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match &self.inner {
            Inner::Pgpe(p) => Some(PyArray1::from_slice(py, p.sigma())),
            Inner::Other(_) => None,
        }
    }

    /// Candidates per generation.
    #[getter]
    fn popsize(&self) -> usize {
        self.inner.as_dyn().popsize()
    }

    /// Parameters per candidate.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.as_dyn().dim()
    }

    /// The seed the generator derives from.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// Whether the fitness is minimised.
    #[getter]
    fn minimize(&self) -> bool {
        self.minimize
    }

    /// The resolved settings (JSON, as `pgpe list` shows them).
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.config).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The complete state as the text of a run checkpoint file (`pgpe::checkpoint`:
    /// `{"format", "tool", "checksum", "state"}`, the state holding the strategy's
    /// `SavedStrategy` and the ChaCha8 generator, at generation 0 of run 0 with this
    /// object's seed): loaded back, the strategy continues bit for bit.
    fn state_json(&self) -> PyResult<String> {
        let run = Run::new(0, self.seed);
        let cp = Checkpoint {
            run,
            stage: 0,
            seeds: EpisodeSeeds::Run,
            earlier: Vec::new(),
            progress: None,
            strategy: self.inner.as_dyn().save(),
            rng: self.rng.clone(),
        };
        checkpoint::to_text(&cp).map_err(to_py)
    }

    /// Replaces the whole state with one written by `state_json` (or a run checkpoint
    /// of the same strategy kind); errors name the file's problem or `kind`.
    fn load_state_json(&mut self, text: &str) -> PyResult<()> {
        let cp = guard(|| {
            checkpoint::from_text(std::path::Path::new("state_dict"), text).map_err(to_py)
        })?;
        let config = cp.strategy.config();
        if config.kind() != self.config.kind() {
            return Err(PyValueError::new_err(format!(
                "invalid value for `kind`: the state is of {}, this strategy is {}",
                config.kind(),
                self.config.kind()
            )));
        }
        let (inner, f32) = match cp.strategy {
            SavedStrategy::Pgpe(p) => {
                let f32 = p.config().numbers == Numbers::F32;
                (Inner::Pgpe(Box::new(p)), f32)
            }
            other => (Inner::Other(other.into_strategy()), false),
        };
        self.inner = inner;
        self.f32 = f32;
        self.config = config;
        self.rng = cp.rng;
        self.seed = cp.run.seed;
        self.last_f32 = None;
        Ok(())
    }

    /// Mean σ, baseline, best return and effective sample size, where the strategy has
    /// them (None otherwise).
    fn stats(&self) -> (Option<f64>, Option<f64>, Option<f64>, Option<f64>) {
        let s = self.inner.as_dyn().stats();
        (s.mean_sigma, s.baseline, s.best, s.ess)
    }
}

/// The reset seed of episode `e` of a run with seed `seed`: `derive_seed(seed, Episode,
/// e)`, as the Rust training loop seeds its episodes.
#[pyfunction]
pub(crate) fn derive_episode_seed(seed: u64, episode: u64) -> u64 {
    derive_seed(seed, Stream::Episode, episode)
}

/// The seed of run `run` of an experiment with seed `seed`: `derive_seed(seed, Run, run)`
/// (`pgpe train --seed S` trains run 0 of an experiment with seed S).
#[pyfunction]
pub(crate) fn derive_run_seed(seed: u64, run: u64) -> u64 {
    derive_seed(seed, Stream::Run, run)
}

/// μ_init of a run with seed `seed`: `dim` values drawn as `init` ("normal": N(0, 1), or
/// "zeros") from `derive_seed(seed, Init, 0)`, as [`Run::init`].
#[pyfunction]
#[pyo3(signature = (seed, dim, init = "normal"))]
pub(crate) fn init_params<'py>(
    py: Python<'py>,
    seed: u64,
    dim: usize,
    init: &str,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let init: ParamInit = serde_json::from_value(serde_json::Value::from(init)).map_err(|_| {
        PyValueError::new_err(format!(
            "invalid value for `init`: {init:?} (\"normal\" or \"zeros\")"
        ))
    })?;
    Ok(PyArray1::from_vec(py, Run::new(0, seed).init(init, dim)))
}
