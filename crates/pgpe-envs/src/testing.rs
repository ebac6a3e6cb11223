//! # Conformance checks for environments
//!
//! Contract checks every [`Env`] must pass, written against [`MakeEnv`] so that they run
//! unchanged on every [`EnvConfig`](crate::EnvConfig) (`tests/conformance.rs`) and on
//! environments defined elsewhere. Each check panics with a message naming the
//! environment's label and what broke; [`check_env`] runs them all.
//!
//! Episodes are driven by two action sources: the zero action and actions drawn
//! uniformly from the action space (from [−1, 1] along unbounded axes) by a generator
//! seeded from the episode's seed, so every check is itself reproducible.

use pgpe::env::{BoxSpace, Env, MakeEnv, Transition};
use pgpe::rng::{Rng, Stream, derive_seed, rng_from_seed};
use rand::RngExt;

/// How the checks choose actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Actions {
    /// Always the zero vector (clipped to the action space).
    Zero,
    /// Uniform draws from the action space, bounded to [−1, 1] where it is unbounded,
    /// from a generator seeded with the given seed.
    Uniform(u64),
}

/// What one episode produced, for comparison and inspection.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Episode {
    /// All observations, concatenated: the one of `reset`, then one per step.
    pub observations: Vec<f64>,
    /// One transition per step.
    pub transitions: Vec<Transition>,
}

impl Episode {
    /// The observations and rewards as bit patterns (so NaN equals NaN and −0 ≠ +0), with
    /// the end flags: equal keys mean bitwise-identical episodes.
    pub fn bits(&self) -> (Vec<u64>, Vec<(u64, bool, bool)>) {
        (
            self.observations.iter().map(|v| v.to_bits()).collect(),
            self.transitions
                .iter()
                .map(|t| (t.reward.to_bits(), t.terminated, t.truncated))
                .collect(),
        )
    }

    /// The undiscounted return.
    pub fn episode_return(&self) -> f64 {
        self.transitions.iter().map(|t| t.reward).sum()
    }
}

/// Fills `out` with the next action of `source`.
fn next_action(space: &BoxSpace, rng: &mut Rng, source: Actions, out: &mut [f64]) {
    for (a, (lo, hi)) in out.iter_mut().zip(space.low.iter().zip(&space.high)) {
        *a = match source {
            Actions::Zero => 0.0_f64.clamp(*lo, *hi),
            Actions::Uniform(_) => {
                let lo = if lo.is_finite() { *lo } else { -1.0 };
                let hi = if hi.is_finite() { *hi } else { 1.0 };
                if lo < hi {
                    rng.random_range(lo..=hi)
                } else {
                    lo
                }
            }
        };
    }
}

/// Runs one episode from `env.reset(seed)` until `terminated` or `truncated`.
///
/// The observation buffer is filled with NaN before every `reset` and `step`, so an
/// entry the environment forgets to write shows up as non-finite.
///
/// # Panics
///
/// If the episode has not ended after `max_steps` steps.
pub fn run_episode(env: &mut dyn Env, seed: Option<u64>, actions: Actions) -> Episode {
    let obs_dim = env.observation_space().dim();
    let act_dim = env.action_space().dim();
    let max_steps = env.max_steps();
    let mut rng = rng_from_seed(match actions {
        Actions::Zero => 0,
        Actions::Uniform(s) => s,
    });
    let mut obs = vec![f64::NAN; obs_dim];
    let mut action = vec![0.0; act_dim];
    let mut episode = Episode::default();
    env.reset(seed, &mut obs);
    episode.observations.extend_from_slice(&obs);
    loop {
        assert!(
            episode.transitions.len() < max_steps as usize,
            "episode did not end within max_steps = {max_steps} steps"
        );
        next_action(env.action_space(), &mut rng, actions, &mut action);
        obs.fill(f64::NAN);
        let t = env.step(&action, &mut obs);
        episode.observations.extend_from_slice(&obs);
        episode.transitions.push(t);
        if t.done() {
            return episode;
        }
    }
}

/// The action sources used for episode `i` of a check.
fn sources(seed: u64, i: u64) -> [Actions; 2] {
    [
        Actions::Zero,
        Actions::Uniform(derive_seed(seed, Stream::Strategy, i)),
    ]
}

/// The configuration validates, the label is non-empty, both spaces have dimension ≥ 1
/// with `low ≤ high`, `max_steps ≥ 1`, and a known maximum return is finite.
///
/// # Panics
///
/// If any of these fails.
pub fn check_config(make: &dyn MakeEnv) {
    let label = make.label();
    assert!(!label.is_empty(), "empty label");
    if let Err(e) = make.validate() {
        panic!("{label}: configuration does not validate: {e}");
    }
    let env = make.make().expect("the configuration makes an environment");
    for (name, space) in [
        ("observation", env.observation_space()),
        ("action", env.action_space()),
    ] {
        assert!(space.dim() >= 1, "{label}: empty {name} space");
        assert_eq!(space.low.len(), space.high.len(), "{label}: {name} bounds");
        assert!(
            space.low.iter().zip(&space.high).all(|(lo, hi)| lo <= hi),
            "{label}: {name} space has low > high"
        );
    }
    assert!(env.max_steps() >= 1, "{label}: max_steps = 0");
    if let Some(r) = env.max_return() {
        assert!(r.is_finite(), "{label}: max_return {r}");
    }
}

/// Seeded resets are reproducible: two fresh environments, and one that has already run
/// an episode from another seed, give bitwise-identical episodes from
/// `reset(Some(seed))` followed by `reset(None)` under the same actions.
///
/// # Panics
///
/// If any two of the three differ.
pub fn check_seeded_reset_reproducible(make: &dyn MakeEnv, seed: u64) {
    let label = make.label();
    let run = |env: &mut dyn Env| {
        sources(seed, 0).map(|actions| {
            [
                run_episode(env, Some(seed), actions).bits(),
                run_episode(env, None, actions).bits(),
            ]
        })
    };
    let first = run(make
        .make()
        .expect("the configuration makes an environment")
        .as_mut());
    let second = run(make
        .make()
        .expect("the configuration makes an environment")
        .as_mut());
    assert!(
        first == second,
        "{label}: two fresh environments differ from seed {seed}"
    );
    let mut used = make.make().expect("the configuration makes an environment");
    run_episode(used.as_mut(), Some(seed ^ 0x5eed), Actions::Uniform(1));
    assert!(
        run(used.as_mut()) == first,
        "{label}: reset(Some({seed})) depends on earlier episodes"
    );
}

/// Over `episodes` seeded episodes per action source: every observation (of `reset` and
/// of each step) has the observation space's dimension, is finite and lies in the
/// space, and every reward is finite.
///
/// # Panics
///
/// On the first violation.
pub fn check_observations_and_rewards(make: &dyn MakeEnv, seed: u64, episodes: u64) {
    let label = make.label();
    let mut env = make.make().expect("the configuration makes an environment");
    let space = env.observation_space().clone();
    for i in 0..episodes {
        let episode_seed = derive_seed(seed, Stream::Episode, i);
        for actions in sources(seed, i) {
            let ep = run_episode(env.as_mut(), Some(episode_seed), actions);
            for (k, obs) in ep.observations.chunks(space.dim()).enumerate() {
                assert!(
                    obs.iter().all(|v| v.is_finite()) && space.contains(obs),
                    "{label}: observation {k} of episode {i} ({actions:?}) is {obs:?}"
                );
            }
            for (k, t) in ep.transitions.iter().enumerate() {
                assert!(
                    t.reward.is_finite(),
                    "{label}: reward of step {} of episode {i} ({actions:?}) is {}",
                    k + 1,
                    t.reward
                );
            }
        }
    }
}

/// Over `episodes` seeded episodes per action source: every episode ends by
/// `max_steps` (checked by [`run_episode`]); `terminated` and `truncated` are never both
/// set; and `truncated` is set exactly when the episode lasted `max_steps` steps without
/// terminating.
///
/// # Panics
///
/// On the first violation.
pub fn check_episode_end(make: &dyn MakeEnv, seed: u64, episodes: u64) {
    let label = make.label();
    let mut env = make.make().expect("the configuration makes an environment");
    let max_steps = env.max_steps() as usize;
    for i in 0..episodes {
        let episode_seed = derive_seed(seed, Stream::Episode, i);
        for actions in sources(seed, i) {
            let ep = run_episode(env.as_mut(), Some(episode_seed), actions);
            let last = ep.transitions.last().copied().unwrap_or_else(|| {
                panic!("{label}: episode {i} ({actions:?}) has no steps");
            });
            let steps = ep.transitions.len();
            assert!(
                !(last.terminated && last.truncated),
                "{label}: episode {i} ({actions:?}) both terminated and truncated"
            );
            assert_eq!(
                last.truncated,
                steps == max_steps && !last.terminated,
                "{label}: episode {i} ({actions:?}) ended after {steps} of {max_steps} \
                 steps with {last:?}"
            );
        }
    }
}

/// Runs every check: [`check_config`], [`check_seeded_reset_reproducible`] for three
/// seeds, and [`check_observations_and_rewards`] and [`check_episode_end`] over
/// `episodes` episodes per action source.
///
/// # Panics
///
/// On the first failed check.
pub fn check_env(make: &dyn MakeEnv, episodes: u64) {
    check_config(make);
    for seed in [0, 1, 2010] {
        check_seeded_reset_reproducible(make, seed);
    }
    check_observations_and_rewards(make, 7, episodes);
    check_episode_end(make, 8, episodes);
}
