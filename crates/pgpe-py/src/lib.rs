//! # The Python module `pgpe._pgpe`
//!
//! The compiled half of the Python package `pgpe` (the Python half lives in
//! `python/pgpe/`): ask/tell strategies on NumPy arrays (`strategy`), the benchmark
//! tasks stepped in Rust (`envs`), controllers for Gymnasium loops (`controller`) and
//! experiments from TOML (`experiment`).
//!
//! Conventions at the boundary:
//!
//! * Settings arrive as a JSON object of the Python keywords and are read by the same
//!   serde `Deserialize` the TOML files go through (`config`), so names, defaults and
//!   messages are the library's.
//! * [`pgpe::Error::InvalidConfig`] becomes `ValueError` with the library's message
//!   (which names the field); every call runs under `guard`, so a Rust panic reaches
//!   Python as a `RuntimeError`, never as a crossing unwind.
//! * Heavy calls (ask, tell, episodes, experiments) run with the GIL released.

mod config;
mod controller;
mod envs;
mod experiment;
mod strategy;

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// A library error as the Python exception that fits it: invalid settings and bad
/// arguments as `ValueError`, files as `OSError`, the rest as `RuntimeError`.
pub(crate) fn to_py(e: pgpe::Error) -> PyErr {
    let msg = e.to_string();
    exception(&e, msg)
}

/// [`to_py`] with the message prefixed by where it happened (`phase 2: …`).
pub(crate) fn to_py_at(context: &str, e: pgpe::Error) -> PyErr {
    let msg = format!("{context}: {e}");
    exception(&e, msg)
}

/// The Python exception class for `e`, carrying `msg`.
fn exception(e: &pgpe::Error, msg: String) -> PyErr {
    use pgpe::Error as E;
    match e {
        E::InvalidConfig { .. }
        | E::BatchMismatch { .. }
        | E::NonFiniteReturn { .. }
        | E::NonFinite { .. }
        | E::ScoreMismatch { .. }
        | E::NonFiniteScore { .. }
        | E::Arm { .. }
        | E::Parse { .. } => PyValueError::new_err(msg),
        E::Io { .. } => PyOSError::new_err(msg),
        _ => PyRuntimeError::new_err(msg),
    }
}

/// Runs `f`, turning a panic into a `RuntimeError` (a panic must never unwind into the
/// interpreter).
pub(crate) fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(PyRuntimeError::new_err(format!("internal error: {msg}")))
        }
    }
}

/// `guard` with the GIL released around `f`.
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> PyResult<T> + Send,
) -> PyResult<T> {
    py.detach(|| guard(f))
}

#[pymodule]
fn _pgpe(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<strategy::PyStrategy>()?;
    m.add_class::<envs::PyEnv>()?;
    m.add_class::<controller::PyController>()?;
    m.add_function(wrap_pyfunction!(config::strategy_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(envs::env_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(envs::env_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::run_experiment_text, m)?)?;
    m.add_function(wrap_pyfunction!(strategy::derive_episode_seed, m)?)?;
    m.add_function(wrap_pyfunction!(strategy::derive_run_seed, m)?)?;
    m.add_function(wrap_pyfunction!(strategy::init_params, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
