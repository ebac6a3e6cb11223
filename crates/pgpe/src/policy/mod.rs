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
