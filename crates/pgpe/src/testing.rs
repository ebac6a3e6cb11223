//! # Toy tasks for tests, doctests and examples
//!
//! * [`Quadratic`]: a one-step task with return −‖a − target‖²; with the default linear
//!   policy (no bias) and its constant observation 1, the action equals θ, so the task is
//!   the sphere function in parameter space; [`Quadratic::bounded`] returns
//!   1/(1 + ‖a − target‖²) instead, finite wherever a is (a diverging centre shows as a
//!   non-finite centre, not as a non-finite return).
//! * [`LinearSystem`]: a multi-step regulator x ← x + 0.1·a with reward −‖x‖², random
//!   start states from the reset seed, for tests that need episodes of many steps (the
//!   action-noise rollouts of REINFORCE and eNAC).
//! * [`NanAfter`]: a one-step task whose reward turns NaN after a given number of
//!   episodes, to test how runs stop on non-finite returns.
//! * [`sys_and_no_sys`]: the two arms of most experiment tests.

use crate::env::{BoxSpace, Env, MakeEnv, Transition};
use crate::experiment::Arm;
use crate::rng::{Rng, rng_from_seed, standard_normal};
use crate::strategy::{PgpeConfig, PgpeSampling, StrategyConfig};

/// One step, observation `[1.0]`, return −‖action − target‖² (serialises as its
/// target, for the output tests).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Quadratic {
    target: Vec<f64>,
    #[serde(skip)]
    bounded: bool,
    #[serde(skip)]
    obs_space: BoxSpace,
    #[serde(skip)]
    act_space: BoxSpace,
}

impl Quadratic {
    /// A task whose best action is `target`.
    pub fn new(target: Vec<f64>) -> Self {
        let dim = target.len();
        Quadratic {
            target,
            bounded: false,
            obs_space: BoxSpace::uniform(1, 1.0, 1.0),
            act_space: BoxSpace::unbounded(dim),
        }
    }

    /// The task with return 1/(1 + ‖action − target‖²).
    pub fn bounded(target: Vec<f64>) -> Self {
        Quadratic {
            bounded: true,
            ..Quadratic::new(target)
        }
    }
}

impl Env for Quadratic {
    fn observation_space(&self) -> &BoxSpace {
        &self.obs_space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.act_space
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) {
        obs[0] = 1.0;
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        obs[0] = 1.0;
        let d: f64 = action
            .iter()
            .zip(&self.target)
            .map(|(a, t)| (a - t) * (a - t))
            .sum();
        Transition {
            reward: if self.bounded { 1.0 / (1.0 + d) } else { -d },
            terminated: true,
            truncated: false,
        }
    }
    fn max_steps(&self) -> u32 {
        1
    }
    fn max_return(&self) -> Option<f64> {
        None
    }
}

impl MakeEnv for Quadratic {
    fn make(&self) -> crate::Result<Box<dyn Env>> {
        Ok(Box::new(self.clone()))
    }
    fn label(&self) -> String {
        format!("quadratic({})", self.target.len())
    }
}

/// [`Quadratic`] whose reward is NaN from episode `after` on (counted per environment
/// instance, by resets).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NanAfter {
    inner: Quadratic,
    after: u64,
    #[serde(skip)]
    resets: u64,
}

impl NanAfter {
    /// A task of dimension `dim` that returns NaN from its `after`-th episode on.
    pub fn new(dim: usize, after: u64) -> Self {
        NanAfter {
            inner: Quadratic::new(vec![0.0; dim]),
            after,
            resets: 0,
        }
    }
}

impl Env for NanAfter {
    fn observation_space(&self) -> &BoxSpace {
        self.inner.observation_space()
    }
    fn action_space(&self) -> &BoxSpace {
        self.inner.action_space()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) {
        self.resets += 1;
        self.inner.reset(seed, obs);
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        let mut t = self.inner.step(action, obs);
        if self.resets > self.after {
            t.reward = f64::NAN;
        }
        t
    }
    fn max_steps(&self) -> u32 {
        1
    }
}

impl MakeEnv for NanAfter {
    fn make(&self) -> crate::Result<Box<dyn Env>> {
        Ok(Box::new(self.clone()))
    }
    fn label(&self) -> String {
        "nan_after".into()
    }
}

/// A `dim`-dimensional integrator x_{t+1} = x_t + 0.1·a_t, observation x, reward −‖x_{t+1}‖²,
/// `steps` steps (truncated), x₀ ~ N(0, I) from the reset seed. A linear policy a = −k·x
/// with 0 < k < 20 is stabilising; the best is k = 10 (x reaches 0 in one step).
#[derive(Clone, Debug)]
pub struct LinearSystem {
    steps: u32,
    t: u32,
    x: Vec<f64>,
    rng: Rng,
    space: BoxSpace,
}

impl LinearSystem {
    /// A regulator of dimension `dim` with episodes of `steps` steps.
    pub fn new(dim: usize, steps: u32) -> Self {
        LinearSystem {
            steps,
            t: 0,
            x: vec![0.0; dim],
            rng: rng_from_seed(0),
            space: BoxSpace::unbounded(dim),
        }
    }
}

impl Env for LinearSystem {
    fn observation_space(&self) -> &BoxSpace {
        &self.space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.space
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) {
        if let Some(s) = seed {
            self.rng = rng_from_seed(s);
        }
        self.t = 0;
        for (x, o) in self.x.iter_mut().zip(obs.iter_mut()) {
            *x = standard_normal(&mut self.rng);
            *o = *x;
        }
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        self.t += 1;
        let mut cost = 0.0;
        for ((x, a), o) in self.x.iter_mut().zip(action).zip(obs.iter_mut()) {
            *x += 0.1 * a;
            cost += *x * *x;
            *o = *x;
        }
        Transition {
            reward: -cost,
            terminated: false,
            truncated: self.t >= self.steps,
        }
    }
    fn max_steps(&self) -> u32 {
        self.steps
    }
}

impl MakeEnv for LinearSystem {
    fn make(&self) -> crate::Result<Box<dyn Env>> {
        Ok(Box::new(self.clone()))
    }
    fn label(&self) -> String {
        format!("linear_system({})", self.x.len())
    }
}

/// Two experiment arms: `"SyS"` (PGPE's defaults) and `"no SyS"` (one unmirrored sample).
pub fn sys_and_no_sys() -> Vec<Arm> {
    vec![
        Arm {
            label: "SyS".into(),
            strategy: StrategyConfig::default(),
        },
        Arm {
            label: "no SyS".into(),
            strategy: StrategyConfig::Pgpe(PgpeConfig {
                sampling: PgpeSampling::Plain,
                samples: 1,
                ..PgpeConfig::default()
            }),
        },
    ]
}
