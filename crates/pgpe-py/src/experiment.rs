//! # Experiments from Python
//!
//! `run_experiment_text` reads an experiment (the TOML of `pgpe run`, or the same
//! table as JSON from a Python dict) into [`ExperimentConfig<EnvConfig>`], plays it with
//! the GIL released, in memory or into an output folder as `pgpe run --out` does, and
//! hands back its curves and runs as JSON for the Python side to turn into arrays.

use std::path::PathBuf;

use pgpe::experiment::{ExperimentConfig, ExperimentResult, run_experiment};
use pgpe::output::{Start, run_in_folder};
use pgpe_envs::EnvConfig;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use serde_json::{Value, json};

use crate::{detached, to_py};

/// The curves and runs of `result` as one JSON object.
fn result_json(result: &ExperimentResult) -> PyResult<String> {
    let ser = |e: serde_json::Error| PyValueError::new_err(e.to_string());
    let curves: Vec<Value> = result
        .curves
        .iter()
        .map(serde_json::to_value)
        .collect::<Result<_, _>>()
        .map_err(ser)?;
    let runs: Vec<Value> = result
        .runs
        .iter()
        .map(serde_json::to_value)
        .collect::<Result<_, _>>()
        .map_err(ser)?;
    serde_json::to_string(&json!({ "labels": result.labels, "curves": curves, "runs": runs }))
        .map_err(ser)
}

/// Plays the experiment in `text` (`format` "toml" or "json"), with `runs` runs per arm
/// if given, into the folder `out` if given; returns the curves and runs as JSON.
/// Errors name the field (TOML errors also the line); a `[curriculum]` table is refused
/// (run it with `pgpe run`).
#[pyfunction]
#[pyo3(signature = (text, format, out = None, runs = None))]
pub(crate) fn run_experiment_text(
    py: Python<'_>,
    text: &str,
    format: &str,
    out: Option<PathBuf>,
    runs: Option<usize>,
) -> PyResult<String> {
    let mut cfg: ExperimentConfig<EnvConfig> = match format {
        "toml" => toml::from_str(text)
            .map_err(|e| PyValueError::new_err(e.to_string().trim().replace('\n', " ")))?,
        "json" => crate::config::read_named(text, &[])?,
        other => {
            return Err(PyValueError::new_err(format!(
                "invalid value for `format`: {other:?} (toml or json)"
            )));
        }
    };
    if let Some(r) = runs {
        cfg.runs = r;
    }
    cfg.validate().map_err(to_py)?;
    let result = detached(py, move || match &out {
        Some(dir) => run_in_folder(dir, &cfg, Start::Fresh, &())
            .map(|f| f.result)
            .map_err(to_py),
        None => run_experiment(&cfg, &()).map_err(|f| to_py(f.error)),
    })?;
    result_json(&result)
}
