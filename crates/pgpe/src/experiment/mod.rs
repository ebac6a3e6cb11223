//! # Experiments: arms × runs × an episode budget
//!
//! An [`ExperimentConfig`] (one TOML file) names an environment, a controller, the
//! strategies to compare (arms), the number of independent runs (40 in the paper) and
//! the episode budget. [`run_experiment`] plays every (arm, run) pair in parallel and
//! aggregates each arm's runs into a [`Curve`]: mean and sample standard deviation over
//! runs at every grid point (the paper plots mean ± ½ std). [`resume_experiment`] plays
//! only the pairs not yet finished (an interrupted experiment, its finished runs read
//! back with [`crate::output::RunStore`]) and hands each new run to a callback as it
//! finishes.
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
mod paired;

pub use curve::{ArmSummary, Curve, mean_std};
#[cfg(test)]
pub(crate) use paired::normal_cdf; // the noise tests check Φ⁻¹ against it
pub use paired::{EXACT_MAX, Paired, signed_rank_p};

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

impl<E> ExperimentConfig<E> {
    /// The per-run training settings.
    pub fn train_config(&self) -> TrainConfig {
        TrainConfig {
            episodes: self.episodes,
            record_every: self.record_every,
            window: self.window,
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
        None
    }
}

impl<E: MakeEnv> ExperimentConfig<E> {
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

/// Progress of an experiment, reported after each finished run. It counts the runs this
/// call plays: all of them in [`run_experiment`], the missing ones in
/// [`resume_experiment`].
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Runs finished so far (over all arms).
    pub done: usize,
    /// Runs to play in total.
    pub total: usize,
}

/// Plays every (arm, run) of `cfg` on the current rayon pool (install a pool to choose the
/// thread count) and aggregates the curves. `on_progress` is called after each run.
/// Results are bitwise identical for any thread count. Runs start in run-major order
/// (run 0 of every arm, then run 1, …), so an experiment stopped early has about as many
/// runs of each arm. A failed run does not stop the others; the failure holds every run
/// that finished.
pub fn run_experiment<E: MakeEnv + Clone + 'static>(
    cfg: &ExperimentConfig<E>,
    on_progress: &(dyn Fn(Progress) + Sync),
) -> std::result::Result<ExperimentResult, Box<ExperimentFailure>> {
    resume_experiment(cfg, Vec::new(), &|_| Ok(()), on_progress)
}

/// [`run_experiment`] for an experiment of which the runs `finished` are already done
/// (in any order; e.g. read back from disk after an interruption): plays only the
/// missing (arm, run) pairs and aggregates all of them, so the result is exactly that
/// of one uninterrupted [`run_experiment`] (runs are independent and seeded by their
/// index).
///
/// `on_run` is called once with each newly finished run, on the worker thread that
/// played it and before `on_progress` (to persist it at once); an error from it is
/// reported like a failed run (the run itself is kept in the result) and does not stop
/// the other runs. A finished run that cannot belong to `cfg` (arm or run out of range,
/// another seed or curve grid, given twice) is an [`Error::InvalidConfig`] naming
/// `finished[i]`, before anything runs.
pub fn resume_experiment<E: MakeEnv + Clone + 'static>(
    cfg: &ExperimentConfig<E>,
    finished: Vec<RunResult>,
    on_run: &(dyn Fn(&RunResult) -> Result<()> + Sync),
    on_progress: &(dyn Fn(Progress) + Sync),
) -> std::result::Result<ExperimentResult, Box<ExperimentFailure>> {
    let fail = |error| {
        Box::new(ExperimentFailure {
            error,
            partial: ExperimentResult::from_runs(cfg.labels(), Vec::new()),
        })
    };
    cfg.validate().map_err(fail)?;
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
    let todo = run_major(cfg.arms.len(), cfg.runs, |job| slots[job].is_none());
    let make: Arc<dyn MakeEnv> = Arc::new(cfg.env.clone());
    let total = todo.len();
    let done = AtomicUsize::new(0);
    // per job: the job, the finished run, if any, and the error, if any; `par_bridge`
    // hands the jobs out one at a time in `todo`'s order
    let mut outcomes: Vec<(usize, Option<RunResult>, Option<Error>)> = todo
        .iter()
        .par_bridge()
        .map(|&job| {
            let (arm, run) = (job / cfg.runs, job % cfg.runs);
            let mut evaluator = SequentialEvaluator::from_arc(&make, &cfg.policy);
            let (finished, error) = match run_one(cfg, arm, run, &mut evaluator, &mut ()) {
                Ok(history) => {
                    let r = RunResult { arm, history };
                    let error = on_run(&r).err();
                    (Some(r), error)
                }
                Err(e) => {
                    let error = Error::Arm {
                        label: cfg.arms[arm].label.clone(),
                        source: Box::new(e),
                    };
                    (None, Some(error))
                }
            };
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            on_progress(Progress { done: d, total });
            (job, finished, error)
        })
        .collect();
    // the first error in (arm, run) order, whatever order the runs finished in
    outcomes.sort_by_key(|o| o.0);
    let mut first_error = None;
    for (job, run, error) in outcomes {
        slots[job] = run;
        if first_error.is_none() {
            first_error = error;
        }
    }
    let result = ExperimentResult::from_runs(cfg.labels(), slots.into_iter().flatten().collect());
    match first_error {
        None => Ok(result),
        Some(error) => Err(Box::new(ExperimentFailure {
            error,
            partial: result,
        })),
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

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;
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
        }
    }

    #[test]
    fn resuming_plays_only_the_missing_runs_and_gives_the_full_result() {
        let cfg = config();
        let full = run_experiment(&cfg, &|_| {}).unwrap();
        // runs (0, 1), (1, 0) and (1, 2) finished, handed over out of order
        let finished: Vec<RunResult> = [4, 1, 5].iter().map(|&j| full.runs[j].clone()).collect();
        let played = Mutex::new(Vec::new());
        let totals = Mutex::new(Vec::new());
        let resumed = resume_experiment(
            &cfg,
            finished,
            &|r| {
                played.lock().unwrap().push((r.arm, r.history.run));
                Ok(())
            },
            &|p| totals.lock().unwrap().push((p.done, p.total)),
        )
        .unwrap();
        assert_eq!(resumed, full);
        let mut played = played.into_inner().unwrap();
        played.sort();
        assert_eq!(played, [(0, 0), (0, 2), (1, 0)]);
        let mut totals = totals.into_inner().unwrap();
        totals.sort();
        assert_eq!(totals, [(1, 3), (2, 3), (3, 3)]);
        // everything finished: nothing to play
        let all = resume_experiment(&cfg, full.runs.clone(), &|_| panic!("played"), &|_| {});
        assert_eq!(all.unwrap(), full);
    }

    #[test]
    fn runs_start_in_run_major_order() {
        assert_eq!(run_major(2, 3, |_| true), [0, 3, 1, 4, 2, 5]);
        assert_eq!(run_major(2, 3, |job| job != 3), [0, 1, 4, 2, 5]);
        // on one thread the runs finish in the order they start
        let cfg = config();
        let played = Mutex::new(Vec::new());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        pool.install(|| {
            let on_run = |r: &RunResult| {
                played.lock().unwrap().push((r.history.run, r.arm));
                Ok(())
            };
            resume_experiment(&cfg, Vec::new(), &on_run, &|_| {}).unwrap()
        });
        let played = played.into_inner().unwrap();
        let mut sorted = played.clone();
        sorted.sort();
        assert_eq!(played, sorted);
        assert_eq!(played.len(), 6);
    }

    #[test]
    fn finished_runs_of_another_experiment_are_refused() {
        let cfg = config();
        let full = run_experiment(&cfg, &|_| {}).unwrap();
        let field_of = |finished: Vec<RunResult>| match resume_experiment(
            &cfg,
            finished,
            &|_| panic!("played"),
            &|_| {},
        ) {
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
    fn a_failing_callback_fails_the_experiment_but_keeps_every_run() {
        let cfg = config();
        let full = run_experiment(&cfg, &|_| {}).unwrap();
        let failure = resume_experiment(
            &cfg,
            vec![full.runs[0].clone()],
            &|r| match (r.arm, r.history.run) {
                (0, 2) | (1, 1) => Err(Error::io(
                    format!("a{}-r{}", r.arm, r.history.run),
                    std::io::ErrorKind::Other.into(),
                )),
                _ => Ok(()),
            },
            &|_| {},
        )
        .unwrap_err();
        assert!(matches!(&failure.error, Error::Io { path, .. } if path.ends_with("a0-r2")));
        assert_eq!(failure.partial, full);
    }
}
