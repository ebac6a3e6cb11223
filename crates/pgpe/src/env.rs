//! # Environments
//!
//! A Gymnasium-shaped environment interface in Rust form: caller-owned observation
//! buffers, no info dictionary, maximisation of returns.
//!
//! * [`Env::reset`] takes an optional seed (Gymnasium's `reset(seed=…)`): `Some(s)`
//!   re-seeds the environment's own generator, `None` continues it.
//! * [`Env::step`] clips the action to the action space, advances the simulation by one
//!   control step and returns the reward with Gymnasium's two end flags: `terminated`
//!   (a terminal state of the task, e.g. the pole fell) and `truncated` (the time limit).
//! * [`Env::max_return`] reports the known maximum return r_max when there is one
//!   (Table 1, version 4 of the paper divides by it).
//! * [`Env::episode_metrics`] reports named numbers about the episode just played
//!   beyond its return (the grasping arm's `success` and `held`), for evaluation reports.
//! * [`Env::max_steps`] is the time limit; [`crate::eval::rollout`] ends every episode
//!   there even if the environment never sets `truncated`.
//!
//! A [`MakeEnv`] is a recipe: experiment configs hold one, and every worker thread makes
//! its own environment from it ([`MakeEnv::make`] fails with the field that is wrong).

/// An axis-aligned box of real vectors: `low[i] ≤ x[i] ≤ high[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxSpace {
    /// Lower bounds (may be `-inf`).
    pub low: Vec<f64>,
    /// Upper bounds (may be `+inf`).
    pub high: Vec<f64>,
}

impl BoxSpace {
    /// A box with the given bounds. Panics in debug builds if lengths differ.
    pub fn new(low: Vec<f64>, high: Vec<f64>) -> Self {
        debug_assert_eq!(low.len(), high.len());
        BoxSpace { low, high }
    }

    /// The unbounded box of dimension `dim`.
    pub fn unbounded(dim: usize) -> Self {
        BoxSpace::new(vec![f64::NEG_INFINITY; dim], vec![f64::INFINITY; dim])
    }

    /// The box `[lo, hi]^dim`.
    pub fn uniform(dim: usize, lo: f64, hi: f64) -> Self {
        BoxSpace::new(vec![lo; dim], vec![hi; dim])
    }

    /// Dimension of the vectors in the box.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Whether `x` has the right length and lies inside the box.
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim()
            && x.iter()
                .zip(self.low.iter().zip(&self.high))
                .all(|(v, (lo, hi))| *v >= *lo && *v <= *hi)
    }

    /// Clips `x` into the box in place (NaN stays NaN).
    pub fn clip(&self, x: &mut [f64]) {
        for (v, (lo, hi)) in x.iter_mut().zip(self.low.iter().zip(&self.high)) {
            *v = v.clamp(*lo, *hi);
        }
    }
}

/// The result of one [`Env::step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// The reward of this step.
    pub reward: f64,
    /// The task reached a terminal state (e.g. the pole fell).
    pub terminated: bool,
    /// The time limit was reached without a terminal state.
    pub truncated: bool,
}

impl Transition {
    /// Whether the episode is over.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A reinforcement-learning environment with continuous observations and actions.
pub trait Env: Send {
    /// The box observations lie in.
    fn observation_space(&self) -> &BoxSpace;
    /// The box actions are clipped to.
    fn action_space(&self) -> &BoxSpace;
    /// Starts a new episode and writes the first observation into `obs`.
    /// `Some(seed)` re-seeds the environment's generator first; `None` continues it.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]);
    /// Applies `action` (clipped to the action space) for one control step and writes the
    /// next observation into `obs`. Calling it after the episode ended is a logic error.
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition;
    /// The time limit in steps.
    fn max_steps(&self) -> u32;
    /// The known maximum return r_max, if the task has one.
    fn max_return(&self) -> Option<f64> {
        None
    }
    /// Named numbers about the episode just played, beyond its return (default: none).
    /// The grasping arm reports `success` and `held` (1 or 0); an evaluation averages each
    /// over its episodes. Called once after an episode, never inside it.
    fn episode_metrics(&self) -> Vec<Metric> {
        Vec::new()
    }
}

/// One named number about an episode ([`Env::episode_metrics`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metric {
    /// A short lower-case name (`"success"`), the same for every episode of an environment.
    pub name: &'static str,
    /// Its value for the episode (a flag is 1 or 0).
    pub value: f64,
}

/// A recipe for environments: experiment configs hold one and every worker makes its own
/// environment from it.
///
/// ```
/// use pgpe::env::MakeEnv;
/// use pgpe::testing::Quadratic;
///
/// let env = Quadratic::new(vec![1.0, 2.0]).make()?;
/// assert_eq!(env.action_space().dim(), 2);
/// # Ok::<(), pgpe::Error>(())
/// ```
pub trait MakeEnv: Send + Sync {
    /// A new environment in its initial state; an invalid configuration is an
    /// [`Error::InvalidConfig`](crate::Error::InvalidConfig) naming the field.
    fn make(&self) -> crate::Result<Box<dyn Env>>;
    /// A short name for logs and plots.
    fn label(&self) -> String;
    /// Checks the configuration; the error names the offending field.
    fn validate(&self) -> crate::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_contains_and_clips() {
        let b = BoxSpace::uniform(2, -1.0, 1.0);
        assert!(b.contains(&[0.5, -1.0]));
        assert!(!b.contains(&[1.5, 0.0]));
        assert!(!b.contains(&[0.0]));
        let mut x = [3.0, -7.0];
        b.clip(&mut x);
        assert_eq!(x, [1.0, -1.0]);
    }
}
