//! # The benchmark tasks, stepped in Rust
//!
//! `PyEnv` is one environment of `pgpe-envs` built from its [`EnvConfig`] (the
//! `env = { kind = …, … }` table of an experiment file, as keywords), with
//! Gymnasium's reset/step: `reset(seed)` re-seeds the task's generator when a seed is
//! given, `step(action)` clips the action to the box and returns
//! `(observation, reward, terminated, truncated)`. The time limit
//! ([`Env::max_steps`](pgpe::env::Env::max_steps)) truncates, as the Rust episode loop
//! ends every episode there. The Python class `pgpe.envs.PgpeEnv` wraps it as a
//! `gymnasium.Env`.

use numpy::{PyArray1, PyReadonlyArray1};
use pgpe::env::{Env, MakeEnv};
use pgpe_envs::EnvConfig;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use serde_json::Value;

use crate::{guard, to_py};

/// The environment of kind `kind` with settings `fields_json`; errors name the field.
pub(crate) fn env_config(kind: &str, fields_json: &str) -> PyResult<EnvConfig> {
    let cfg: EnvConfig = crate::config::read_named(fields_json, &[("kind", Value::from(kind))])?;
    cfg.validate().map_err(to_py)?;
    Ok(cfg)
}

/// One benchmark environment: `Env(kind, fields_json)`.
#[pyclass(module = "pgpe._pgpe", name = "Env", unsendable)]
pub struct PyEnv {
    env: Box<dyn Env>,
    config: EnvConfig,
    obs: Vec<f64>,
    steps: u32,
    /// No episode under way (before the first reset, or after its end).
    done: bool,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (kind, fields_json = "{}"))]
    fn new(kind: &str, fields_json: &str) -> PyResult<Self> {
        guard(|| {
            let config = env_config(kind, fields_json)?;
            let env = config.make().map_err(to_py)?;
            let obs = vec![0.0; env.observation_space().dim()];
            Ok(PyEnv {
                env,
                config,
                obs,
                steps: 0,
                done: true,
            })
        })
    }

    /// The observation box `(low, high)`.
    fn observation_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let b = self.env.observation_space();
        (b.low.clone(), b.high.clone())
    }

    /// The action box `(low, high)`.
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let b = self.env.action_space();
        (b.low.clone(), b.high.clone())
    }

    /// The time limit in steps.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.env.max_steps()
    }

    /// The known maximum return, if the task has one.
    #[getter]
    fn max_return(&self) -> Option<f64> {
        self.env.max_return()
    }

    /// The settings as JSON (the `env` table of an experiment, every field resolved).
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.config).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The paper's controller for this task (a policy JSON object).
    fn default_policy_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.config.default_policy())
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Starts an episode; `seed` re-seeds the task's generator first.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            self.env.reset(seed, &mut self.obs);
            Ok(())
        })?;
        self.steps = 0;
        self.done = false;
        Ok(PyArray1::from_slice(py, &self.obs))
    }

    /// One control step: `(observation, reward, terminated, truncated)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        if self.done {
            return Err(PyRuntimeError::new_err(
                "step() needs an episode under way: call reset() first",
            ));
        }
        let action = action.as_slice()?;
        let dim = self.env.action_space().dim();
        if action.len() != dim {
            return Err(PyValueError::new_err(format!(
                "invalid value for `action`: has {} values, the task takes {dim}",
                action.len()
            )));
        }
        if action.iter().any(|a| a.is_nan()) {
            return Err(PyValueError::new_err("invalid value for `action`: NaN"));
        }
        let t = guard(|| Ok(self.env.step(action, &mut self.obs)))?;
        self.steps += 1;
        let truncated = !t.terminated && (t.truncated || self.steps >= self.env.max_steps());
        self.done = t.terminated || truncated;
        Ok((
            PyArray1::from_slice(py, &self.obs),
            t.reward,
            t.terminated,
            truncated,
        ))
    }

    /// Named numbers about the episode just played (the grasp's `success` and `held`).
    fn episode_metrics(&self) -> Vec<(String, f64)> {
        self.env
            .episode_metrics()
            .into_iter()
            .map(|m| (m.name.to_string(), m.value))
            .collect()
    }
}

/// The environment kinds, as spelled in files.
#[pyfunction]
pub(crate) fn env_kinds() -> Vec<String> {
    pgpe_envs::config::all_defaults()
        .iter()
        .filter_map(|c| serde_json::to_value(c).ok())
        .filter_map(|v| v.get("kind").and_then(Value::as_str).map(str::to_string))
        .collect()
}

/// The resolved settings of environment `kind` with `fields_json` applied (JSON).
#[pyfunction]
#[pyo3(signature = (kind, fields_json = "{}"))]
pub(crate) fn env_defaults(kind: &str, fields_json: &str) -> PyResult<String> {
    let cfg = env_config(kind, fields_json)?;
    serde_json::to_string(&cfg).map_err(|e| PyValueError::new_err(e.to_string()))
}
