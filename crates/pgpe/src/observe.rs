//! # Observers: what runs, stages and experiments report as they go
//!
//! One [`Observer`] watches everything the library runs: a single [`train`](crate::train)
//! call, an experiment of arms × runs ([`crate::experiment`]) and a staged experiment (one
//! strategy carried through several environments, the grasping curriculum). Its five
//! events, each a method with a no-op default:
//!
//! | event | when | what it carries |
//! |---|---|---|
//! | [`on_generation`](Observer::on_generation) | after every update of a strategy | [`GenerationRecord`]: arm, run, stage, episodes, returns, centre, σ |
//! | [`on_run`](Observer::on_run) | a run finished a stage | [`RunDone`]: the run's history, runs done so far |
//! | [`on_stage`](Observer::on_stage) | every run finished a stage (or failed) | [`StageDone`]: the stage's aggregated result |
//! | [`on_experiment`](Observer::on_experiment) | everything finished (or failed) | [`ExperimentDone`]: every stage's result |
//! | [`on_checkpoint`](Observer::on_checkpoint) | between two generations, as often as [`checkpoint_every`](Observer::checkpoint_every) asks | [`Checkpoint`]: the run's complete state |
//!
//! Runs play in parallel, so the methods take `&self` and observers are `Sync` (counters
//! in atomics, files behind a mutex); events of different runs arrive in any order, the
//! events of one run in its order. An error returned by `on_run` is reported like a
//! failed run; one returned by `on_stage` stops the experiment after that stage; nothing
//! an observer does changes a result. An experiment refused before any run
//! starts (an invalid configuration) sends no event.
//!
//! `()` is the no-op observer; a pair `(a, b)` is both, in order; a reference observes as
//! what it refers to, an `Option` as its observer or nothing. [`Progress`] counts episodes for a progress bar, [`JsonLog`] writes
//! one JSON line per generation.

use std::io::Write;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

use crate::checkpoint::{Checkpoint, CheckpointEvery};
use crate::experiment::{ExperimentResult, RunResult};
use crate::strategy::StrategyStats;
use crate::{Error, Result};

/// What an observer sees after each generation's update.
#[derive(Clone, Debug)]
pub struct GenerationRecord<'a> {
    /// Arm index (0 outside experiments).
    pub arm: usize,
    /// Run index.
    pub run: usize,
    /// Stage index (0 outside staged experiments).
    pub stage: usize,
    /// Generation index within the stage (0-based).
    pub generation: u64,
    /// Episodes spent in the stage so far, including this generation.
    pub episodes: u64,
    /// The returns of this generation, in ask order.
    pub returns: &'a [f64],
    /// The best return of the stage so far.
    pub best_return: f64,
    /// The strategy's centre after its update.
    pub center: &'a [f64],
    /// The strategy's diagnostics after its update.
    pub stats: StrategyStats,
    /// Wall-clock seconds since the stage of this run started (for logs; no result
    /// depends on it).
    pub seconds: f64,
}

/// A run that finished a stage.
#[derive(Clone, Copy, Debug)]
pub struct RunDone<'a> {
    /// Stage index (0 outside staged experiments).
    pub stage: usize,
    /// The finished run: its arm and history.
    pub result: &'a RunResult,
    /// Runs that ended so far in this call over all arms and stages, this one included
    /// (a run that failed counts too, without an event of its own).
    pub done: usize,
    /// Runs this call plays over all arms and stages (runs already finished before a
    /// resume are not counted).
    pub total: usize,
}

/// Every run of a stage finished (or some failed).
#[derive(Clone, Copy, Debug)]
pub struct StageDone<'a> {
    /// Stage index.
    pub stage: usize,
    /// The stage's name (the experiment's name for a plain experiment).
    pub name: &'a str,
    /// The stage's finished runs and curves.
    pub result: &'a ExperimentResult,
    /// The first error of the stage in (arm, run) order, if any: the experiment stops
    /// after this stage.
    pub error: Option<&'a Error>,
}

/// The whole experiment finished (or stopped at an error).
#[derive(Clone, Copy, Debug)]
pub struct ExperimentDone<'a> {
    /// One result per stage that was played, in order.
    pub stages: &'a [ExperimentResult],
    /// The error that stopped it, if any.
    pub error: Option<&'a Error>,
}

/// Watches runs, stages and experiments; every method has a no-op default.
pub trait Observer: Sync {
    /// After every generation's update.
    fn on_generation(&self, _record: &GenerationRecord<'_>) {}
    /// After a run finished a stage, on the thread that played it (persist it here: an
    /// error is reported like a failed run, the run itself is kept in the result).
    fn on_run(&self, _done: &RunDone<'_>) -> Result<()> {
        Ok(())
    }
    /// After every run of a stage finished, before the next stage starts (write the
    /// stage's outputs or measure its controllers here: an error stops the experiment).
    fn on_stage(&self, _done: &StageDone<'_>) -> Result<()> {
        Ok(())
    }
    /// When the experiment is over.
    fn on_experiment(&self, _done: &ExperimentDone<'_>) {}
    /// How often a run should hand this observer a checkpoint (default: never).
    fn checkpoint_every(&self) -> Option<CheckpointEvery> {
        None
    }
    /// A run's checkpoint, between two of its generations, when
    /// [`checkpoint_every`](Observer::checkpoint_every) says one is due, on the thread that
    /// plays the run (keep it here: an error stops the run).
    fn on_checkpoint(&self, _checkpoint: &Checkpoint) -> Result<()> {
        Ok(())
    }
}

impl Observer for () {}

impl<T: Observer + ?Sized> Observer for &T {
    fn on_generation(&self, record: &GenerationRecord<'_>) {
        (**self).on_generation(record)
    }
    fn on_run(&self, done: &RunDone<'_>) -> Result<()> {
        (**self).on_run(done)
    }
    fn on_stage(&self, done: &StageDone<'_>) -> Result<()> {
        (**self).on_stage(done)
    }
    fn on_experiment(&self, done: &ExperimentDone<'_>) {
        (**self).on_experiment(done)
    }
    fn checkpoint_every(&self) -> Option<CheckpointEvery> {
        (**self).checkpoint_every()
    }
    fn on_checkpoint(&self, checkpoint: &Checkpoint) -> Result<()> {
        (**self).on_checkpoint(checkpoint)
    }
}

/// The observer if there is one, else nothing.
impl<T: Observer> Observer for Option<T> {
    fn on_generation(&self, record: &GenerationRecord<'_>) {
        if let Some(o) = self {
            o.on_generation(record)
        }
    }
    fn on_run(&self, done: &RunDone<'_>) -> Result<()> {
        self.as_ref().map_or(Ok(()), |o| o.on_run(done))
    }
    fn on_stage(&self, done: &StageDone<'_>) -> Result<()> {
        self.as_ref().map_or(Ok(()), |o| o.on_stage(done))
    }
    fn on_experiment(&self, done: &ExperimentDone<'_>) {
        if let Some(o) = self {
            o.on_experiment(done)
        }
    }
    fn checkpoint_every(&self) -> Option<CheckpointEvery> {
        self.as_ref().and_then(|o| o.checkpoint_every())
    }
    fn on_checkpoint(&self, checkpoint: &Checkpoint) -> Result<()> {
        self.as_ref()
            .map_or(Ok(()), |o| o.on_checkpoint(checkpoint))
    }
}

/// Both observers, the first first; an error of either is returned (the first's when
/// both fail), and the second is called even when the first failed.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn on_generation(&self, record: &GenerationRecord<'_>) {
        self.0.on_generation(record);
        self.1.on_generation(record);
    }
    fn on_run(&self, done: &RunDone<'_>) -> Result<()> {
        let a = self.0.on_run(done);
        let b = self.1.on_run(done);
        a.and(b)
    }
    fn on_stage(&self, done: &StageDone<'_>) -> Result<()> {
        let a = self.0.on_stage(done);
        let b = self.1.on_stage(done);
        a.and(b)
    }
    fn on_experiment(&self, done: &ExperimentDone<'_>) {
        self.0.on_experiment(done);
        self.1.on_experiment(done);
    }
    /// The first's, else the second's.
    fn checkpoint_every(&self) -> Option<CheckpointEvery> {
        self.0.checkpoint_every().or(self.1.checkpoint_every())
    }
    fn on_checkpoint(&self, checkpoint: &Checkpoint) -> Result<()> {
        let a = self.0.on_checkpoint(checkpoint);
        let b = self.1.on_checkpoint(checkpoint);
        a.and(b)
    }
}

/// Counts the episodes played over all runs and stages and hands the running total to a
/// callback after every generation (a progress bar's `set_position`).
pub struct Progress<F> {
    episodes: AtomicU64,
    report: F,
}

impl<F: Fn(u64) + Sync> Progress<F> {
    /// A counter at 0 that calls `report(total)` after every generation.
    pub fn new(report: F) -> Self {
        Progress {
            episodes: AtomicU64::new(0),
            report,
        }
    }

    /// Episodes counted so far.
    pub fn episodes(&self) -> u64 {
        self.episodes.load(Ordering::Relaxed)
    }
}

impl<F: Fn(u64) + Sync> Observer for Progress<F> {
    fn on_generation(&self, record: &GenerationRecord<'_>) {
        let n = record.returns.len() as u64;
        let total = self.episodes.fetch_add(n, Ordering::Relaxed) + n;
        (self.report)(total);
    }
}

/// One line of a [`JsonLog`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogLine<'a> {
    /// The arm's label.
    pub arm: &'a str,
    /// Run index.
    pub run: usize,
    /// Stage index.
    pub stage: usize,
    /// Generation index within the stage.
    pub generation: u64,
    /// Episodes spent in the stage so far.
    pub episodes: u64,
    /// Mean return of the generation (`null` if not finite).
    pub mean_return: Option<f64>,
    /// Best return of the generation (`null` if not finite).
    pub best_return: Option<f64>,
    /// Mean exploration standard deviation, if the strategy has one.
    pub mean_sigma: Option<f64>,
    /// Euclidean norm of the centre after the update (`null` if not finite).
    pub center_norm: Option<f64>,
    /// The effective sample size of an IW-PGPE update (absent without sample reuse).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ess: Option<f64>,
    /// Wall-clock seconds since the run's stage started.
    pub seconds: f64,
}

impl<'a> LogLine<'a> {
    /// The line of `record`, whose arm is labelled `arm`.
    pub fn of(arm: &'a str, record: &GenerationRecord<'_>) -> Self {
        let finite = |x: f64| x.is_finite().then_some(x);
        let n = record.returns.len().max(1) as f64;
        let best = record
            .returns
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        LogLine {
            arm,
            run: record.run,
            stage: record.stage,
            generation: record.generation,
            episodes: record.episodes,
            mean_return: finite(record.returns.iter().sum::<f64>() / n),
            best_return: finite(best),
            mean_sigma: record.stats.mean_sigma.and_then(finite),
            center_norm: finite(record.center.iter().map(|c| c * c).sum::<f64>().sqrt()),
            ess: record.stats.ess.and_then(finite),
            seconds: record.seconds,
        }
    }
}

/// Writes one JSON object per generation ([`LogLine`]) to a file, one per line, in the
/// order the generations finish (runs play in parallel: sort by arm, run, stage and
/// generation to read one run). Each line is written whole; a write error is kept and
/// returned by [`JsonLog::finish`] (logging never stops a run).
pub struct JsonLog {
    labels: Vec<String>,
    path: std::path::PathBuf,
    out: Mutex<(std::io::BufWriter<std::fs::File>, Option<std::io::Error>)>,
}

impl JsonLog {
    /// Creates (or truncates) `path`; `labels` are the arms' labels by index.
    pub fn create(path: &Path, labels: Vec<String>) -> Result<Self> {
        JsonLog::open(path, labels, false)
    }

    /// Opens `path` to add lines at its end when `append` (creating it if needed), or
    /// as [`create`](JsonLog::create) does.
    pub fn open(path: &Path, labels: Vec<String>, append: bool) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        Ok(JsonLog {
            labels,
            path: path.to_path_buf(),
            out: Mutex::new((std::io::BufWriter::new(file), None)),
        })
    }

    /// Flushes the file; the first write error, if there was one, names the file.
    pub fn finish(self) -> Result<()> {
        let (mut out, error) = self.out.into_inner().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = error {
            return Err(Error::io(&self.path, e));
        }
        out.flush().map_err(|e| Error::io(&self.path, e))
    }
}

impl Observer for JsonLog {
    fn on_generation(&self, record: &GenerationRecord<'_>) {
        let label = self.labels.get(record.arm).map_or("", String::as_str);
        let mut text = match serde_json::to_string(&LogLine::of(label, record)) {
            Ok(text) => text,
            Err(_) => return,
        };
        text.push('\n');
        let mut out = self.out.lock().unwrap_or_else(|e| e.into_inner());
        if out.1.is_none()
            && let Err(e) = out.0.write_all(text.as_bytes())
        {
            out.1 = Some(e);
        }
    }

    fn on_experiment(&self, _done: &ExperimentDone<'_>) {
        let mut out = self.out.lock().unwrap_or_else(|e| e.into_inner());
        if out.1.is_none()
            && let Err(e) = out.0.flush()
        {
            out.1 = Some(e);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record<'a>(returns: &'a [f64], center: &'a [f64]) -> GenerationRecord<'a> {
        GenerationRecord {
            arm: 1,
            run: 2,
            stage: 0,
            generation: 3,
            episodes: 8,
            returns,
            best_return: 4.0,
            center,
            stats: StrategyStats {
                mean_sigma: Some(0.5),
                ..StrategyStats::default()
            },
            seconds: 0.25,
        }
    }

    #[test]
    fn log_line_by_hand() {
        let line = LogLine::of("PGPE", &record(&[1.0, 3.0], &[3.0, 4.0]));
        assert_eq!(line.mean_return, Some(2.0));
        assert_eq!(line.best_return, Some(3.0));
        assert_eq!(line.center_norm, Some(5.0));
        assert_eq!(line.mean_sigma, Some(0.5));
        assert_eq!((line.arm, line.run, line.generation), ("PGPE", 2, 3));
        let nan = LogLine::of("x", &record(&[f64::NAN], &[f64::INFINITY]));
        assert_eq!((nan.mean_return, nan.center_norm), (None, None));
        // the effective sample size of sample reuse is written only when there is one
        let json = serde_json::to_string(&line).unwrap();
        assert!(!json.contains("ess"), "{json}");
        let mut reuse = record(&[1.0, 3.0], &[3.0, 4.0]);
        reuse.stats.ess = Some(7.5);
        let json = serde_json::to_string(&LogLine::of("PGPE", &reuse)).unwrap();
        assert!(json.contains(r#""ess":7.5"#), "{json}");
    }

    #[test]
    fn pairs_call_both_and_progress_counts_episodes() {
        let seen = Mutex::new(Vec::new());
        let progress = Progress::new(|n| seen.lock().unwrap().push(n));
        let both = (&progress, Progress::new(|_| ()));
        both.on_generation(&record(&[1.0, 2.0], &[0.0]));
        both.on_generation(&record(&[1.0; 3], &[0.0]));
        assert_eq!(progress.episodes(), 5);
        assert_eq!(both.1.episodes(), 5);
        assert_eq!(*seen.lock().unwrap(), [2, 5]);
    }

    #[test]
    fn json_log_writes_one_object_per_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.jsonl");
        let log = JsonLog::create(&path, vec!["a".into(), "b".into()]).unwrap();
        log.on_generation(&record(&[1.0, 3.0], &[3.0, 4.0]));
        log.on_generation(&record(&[2.0], &[0.0]));
        log.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0]["arm"], "b");
        assert_eq!(lines[0]["mean_return"], 2.0);
        assert_eq!(lines[1]["center_norm"], 0.0);
        let bad = JsonLog::create(&dir.path().join("no/such/dir/log"), vec![]);
        assert!(bad.is_err());
    }
}
