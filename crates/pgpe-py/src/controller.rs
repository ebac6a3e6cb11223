//! # Controllers for Python loops
//!
//! `PyController` is a library controller ([`PolicySpec`]: linear, or a Jordan
//! network) with its parameters, acting on one observation at a time, so a Gymnasium
//! loop plays exactly the controller a saved file (`pgpe train --save`) describes: the
//! same parameter layout and the same arithmetic as the Rust episode loop. It writes the
//! raw output F_θ(obs); what becomes of it (argmax for `Discrete`, tanh scaled to the
//! bounds for `Box`) is the Python side's.

use numpy::{PyArray1, PyReadonlyArray1};
use pgpe::policy::{Policy, PolicySpec};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::guard;

/// `Controller(policy_json, obs_dim, act_dim, params=None)`: a controller of the library.
#[pyclass(module = "pgpe._pgpe", name = "Controller", unsendable)]
pub struct PyController {
    policy: Box<dyn Policy>,
    spec: PolicySpec,
    params: Vec<f64>,
    obs_dim: usize,
    action: Vec<f64>,
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (policy_json, obs_dim, act_dim, params = None))]
    fn new(
        policy_json: &str,
        obs_dim: usize,
        act_dim: usize,
        params: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let spec: PolicySpec = crate::config::read_named(policy_json, &[])?;
        spec.validate().map_err(crate::to_py)?;
        let n = spec
            .checked_num_params(obs_dim, act_dim)
            .filter(|&n| n <= pgpe::policy::MAX_PARAMS)
            .ok_or_else(|| {
                PyValueError::new_err("invalid value for `policy`: too many parameters")
            })?;
        let params = match params {
            Some(p) => p.as_slice()?.to_vec(),
            None => vec![0.0; n],
        };
        let mut c = guard(|| {
            Ok(PyController {
                policy: spec.build(obs_dim, act_dim),
                spec,
                params: Vec::new(),
                obs_dim,
                action: vec![0.0; act_dim],
            })
        })?;
        c.set_params(params)?;
        Ok(c)
    }

    /// The parameter count P.
    #[getter]
    fn num_params(&self) -> usize {
        self.policy.num_params()
    }

    /// The controller's settings (a policy JSON object, as in saved files).
    fn policy_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.spec).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The parameters θ (a new array).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.params)
    }

    /// Replaces θ; errors name `params`.
    fn set_params(&mut self, params: Vec<f64>) -> PyResult<()> {
        if params.len() != self.policy.num_params() {
            return Err(PyValueError::new_err(format!(
                "invalid value for `params`: has {} values but the controller needs {}",
                params.len(),
                self.policy.num_params()
            )));
        }
        if params.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(
                "invalid value for `params`: has a non-finite value",
            ));
        }
        self.params = params;
        Ok(())
    }

    /// The parameters that make this controller act on raw observations x as it acts on
    /// (x − mean)/std ([`PolicySpec::fold_standardization`]; a new array, θ itself
    /// unchanged). Errors name `obs_norm` (a linear controller without bias cannot take
    /// the mean).
    fn fold_obs_norm<'py>(
        &self,
        py: Python<'py>,
        mean: PyReadonlyArray1<'_, f64>,
        std: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (mean, std) = (mean.as_slice()?, std.as_slice()?);
        let act_dim = self.action.len();
        let folded = guard(|| {
            self.spec
                .fold_standardization(self.obs_dim, act_dim, &self.params, mean, std)
                .map_err(|e| {
                    PyValueError::new_err(format!(
                        "invalid value for `obs_norm`: cannot be folded into the controller ({e})"
                    ))
                })
        })?;
        Ok(PyArray1::from_vec(py, folded))
    }

    /// Clears the episode state (the Jordan context): call at every episode start.
    fn reset(&mut self) {
        self.policy.reset();
    }

    /// F_θ(obs) for one observation (advances the episode state).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let obs = obs.as_slice()?;
        if obs.len() != self.obs_dim {
            return Err(PyValueError::new_err(format!(
                "invalid value for `observation`: has {} values, the controller takes {}",
                obs.len(),
                self.obs_dim
            )));
        }
        guard(|| {
            self.policy.act(&self.params, obs, &mut self.action);
            Ok(())
        })?;
        Ok(PyArray1::from_slice(py, &self.action))
    }
}
