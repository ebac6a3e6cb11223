//! # Experiments: arms × runs × an episode budget
//!
//! An [`ExperimentConfig`] (one TOML file) names an environment, a controller, the
//! strategies to compare (arms), the number of independent runs (40 in the paper) and
//! the episode budget. [`run_experiment`] plays every (arm, run) pair in parallel and
//! aggregates each arm's runs into a [`Curve`]: mean and sample standard deviation over
//! runs at every grid point (the paper plots mean ± ½ std). [`resume_experiment`] plays
//! only the pairs not yet finished (an interrupted experiment, its finished runs read
//! back with [`crate::output::RunStore`]) and hands each new run to the observer's
//! `on_run` as it finishes. [`run_stages`] carries each run through several stages.
//!
//! Randomness of run r (the same for every arm, so arms are compared on the same start
//! states and the same μ_init):
//!
//! ```text
//! run_seed = derive_seed(seed, Run, r)
//! μ_init   ~ init,  from derive_seed(run_seed, Init, 0)
//! strategy draws    from derive_seed(run_seed, Strategy, 0)
//! episode e reset   with derive_seed(run_seed, Episode, e)
//! held-out start j  with derive_seed(run_seed, Eval, j)     (eval_every)
//! ```
//!
//! With `eval_every` (off unless set) each run also evaluates its centre without
//! exploration on `eval_episodes` held-out starts at episodes 0, eval_every,
//! 2·eval_every, …, episodes ([`crate::train`] says when), and each arm gets an
//! evaluated [`Curve`] beside its sampled one ([`ExperimentResult::evaluated`]).

mod curve;
mod paired;
mod result;

pub use crate::history::CurveKind;
pub use curve::{ArmSummary, Curve, mean_std};
#[cfg(test)]
pub(crate) use paired::normal_cdf; // the noise tests check Φ⁻¹ against it
pub use paired::{EXACT_MAX, Paired, signed_rank_p};
pub use result::{ExperimentResult, RunResult};

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{Checkpoint, CheckpointEvery};
use crate::env::{Env, MakeEnv};
use crate::eval::{Evaluator, Local, MakeEvaluator};
use crate::history::RunHistory;
use crate::observe::{ExperimentDone, Observer, RunDone, StageDone};
use crate::policy::{ParamInit, PolicySpec};
use crate::rng::{Stream, derive_seed};
use crate::run::EvalSchedule;
use crate::strategy::{StrategyConfig, TaskInfo};
use crate::train::{EpisodeSeeds, Learner, Run, TrainConfig, train};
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

/// Held-out episodes per evaluation when `eval_every` is set and `eval_episodes` is not.
pub const DEFAULT_EVAL_EPISODES: u64 = 10;

/// The most runs per arm an experiment may have: 10⁶.
pub const MAX_RUNS: usize = 1_000_000;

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
    /// A per-generation log to write: JSON lines with arm, run, stage, generation,
    /// episodes, mean and best return, mean σ, centre norm and seconds
    /// ([`crate::observe::JsonLog`]); a relative path lies inside the output folder
    /// (default: none). It does not change any result, and a resumed experiment may set
    /// or drop it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<std::path::PathBuf>,
    /// When each run of `pgpe run` saves a checkpoint into `runs/`: `"off"`, every N
    /// generations (an integer) or every so long (`"90s"`, `"5m"`; default: every 60 s of
    /// the run's wall time, [`CheckpointEvery::default`]). It does not change any result,
    /// and a resumed experiment may change it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every: Option<CheckpointEvery>,
    /// Episodes of training between two noise-free evaluations of each run's centre
    /// (default: none, no evaluated curve). See [`crate::train`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_every: Option<u64>,
    /// Held-out episodes per evaluation, 1 to [`MAX_EVAL_EPISODES`](crate::run::MAX_EVAL_EPISODES)
    /// (default: [`DEFAULT_EVAL_EPISODES`]; only with `eval_every`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_episodes: Option<u64>,
}

impl<E> ExperimentConfig<E> {
    /// The per-run training settings.
    pub fn train_config(&self) -> TrainConfig {
        TrainConfig {
            episodes: self.episodes,
            record_every: self.record_every,
            window: self.window,
            eval: self.eval_every.map(|every| EvalSchedule {
                every,
                episodes: self.eval_episodes.unwrap_or(DEFAULT_EVAL_EPISODES),
            }),
        }
    }

    /// The arms' labels, in config order.
    pub fn labels(&self) -> Vec<String> {
        self.arms.iter().map(|a| a.label.clone()).collect()
    }

    /// The seed of run `r`.
    pub fn run_seed(&self, run: usize) -> u64 {
        derive_seed(self.seed, Stream::Run, run as u64)
    }

    /// Why `r` cannot be a finished run of this experiment (its arm or run out of range,
    /// another seed or curve grid), or `None` if it can.
    pub(crate) fn run_mismatch(&self, r: &RunResult) -> Option<String> {
        let h = &r.history;
        if r.arm >= self.arms.len() {
            return Some(format!(
                "arm {} out of range (the experiment has {} arms)",
                r.arm,
                self.arms.len()
            ));
        }
        if h.run >= self.runs {
            return Some(format!("run {} out of range (runs = {})", h.run, self.runs));
        }
        if h.seed != self.run_seed(h.run) {
            return Some(format!(
                "run {} has seed {}, expected {} (from seed = {})",
                h.run,
                h.seed,
                self.run_seed(h.run),
                self.seed
            ));
        }
        let grid = self.train_config().grid();
        if h.grid != grid || h.values.len() != h.grid.len() {
            return Some(format!(
                "run {} has {} curve values on a grid of {} points, expected {} \
                 (episodes = {}, record_every = {})",
                h.run,
                h.values.len(),
                h.grid.len(),
                grid.len(),
                self.episodes,
                self.record_every
            ));
        }
        let eval_grid = self.train_config().eval_grid();
        if h.eval_grid != eval_grid || h.eval_values.len() != h.eval_grid.len() {
            return Some(format!(
                "run {} has {} evaluated values on a grid of {} points, expected {} \
                 (episodes = {}, eval_every = {:?})",
                h.run,
                h.eval_values.len(),
                h.eval_grid.len(),
                eval_grid.len(),
                self.episodes,
                self.eval_every
            ));
        }
        None
    }
}

impl<E: MakeEnv> ExperimentConfig<E> {
    /// Checks everything that can be checked before running; errors name the field
    /// (`arms[1].strategy.samples`).
    pub fn validate(&self) -> Result<()> {
        check_name(&self.name)?;
        if self.runs == 0 {
            return Err(Error::invalid("runs", "must be at least 1"));
        }
        if self.runs > MAX_RUNS {
            return Err(Error::invalid(
                "runs",
                format!("must be at most {MAX_RUNS}"),
            ));
        }
        if self.arms.is_empty() {
            return Err(Error::invalid("arms", "at least one arm is needed"));
        }
        if self.eval_episodes.is_some() && self.eval_every.is_none() {
            return Err(Error::invalid(
                "eval_episodes",
                "needs eval_every (the episodes between two evaluations)",
            ));
        }
        self.train_config().validate()?;
        self.env.validate()?;
        let env = self.env.make()?;
        let dim = self.policy.validate_for(env.as_ref())?;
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
            if let Some(other) = self.arms[..i]
                .iter()
                .find(|a| slug(&a.label) == slug(&arm.label))
            {
                return Err(Error::invalid(
                    format!("arms[{i}].label"),
                    format!(
                        "{:?} and {:?} have the same file-name form {:?} (their best_*.json \
                         would overwrite each other)",
                        other.label,
                        arm.label,
                        slug(&arm.label)
                    ),
                ));
            }
            arm.strategy
                .build(&vec![0.0; dim], &TaskInfo::of(env.as_ref()))
                .map_err(|e| e.in_field(&format!("arms[{i}]")))?;
        }
        Ok(())
    }
}

impl<E: MakeEnv> ExperimentConfig<E> {
    /// The episodes each arm plays per strategy update (its popsize: a symmetric pair
    /// spends two), in config order: the x-axis scale of a per-update figure
    /// ([`Curve::per_update`]). Builds every arm's strategy for the environment and
    /// controller, as [`validate`](ExperimentConfig::validate) does; errors name the arm.
    pub fn episodes_per_update(&self) -> Result<Vec<u64>> {
        let env = self.env.make()?;
        let dim = self.policy.validate_for(env.as_ref())?;
        self.arms
            .iter()
            .enumerate()
            .map(|(i, arm)| {
                let strategy = arm
                    .strategy
                    .build(&vec![0.0; dim], &TaskInfo::of(env.as_ref()))
                    .map_err(|e| e.in_field(&format!("arms[{i}]")))?;
                Ok(strategy.popsize() as u64)
            })
            .collect()
    }
}

/// The file-name form of an arm label: lower case ASCII letters and digits, every run of
/// other characters as one `-`, none at either end (`"PGPE (SyS)"` → `pgpe-sys`); `arm`
/// when nothing is left.
pub fn slug(label: &str) -> String {
    let mut s = String::new();
    for c in label.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.is_empty() && !s.ends_with('-') {
            s.push('-');
        }
    }
    while s.ends_with('-') {
        s.pop();
    }
    if s.is_empty() { "arm".into() } else { s }
}

/// Checks that an experiment's `name` is a plain file name (the default output folder is
/// `results/NAME`): not empty, no `/` or `\\`, not `.` or `..`.
fn check_name(name: &str) -> Result<()> {
    let plain =
        !name.trim().is_empty() && !name.contains(['/', '\\', '\0']) && name != "." && name != "..";
    if plain {
        Ok(())
    } else {
        Err(Error::invalid(
            "name",
            format!("must be a plain file name (no `/`, `\\`, `.` or `..`), got {name:?}"),
        ))
    }
}

/// An experiment stopped by an error; `partial` holds the runs that finished the stage
/// that failed, `stages` the results of the stages before it.
#[derive(Debug)]
pub struct ExperimentFailure {
    /// The first error of the failed stage, in (arm, run) order.
    pub error: Error,
    /// The index of the stage that failed (0 for a plain experiment).
    pub stage: usize,
    /// The runs that finished the failed stage, aggregated.
    pub partial: ExperimentResult,
    /// The results of the stages that finished before it.
    pub stages: Vec<ExperimentResult>,
}

/// What an interrupted experiment left to go on from: runs that finished (read back
/// with [`crate::output::RunStore`]) and checkpoints of runs that had not
/// ([`crate::checkpoint`]). `Default` is nothing: a fresh start.
#[derive(Clone, Debug, Default)]
pub struct Resume {
    /// Finished runs, in any order (only for an experiment of one stage).
    pub finished: Vec<RunResult>,
    /// Checkpoints of unfinished runs, in any order, at most one per run.
    pub checkpoints: Vec<Checkpoint>,
}

impl From<Vec<RunResult>> for Resume {
    fn from(finished: Vec<RunResult>) -> Self {
        Resume {
            finished,
            checkpoints: Vec::new(),
        }
    }
}

/// One stage of a staged experiment ([`run_stages`]): the environment its runs train
/// on, its budget and how its episodes are seeded. Every run carries one [`Learner`]
/// through the stages: a stage continues from the state the last one left, or, with
/// `restart_sigma`, from a fresh strategy centred where the last one ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage<E> {
    /// A name for outputs and observers (`"grasp phase 2"`).
    pub name: String,
    /// The environment of the stage; it must have the observation and action spaces of
    /// the experiment's environment (the parameter vectors stay the same).
    pub env: E,
    /// Budget and recording of the stage.
    pub train: TrainConfig,
    /// How the stage's episodes are seeded.
    pub seeds: EpisodeSeeds,
    /// A stage after the first may start each run's strategy afresh: the arm's settings
    /// with `sigma_init` = this, centred on the centre the last stage ended at (σ,
    /// baselines, best return and optimiser state new; the run's generator goes on), as
    /// the paper's authors resumed their grasping scripts from saved weights with
    /// σ_init = 0.2. `None` (default): the stage continues the last stage's whole state.
    pub restart_sigma: Option<f64>,
}

impl<E: Clone> ExperimentConfig<E> {
    /// The one stage of a plain experiment: its environment, budget and run seeds.
    pub fn stage(&self) -> Stage<E> {
        Stage {
            name: self.name.clone(),
            env: self.env.clone(),
            train: self.train_config(),
            seeds: EpisodeSeeds::Run,
            restart_sigma: None,
        }
    }
}

/// Plays every (arm, run) of `cfg` on the current rayon pool (install a pool to choose the
/// thread count) and aggregates the curves; `observer` sees every generation, run and
/// the experiment's end. Results are bitwise identical for any thread count. Runs start
/// in run-major order (run 0 of every arm, then run 1, …), so an experiment stopped early
/// has about as many runs of each arm. A failed run does not stop the others; the failure
/// holds every run that finished.
pub fn run_experiment<E: MakeEnv + Clone>(
    cfg: &ExperimentConfig<E>,
    observer: &dyn Observer,
) -> std::result::Result<ExperimentResult, Box<ExperimentFailure>> {
    resume_experiment(cfg, Resume::default(), observer)
}

/// [`run_experiment`] for an experiment of which some runs are already done and others
/// were checkpointed (`resume`, e.g. read back from disk after an interruption): plays
/// only the missing (arm, run) pairs, each from its checkpoint if it has one, and
/// aggregates all of them, so the result is exactly that of one uninterrupted
/// [`run_experiment`] (runs are independent and seeded by their index). The observer's
/// counts ([`RunDone`]) count the missing runs only. A finished run or a checkpoint that
/// cannot belong to `cfg` (arm or run out of range, another seed, curve grid or
/// strategy, given twice) is an [`Error::InvalidConfig`] naming `finished[i]` or
/// `checkpoints[i]`, before anything runs.
pub fn resume_experiment<E: MakeEnv + Clone>(
    cfg: &ExperimentConfig<E>,
    resume: impl Into<Resume>,
    observer: &dyn Observer,
) -> std::result::Result<ExperimentResult, Box<ExperimentFailure>> {
    resume_experiment_with(cfg, resume, observer, &Local)
}

/// [`resume_experiment`] with the episodes played by the evaluators `evaluators` makes
/// (one per run; [`Local`] is what [`resume_experiment`] uses). The result is the same
/// for any evaluators that keep [`MakeEvaluator`]'s promise.
pub fn resume_experiment_with<E: MakeEnv + Clone>(
    cfg: &ExperimentConfig<E>,
    resume: impl Into<Resume>,
    observer: &dyn Observer,
    evaluators: &dyn MakeEvaluator<E>,
) -> std::result::Result<ExperimentResult, Box<ExperimentFailure>> {
    let mut results = run_stages_with(cfg, &[cfg.stage()], resume, observer, evaluators)?;
    Ok(results.remove(0))
}

/// Plays every (arm, run) of `cfg` through `stages`, one stage after the other: every
/// run starts as [`Learner::start`] says (μ_init from `cfg.init`, the strategy of its
/// arm, built for `cfg.env`) and trains the same learner once per stage, on the stage's
/// environment with the stage's budget and seeds. Within a stage the runs play in
/// parallel (run-major order); after each stage `observer.on_stage` sees its aggregated
/// result (a hook: measure, write, or return an error to stop). A stage in which a run
/// failed ends the experiment after the stage, with a failure holding everything
/// finished. Results are bitwise identical for any thread count.
///
/// `resume` goes on from an interruption as for [`resume_experiment`]; finished runs are
/// allowed only with a single stage, checkpoints with any: a run checkpointed in stage k
/// takes the histories of the stages before from its checkpoint and trains on from
/// there (the hooks of those stages run again on the same results). With more than one
/// stage, a run that finishes a stage hands the observer a checkpoint at the start of the
/// next (when the observer asks for checkpoints at all), so a resume never plays a
/// finished stage again.
pub fn run_stages<E: MakeEnv + Clone>(
    cfg: &ExperimentConfig<E>,
    stages: &[Stage<E>],
    resume: impl Into<Resume>,
    observer: &dyn Observer,
) -> std::result::Result<Vec<ExperimentResult>, Box<ExperimentFailure>> {
    run_stages_with(cfg, stages, resume, observer, &Local)
}

/// [`run_stages`] with the episodes played by the evaluators `evaluators` makes, one
/// per run and stage ([`Local`] is what [`run_stages`] uses).
pub fn run_stages_with<E: MakeEnv + Clone>(
    cfg: &ExperimentConfig<E>,
    stages: &[Stage<E>],
    resume: impl Into<Resume>,
    observer: &dyn Observer,
    evaluators: &dyn MakeEvaluator<E>,
) -> std::result::Result<Vec<ExperimentResult>, Box<ExperimentFailure>> {
    let Resume {
        finished,
        checkpoints,
    } = resume.into();
    let fail = |error| {
        Box::new(ExperimentFailure {
            error,
            stage: 0,
            partial: ExperimentResult::from_runs(cfg.labels(), Vec::new()),
            stages: Vec::new(),
        })
    };
    cfg.validate().map_err(fail)?;
    validate_stages(cfg, stages).map_err(fail)?;
    if !finished.is_empty() && stages.len() != 1 {
        let why = "finished runs can be resumed only in an experiment of one stage";
        return Err(fail(Error::invalid("finished", why)));
    }
    // one slot per job, job = arm × runs + run: (arm, run) order
    let mut slots: Vec<Option<RunResult>> = (0..cfg.arms.len() * cfg.runs).map(|_| None).collect();
    for (i, r) in finished.into_iter().enumerate() {
        let field = || format!("finished[{i}]");
        if let Some(why) = cfg.run_mismatch(&r) {
            return Err(fail(Error::invalid(field(), why)));
        }
        let slot = &mut slots[r.arm * cfg.runs + r.history.run];
        if slot.is_some() {
            let why = format!("run {} of arm {} is given twice", r.history.run, r.arm);
            return Err(fail(Error::invalid(field(), why)));
        }
        *slot = Some(r);
    }
    let mut saved: Vec<Option<Checkpoint>> = (0..slots.len()).map(|_| None).collect();
    let dim = match checkpoints.is_empty() {
        true => 0,
        false => cfg
            .env
            .make()
            .and_then(|env| cfg.policy.validate_for(env.as_ref()))
            .map_err(fail)?,
    };
    for (i, c) in checkpoints.into_iter().enumerate() {
        let field = || format!("checkpoints[{i}]");
        if let Some(why) = checkpoint_mismatch(cfg, stages, dim, &c) {
            return Err(fail(Error::invalid(field(), why)));
        }
        let job = c.run.arm * cfg.runs + c.run.index;
        if saved[job].is_some() {
            let why = format!("run {} of arm {} is given twice", c.run.index, c.run.arm);
            return Err(fail(Error::invalid(field(), why)));
        }
        // a run that finished needs no checkpoint (a kill between the two files)
        if slots[job].is_none() {
            saved[job] = Some(c);
        }
    }
    let todo = run_major(cfg.arms.len(), cfg.runs, |job| slots[job].is_none());
    let mut learners: Vec<(usize, Option<Learner>, Option<Checkpoint>)> =
        todo.iter().map(|&j| (j, None, saved[j].take())).collect();
    let total = todo.len() * stages.len();
    let done = AtomicUsize::new(0);
    let mut results = Vec::with_capacity(stages.len());
    for (k, stage) in stages.iter().enumerate() {
        // per job in `todo`'s order: the finished run or the error; `par_bridge` hands
        // the jobs out one at a time in that order
        let outcomes: Vec<(usize, Result<RunResult>, Option<Error>)> = learners
            .iter_mut()
            .par_bridge()
            .map(|(job, learner, checkpoint)| {
                let (arm, run) = (*job / cfg.runs, *job % cfg.runs);
                let next = stages.get(k + 1).map(|s| s.seeds);
                let at = Place { k, arm, run, next };
                let played = play_stage(cfg, stage, at, learner, checkpoint, observer, evaluators);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                let outcome = played.map(|history| RunResult { arm, history });
                let saved = outcome.as_ref().ok().and_then(|r| {
                    let event = RunDone {
                        stage: k,
                        result: r,
                        done: d,
                        total,
                    };
                    observer.on_run(&event).err()
                });
                let outcome = outcome.map_err(|e| Error::Arm {
                    label: cfg.arms[arm].label.clone(),
                    source: Box::new(e),
                });
                (*job, outcome, saved)
            })
            .collect();
        let mut runs: Vec<Option<RunResult>> = if k == 0 {
            std::mem::take(&mut slots)
        } else {
            (0..cfg.arms.len() * cfg.runs).map(|_| None).collect()
        };
        // the first error in (arm, run) order, whatever order the runs finished in
        let mut errors: Vec<(usize, Error)> = Vec::new();
        for (job, outcome, saved) in outcomes {
            match outcome {
                Ok(r) => runs[job] = Some(r),
                Err(e) => errors.push((job, e)),
            }
            if let Some(e) = saved {
                errors.push((job, e));
            }
        }
        errors.sort_by_key(|e| e.0);
        let mut error = errors.into_iter().next().map(|e| e.1);
        let result =
            ExperimentResult::from_runs(cfg.labels(), runs.into_iter().flatten().collect());
        let event = StageDone {
            stage: k,
            name: &stage.name,
            result: &result,
            error: error.as_ref(),
        };
        if let Err(e) = observer.on_stage(&event) {
            error.get_or_insert(e);
        }
        if let Some(error) = error {
            observer.on_experiment(&ExperimentDone {
                stages: &results,
                error: Some(&error),
            });
            return Err(Box::new(ExperimentFailure {
                error,
                stage: k,
                partial: result,
                stages: results,
            }));
        }
        results.push(result);
    }
    observer.on_experiment(&ExperimentDone {
        stages: &results,
        error: None,
    });
    Ok(results)
}

/// Checks that every stage validates and keeps the experiment's spaces; errors name
/// `stages[k]`.
fn validate_stages<E: MakeEnv>(cfg: &ExperimentConfig<E>, stages: &[Stage<E>]) -> Result<()> {
    if stages.is_empty() {
        return Err(Error::invalid("stages", "at least one stage is needed"));
    }
    let base = cfg.env.make()?;
    let spaces = |e: &dyn Env| (e.observation_space().dim(), e.action_space().dim());
    for (k, stage) in stages.iter().enumerate() {
        let field = |e: Error| e.in_field(&format!("stages[{k}]"));
        if let Some(sigma) = stage.restart_sigma {
            let name = format!("stages[{k}].restart_sigma");
            if k == 0 {
                return Err(Error::invalid(name, "the first stage starts afresh anyway"));
            }
            for arm in &cfg.arms {
                arm.strategy.with_sigma_init(sigma, &name)?;
            }
        }
        stage.env.validate().map_err(field)?;
        stage.train.validate().map_err(field)?;
        let env = stage.env.make().map_err(field)?;
        if spaces(env.as_ref()) != spaces(base.as_ref()) {
            return Err(Error::invalid(
                format!("stages[{k}].env"),
                format!(
                    "has {:?} (observations, actions), the experiment's environment {:?}",
                    spaces(env.as_ref()),
                    spaces(base.as_ref())
                ),
            ));
        }
    }
    Ok(())
}

/// Where a run is in a staged experiment: stage `k` of run `run` of arm `arm`, and how
/// the next stage (if any) seeds its episodes.
#[derive(Clone, Copy)]
struct Place {
    k: usize,
    arm: usize,
    run: usize,
    next: Option<EpisodeSeeds>,
}

/// Stage `at.k` of a run: starts the learner at stage 0 (or from its checkpoint), then
/// trains it on the stage's environment; a stage a checkpoint has already finished is
/// its history. Before a next stage, the observer gets the checkpoint of its start.
fn play_stage<E: MakeEnv>(
    cfg: &ExperimentConfig<E>,
    stage: &Stage<E>,
    at: Place,
    learner: &mut Option<Learner>,
    checkpoint: &mut Option<Checkpoint>,
    observer: &dyn Observer,
    evaluators: &dyn MakeEvaluator<E>,
) -> Result<RunHistory> {
    if let Some(c) = checkpoint.as_ref().filter(|c| c.stage > at.k) {
        return Ok(c.earlier[at.k].clone());
    }
    if let Some(c) = checkpoint.take() {
        *learner = Some(Learner::resume(c));
    }
    let learner = match learner {
        Some(l) => l,
        None => learner.insert(cfg.learner(at.arm, at.run)?),
    };
    // a fresh strategy at the stage's start (not when a checkpoint resumes it midway)
    if let Some(sigma) = stage.restart_sigma.filter(|_| learner.progress.is_none()) {
        let config = cfg.arms[at.arm]
            .strategy
            .with_sigma_init(sigma, "restart_sigma")?;
        let env = stage.env.make()?;
        let info = TaskInfo::of(env.as_ref());
        learner.strategy = config.build(learner.strategy.center(), &info)?;
    }
    learner.stage = at.k;
    learner.seeds = stage.seeds;
    let mut evaluator = evaluators.make_evaluator(&stage.env, &cfg.policy, learner.run)?;
    let history = train(learner, evaluator.as_mut(), &stage.train, observer)?;
    learner.earlier.push(history.clone());
    let wants = observer
        .checkpoint_every()
        .is_some_and(|e| e != CheckpointEvery::Off);
    if let Some(seeds) = at.next.filter(|_| wants) {
        let mut c = learner.checkpoint(None);
        c.stage = at.k + 1;
        c.seeds = seeds;
        observer.on_checkpoint(&c)?;
    }
    Ok(history)
}

/// Why checkpoint `c` cannot belong to `cfg` played through `stages`, or `None`.
fn checkpoint_mismatch<E: MakeEnv>(
    cfg: &ExperimentConfig<E>,
    stages: &[Stage<E>],
    dim: usize,
    c: &Checkpoint,
) -> Option<String> {
    let (arm, run) = (c.run.arm, c.run.index);
    if arm >= cfg.arms.len() || run >= cfg.runs {
        return Some(format!(
            "holds run {run} of arm {arm}, out of range ({} arms × {} runs)",
            cfg.arms.len(),
            cfg.runs
        ));
    }
    if c.run != cfg.run(arm, run) {
        return Some(format!(
            "run {run} has seed {}, expected {} (from seed = {})",
            c.run.seed,
            cfg.run_seed(run),
            cfg.seed
        ));
    }
    // the arm's settings, or those a restarted stage up to the checkpoint's gave it
    let arm_config = &cfg.arms[arm].strategy;
    let mut restarted = stages
        .iter()
        .take(c.stage + 1)
        .filter_map(|s| s.restart_sigma)
        .filter_map(|s| arm_config.with_sigma_init(s, "restart_sigma").ok());
    let config = c.strategy.config();
    if config != *arm_config && !restarted.any(|r| r == config) {
        return Some(format!(
            "holds a {} strategy with other settings than arm {arm} ({:?})",
            c.strategy.config().kind(),
            cfg.arms[arm].label
        ));
    }
    if c.strategy.dim() != dim {
        return Some(format!(
            "searches {} parameters, the experiment's controller has {dim}",
            c.strategy.dim()
        ));
    }
    if c.stage > stages.len() || c.earlier.len() != c.stage {
        return Some(format!(
            "stands in stage {} with {} earlier histories ({} stages)",
            c.stage,
            c.earlier.len(),
            stages.len()
        ));
    }
    if let Some(j) = (0..c.stage).find(|&j| {
        let h = &c.earlier[j];
        h.grid != stages[j].train.grid()
            || h.values.len() != h.grid.len()
            || h.eval_grid != stages[j].train.eval_grid()
            || h.eval_values.len() != h.eval_grid.len()
            || h.run != run
    }) {
        return Some(format!("its history of stage {j} does not fit the stage"));
    }
    match (stages.get(c.stage), &c.progress) {
        (None, None) => None,
        (None, Some(_)) => Some("holds progress past the last stage".into()),
        (Some(s), _) if s.seeds != c.seeds => {
            Some(format!("seeds stage {} otherwise than it does", c.stage))
        }
        (Some(s), Some(p)) => p.mismatch(&s.train),
        (Some(_), None) => None,
    }
}

/// The jobs (`arm × runs + run`) with `todo(job)`, in run-major order: run 0 of every
/// arm, then run 1 of every arm, and so on. Jobs start in this order, so an experiment
/// stopped early holds about as many runs of each arm (a partial figure compares like
/// with like).
fn run_major(arms: usize, runs: usize, todo: impl Fn(usize) -> bool) -> Vec<usize> {
    (0..runs)
        .flat_map(|run| (0..arms).map(move |arm| arm * runs + run))
        .filter(|&job| todo(job))
        .collect()
}

impl<E: MakeEnv> ExperimentConfig<E> {
    /// Run `run` of arm `arm`: its index, arm and seed.
    pub fn run(&self, arm: usize, run: usize) -> Run {
        Run {
            arm,
            index: run,
            seed: self.run_seed(run),
        }
    }

    /// The learner that run `run` of arm `arm` starts with ([`Learner::start`] with the
    /// arm's strategy, `init`, `policy` and `env`).
    pub fn learner(&self, arm: usize, run: usize) -> Result<Learner> {
        Learner::start(
            &self.arms[arm].strategy,
            self.init,
            &self.policy,
            &self.env,
            self.run(arm, run),
        )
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
    observer: &dyn Observer,
) -> Result<RunHistory> {
    let mut learner = cfg.learner(arm, run)?;
    train(&mut learner, evaluator, &cfg.train_config(), observer)
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;
    use crate::eval::SequentialEvaluator;
    use crate::testing::Quadratic;

    fn config() -> ExperimentConfig<Quadratic> {
        ExperimentConfig {
            name: "resume".into(),
            runs: 3,
            seed: 5,
            episodes: 60,
            record_every: 20,
            window: 10,
            init: ParamInit::Normal,
            env: Quadratic::new(vec![0.5, -1.0]),
            policy: PolicySpec::default(),
            arms: crate::testing::sys_and_no_sys(),
            log: None,
            checkpoint_every: None,
            eval_every: None,
            eval_episodes: None,
        }
    }

    /// Records (arm, run) of each finished run and (done, total) of each count; fails
    /// the runs listed in `fail`.
    #[derive(Default)]
    struct Recorder {
        played: Mutex<Vec<(usize, usize)>>,
        counts: Mutex<Vec<(usize, usize)>>,
        stages: Mutex<Vec<(usize, String, usize)>>,
        fail: Vec<(usize, usize)>,
    }

    impl Observer for Recorder {
        fn on_run(&self, done: &RunDone<'_>) -> Result<()> {
            let key = (done.result.arm, done.result.history.run);
            self.played.lock().unwrap().push(key);
            self.counts.lock().unwrap().push((done.done, done.total));
            if self.fail.contains(&key) {
                let name = format!("a{}-r{}", key.0, key.1);
                return Err(Error::io(name, std::io::ErrorKind::Other.into()));
            }
            Ok(())
        }
        fn on_stage(&self, done: &StageDone<'_>) -> Result<()> {
            let entry = (done.stage, done.name.to_string(), done.result.runs.len());
            self.stages.lock().unwrap().push(entry);
            Ok(())
        }
    }

    #[test]
    fn sizes_beyond_the_maxima_are_rejected_naming_the_field() {
        let mut cfg = config();
        cfg.runs = MAX_RUNS + 1;
        let err = cfg.validate().unwrap_err().to_string();
        assert!(err.contains("runs"), "{err}");
        let mut cfg = config();
        cfg.window = usize::MAX;
        let err = cfg.validate().unwrap_err().to_string();
        assert!(err.contains("window"), "{err}");
        let mut cfg = config();
        cfg.policy = PolicySpec::Jordan {
            hidden: usize::MAX / 2,
            output: crate::policy::Activation::Tanh,
            feedback: true,
        };
        let err = cfg.validate().unwrap_err().to_string();
        assert!(err.contains("policy.hidden"), "{err}");
    }

    #[test]
    fn resuming_plays_only_the_missing_runs_and_gives_the_full_result() {
        let cfg = config();
        let full = run_experiment(&cfg, &()).unwrap();
        // runs (0, 1), (1, 0) and (1, 2) finished, handed over out of order
        let finished: Vec<RunResult> = [4, 1, 5].iter().map(|&j| full.runs[j].clone()).collect();
        let rec = Recorder::default();
        let resumed = resume_experiment(&cfg, finished, &rec).unwrap();
        assert_eq!(resumed, full);
        let mut played = rec.played.into_inner().unwrap();
        played.sort();
        assert_eq!(played, [(0, 0), (0, 2), (1, 0)]);
        let mut counts = rec.counts.into_inner().unwrap();
        counts.sort();
        assert_eq!(counts, [(1, 3), (2, 3), (3, 3)]);
        assert_eq!(*rec.stages.lock().unwrap(), [(0, "resume".to_string(), 6)]);
        // everything finished: nothing to play
        let all = Recorder::default();
        assert_eq!(
            resume_experiment(&cfg, full.runs.clone(), &all).unwrap(),
            full
        );
        assert!(all.played.into_inner().unwrap().is_empty());
    }

    #[test]
    fn runs_start_in_run_major_order() {
        assert_eq!(run_major(2, 3, |_| true), [0, 3, 1, 4, 2, 5]);
        assert_eq!(run_major(2, 3, |job| job != 3), [0, 1, 4, 2, 5]);
        // on one thread the runs finish in the order they start
        let cfg = config();
        let rec = Recorder::default();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        pool.install(|| resume_experiment(&cfg, Vec::new(), &rec).unwrap());
        let played: Vec<(usize, usize)> = rec
            .played
            .into_inner()
            .unwrap()
            .into_iter()
            .map(|(arm, run)| (run, arm))
            .collect();
        let mut sorted = played.clone();
        sorted.sort();
        assert_eq!(played, sorted);
        assert_eq!(played.len(), 6);
    }

    #[test]
    fn finished_runs_of_another_experiment_are_refused() {
        let cfg = config();
        let full = run_experiment(&cfg, &()).unwrap();
        let field_of = |finished: Vec<RunResult>| match resume_experiment(&cfg, finished, &()) {
            Err(f) => match f.error {
                Error::InvalidConfig { field, reason } => format!("{field}: {reason}"),
                e => panic!("{e}"),
            },
            Ok(_) => panic!("accepted"),
        };
        let mut r = full.runs[0].clone();
        r.arm = 2;
        assert!(field_of(vec![r]).starts_with("finished[0]: arm 2 out of range"));
        let mut r = full.runs[0].clone();
        r.history.run = 3;
        assert!(field_of(vec![full.runs[1].clone(), r]).starts_with("finished[1]: run 3"));
        let mut r = full.runs[0].clone();
        r.history.seed += 1;
        assert!(field_of(vec![r]).contains("seed"));
        let mut r = full.runs[0].clone();
        r.history.grid.pop();
        assert!(field_of(vec![r]).contains("grid"));
        let twice = vec![full.runs[2].clone(), full.runs[2].clone()];
        assert!(field_of(twice).contains("given twice"));
    }

    #[test]
    fn a_failing_observer_fails_the_experiment_but_keeps_every_run() {
        let cfg = config();
        let full = run_experiment(&cfg, &()).unwrap();
        let rec = Recorder {
            fail: vec![(0, 2), (1, 1)],
            ..Recorder::default()
        };
        let failure = resume_experiment(&cfg, vec![full.runs[0].clone()], &rec).unwrap_err();
        assert!(matches!(&failure.error, Error::Io { path, .. } if path.ends_with("a0-r2")));
        assert_eq!(failure.partial, full);
        assert_eq!((failure.stage, failure.stages.len()), (0, 0));
    }

    /// Two stages: the second on another target, with seeds of its own.
    fn two_stages(cfg: &ExperimentConfig<Quadratic>) -> Vec<Stage<Quadratic>> {
        let first = Stage {
            name: "near".into(),
            ..cfg.stage()
        };
        let second = Stage {
            name: "far".into(),
            env: Quadratic::new(vec![2.0, 1.0]),
            train: TrainConfig {
                episodes: 40,
                ..cfg.train_config()
            },
            seeds: EpisodeSeeds::Stage(7),
            restart_sigma: None,
        };
        vec![first, second]
    }

    #[test]
    fn stages_carry_one_learner_and_ignore_the_thread_count() {
        let cfg = config();
        let stages = two_stages(&cfg);
        let on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let rec = Recorder::default();
            let r = pool.install(|| run_stages(&cfg, &stages, Vec::new(), &rec).unwrap());
            (r, rec)
        };
        let (one, rec) = on(1);
        let (two, _) = on(2);
        assert_eq!(one, two);
        assert_eq!(one.len(), 2);
        // the first stage is the plain experiment
        assert_eq!(one[0], run_experiment(&cfg, &()).unwrap());
        let stages_seen = rec.stages.into_inner().unwrap();
        assert_eq!(stages_seen, [(0, "near".into(), 6), (1, "far".into(), 6)]);
        let counts = rec.counts.into_inner().unwrap();
        assert!(counts.iter().all(|&(_, total)| total == 12));
        // by hand: one learner per run, trained once per stage
        for arm in 0..2 {
            for run in 0..3 {
                let mut learner = cfg.learner(arm, run).unwrap();
                let mut histories = Vec::new();
                for (k, stage) in stages.iter().enumerate() {
                    learner.stage = k;
                    learner.seeds = stage.seeds;
                    let mut ev = SequentialEvaluator::new(&stage.env, &cfg.policy).unwrap();
                    histories.push(train(&mut learner, &mut ev, &stage.train, &()).unwrap());
                }
                for (k, h) in histories.iter().enumerate() {
                    assert_eq!(&one[k].runs[arm * 3 + run].history, h);
                }
                let stage_seed = derive_seed(cfg.run_seed(run), Stream::Episode, 7);
                assert_eq!(histories[1].seed, stage_seed);
                // the second stage starts where the first ended, not from μ_init
                assert_ne!(
                    histories[0].final_center,
                    cfg.learner(arm, run).unwrap().strategy.center()
                );
            }
        }
    }

    /// Keeps every checkpoint of arm 0's run 1, one after every generation.
    #[derive(Default)]
    struct Keep(Mutex<Vec<Checkpoint>>);

    impl Observer for Keep {
        fn checkpoint_every(&self) -> Option<CheckpointEvery> {
            Some(CheckpointEvery::Generations(1))
        }
        fn on_checkpoint(&self, c: &Checkpoint) -> Result<()> {
            if (c.run.arm, c.run.index) == (0, 1) {
                self.0.lock().unwrap().push(c.clone());
            }
            Ok(())
        }
    }

    #[test]
    fn a_restarted_stage_starts_a_fresh_strategy_where_the_last_ended() {
        let cfg = config();
        let mut stages = two_stages(&cfg);
        stages[1].restart_sigma = Some(0.3);
        let keep = Keep::default();
        let restarted = run_stages(&cfg, &stages, Vec::new(), &keep).unwrap();
        let continued = run_stages(&cfg, &two_stages(&cfg), Vec::new(), &()).unwrap();
        assert_eq!(restarted[0], continued[0], "the first stage is the same");
        assert_ne!(restarted[1], continued[1]);
        // by hand: stage 1 plays a new strategy of the arm's settings with σ_init = 0.3,
        // built at the centre stage 0 ended at, the run's generator going on
        for arm in 0..2 {
            for run in 0..3 {
                let mut learner = cfg.learner(arm, run).unwrap();
                let mut histories = Vec::new();
                for (k, stage) in stages.iter().enumerate() {
                    if k == 1 {
                        let fresh = cfg.arms[arm].strategy.with_sigma_init(0.3, "s").unwrap();
                        let env = stage.env.make().unwrap();
                        let info = TaskInfo::of(env.as_ref());
                        learner.strategy = fresh.build(learner.strategy.center(), &info).unwrap();
                        assert_eq!(learner.strategy.stats().mean_sigma, Some(0.3));
                    }
                    learner.stage = k;
                    learner.seeds = stage.seeds;
                    let mut ev = SequentialEvaluator::new(&stage.env, &cfg.policy).unwrap();
                    histories.push(train(&mut learner, &mut ev, &stage.train, &()).unwrap());
                }
                for (k, h) in histories.iter().enumerate() {
                    assert_eq!(&restarted[k].runs[arm * 3 + run].history, h);
                }
            }
        }
        // resumed from the checkpoint between the stages (the restart still to come) and
        // from one inside the restarted stage (its strategy has σ_init = 0.3): the same
        let kept = keep.0.into_inner().unwrap();
        let between = kept.iter().find(|c| c.stage == 1 && c.progress.is_none());
        let inside = kept.iter().find(|c| c.stage == 1 && c.progress.is_some());
        for c in [between.unwrap(), inside.unwrap()] {
            let resume = Resume {
                finished: Vec::new(),
                checkpoints: vec![c.clone()],
            };
            let again = run_stages(&cfg, &stages, resume, &()).unwrap();
            assert_eq!(again[1], restarted[1]);
        }
    }

    #[test]
    fn bad_stages_are_named_and_resume_needs_one_stage() {
        let cfg = config();
        let field_of =
            |stages: &[Stage<Quadratic>], finished| match run_stages(&cfg, stages, finished, &()) {
                Err(f) => match f.error {
                    Error::InvalidConfig { field, .. } => field,
                    e => panic!("{e}"),
                },
                Ok(_) => panic!("accepted"),
            };
        assert_eq!(field_of(&[], Vec::new()), "stages");
        let mut stages = two_stages(&cfg);
        stages[1].env = Quadratic::new(vec![1.0; 3]);
        assert_eq!(field_of(&stages, Vec::new()), "stages[1].env");
        let mut stages = two_stages(&cfg);
        stages[1].train.window = 0;
        assert_eq!(field_of(&stages, Vec::new()), "stages[1].window");
        let mut stages = two_stages(&cfg);
        stages[0].restart_sigma = Some(0.3);
        assert_eq!(field_of(&stages, Vec::new()), "stages[0].restart_sigma");
        let mut stages = two_stages(&cfg);
        stages[1].restart_sigma = Some(-1.0);
        assert_eq!(field_of(&stages, Vec::new()), "stages[1].restart_sigma");
        let full = run_experiment(&cfg, &()).unwrap();
        let stages = two_stages(&cfg);
        assert_eq!(field_of(&stages, vec![full.runs[0].clone()]), "finished");
    }

    #[test]
    fn a_name_must_be_a_plain_file_name_and_labels_distinct_file_names() {
        let field_of = |cfg: &ExperimentConfig<Quadratic>| match cfg.validate() {
            Err(Error::InvalidConfig { field, reason }) => format!("{field}: {reason}"),
            other => panic!("{other:?}"),
        };
        for bad in ["", " ", ".", "..", "../up", "a/b", "/abs", "a\\b"] {
            let cfg = ExperimentConfig {
                name: bad.into(),
                ..config()
            };
            assert!(field_of(&cfg).starts_with("name: "), "{bad:?}");
        }
        for good in ["fig01_cartpole", "sphere, 2 arms", "v1.2 (quick)"] {
            let cfg = ExperimentConfig {
                name: good.into(),
                ..config()
            };
            cfg.validate().unwrap();
        }
        let mut cfg = config();
        cfg.arms[0].label = "PGPE (SyS)".into();
        cfg.arms[1].label = "PGPE SyS".into();
        let e = field_of(&cfg);
        assert!(
            e.starts_with("arms[1].label: ") && e.contains("\"pgpe-sys\""),
            "{e}"
        );
    }

    #[test]
    fn a_failed_stage_stops_the_experiment_with_what_finished() {
        struct StopAfterFirst;
        impl Observer for StopAfterFirst {
            fn on_stage(&self, done: &StageDone<'_>) -> Result<()> {
                match done.stage {
                    0 => Err(Error::invalid("hook", "stop")),
                    _ => panic!("the second stage ran"),
                }
            }
        }
        let cfg = config();
        let failure = run_stages(&cfg, &two_stages(&cfg), Vec::new(), &StopAfterFirst).unwrap_err();
        assert_eq!(failure.stage, 0);
        assert_eq!(failure.partial.runs.len(), 6);
        assert!(failure.stages.is_empty());
        assert!(failure.error.to_string().contains("hook"));
    }

    #[test]
    fn evaluated_curves_pair_the_arms_and_leave_the_sampled_ones_alone() {
        let plain = config();
        let cfg = ExperimentConfig {
            eval_every: Some(20),
            eval_episodes: Some(3),
            ..config()
        };
        let on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| run_experiment(&cfg, &()).unwrap())
        };
        let one = on(1);
        assert_eq!(one, on(2));
        let without = run_experiment(&plain, &()).unwrap();
        assert_eq!(one.curves, without.curves);
        assert!(without.evaluated.is_empty());
        assert_eq!(one.evaluated.len(), 2);
        assert_eq!(one.evaluated[0].episodes, [0, 20, 40, 60]);
        for (a, b) in one.runs.iter().zip(&without.runs) {
            assert_eq!(a.history.values, b.history.values);
            assert_eq!(a.history.final_center, b.history.final_center);
        }
        // run r of both arms starts from one μ_init on the same held-out starts
        for run in 0..3 {
            let (a, b) = (&one.runs[run].history, &one.runs[3 + run].history);
            assert_eq!(a.eval_values[0].to_bits(), b.eval_values[0].to_bits());
            assert_ne!(a.eval_values[3], b.eval_values[3]);
        }
        // finished runs of the other schedule do not fit
        let err = resume_experiment(&plain, vec![one.runs[0].clone()], &()).unwrap_err();
        assert!(
            err.error.to_string().contains("evaluated values"),
            "{}",
            err.error
        );
        let err = resume_experiment(&cfg, vec![without.runs[0].clone()], &()).unwrap_err();
        assert!(
            err.error.to_string().contains("evaluated values"),
            "{}",
            err.error
        );
        assert_eq!(
            resume_experiment(&cfg, vec![one.runs[4].clone()], &()).unwrap(),
            one
        );
    }

    #[test]
    fn evaluation_settings_are_checked_naming_the_field() {
        let field_of = |cfg: ExperimentConfig<Quadratic>| match cfg.validate() {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let cfg = |every, episodes| ExperimentConfig {
            eval_every: every,
            eval_episodes: episodes,
            ..config()
        };
        assert_eq!(field_of(cfg(None, Some(5))), "eval_episodes");
        assert_eq!(field_of(cfg(Some(0), None)), "eval_every");
        assert_eq!(field_of(cfg(Some(10), Some(0))), "eval_episodes");
        assert_eq!(field_of(cfg(Some(10), Some(10_001))), "eval_episodes");
        cfg(Some(10), None).validate().unwrap();
        let schedule = cfg(Some(10), None).train_config().eval.unwrap();
        assert_eq!(schedule.episodes, DEFAULT_EVAL_EPISODES);
        // per update: the SyS arm plays a pair per update, the other one sample
        assert_eq!(config().episodes_per_update().unwrap(), [2, 1]);
    }
}
