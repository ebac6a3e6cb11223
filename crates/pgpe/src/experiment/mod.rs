//! # Experiments: arms × runs × an episode budget
//!
//! An [`ExperimentConfig`] (one TOML file) names an environment, a controller, the
//! strategies to compare (arms), the number of independent runs (40 in the paper) and
//! the episode budget. [`run_experiment`] plays every (arm, run) pair in parallel and
//! aggregates each arm's runs into a [`Curve`]: mean and sample standard deviation over
//! runs at every grid point (the paper plots mean ± ½ std).
//!
//! Randomness of run r (the same for every arm, so arms are compared on the same start
//! states and the same μ_init):
//!
//! ```text
//! run_seed = derive_seed(seed, Run, r)
//! μ_init   ~ init,  from derive_seed(run_seed, Init, 0)
//! strategy draws    from derive_seed(run_seed, Strategy, 0)
//! episode e reset   with derive_seed(run_seed, Episode, e)
//! ```

mod curve;

pub use curve::{ArmSummary, Curve};

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::env::MakeEnv;
use crate::eval::{Evaluator, SequentialEvaluator};
use crate::policy::{ParamInit, PolicySpec};
use crate::rng::{Rng, Stream, derive_seed, rng_from_seed};
use crate::strategy::{Strategy, StrategyConfig, TaskInfo};
use crate::train::{Observer, RunHistory, TrainConfig, train};
use crate::{Error, Result};

/// One compared method: a label for legends and tables, and its strategy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arm {
    /// Legend label (`"PGPE (SyS)"`).
    pub label: String,
    /// The strategy and its settings (default: PGPE with the paper's settings).
    #[serde(default)]
    pub strategy: StrategyConfig,
}

fn default_runs() -> usize {
    40
}
fn default_seed() -> u64 {
    2010
}
fn default_episodes() -> u64 {
    TrainConfig::default().episodes
}
fn default_record_every() -> u64 {
    TrainConfig::default().record_every
}
fn default_window() -> usize {
    TrainConfig::default().window
}

/// A whole experiment, as read from TOML; `E` is the environment config type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig<E> {
    /// Name for titles and logs.
    pub name: String,
    /// Independent runs per arm (default: 40).
    #[serde(default = "default_runs")]
    pub runs: usize,
    /// Experiment seed (default: 2010).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Episode budget per run (default: 4000).
    #[serde(default = "default_episodes")]
    pub episodes: u64,
    /// Episodes between curve points (default: 20).
    #[serde(default = "default_record_every")]
    pub record_every: u64,
    /// Episodes averaged into each curve point (default: 50).
    #[serde(default = "default_window")]
    pub window: usize,
    /// How μ_init is drawn (default: normal, N(0, 1)).
    #[serde(default)]
    pub init: ParamInit,
    /// The environment.
    pub env: E,
    /// The controller (default: linear, no bias).
    #[serde(default)]
    pub policy: PolicySpec,
    /// The compared strategies.
    pub arms: Vec<Arm>,
}

impl<E: MakeEnv> ExperimentConfig<E> {
    /// The per-run training settings.
    pub fn train_config(&self) -> TrainConfig {
        TrainConfig {
            episodes: self.episodes,
            record_every: self.record_every,
            window: self.window,
        }
    }

    /// Checks everything that can be checked before running; errors name the field
    /// (`arms[1].strategy.samples`).
    pub fn validate(&self) -> Result<()> {
        if self.runs == 0 {
            return Err(Error::invalid("runs", "must be at least 1"));
        }
        if self.arms.is_empty() {
            return Err(Error::invalid("arms", "at least one arm is needed"));
        }
        self.train_config().validate()?;
        self.env.validate()?;
        self.policy.validate()?;
        let env = self.env.make();
        let dim = self
            .policy
            .num_params(env.observation_space().dim(), env.action_space().dim());
        for (i, arm) in self.arms.iter().enumerate() {
            if arm.label.trim().is_empty() {
                return Err(Error::invalid(
                    format!("arms[{i}].label"),
                    "must not be empty",
                ));
            }
            if self.arms[..i].iter().any(|a| a.label == arm.label) {
                return Err(Error::invalid(
                    format!("arms[{i}].label"),
                    format!("duplicate label {:?}", arm.label),
                ));
            }
            arm.strategy
                .build(&vec![0.0; dim], &TaskInfo::of(env.as_ref()))
                .map_err(|e| e.in_field(&format!("arms[{i}]")))?;
        }
        Ok(())
    }

    /// The seed of run `r`.
    pub fn run_seed(&self, run: usize) -> u64 {
        derive_seed(self.seed, Stream::Run, run as u64)
    }
}

/// One finished (arm, run).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Arm index.
    pub arm: usize,
    /// The run's history.
    pub history: RunHistory,
}

/// Everything an experiment produced.
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentResult {
    /// Arm labels, in config order.
    pub labels: Vec<String>,
    /// Finished runs, ordered by (arm, run).
    pub runs: Vec<RunResult>,
    /// One curve per arm (over the finished runs).
    pub curves: Vec<Curve>,
}

/// An experiment stopped by an error; `partial` holds the runs that finished.
#[derive(Debug)]
pub struct ExperimentFailure {
    /// The first error, in (arm, run) order.
    pub error: Error,
    /// The runs that finished, aggregated.
    pub partial: ExperimentResult,
}

/// Progress of an experiment, reported after each finished run.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Runs finished so far (over all arms).
    pub done: usize,
    /// Runs in total.
    pub total: usize,
}

/// Plays every (arm, run) of `cfg` on the current rayon pool (install a pool to choose the
/// thread count) and aggregates the curves. `on_progress` is called after each run.
/// Results are bitwise identical for any thread count.
pub fn run_experiment<E: MakeEnv + Clone + 'static>(
    cfg: &ExperimentConfig<E>,
    on_progress: &(dyn Fn(Progress) + Sync),
) -> std::result::Result<ExperimentResult, Box<ExperimentFailure>> {
    let fail = |error| {
        Box::new(ExperimentFailure {
            error,
            partial: aggregate(cfg, Vec::new()),
        })
    };
    cfg.validate().map_err(fail)?;
    let make: Arc<dyn MakeEnv> = Arc::new(cfg.env.clone());
    let total = cfg.arms.len() * cfg.runs;
    let done = AtomicUsize::new(0);
    let outcomes: Vec<Result<RunResult>> = (0..total)
        .into_par_iter()
        .with_max_len(1)
        .map(|job| {
            let (arm, run) = (job / cfg.runs, job % cfg.runs);
            let mut evaluator = SequentialEvaluator::from_arc(&make, &cfg.policy);
            let history = run_one(cfg, arm, run, &mut evaluator, &mut ());
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            on_progress(Progress { done: d, total });
            history.map(|history| RunResult { arm, history })
        })
        .collect();
    let mut runs = Vec::with_capacity(total);
    let mut first_error = None;
    for (job, outcome) in outcomes.into_iter().enumerate() {
        match outcome {
            Ok(r) => runs.push(r),
            Err(e) => {
                if first_error.is_none() {
                    first_error = Some(Error::Arm {
                        label: cfg.arms[job / cfg.runs].label.clone(),
                        source: Box::new(e),
                    });
                }
            }
        }
    }
    let result = aggregate(cfg, runs);
    match first_error {
        None => Ok(result),
        Some(error) => Err(Box::new(ExperimentFailure {
            error,
            partial: result,
        })),
    }
}

/// Plays run `run` of arm `arm` with `evaluator` (which must evaluate `cfg.env` with
/// `cfg.policy`), with exactly the seeds [`run_experiment`] uses: `pgpe train` with seed
/// S reproduces run 0 of an experiment with seed S.
pub fn run_one<E: MakeEnv>(
    cfg: &ExperimentConfig<E>,
    arm: usize,
    run: usize,
    evaluator: &mut dyn Evaluator,
    observer: &mut dyn Observer,
) -> Result<RunHistory> {
    let (mut strategy, mut rng) = start_run(cfg, arm, run)?;
    train(
        strategy.as_mut(),
        evaluator,
        &cfg.train_config(),
        run,
        cfg.run_seed(run),
        &mut rng,
        observer,
    )
}

/// The strategy (at its μ_init) and the generator that run `run` of arm `arm` starts
/// with. [`run_one`] trains them once; a curriculum trains the same pair through its
/// stages, calling [`train`] once per stage.
pub fn start_run<E: MakeEnv>(
    cfg: &ExperimentConfig<E>,
    arm: usize,
    run: usize,
) -> Result<(Box<dyn Strategy>, Rng)> {
    let env = cfg.env.make();
    let dim = cfg
        .policy
        .num_params(env.observation_space().dim(), env.action_space().dim());
    let run_seed = cfg.run_seed(run);
    let init = cfg.init.sample(
        dim,
        &mut rng_from_seed(derive_seed(run_seed, Stream::Init, 0)),
    );
    let strategy = cfg.arms[arm]
        .strategy
        .build(&init, &TaskInfo::of(env.as_ref()))?;
    Ok((
        strategy,
        rng_from_seed(derive_seed(run_seed, Stream::Strategy, 0)),
    ))
}

impl ExperimentResult {
    /// Aggregates finished runs (ordered by (arm, run)) into one curve per arm of
    /// `labels`, as [`run_experiment`] does; an arm without runs gets an empty curve.
    pub fn from_runs(labels: Vec<String>, runs: Vec<RunResult>) -> Self {
        let curves = labels
            .iter()
            .enumerate()
            .map(|(i, label)| {
                let histories: Vec<&RunHistory> = runs
                    .iter()
                    .filter(|r| r.arm == i)
                    .map(|r| &r.history)
                    .collect();
                Curve::from_runs(label, &histories)
            })
            .collect();
        ExperimentResult {
            labels,
            runs,
            curves,
        }
    }
}

fn aggregate<E>(cfg: &ExperimentConfig<E>, runs: Vec<RunResult>) -> ExperimentResult {
    ExperimentResult::from_runs(cfg.arms.iter().map(|a| a.label.clone()).collect(), runs)
}
