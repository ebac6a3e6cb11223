//! # An experiment into an output folder: what `pgpe run FILE` does
//!
//! [`run_in_folder`] plays an experiment and writes its folder: each run into `runs/` as
//! it finishes ([`RunStore`], an observer), the per-generation log if the experiment asks
//! for one (`log`, a [`JsonLog`]), and at the end `curves.csv`, `runs.csv`,
//! `summary.json`, the plots and each arm's best controller (`best_<arm>.json`), each
//! file atomically, `summary.json` last, then `runs/complete.json` (the mark that the
//! outputs are complete, [`super::COMPLETE_JSON`]). With
//! [`Start::Resume`] it keeps the runs saved in `runs/` and plays only the missing ones:
//! the outputs equal those of one uninterrupted run. A failed run does not stop the
//! others; the folder then holds the partial outputs with the error in `summary.json`.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{
    RunStore, best_file_name, complete, save_best_runs, saved_checkpoints, saved_runs,
    write_experiment,
};
use crate::checkpoint::{Checkpoint, CheckpointEvery};
use crate::env::MakeEnv;
use crate::eval::{Local, MakeEvaluator};
use crate::experiment::{ExperimentConfig, ExperimentResult, Resume, resume_experiment_with};
use crate::observe::{JsonLog, Observer, RunDone};
use crate::{Error, Result};

/// What [`run_in_folder`] does with what the folder holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// A new experiment into a folder that holds no saved runs (else an error: the runs
    /// are kept, so that forgetting `--resume` never deletes them).
    Fresh,
    /// A new experiment: the runs an older one saved in `runs/` are removed first.
    Replace,
    /// Finish an interrupted experiment: keep the runs in `runs/` (its
    /// `experiment.json` must describe the same experiment) and play the missing ones.
    Resume,
}

/// What [`run_in_folder`] played and wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct FolderRun {
    /// Every run of the experiment, aggregated (also those finished before a resume).
    pub result: ExperimentResult,
    /// Runs that were already finished in `runs/` (0 unless resumed).
    pub resumed: usize,
    /// The folder the runs are kept in (`OUT/runs`).
    pub store: PathBuf,
}

/// Where the log of `cfg` goes: its `log` path, inside `out` when relative.
pub fn log_path<E>(out: &Path, cfg: &ExperimentConfig<E>) -> Option<PathBuf> {
    cfg.log.as_ref().map(|p| out.join(p))
}

/// Plays `cfg` into the folder `out` (created if needed) on the current rayon pool: runs
/// into `runs/` as they finish, the `log` if asked for, then the best controllers, the
/// outputs and the mark that they are complete; `observer` sees every generation and run as well. The
/// experiment's `log` is not part of what a resume compares: it may be set or dropped.
///
/// Errors: the config's, the folder's or a file's ([`Error::Io`] naming it, `--resume`
/// of a folder of another experiment: [`Error::ConfigMismatch`]); a failed run is
/// [`Error::Stopped`] naming the folder that keeps the finished runs, with the first
/// error as its source.
pub fn run_in_folder<E: MakeEnv + Clone + Serialize>(
    out: &Path,
    cfg: &ExperimentConfig<E>,
    start: Start,
    observer: &dyn Observer,
) -> Result<FolderRun> {
    run_in_folder_with(out, cfg, start, observer, &Local)
}

/// [`run_in_folder`] with the episodes played by the evaluators `evaluators` makes (one
/// per run; [`Local`] is what [`run_in_folder`] uses): the folder's files are the same.
pub fn run_in_folder_with<E: MakeEnv + Clone + Serialize>(
    out: &Path,
    cfg: &ExperimentConfig<E>,
    start: Start,
    observer: &dyn Observer,
    evaluators: &dyn MakeEvaluator<E>,
) -> Result<FolderRun> {
    cfg.validate()?;
    let log = log_path(out, cfg);
    let every = cfg.checkpoint_every.unwrap_or_default();
    // neither is part of what a resume compares
    let cfg = &ExperimentConfig {
        log: None,
        checkpoint_every: None,
        ..cfg.clone()
    };
    let (store, resume) = match start {
        Start::Resume => {
            let (store, finished) = RunStore::open(out, cfg)?;
            let checkpoints = store.checkpoints()?;
            (
                store,
                Resume {
                    finished,
                    checkpoints,
                },
            )
        }
        Start::Fresh | Start::Replace => {
            let saved = saved_runs(out)?;
            let checkpoints = saved_checkpoints(out)?;
            if start == Start::Fresh && saved + checkpoints > 0 {
                let held = match (saved, checkpoints) {
                    (n, 0) => format!("{n} saved runs"),
                    (0, c) => format!("{c} checkpoints"),
                    (n, c) => format!("{n} saved runs and {c} checkpoints"),
                };
                let why =
                    format!("holds {held}: finish them with --resume or replace them with --force");
                let e = std::io::Error::new(std::io::ErrorKind::AlreadyExists, why);
                return Err(Error::io(out.join(super::RUNS_DIR), e));
            }
            std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
            let store = RunStore::create(out, cfg)?;
            if start == Start::Replace {
                remove_stale_best_files(out, cfg)?;
            }
            (store, Resume::default())
        }
    };
    let store = store.with_checkpoints(every);
    let resumed = resume.finished.len();
    // a resumed experiment adds to the log of its first part
    let log = log
        .map(|path| JsonLog::open(&path, cfg.labels(), start == Start::Resume))
        .transpose()?;
    let outcome = match &log {
        Some(log) => resume_experiment_with(cfg, resume, &(&store, (log, observer)), evaluators),
        None => resume_experiment_with(cfg, resume, &(&store, observer), evaluators),
    };
    // the outputs first: a log that cannot be written loses nothing else
    let logged = log.map(JsonLog::finish).transpose();
    match outcome {
        Ok(result) => {
            // the best controllers, the outputs with summary.json last, then the mark
            // that they are complete
            let mut written = save_best_runs(out, cfg, &result, &|r| r.history.episodes)?;
            written.extend(write_experiment(out, cfg, &result, None)?);
            let runs: Vec<(usize, usize)> =
                result.runs.iter().map(|r| (r.arm, r.history.run)).collect();
            complete::write(out, &runs, &written)?;
            logged?;
            Ok(FolderRun {
                result,
                resumed,
                store: store.dir().to_path_buf(),
            })
        }
        Err(failure) => {
            write_experiment(out, cfg, &failure.partial, Some(&failure.error))?;
            Err(Error::Stopped {
                dir: out.to_path_buf(),
                source: Box::new(failure.error),
            })
        }
    }
}

/// Removes the `best_*.json` files in `out` that no arm of `cfg` writes (those of the
/// experiment a `--force` replaces).
fn remove_stale_best_files<E>(out: &Path, cfg: &ExperimentConfig<E>) -> Result<()> {
    let ours: Vec<String> = cfg.arms.iter().map(|a| best_file_name(&a.label)).collect();
    for entry in std::fs::read_dir(out).map_err(|e| Error::io(out, e))? {
        let path = entry.map_err(|e| Error::io(out, e))?.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        let best = name.starts_with("best_") && name.ends_with(".json");
        if best && path.is_file() && !ours.iter().any(|o| o == name) {
            std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
        }
    }
    Ok(())
}

/// A store keeps every run as it finishes, and its checkpoints until then.
impl Observer for RunStore {
    fn on_run(&self, done: &RunDone<'_>) -> Result<()> {
        self.save(done.result)
    }
    fn checkpoint_every(&self) -> Option<CheckpointEvery> {
        RunStore::checkpoint_every(self)
    }
    fn on_checkpoint(&self, checkpoint: &Checkpoint) -> Result<()> {
        self.save_checkpoint(checkpoint)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::run_experiment;
    use crate::output::{COMPLETE_JSON, CURVES_CSV, RUNS_CSV, RUNS_DIR, SUMMARY_JSON};
    use crate::policy::{ParamInit, PolicySpec};
    use crate::testing::{NanAfter, Quadratic, sys_and_no_sys};

    fn config<E>(env: E) -> ExperimentConfig<E> {
        ExperimentConfig {
            name: "folder".into(),
            runs: 2,
            seed: 3,
            episodes: 40,
            record_every: 10,
            window: 10,
            init: ParamInit::Normal,
            env,
            policy: PolicySpec::default(),
            arms: sys_and_no_sys(),
            log: Some("log.jsonl".into()),
            checkpoint_every: None,
            eval_every: None,
            eval_episodes: None,
        }
    }

    #[test]
    fn writes_the_folder_the_log_and_resumes_to_the_same_bytes() {
        let cfg = config(Quadratic::new(vec![0.5, -1.0]));
        let dir = tempfile::tempdir().unwrap();
        let first = run_in_folder(dir.path(), &cfg, Start::Fresh, &()).unwrap();
        assert_eq!(first.result, run_experiment(&cfg, &()).unwrap());
        assert_eq!(first.resumed, 0);
        let read = |f: &str| std::fs::read(dir.path().join(f)).unwrap();
        let (curves, runs, summary) = (read(CURVES_CSV), read(RUNS_CSV), read(SUMMARY_JSON));
        assert!(dir.path().join("best_sys.json").is_file());
        // one log line per generation: 2 arms × 2 runs, SyS 20 generations of 2, no SyS 40
        let log = String::from_utf8(read("log.jsonl")).unwrap();
        assert_eq!(log.lines().count(), 2 * 20 + 2 * 40);
        assert!(
            !String::from_utf8(summary.clone())
                .unwrap()
                .contains("log.jsonl")
        );
        // drop one run and resume: same bytes, and the log grows by the run played again
        std::fs::remove_file(dir.path().join("runs/a1-r0.json")).unwrap();
        let again = run_in_folder(dir.path(), &cfg, Start::Resume, &()).unwrap();
        assert_eq!(again.resumed, 3);
        assert_eq!((read(CURVES_CSV), read(RUNS_CSV)), (curves, runs));
        assert_eq!(read(SUMMARY_JSON), summary);
        let log = String::from_utf8(read("log.jsonl")).unwrap();
        assert_eq!(log.lines().count(), 2 * 20 + 2 * 40 + 40);
        // and without the log
        std::fs::remove_file(dir.path().join("runs/a0-r1.json")).unwrap();
        let no_log = ExperimentConfig { log: None, ..cfg };
        run_in_folder(dir.path(), &no_log, Start::Resume, &()).unwrap();
        assert_eq!(read(SUMMARY_JSON), summary);
    }

    #[test]
    fn the_outputs_are_marked_complete_last_and_a_resume_marks_them_again() {
        let mut cfg = config(Quadratic::new(vec![0.5, -1.0]));
        cfg.log = None;
        let dir = tempfile::tempdir().unwrap();
        let pairs = [(0, 0), (0, 1), (1, 0), (1, 1)];
        run_in_folder(dir.path(), &cfg, Start::Fresh, &()).unwrap();
        assert_eq!(complete::check(dir.path(), &pairs), None);
        let mark = dir.path().join(RUNS_DIR).join(COMPLETE_JSON);
        let text = std::fs::read_to_string(&mark).unwrap();
        // every output is listed, summary.json last
        let files: Vec<&str> = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("\"file\": \""))
            .map(|l| l.trim_end_matches("\","))
            .collect();
        let mut expected = vec!["best_sys.json", "best_no-sys.json", CURVES_CSV, RUNS_CSV];
        if cfg!(feature = "plot") {
            expected.extend([super::super::CURVES_SVG, super::super::CURVES_PNG]);
        }
        expected.push(SUMMARY_JSON);
        assert_eq!(files, expected);
        // a resume of a finished folder plays nothing and writes the same mark
        std::fs::write(dir.path().join(RUNS_CSV), "").unwrap();
        assert!(complete::check(dir.path(), &pairs).is_some());
        let again = run_in_folder(dir.path(), &cfg, Start::Resume, &()).unwrap();
        assert_eq!(again.resumed, 4);
        assert_eq!(std::fs::read_to_string(&mark).unwrap(), text);
        assert_eq!(complete::check(dir.path(), &pairs), None);
        // a new experiment into a folder with saved runs is refused and keeps them …
        let mut failing = config(NanAfter::new(2, 37));
        failing.log = None;
        let err = run_in_folder(dir.path(), &failing, Start::Fresh, &()).unwrap_err();
        assert!(err.to_string().contains("holds 4 saved runs"), "{err}");
        assert_eq!(saved_runs(dir.path()).unwrap(), 4);
        assert!(mark.exists());
        // … unless it replaces them; and a failed experiment is not marked
        std::fs::write(dir.path().join("best_gone.json"), "{}").unwrap();
        std::fs::write(dir.path().join("notes.json"), "{}").unwrap();
        run_in_folder(dir.path(), &failing, Start::Replace, &()).unwrap_err();
        assert!(!mark.exists());
        // the best files of arms it does not have are gone, other files stay
        assert!(!dir.path().join("best_gone.json").exists());
        assert!(dir.path().join("notes.json").exists());
    }

    #[test]
    fn a_failed_run_keeps_the_finished_ones_and_names_the_folder() {
        let mut cfg = config(NanAfter::new(2, 37));
        cfg.log = None;
        let dir = tempfile::tempdir().unwrap();
        let err = run_in_folder(dir.path(), &cfg, Start::Fresh, &()).unwrap_err();
        assert!(
            matches!(&err, Error::Stopped { dir: d, .. } if d == dir.path()),
            "{err}"
        );
        let summary = std::fs::read_to_string(dir.path().join(SUMMARY_JSON)).unwrap();
        assert!(summary.contains("non-finite"), "{summary}");
        let missing = dir.path().join("nothing-here");
        let err = run_in_folder(&missing, &cfg, Start::Resume, &()).unwrap_err();
        assert!(err.to_string().contains("runs"), "{err}");
    }
}
