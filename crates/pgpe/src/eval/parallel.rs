//! Parallel evaluation over the candidates of a population with rayon.

use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use super::{Evaluator, Scratch, rollout};
use crate::Result;
use crate::env::{Env, MakeEnv};
use crate::policy::{Policy, PolicySpec};
use crate::strategy::Population;

struct Worker {
    env: Box<dyn Env>,
    policy: Box<dyn Policy>,
    scratch: Scratch,
}

/// Evaluates candidates in parallel on the current rayon pool. Each pool thread keeps its
/// own environment and policy (made once, reused), so no state is shared between
/// episodes; results equal [`super::SequentialEvaluator`]'s bit for bit.
pub struct RayonEvaluator {
    make: Arc<dyn MakeEnv>,
    spec: PolicySpec,
    /// One worker slot per pool thread (index = rayon thread index); the slot of the
    /// thread calling from outside the pool is the last one.
    workers: Vec<Mutex<Option<Worker>>>,
}

impl RayonEvaluator {
    /// An evaluator for the environments of `make` and the controller `spec`.
    pub fn new(make: Arc<dyn MakeEnv>, spec: PolicySpec) -> Self {
        RayonEvaluator {
            make,
            spec,
            workers: Vec::new(),
        }
    }
}

impl Evaluator for RayonEvaluator {
    fn evaluate(&mut self, pop: &Population, seeds: &[u64], returns: &mut [f64]) -> Result<()> {
        let threads = rayon::current_num_threads() + 1;
        if self.workers.len() < threads {
            self.workers.resize_with(threads, || Mutex::new(None));
        }
        let (make, spec, workers) = (&self.make, &self.spec, &self.workers);
        returns
            .par_iter_mut()
            .zip(seeds.par_iter())
            .enumerate()
            .for_each(|(i, (r, &seed))| {
                let slot = rayon::current_thread_index().unwrap_or(threads - 1);
                let mut guard = workers[slot].lock().unwrap_or_else(|e| e.into_inner());
                let w = guard.get_or_insert_with(|| {
                    let env = make.make();
                    let policy =
                        spec.build(env.observation_space().dim(), env.action_space().dim());
                    let scratch = Scratch::for_env(env.as_ref());
                    Worker {
                        env,
                        policy,
                        scratch,
                    }
                });
                *r = rollout(
                    w.env.as_mut(),
                    w.policy.as_mut(),
                    pop.row(i),
                    seed,
                    &mut w.scratch,
                )
                .ret;
            });
        Ok(())
    }
}
