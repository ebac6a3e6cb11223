//! # The benchmark tasks, stepped in Rust
//!
//! `PyEnv` is one environment of `pgpe-envs` built from its [`EnvConfig`] (the
//! `env = { kind = …, … }` table of an experiment file, as keywords), with
//! Gymnasium's reset/step: `reset(seed)` re-seeds the task's generator when a seed is
//! given, `step(action)` clips the action to the box and returns
//! `(observation, reward, terminated, truncated)`. The time limit
//! ([`Env::max_steps`](pgpe::env::Env::max_steps)) truncates, as the Rust episode loop
//! ends every episode there. With `frames=True` the task is a [`Live`] and `render()`
//! returns its current state as a `uint8` array of shape (height, width, 3). The Python
//! class `pgpe.envs.PgpeEnv` wraps it as a `gymnasium.Env`.

use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray1};
use pgpe::env::{Env, MakeEnv};
use pgpe_envs::EnvConfig;
use pgpe_envs::live::Live;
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

/// The task, wrapped in a [`Live`] when frames are drawn.
enum Task {
    Plain(Box<dyn Env>),
    Drawn(Box<Live>),
}

impl Task {
    fn env(&self) -> &dyn Env {
        match self {
            Task::Plain(env) => env.as_ref(),
            Task::Drawn(live) => live.as_ref(),
        }
    }

    fn env_mut(&mut self) -> &mut dyn Env {
        match self {
            Task::Plain(env) => env.as_mut(),
            Task::Drawn(live) => live.as_mut(),
        }
    }
}

/// One benchmark environment: `Env(kind, fields_json, frames=False)`.
#[pyclass(module = "pgpe._pgpe", name = "Env", unsendable)]
pub struct PyEnv {
    task: Task,
    config: EnvConfig,
    obs: Vec<f64>,
    steps: u32,
    /// No episode under way (before the first reset, or after its end).
    done: bool,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (kind, fields_json = "{}", frames = false))]
    fn new(kind: &str, fields_json: &str, frames: bool) -> PyResult<Self> {
        guard(|| {
            let config = env_config(kind, fields_json)?;
            let task = if frames {
                if pgpe_envs::live::frame_size(&config).is_none() {
                    return Err(PyValueError::new_err(format!(
                        "invalid value for `render_mode`: `{kind}` has no picture \
                         (frames are drawn for `flexcube`, `ship`, `biped` and `grasp`)"
                    )));
                }
                Task::Drawn(Box::new(Live::new(&config).map_err(to_py)?))
            } else {
                Task::Plain(config.make().map_err(to_py)?)
            };
            let obs = vec![0.0; task.env().observation_space().dim()];
            Ok(PyEnv {
                task,
                config,
                obs,
                steps: 0,
                done: true,
            })
        })
    }

    /// The observation box `(low, high)`.
    fn observation_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let b = self.task.env().observation_space();
        (b.low.clone(), b.high.clone())
    }

    /// The action box `(low, high)`.
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let b = self.task.env().action_space();
        (b.low.clone(), b.high.clone())
    }

    /// The time limit in steps.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.task.env().max_steps()
    }

    /// Seconds of the task's time per step (`None` for Rastrigin).
    #[getter]
    fn control_period(&self) -> Option<f64> {
        self.config.control_period()
    }

    /// The frame size `(width, height)` in pixels, `None` if the task has no picture.
    #[getter]
    fn frame_size(&self) -> Option<(u32, u32)> {
        pgpe_envs::live::frame_size(&self.config)
    }

    /// The current state as a `uint8` array of shape (height, width, 3); needs
    /// `frames=True`.
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let Task::Drawn(live) = &self.task else {
            return Err(PyRuntimeError::new_err(
                "render() needs an environment made with frames=True",
            ));
        };
        let image = guard(|| live.frame().map_err(to_py))?;
        let (h, w) = (image.height as usize, image.width as usize);
        PyArray1::from_vec(py, image.rgb).reshape([h, w, 3])
    }

    /// The known maximum return, if the task has one.
    #[getter]
    fn max_return(&self) -> Option<f64> {
        self.task.env().max_return()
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
            self.task.env_mut().reset(seed, &mut self.obs);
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
        let dim = self.task.env().action_space().dim();
        if action.len() != dim {
            return Err(PyValueError::new_err(format!(
                "invalid value for `action`: has {} values, the task takes {dim}",
                action.len()
            )));
        }
        if action.iter().any(|a| a.is_nan()) {
            return Err(PyValueError::new_err("invalid value for `action`: NaN"));
        }
        let t = guard(|| Ok(self.task.env_mut().step(action, &mut self.obs)))?;
        self.steps += 1;
        let truncated = !t.terminated && (t.truncated || self.steps >= self.task.env().max_steps());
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
        self.task
            .env()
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
