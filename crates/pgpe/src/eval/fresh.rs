//! # Evaluating parameters on fresh episodes
//!
//! A learning-curve point is the mean return of the episodes a run *explored* with; what a
//! user wants of a result is how the controller itself does on fresh episodes.
//! [`evaluate_fresh`] plays a parameter vector (a run's final centre μ, no exploration) on
//! `episodes` episodes, episode e reset with seed `seed + e` (wrapping; training resets
//! with derived seeds, not these), and collects each episode's return, length and the
//! environment's episode metrics ([`Env::episode_metrics`](crate::env::Env::episode_metrics): the grasping arm's success and
//! held flags).
//!
//! Episodes run in parallel on the current rayon pool; each is a pure function of its seed
//! (the environment and the controller are reset with it), so the result is bitwise
//! identical for any thread count.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::Worker;
use crate::env::{MakeEnv, Metric};
use crate::experiment::mean_std;
use crate::policy::PolicySpec;
use crate::{Error, Result};

/// One evaluation episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The episode's reset seed.
    pub seed: u64,
    /// The undiscounted sum of rewards.
    pub ret: f64,
    /// Steps played.
    pub steps: u32,
    /// The environment's metrics of the episode ([`Env::episode_metrics`](crate::env::Env::episode_metrics)).
    pub metrics: Vec<Metric>,
}

impl Outcome {
    /// The value of metric `name`, if the environment reported it.
    pub fn metric(&self, name: &str) -> Option<f64> {
        self.metrics
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.value)
    }
}

/// Summary statistics of the returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    /// Mean return.
    pub mean: f64,
    /// Sample standard deviation of the returns (0 for one episode).
    pub std: f64,
    /// Smallest return.
    pub min: f64,
    /// Median return (the mean of the two middle ones for an even count).
    pub median: f64,
    /// Largest return.
    pub max: f64,
    /// Mean episode length in steps.
    pub mean_steps: f64,
}

/// What [`evaluate_fresh`] measured, episode by episode in seed order.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The episodes, episode e with seed `seed + e`.
    pub episodes: Vec<Outcome>,
}

impl Evaluation {
    /// Mean, std, min, median, max of the returns and the mean length. NaN returns sort
    /// last (a diverged episode shows as a NaN mean, never as a hidden minimum).
    pub fn stats(&self) -> Stats {
        let returns = || self.episodes.iter().map(|o| o.ret);
        let (mean, std) = mean_std(returns());
        let mut sorted: Vec<f64> = returns().collect();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median = match n {
            0 => f64::NAN,
            _ if n % 2 == 1 => sorted[n / 2],
            _ => 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]),
        };
        let steps = self.episodes.iter().map(|o| f64::from(o.steps));
        Stats {
            mean,
            std,
            min: sorted.first().copied().unwrap_or(f64::NAN),
            median,
            max: sorted.last().copied().unwrap_or(f64::NAN),
            mean_steps: steps.sum::<f64>() / n.max(1) as f64,
        }
    }

    /// The names of the environment's episode metrics ([`Env::episode_metrics`](crate::env::Env::episode_metrics)), in
    /// its order (those of the first episode).
    pub fn metric_names(&self) -> Vec<&'static str> {
        self.episodes
            .first()
            .map_or_else(Vec::new, |o| o.metrics.iter().map(|m| m.name).collect())
    }

    /// The mean of metric `name` over the episodes (for a flag: the fraction of episodes
    /// where it is 1); `None` when some episode lacks it or there are no episodes.
    pub fn metric_mean(&self, name: &str) -> Option<f64> {
        let values: Option<Vec<f64>> = self.episodes.iter().map(|o| o.metric(name)).collect();
        let values = values.filter(|v| !v.is_empty())?;
        Some(values.iter().sum::<f64>() / values.len() as f64)
    }
}

/// Plays `params` with the controller `policy` on `episodes` episodes of the environments
/// of `make`, from seeds `seed`, `seed + 1`, … (see the [module docs](self)), calling
/// `progress` with the number of episodes played so far after each. Fails if `make`
/// cannot make an environment, `params` has not the controller's parameter count or a
/// non-finite value (named `center`), or `episodes` is 0.
pub fn evaluate_fresh(
    make: &dyn MakeEnv,
    policy: &PolicySpec,
    params: &[f64],
    seed: u64,
    episodes: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Evaluation> {
    if episodes == 0 {
        return Err(Error::invalid("episodes", "must be at least 1"));
    }
    let probe = make.make()?;
    let needed = policy.num_params_for(probe.as_ref());
    if params.len() != needed {
        return Err(Error::invalid(
            "center",
            format!(
                "has {} values but the controller needs {needed}",
                params.len()
            ),
        ));
    }
    if params.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("center", "has a non-finite value"));
    }
    let played = AtomicU64::new(0);
    let episodes = (0..episodes)
        .into_par_iter()
        .map_init(
            || Worker::new(make, policy),
            |worker, e| {
                let worker = worker
                    .as_mut()
                    .map_err(|e| Error::invalid("env", e.to_string()))?;
                let seed = seed.wrapping_add(e);
                let (episode, metrics) = worker.play_fresh(params, seed);
                progress(played.fetch_add(1, Ordering::Relaxed) + 1);
                Ok(Outcome {
                    seed,
                    ret: episode.ret,
                    steps: episode.steps,
                    metrics,
                })
            },
        )
        .collect::<Result<Vec<Outcome>>>()?;
    Ok(Evaluation { episodes })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{MakeEnv, Metric};
    use crate::eval::{Scratch, rollout};
    use crate::testing::LinearSystem;

    fn outcome(ret: f64, steps: u32) -> Outcome {
        Outcome {
            seed: 0,
            ret,
            steps,
            metrics: Vec::new(),
        }
    }

    #[test]
    fn stats_by_hand() {
        let eval = Evaluation {
            episodes: vec![
                outcome(3.0, 10),
                outcome(1.0, 20),
                outcome(2.0, 30),
                outcome(6.0, 40),
            ],
        };
        let s = eval.stats();
        assert_eq!(s.mean, 3.0);
        // Deviations 0, −2, −1, 3: sum of squares 14 over n − 1 = 3.
        assert_eq!(s.std, (14.0f64 / 3.0).sqrt());
        assert_eq!((s.min, s.median, s.max), (1.0, 2.5, 6.0));
        assert_eq!(s.mean_steps, 25.0);
        let odd = Evaluation {
            episodes: vec![outcome(5.0, 1), outcome(-1.0, 1), outcome(2.0, 1)],
        };
        assert_eq!(odd.stats().median, 2.0);
        assert_eq!(odd.metric_mean("success"), None);
        assert!(odd.metric_names().is_empty());
    }

    #[test]
    fn episode_e_is_the_rollout_from_seed_plus_e_on_any_thread_count() {
        let env = LinearSystem::new(2, 20);
        let policy = PolicySpec::default();
        let params = [0.3, -0.2, 0.1, 0.4];
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| evaluate_fresh(&env, &policy, &params, u64::MAX - 1, 5, &|_| ()))
                .unwrap()
        };
        let one = on(1);
        assert_eq!(one, on(2));
        let seeds: Vec<u64> = one.episodes.iter().map(|o| o.seed).collect();
        assert_eq!(seeds, [u64::MAX - 1, u64::MAX, 0, 1, 2], "seed + e wraps");
        let mut e = env.make().unwrap();
        let mut p = policy.build(2, 2);
        let mut scratch = Scratch::for_env(e.as_ref());
        for o in &one.episodes {
            let ep = rollout(
                e.as_mut(),
                p.as_mut(),
                &params,
                o.seed,
                None,
                &mut scratch,
                |_| (),
            );
            assert_eq!((o.ret.to_bits(), o.steps), (ep.ret.to_bits(), ep.steps));
        }
        let err = evaluate_fresh(&env, &policy, &params, 0, 0, &|_| ()).unwrap_err();
        assert!(err.to_string().contains("episodes"));
        let err = evaluate_fresh(&env, &policy, &params[..2], 0, 1, &|_| ()).unwrap_err();
        assert!(err.to_string().contains("center"), "{err}");
    }

    #[test]
    fn a_nan_return_shows_in_the_mean_and_sorts_last() {
        let eval = Evaluation {
            episodes: vec![outcome(f64::NAN, 1), outcome(1.0, 1), outcome(2.0, 1)],
        };
        let s = eval.stats();
        assert!(s.mean.is_nan());
        assert_eq!(s.min, 1.0);
        assert!(s.max.is_nan());
    }

    #[test]
    fn metric_means_count_the_flags() {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let flagged = |success, held| Outcome {
            metrics: vec![
                Metric {
                    name: "success",
                    value: flag(success),
                },
                Metric {
                    name: "held",
                    value: flag(held),
                },
            ],
            ..outcome(0.0, 1)
        };
        let eval = Evaluation {
            episodes: vec![
                flagged(true, true),
                flagged(false, true),
                flagged(false, false),
                flagged(false, true),
            ],
        };
        assert_eq!(eval.metric_mean("success"), Some(0.25));
        assert_eq!(eval.metric_mean("held"), Some(0.75));
        assert_eq!(eval.metric_names(), ["success", "held"]);
        assert_eq!(eval.metric_mean("other"), None);
    }
}
