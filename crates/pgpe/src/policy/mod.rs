//! # Controllers (policies)
//!
//! A policy maps an observation to an action with a flat parameter vector θ that lives
//! outside the policy (the strategy owns it). The policy holds only structure and the
//! per-episode state (the Jordan network's context), which [`Policy::reset`] clears at
//! every episode start.
//!
//! | spec | parameters P | used by |
//! |---|---|---|
//! | [`PolicySpec::Linear`] `bias = false` | A·O | cart-pole 4→1: P = 4 (paper §3.1) |
//! | [`PolicySpec::Linear`] `bias = true` | A·O + A | ship 3→2: P = 8 |
//! | [`PolicySpec::Jordan`] `hidden = H` | H·(O+A) + H + A·H + A (`feedback = false`: H·O + H + A·H + A) | FlexCube, biped, grasping |
//!
//! O = observation dimension, A = action dimension.
//!
//! A Jordan network's hidden layer and a linear controller with bias are affine in the
//! observation, so such a controller trained on standardised observations has an equal
//! one on raw observations: [`PolicySpec::fold_standardization`].

mod jordan;
mod linear;

pub use jordan::Jordan;
pub use linear::Linear;

use serde::{Deserialize, Serialize};

use crate::rng::fill_standard_normal;

/// A deterministic controller `action = F_θ(observation)` with optional recurrent state.
pub trait Policy: Send {
    /// Length of the parameter vector θ.
    fn num_params(&self) -> usize;
    /// Clears the episode state (the Jordan context); called at every episode start.
    fn reset(&mut self);
    /// Writes `F_θ(obs)` into `action` and advances the episode state.
    fn act(&mut self, params: &[f64], obs: &[f64], action: &mut [f64]);
    /// Back-propagates through the last [`act`](Policy::act): accumulates
    /// `d_params += (∂F_θ(obs)/∂θ)ᵀ · d_action`. `params`, `obs` and `action` must be the
    /// arguments of that call and what it wrote; `d_params` has [`num_params`] entries,
    /// `d_action` one per action. A recurrent policy truncates at one step: its fed-back
    /// state is treated as a constant input (see [`Jordan`]). No allocation.
    ///
    /// [`num_params`]: Policy::num_params
    fn backprop(
        &mut self,
        params: &[f64],
        obs: &[f64],
        action: &[f64],
        d_action: &[f64],
        d_params: &mut [f64],
    );
}

/// The output nonlinearity of a controller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// y = x.
    #[default]
    Linear,
    /// y = tanh(x).
    Tanh,
}

impl Activation {
    /// Applies the activation.
    #[inline]
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Activation::Linear => x,
            Activation::Tanh => x.tanh(),
        }
    }

    /// The derivative dy/dx expressed through the output y: 1 (linear), 1 − y² (tanh).
    #[inline]
    pub fn derivative_from_output(self, y: f64) -> f64 {
        match self {
            Activation::Linear => 1.0,
            Activation::Tanh => 1.0 - y * y,
        }
    }
}

/// Which controller to build; serde tag `kind`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PolicySpec {
    /// `y = act(W·obs [+ b])`.
    Linear {
        /// Add one bias per output (default: false, as the paper's cart-pole controller).
        #[serde(default)]
        bias: bool,
        /// Output nonlinearity (default: linear).
        #[serde(default)]
        output: Activation,
    },
    /// Jordan network: `x = [obs, y_{t−1}]`, `h = tanh(W₁x + b₁)`, `y = act(W₂h + b₂)`,
    /// the context `y_{t−1}` starting at 0 in every episode.
    Jordan {
        /// Hidden units H (default: 10).
        #[serde(default = "default_hidden")]
        hidden: usize,
        /// Output nonlinearity (default: tanh).
        #[serde(default = "default_tanh")]
        output: Activation,
        /// Feed the previous output back as input (default: true; false: a plain
        /// one-hidden-layer network, the other reading of the paper's 41-20-11 and 35-10-8).
        #[serde(default = "default_feedback", skip_serializing_if = "is_true")]
        feedback: bool,
    },
}

fn default_feedback() -> bool {
    true
}

/// The default `feedback` is not written, so that the settings files of experiments that
/// do not set it keep their bytes and older folders resume.
fn is_true(b: &bool) -> bool {
    *b
}

fn default_hidden() -> usize {
    10
}

fn default_tanh() -> Activation {
    Activation::Tanh
}

impl Default for PolicySpec {
    /// The paper's pole-balancing controller: linear, no bias.
    fn default() -> Self {
        PolicySpec::Linear {
            bias: false,
            output: Activation::Linear,
        }
    }
}

impl PolicySpec {
    /// Builds the controller for the given observation and action dimensions.
    pub fn build(&self, obs_dim: usize, act_dim: usize) -> Box<dyn Policy> {
        match *self {
            PolicySpec::Linear { bias, output } => {
                Box::new(Linear::new(obs_dim, act_dim, bias, output))
            }
            PolicySpec::Jordan {
                hidden,
                output,
                feedback,
            } => Box::new(Jordan::new(obs_dim, act_dim, hidden, output, feedback)),
        }
    }

    /// The parameter count of this controller on `env`'s observation and action spaces:
    /// what a strategy's parameter vectors must have.
    pub fn num_params_for(&self, env: &dyn crate::env::Env) -> usize {
        self.num_params(env.observation_space().dim(), env.action_space().dim())
    }

    /// Checks that `center` can be this controller's parameters on `env`: the parameter
    /// count ([`num_params_for`](PolicySpec::num_params_for)) and only finite values;
    /// errors name `center`.
    pub fn check_center(&self, env: &dyn crate::env::Env, center: &[f64]) -> crate::Result<()> {
        let needed = self.num_params_for(env);
        if center.len() != needed {
            return Err(crate::Error::invalid(
                "center",
                format!(
                    "has {} values but the controller needs {needed}",
                    center.len()
                ),
            ));
        }
        if center.iter().any(|v| !v.is_finite()) {
            return Err(crate::Error::invalid("center", "has a non-finite value"));
        }
        Ok(())
    }

    /// Number of parameters for the given dimensions (see the table in the module doc);
    /// `usize::MAX` when the count does not fit (see
    /// [`checked_num_params`](PolicySpec::checked_num_params)).
    pub fn num_params(&self, obs_dim: usize, act_dim: usize) -> usize {
        self.checked_num_params(obs_dim, act_dim)
            .unwrap_or(usize::MAX)
    }

    /// Number of parameters for the given dimensions, `None` when it overflows `usize`.
    pub fn checked_num_params(&self, obs_dim: usize, act_dim: usize) -> Option<usize> {
        match *self {
            PolicySpec::Linear { bias, .. } => {
                act_dim
                    .checked_mul(obs_dim)?
                    .checked_add(if bias { act_dim } else { 0 })
            }
            PolicySpec::Jordan {
                hidden, feedback, ..
            } => {
                // H·(O+A) + H + A·H + A, or H·O + H + A·H + A without feedback
                let inputs = obs_dim.checked_add(if feedback { act_dim } else { 0 })?;
                hidden
                    .checked_mul(inputs)?
                    .checked_add(hidden)?
                    .checked_add(act_dim.checked_mul(hidden)?)?
                    .checked_add(act_dim)
            }
        }
    }

    /// [`validate`](PolicySpec::validate), then the parameter count on `env`'s spaces,
    /// which must be at most [`MAX_PARAMS`]; errors name `policy.hidden` (or `policy`
    /// for a linear controller).
    pub fn validate_for(&self, env: &dyn crate::env::Env) -> crate::Result<usize> {
        self.validate()?;
        let (obs, act) = (env.observation_space().dim(), env.action_space().dim());
        match self.checked_num_params(obs, act) {
            Some(n) if n <= MAX_PARAMS => Ok(n),
            _ => {
                let field = match self {
                    PolicySpec::Jordan { .. } => "policy.hidden",
                    PolicySpec::Linear { .. } => "policy",
                };
                Err(crate::Error::invalid(
                    field,
                    format!(
                        "the controller would have more than {MAX_PARAMS} parameters \
                         ({obs} observations, {act} actions)"
                    ),
                ))
            }
        }
    }

    /// The parameters with which this controller, given raw observations x, computes what
    /// it computes with `params` given the standardised observations (x − m)/s, `m` =
    /// `mean` and `s` = `std` (one value per observation): in the first affine layer (the
    /// linear map, or a Jordan network's hidden layer) the observation columns are divided
    /// by s and the offset goes into that layer's bias, W' = W/s, b' = b − W'·m. A Jordan
    /// network's fed-back columns and its output layer keep their values. The outputs
    /// agree up to rounding.
    ///
    /// Errors name the field: `policy.bias` for a linear controller without bias (it has
    /// no offset to take the mean), `params` for a length other than the parameter count,
    /// `mean` and `std` for a length other than `obs_dim` or a non-finite value, `std`
    /// also for a value that is not positive.
    pub fn fold_standardization(
        &self,
        obs_dim: usize,
        act_dim: usize,
        params: &[f64],
        mean: &[f64],
        std: &[f64],
    ) -> crate::Result<Vec<f64>> {
        // the first layer: its rows, the length of a row (observations first) and where
        // its biases start in θ
        let (rows, row_len, biases) = match *self {
            PolicySpec::Linear { bias: false, .. } => {
                return Err(crate::Error::invalid(
                    "policy.bias",
                    "a linear controller without bias has no offset to take the mean",
                ));
            }
            PolicySpec::Linear { bias: true, .. } => (act_dim, obs_dim, act_dim * obs_dim),
            PolicySpec::Jordan {
                hidden, feedback, ..
            } => {
                let row_len = obs_dim + if feedback { act_dim } else { 0 };
                (hidden, row_len, hidden * row_len)
            }
        };
        let needed = self.num_params(obs_dim, act_dim);
        if params.len() != needed {
            return Err(crate::Error::invalid(
                "params",
                format!(
                    "has {} values but the controller needs {needed}",
                    params.len()
                ),
            ));
        }
        for (field, values) in [("mean", mean), ("std", std)] {
            if values.len() != obs_dim {
                return Err(crate::Error::invalid(
                    field,
                    format!(
                        "has {} values, the controller takes {obs_dim} observations",
                        values.len()
                    ),
                ));
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(crate::Error::invalid(field, "has a non-finite value"));
            }
        }
        if std.iter().any(|&s| s <= 0.0) {
            return Err(crate::Error::invalid("std", "every value must be positive"));
        }
        let mut folded = params.to_vec();
        for k in 0..rows {
            let row = &mut folded[k * row_len..k * row_len + obs_dim];
            let mut offset = 0.0;
            for ((w, m), s) in row.iter_mut().zip(mean).zip(std) {
                *w /= s;
                offset += *w * m;
            }
            folded[biases + k] -= offset;
        }
        Ok(folded)
    }

    /// Checks the spec; errors name the field (`policy.hidden`).
    pub fn validate(&self) -> crate::Result<()> {
        match *self {
            PolicySpec::Jordan { hidden: 0, .. } => {
                Err(crate::Error::invalid("policy.hidden", "must be at least 1"))
            }
            _ => Ok(()),
        }
    }
}

/// The largest parameter count a controller may have (2³¹): far above any controller of
/// the paper, and small enough that its vectors can be allocated.
pub const MAX_PARAMS: usize = 1 << 31;

/// How the initial parameter vector μ_init is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParamInit {
    /// i.i.d. N(0, 1), as PyBrain's networks (default).
    #[default]
    Normal,
    /// All zeros, as the 2008–2009 SPLA code.
    Zeros,
}

impl ParamInit {
    /// The initial vector of length `dim`, drawn from `rng`.
    pub fn sample(self, dim: usize, rng: &mut dyn rand::Rng) -> Vec<f64> {
        let mut v = vec![0.0; dim];
        if self == ParamInit::Normal {
            fill_standard_normal(rng, &mut v);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_counts_match_the_paper() {
        let lin = PolicySpec::default();
        assert_eq!(lin.num_params(4, 1), 4);
        let ship = PolicySpec::Linear {
            bias: true,
            output: Activation::Tanh,
        };
        assert_eq!(ship.num_params(3, 2), 8);
        let jordan = |h| PolicySpec::Jordan {
            hidden: h,
            output: Activation::Tanh,
            feedback: true,
        };
        // FlexCube: 20 sensor inputs + 12 fed-back outputs = 32 inputs, 10 hidden, 12 outputs.
        assert_eq!(jordan(10).num_params(20, 12), 462);
        // the biped without feedback: 41 inputs, 20 hidden, 11 outputs:
        // 20·41 + 20 + 11·20 + 11 = 1071 (with feedback, 52 inputs: 1291)
        let ff = |h| PolicySpec::Jordan {
            hidden: h,
            output: Activation::Tanh,
            feedback: false,
        };
        assert_eq!(ff(20).num_params(41, 11), 1071);
        assert_eq!(jordan(20).num_params(41, 11), 1291);
        // only the non-default feedback is written
        let text = serde_json::to_string(&jordan(10)).unwrap();
        assert!(!text.contains("feedback"), "{text}");
        let text = serde_json::to_string(&ff(10)).unwrap();
        assert!(text.contains(r#""feedback":false"#), "{text}");
        assert_eq!(serde_json::from_str::<PolicySpec>(&text).unwrap(), ff(10));
        for (spec, o, a) in [
            (ff(20), 41, 11),
            (lin, 4, 1),
            (ship, 3, 2),
            (jordan(10), 20, 12),
            (jordan(3), 5, 2),
        ] {
            assert_eq!(spec.build(o, a).num_params(), spec.num_params(o, a));
        }
    }

    #[test]
    fn folded_standardisation_acts_on_raw_observations_as_before() {
        let (o, a) = (3, 2);
        let mut rng = crate::rng::rng_from_seed(5);
        let mut draw = |n: usize| {
            let mut v = vec![0.0; n];
            fill_standard_normal(&mut rng, &mut v);
            v
        };
        let mean = draw(o);
        let std: Vec<f64> = draw(o).iter().map(|x| 0.1 + x.abs()).collect();
        let observations: Vec<Vec<f64>> = (0..6).map(|_| draw(o)).collect();
        let jordan = |feedback| PolicySpec::Jordan {
            hidden: 4,
            output: Activation::Tanh,
            feedback,
        };
        let linear = PolicySpec::Linear {
            bias: true,
            output: Activation::Linear,
        };
        for spec in [linear, jordan(true), jordan(false)] {
            let params = draw(spec.num_params(o, a));
            let folded = spec
                .fold_standardization(o, a, &params, &mean, &std)
                .unwrap();
            let (mut normed, mut plain) = (spec.build(o, a), spec.build(o, a));
            let (mut y, mut z) = (vec![0.0; a], vec![0.0; a]);
            // several steps: a Jordan network's context carries the outputs on
            for x in &observations {
                let standardised: Vec<f64> = (0..o).map(|i| (x[i] - mean[i]) / std[i]).collect();
                normed.act(&params, &standardised, &mut y);
                plain.act(&folded, x, &mut z);
                for (y, z) in y.iter().zip(&z) {
                    assert!(
                        (y - z).abs() <= 1e-12 * (1.0 + y.abs()),
                        "{spec:?}: {y} {z}"
                    );
                }
            }
            // only the first layer's observation columns and biases change
            if let PolicySpec::Jordan {
                hidden, feedback, ..
            } = spec
            {
                let n_in = o + if feedback { a } else { 0 };
                for k in 0..hidden {
                    let ctx = k * n_in + o..(k + 1) * n_in;
                    assert_eq!(folded[ctx.clone()], params[ctx]);
                }
                let out = hidden * n_in + hidden..params.len();
                assert_eq!(folded[out.clone()], params[out]);
            }
        }
        let field = |r: crate::Result<Vec<f64>>| match r.unwrap_err() {
            crate::Error::InvalidConfig { field, .. } => field,
            other => panic!("{other}"),
        };
        let j = jordan(true);
        let p = vec![0.0; j.num_params(o, a)];
        assert_eq!(
            field(PolicySpec::default().fold_standardization(o, a, &[0.0; 6], &mean, &std)),
            "policy.bias"
        );
        assert_eq!(
            field(j.fold_standardization(o, a, &p[1..], &mean, &std)),
            "params"
        );
        assert_eq!(
            field(j.fold_standardization(o, a, &p, &mean[1..], &std)),
            "mean"
        );
        assert_eq!(
            field(j.fold_standardization(o, a, &p, &mean, &[1.0, 0.0, 1.0])),
            "std"
        );
        assert_eq!(
            field(j.fold_standardization(o, a, &p, &[f64::NAN; 3], &std)),
            "mean"
        );
    }

    #[test]
    fn zero_hidden_units_rejected() {
        let err = PolicySpec::Jordan {
            hidden: 0,
            output: Activation::Tanh,
            feedback: true,
        }
        .validate()
        .unwrap_err();
        assert!(err.to_string().contains("policy.hidden"));
    }

    #[test]
    fn huge_hidden_layers_are_rejected_before_allocation() {
        let jordan = |h| PolicySpec::Jordan {
            hidden: h,
            output: Activation::Tanh,
            feedback: true,
        };
        assert_eq!(jordan(10).checked_num_params(20, 12), Some(462));
        assert_eq!(jordan(usize::MAX / 4).checked_num_params(20, 12), None);
        assert_eq!(jordan(usize::MAX / 4).num_params(20, 12), usize::MAX);
        let env = crate::testing::Quadratic::new(vec![0.0; 2]);
        assert_eq!(jordan(10).validate_for(&env).unwrap(), 10 * 3 + 10 + 20 + 2);
        for h in [usize::MAX / 4, 1 << 30] {
            let err = jordan(h).validate_for(&env).unwrap_err().to_string();
            assert!(err.contains("policy.hidden"), "{err}");
        }
    }
}
