//! # Evaluation: returns from parameter vectors
//!
//! [`rollout`] plays one episode; an [`Evaluator`] plays one episode per candidate of a
//! [`Population`], each with its own episode seed, and writes the returns in order.
//! Because every episode resets its environment with its own seed and its policy state,
//! a return depends only on (candidate, seed): the sequential and the parallel
//! evaluators give bitwise-identical results for any thread count.

mod parallel;

pub use parallel::RayonEvaluator;

use std::sync::Arc;

use crate::Result;
use crate::env::{Env, MakeEnv};
use crate::policy::{Policy, PolicySpec};
use crate::strategy::Population;

/// Buffers one episode needs (observation, action); reused across episodes.
#[derive(Clone, Debug)]
pub struct Scratch {
    obs: Vec<f64>,
    action: Vec<f64>,
}

impl Scratch {
    /// Buffers for an environment.
    pub fn for_env(env: &dyn Env) -> Self {
        Scratch {
            obs: vec![0.0; env.observation_space().dim()],
            action: vec![0.0; env.action_space().dim()],
        }
    }
}

/// One episode and what it gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode {
    /// The undiscounted sum of rewards.
    pub ret: f64,
    /// Steps taken.
    pub steps: u32,
}

/// Plays one episode of `params` on `env`: reset the policy and the environment (with
/// `seed`), then observe → act → step until terminated or truncated. The return is the
/// plain sum of rewards (NaN and infinities pass through; the caller checks).
pub fn rollout(
    env: &mut dyn Env,
    policy: &mut dyn Policy,
    params: &[f64],
    seed: u64,
    scratch: &mut Scratch,
) -> Episode {
    policy.reset();
    env.reset(Some(seed), &mut scratch.obs);
    let mut ret = 0.0;
    let mut steps = 0;
    loop {
        policy.act(params, &scratch.obs, &mut scratch.action);
        let t = env.step(&scratch.action, &mut scratch.obs);
        ret += t.reward;
        steps += 1;
        if t.done() {
            return Episode { ret, steps };
        }
    }
}

/// Evaluates whole populations.
pub trait Evaluator: Send {
    /// Plays candidate `i` with episode seed `seeds[i]` and writes its return to
    /// `returns[i]`. `seeds` and `returns` have one entry per candidate.
    fn evaluate(&mut self, pop: &Population, seeds: &[u64], returns: &mut [f64]) -> Result<()>;
}

/// One environment and one policy, candidates in order on the calling thread.
pub struct SequentialEvaluator {
    env: Box<dyn Env>,
    policy: Box<dyn Policy>,
    scratch: Scratch,
}

impl SequentialEvaluator {
    /// An evaluator for the environments of `make` and the controller `spec`.
    pub fn new(make: &dyn MakeEnv, spec: &PolicySpec) -> Self {
        let env = make.make();
        let policy = spec.build(env.observation_space().dim(), env.action_space().dim());
        let scratch = Scratch::for_env(env.as_ref());
        SequentialEvaluator {
            env,
            policy,
            scratch,
        }
    }

    /// The same from a shared recipe.
    pub fn from_arc(make: &Arc<dyn MakeEnv>, spec: &PolicySpec) -> Self {
        SequentialEvaluator::new(make.as_ref(), spec)
    }
}

impl Evaluator for SequentialEvaluator {
    fn evaluate(&mut self, pop: &Population, seeds: &[u64], returns: &mut [f64]) -> Result<()> {
        debug_assert_eq!(pop.len(), seeds.len());
        for ((params, &seed), r) in pop.rows().zip(seeds).zip(returns.iter_mut()) {
            *r = rollout(
                self.env.as_mut(),
                self.policy.as_mut(),
                params,
                seed,
                &mut self.scratch,
            )
            .ret;
        }
        Ok(())
    }
}
