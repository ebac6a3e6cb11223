//! # Experiments from Python
//!
//! `run_experiment_text` reads an experiment (the TOML of `pgpe run`, or the same
//! table as JSON from a Python dict) into [`ExperimentConfig<EnvConfig>`], with its
//! optional `[curriculum]` table taken out into a [`CurriculumConfig`] as `pgpe run`
//! does, and plays it with the GIL released, in memory or into an output folder as
//! `pgpe run --out` does: a plain experiment through [`run_experiment`] or
//! [`run_in_folder`], a curriculum through [`run_curriculum`]. It hands back the curves
//! and runs (per phase for a curriculum) as JSON for the Python side to turn into arrays.

use std::path::PathBuf;

use pgpe::experiment::{ExperimentConfig, ExperimentResult, run_experiment};
use pgpe::output::{Start, run_in_folder};
use pgpe_envs::EnvConfig;
use pgpe_envs::curriculum::{
    CurriculumConfig, CurriculumResult, parse_experiment_toml, run_curriculum,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use serde::Serialize;
use serde_json::{Map, Value, json};

use crate::{detached, to_py, to_py_at};

type Experiment = ExperimentConfig<EnvConfig>;

fn ser(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Each item as a JSON value.
fn values<T: Serialize>(items: &[T]) -> PyResult<Vec<Value>> {
    items
        .iter()
        .map(serde_json::to_value)
        .collect::<Result<_, _>>()
        .map_err(ser)
}

/// The labels, curves (sampled and, with `eval_every`, evaluated) and runs of `result` as
/// one JSON object.
fn result_value(result: &ExperimentResult) -> PyResult<Value> {
    Ok(json!({
        "labels": result.labels,
        "curves": values(&result.curves)?,
        "evaluated": values(&result.evaluated)?,
        "runs": values(&result.runs)?,
    }))
}

/// A curriculum as one JSON object: the labels, the curves of all phases end to end
/// ([`CurriculumResult::combined_curves`], what `curves.csv` holds) and each phase's
/// labels, curves, runs and success and held rates (per arm, in run order).
fn curriculum_value(result: &CurriculumResult) -> PyResult<Value> {
    let curves = values(&result.combined_curves())?;
    let phases: Vec<Value> = result
        .phases
        .iter()
        .map(|p| {
            let mut v = result_value(&p.result)?;
            v["phase"] = json!(p.phase);
            v["name"] = json!(p.config.name);
            v["success"] = json!(p.success);
            v["held"] = json!(p.held);
            Ok(v)
        })
        .collect::<PyResult<_>>()?;
    Ok(json!({ "labels": result.labels, "curves": curves, "phases": phases }))
}

/// The experiment in the TOML `text` and its `[curriculum]` table, if any; errors name the
/// field (`invalid value for `curriculum`: …` inside that table).
fn read_toml(text: &str) -> PyResult<(Experiment, Option<CurriculumConfig>)> {
    parse_experiment_toml(text).map_err(|mut e| {
        e.error.set_input(Some(text));
        let msg = e.error.to_string().trim().replace('\n', " ");
        PyValueError::new_err(match e.table {
            Some(t) => format!("invalid value for `{t}`: {msg}"),
            None => msg,
        })
    })
}

/// The experiment in the JSON object `text` and its `curriculum` object, if any; errors
/// name the field (`curriculum.phases`).
fn read_json(text: &str) -> PyResult<(Experiment, Option<CurriculumConfig>)> {
    let mut table: Map<String, Value> = serde_json::from_str(text)
        .map_err(|e| PyValueError::new_err(format!("settings: {}", crate::config::message(&e))))?;
    let curriculum = match table.remove("curriculum") {
        None => None,
        Some(Value::Object(c)) => Some(crate::config::read_named_in(
            "curriculum.",
            &Value::Object(c).to_string(),
            &[],
        )?),
        Some(_) => {
            return Err(PyValueError::new_err(
                "invalid value for `curriculum`: must be a table (a dict)",
            ));
        }
    };
    let cfg = crate::config::read_named(&Value::Object(table).to_string(), &[])?;
    Ok((cfg, curriculum))
}

/// Plays the experiment in `text` (`format` "toml" or "json"), with `runs` runs per arm
/// if given, into the folder `out` if given (the files of `pgpe run --out`); returns the
/// curves and runs as JSON. A `[curriculum]` table makes it the curriculum
/// `pgpe run` plays (the same files in `out`); its JSON has the curves of all phases end
/// to end and each phase's curves, runs and success rates. Errors name the field (TOML
/// errors also the line).
#[pyfunction]
#[pyo3(signature = (text, format, out = None, runs = None))]
pub(crate) fn run_experiment_text(
    py: Python<'_>,
    text: &str,
    format: &str,
    out: Option<PathBuf>,
    runs: Option<usize>,
) -> PyResult<String> {
    let (mut cfg, curriculum) = match format {
        "toml" => read_toml(text)?,
        "json" => read_json(text)?,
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
    let value = match curriculum {
        Some(c) => {
            let result = detached(py, || {
                run_curriculum(&cfg, &c, out.as_deref(), Start::Fresh, &()).map_err(|f| {
                    match f.phase() {
                        Some(p) => to_py_at(&format!("phase {p}"), f.error),
                        None => to_py(f.error),
                    }
                })
            })?;
            curriculum_value(&result)?
        }
        None => {
            let result = detached(py, || match &out {
                Some(dir) => run_in_folder(dir, &cfg, Start::Fresh, &())
                    .map(|f| f.result)
                    .map_err(to_py),
                None => run_experiment(&cfg, &()).map_err(|f| to_py(f.error)),
            })?;
            result_value(&result)?
        }
    };
    serde_json::to_string(&value).map_err(ser)
}
