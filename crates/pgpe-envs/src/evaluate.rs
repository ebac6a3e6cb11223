//! # Evaluating a saved controller
//!
//! A learning curve point is the mean return of the episodes a run *explored* with; what a
//! user wants of the result is how the controller itself does on fresh episodes.
//! [`evaluate`] plays a [`SavedController`]'s parameters (its final centre μ, no
//! exploration) on `episodes` episodes, episode e reset with seed `seed + e` (wrapping;
//! training resets with derived seeds, not these), so episode 0 is the one `pgpe render`
//! draws for the same seed. For the grasping arm each episode also records success (held
//! and lifted at the end) and held; the curriculum's
//! [`grasp_rates`](crate::rigid::arm::grasp_rates) are these flags' rates.
//!
//! Episodes run in parallel on the current rayon pool; each is a pure function of its
//! seed (the environment and the controller are reset with it), so the result is bitwise
//! identical for any thread count.

use pgpe::Result;
use pgpe::env::{Env, MakeEnv};
use pgpe::eval::{Scratch, rollout};
use pgpe::experiment::mean_std;
use pgpe::output::SavedController;
use pgpe::policy::{Policy, PolicySpec};
use rayon::prelude::*;

use crate::config::EnvConfig;
#[cfg(feature = "rigid")]
use crate::rigid::arm::Grasp;

/// One evaluation episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// The episode's reset seed.
    pub seed: u64,
    /// The undiscounted sum of rewards.
    pub ret: f64,
    /// Steps played.
    pub steps: u32,
    /// Grasping only: whether the object was held and lifted at the end.
    pub success: Option<bool>,
    /// Grasping only: whether both fingers touched the object at the end.
    pub held: Option<bool>,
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

/// What [`evaluate`] measured, episode by episode in seed order.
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

    /// The fraction of episodes that succeeded, for the grasping arm (`None` otherwise).
    pub fn success_rate(&self) -> Option<f64> {
        self.rate(|o| o.success)
    }

    /// The fraction of episodes that ended with the object held, for the grasping arm.
    pub fn held_rate(&self) -> Option<f64> {
        self.rate(|o| o.held)
    }

    fn rate(&self, flag: impl Fn(&Outcome) -> Option<bool>) -> Option<f64> {
        let flags: Option<Vec<bool>> = self.episodes.iter().map(flag).collect();
        let flags = flags.filter(|f| !f.is_empty())?;
        Some(flags.iter().filter(|&&f| f).count() as f64 / flags.len() as f64)
    }
}

/// One worker's environment: the grasping arm concretely (for its success flags), any
/// other behind the trait.
enum Player {
    Any(Box<dyn Env>),
    #[cfg(feature = "rigid")]
    Grasp(Box<Grasp>),
}

impl Player {
    fn new(config: &EnvConfig) -> Result<Self> {
        Ok(match config {
            #[cfg(feature = "rigid")]
            EnvConfig::Grasp(c) => Player::Grasp(Box::new(Grasp::new(c.clone())?)),
            other => Player::Any(other.make()),
        })
    }

    fn env(&mut self) -> &mut dyn Env {
        match self {
            Player::Any(env) => env.as_mut(),
            #[cfg(feature = "rigid")]
            Player::Grasp(env) => env.as_mut(),
        }
    }

    /// Success and held at the end of the episode just played (grasping only).
    fn flags(&self) -> (Option<bool>, Option<bool>) {
        match self {
            Player::Any(_) => (None, None),
            #[cfg(feature = "rigid")]
            Player::Grasp(g) => (Some(g.success()), Some(g.holding())),
        }
    }
}

/// Plays `saved`'s controller on `episodes` episodes from seeds `seed`, `seed + 1`, …
/// (see the [module docs](self)), calling `on_episode` after each. Fails if `saved` does
/// not [validate](SavedController::validate) or `episodes` is 0.
pub fn evaluate(
    saved: &SavedController<EnvConfig>,
    seed: u64,
    episodes: u64,
    on_episode: &(dyn Fn() + Sync),
) -> Result<Evaluation> {
    saved.validate()?;
    evaluate_params(
        &saved.env,
        &saved.policy,
        &saved.center,
        seed,
        episodes,
        on_episode,
    )
}

/// [`evaluate`] for parameters that are not in a file (the grasping curriculum's
/// [`grasp_rates`](crate::rigid::arm::grasp_rates)); `params` must have `policy`'s
/// parameter count and `env` must validate (the callers check both). Fails if `episodes`
/// is 0.
pub(crate) fn evaluate_params(
    env: &EnvConfig,
    policy: &PolicySpec,
    params: &[f64],
    seed: u64,
    episodes: u64,
    on_episode: &(dyn Fn() + Sync),
) -> Result<Evaluation> {
    if episodes == 0 {
        return Err(pgpe::Error::invalid("episodes", "must be at least 1"));
    }
    let episodes = (0..episodes)
        .into_par_iter()
        .map_init(
            || {
                // The callers validate `env`, so building cannot fail here.
                let mut player = Player::new(env).expect("validated environment");
                let e = player.env();
                let (obs, act) = (e.observation_space().dim(), e.action_space().dim());
                let policy: Box<dyn Policy> = policy.build(obs, act);
                let scratch = Scratch::for_env(player.env());
                (player, policy, scratch)
            },
            |(player, policy, scratch), e| {
                let seed = seed.wrapping_add(e);
                let episode = rollout(player.env(), policy.as_mut(), params, seed, scratch);
                let (success, held) = player.flags();
                on_episode();
                Outcome {
                    seed,
                    ret: episode.ret,
                    steps: episode.steps,
                    success,
                    held,
                }
            },
        )
        .collect();
    Ok(Evaluation { episodes })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(ret: f64, steps: u32) -> Outcome {
        Outcome {
            seed: 0,
            ret,
            steps,
            success: None,
            held: None,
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
        assert_eq!(odd.success_rate(), None);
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
    fn rates_count_the_flags() {
        let flagged = |success, held| Outcome {
            success: Some(success),
            held: Some(held),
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
        assert_eq!(eval.success_rate(), Some(0.25));
        assert_eq!(eval.held_rate(), Some(0.75));
    }
}
