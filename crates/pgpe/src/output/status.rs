//! How far the experiment in an output folder has got, also while another process is
//! still writing it: [`status`] reads `DIR/runs/` (the [`RunStore`]) without taking its
//! lock, and [`write_partial`] draws the saved runs to `DIR/partial/`. An experiment is
//! [`State::Finished`] only when its outputs are complete: `runs/complete.json`
//! ([`super::COMPLETE_JSON`]) was written for the runs in `runs/` and every output file it
//! lists has the bytes it had; otherwise it is [`State::Incomplete`], naming the [`Gap`].
//!
//! | file in `DIR/partial/` | contents |
//! |---|---|
//! | `curves.csv` | the curves of the saved runs, as `curves.csv` of a finished experiment |
//! | `curves.svg`, `curves.png` | their figure, titled `NAME (partial: K of N runs)`, each legend `LABEL (k of n runs)` (feature `plot`) |
//!
//! The pace of a running experiment is the mean interval between the last [`PACE_RUNS`]
//! saves (the run files' modification times), without intervals longer than five times
//! their median: a stop of the writer does not slow the estimate.

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::{
    CURVES_CSV, EXPERIMENT_JSON, Gap, RUNS_DIR, RunStore, Writer, complete, run_file_name,
    write_curves_csv_with,
};
use crate::experiment::{ExperimentConfig, ExperimentResult};
use crate::{Error, Result};

/// The folder [`write_partial`] draws into, inside the output folder.
pub const PARTIAL_DIR: &str = "partial";

/// How many of the last saves the pace looks at.
pub const PACE_RUNS: usize = 30;

/// The state of the experiment in an output folder, as [`status`] finds it.
#[derive(Clone, Debug, PartialEq)]
pub struct Status<E> {
    /// The experiment the stored runs belong to (`runs/experiment.json`).
    pub config: ExperimentConfig<E>,
    /// Runs saved so far, over all arms.
    pub saved: usize,
    /// Runs of the whole experiment: runs per arm × arms.
    pub total: usize,
    /// Unfinished runs with a checkpoint in `runs/` (a resume goes on from there).
    pub checkpointed: usize,
    /// Whether a process writes the folder, and if not, whether all runs are in.
    pub state: State,
    /// How long ago the newest run was saved; `None` before the first.
    pub last_saved: Option<Duration>,
    /// The recent time per run (see the module docs); `None` before two saves.
    pub pace: Option<Duration>,
    /// The time the missing runs take at [`Status::pace`]; `None` without a pace.
    pub left: Option<Duration>,
    /// The curves and runs of the saved runs, each arm with as many runs as it saved.
    pub result: ExperimentResult,
}

/// Whether an experiment is being written, complete, or stopped before its end.
#[derive(Clone, Debug, PartialEq)]
pub enum State {
    /// A process holds the store's lock (it may have saved every run and be finishing).
    Running {
        /// Its process id, when the lock file says.
        pid: Option<u32>,
        /// Since when it writes, when the lock file says.
        stint: Option<Stint>,
    },
    /// No process writes the folder, every run is saved and the outputs are complete
    /// (`runs/complete.json` matches the runs and the output files).
    Finished,
    /// No process writes the folder and every run is saved, but the outputs are not
    /// complete (`--resume` writes them again without playing a run).
    Incomplete(Gap),
    /// No process writes the folder and some runs are missing (`--resume` finishes it).
    Stopped,
}

/// The work of the process writing a store since it took the lock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stint {
    /// How long ago it took the lock.
    pub elapsed: Duration,
    /// Runs saved since then.
    pub saved: usize,
}

/// The state of the experiment in the output folder `dir` now; see [`status_at`].
///
/// Errors: as [`status_at`].
pub fn status<E: Serialize + DeserializeOwned>(dir: &Path) -> Result<Status<E>> {
    status_at(dir, SystemTime::now())
}

/// The state of the experiment in the output folder `dir`, with the durations ("ago",
/// "elapsed") taken at `now`: reads `dir/runs/experiment.json` as an
/// [`ExperimentConfig<E>`], the runs stored beside it ([`RunStore::peek`]), their files'
/// modification times, the writer holding the lock ([`RunStore::writer`]) and, when no
/// process writes the folder and every run is saved, whether the outputs are complete
/// (`runs/complete.json` against the run files and the outputs it lists). Reads only;
/// takes no lock.
///
/// Errors: [`Error::Io`] naming `dir/runs/experiment.json` when it cannot be read (a
/// folder without a run store), [`Error::Parse`] naming it when it does not hold an
/// experiment; otherwise as [`RunStore::peek`].
pub fn status_at<E: Serialize + DeserializeOwned>(
    dir: &Path,
    now: SystemTime,
) -> Result<Status<E>> {
    let runs_dir = dir.join(RUNS_DIR);
    let path = runs_dir.join(EXPERIMENT_JSON);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let config: ExperimentConfig<E> = serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let runs = RunStore::peek(dir, &config)?;
    let saved_at: Vec<SystemTime> = runs
        .iter()
        .filter_map(|r| modified(&runs_dir, r.arm, r.history.run))
        .collect();
    let (saved, total) = (runs.len(), config.runs * config.arms.len());
    let pairs: Vec<(usize, usize)> = runs.iter().map(|r| (r.arm, r.history.run)).collect();
    let result = ExperimentResult::from_runs(config.labels(), runs);
    let ago = |t: SystemTime| now.duration_since(t).unwrap_or_default();
    let state = match RunStore::writer(dir) {
        Some(Writer { pid, since }) => State::Running {
            pid,
            stint: since.map(|since| Stint {
                elapsed: ago(since),
                saved: saved_at.iter().filter(|&&t| t >= since).count(),
            }),
        },
        None if saved == total => match complete::check(dir, &pairs) {
            None => State::Finished,
            Some(gap) => State::Incomplete(gap),
        },
        None => State::Stopped,
    };
    let pace = pace(&saved_at);
    Ok(Status {
        saved,
        total,
        checkpointed: super::saved_checkpoints(dir)?,
        state,
        last_saved: saved_at.iter().max().map(|&t| ago(t)),
        pace,
        left: pace.map(|every| every.mul_f64(total.saturating_sub(saved) as f64)),
        result,
        config,
    })
}

/// Draws the saved runs of `status` (of the output folder `dir`) to `dir/partial/`,
/// creating it, and returns that folder: `curves.csv` and, with feature `plot`,
/// `curves.svg` and `curves.png` (see the module docs), each written atomically.
///
/// Errors: [`Error::Io`] naming the folder or file that could not be created or written,
/// [`Error::Plot`] naming the figure that could not be drawn.
pub fn write_partial<E>(dir: &Path, status: &Status<E>) -> Result<PathBuf> {
    let out = dir.join(PARTIAL_DIR);
    std::fs::create_dir_all(&out).map_err(|e| Error::io(&out, e))?;
    let result = &status.result;
    write_curves_csv_with(&out.join(CURVES_CSV), &result.curves, &result.evaluated)?;
    #[cfg(feature = "plot")]
    {
        let curves = partial_curves(status);
        let title = format!(
            "{} (partial: {} of {} runs)",
            status.config.name, status.saved, status.total
        );
        super::plot_curves(
            &curves,
            &title,
            &out.join(super::CURVES_SVG),
            &out.join(super::CURVES_PNG),
        )?;
    }
    Ok(out)
}

/// The curves of `status` with each arm's number of runs in its label:
/// `LABEL (k of n runs)`.
#[cfg(feature = "plot")]
fn partial_curves<E>(status: &Status<E>) -> Vec<crate::experiment::Curve> {
    let mut curves = status.result.curves.clone();
    for c in &mut curves {
        c.label = format!("{} ({} of {} runs)", c.label, c.runs, status.config.runs);
    }
    curves
}

/// When the file of run `run` of arm `arm` in the store folder `runs` was written.
fn modified(runs: &Path, arm: usize, run: usize) -> Option<SystemTime> {
    std::fs::metadata(runs.join(run_file_name(arm, run)))
        .and_then(|m| m.modified())
        .ok()
}

/// The recent time per run from the times runs were saved: the mean interval between
/// consecutive saves over the last [`PACE_RUNS`] saves, without intervals longer than five
/// times their median (stops of the writer). `None` before two saves.
fn pace(saved_at: &[SystemTime]) -> Option<Duration> {
    let mut times = saved_at.to_vec();
    times.sort();
    let recent = &times[times.len().saturating_sub(PACE_RUNS + 1)..];
    let mut gaps: Vec<Duration> = recent
        .windows(2)
        .map(|w| w[1].duration_since(w[0]).unwrap_or_default())
        .collect();
    gaps.sort();
    let median = *gaps.get(gaps.len() / 2)?;
    let kept: Vec<Duration> = gaps.into_iter().filter(|&g| g <= 5 * median).collect();
    Some(kept.iter().sum::<Duration>() / kept.len() as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::read_curves;
    use crate::output::tests::sample;

    fn s(secs: u64) -> Duration {
        Duration::from_secs(secs)
    }

    /// Sets the modification time of the file of run `run` of arm `arm` in `out/runs/`.
    fn saved_at(out: &Path, arm: usize, run: usize, t: SystemTime) {
        std::fs::File::options()
            .write(true)
            .open(out.join(RUNS_DIR).join(run_file_name(arm, run)))
            .unwrap()
            .set_modified(t)
            .unwrap();
    }

    #[test]
    fn the_pace_is_the_recent_mean_interval_without_stops() {
        let at = |secs: &[u64]| -> Vec<SystemTime> {
            secs.iter()
                .map(|&t| SystemTime::UNIX_EPOCH + s(t))
                .collect()
        };
        assert_eq!(pace(&at(&[])), None);
        assert_eq!(pace(&at(&[100])), None);
        // saved out of order; intervals 60, 120, 60: mean 80
        assert_eq!(pace(&at(&[340, 100, 160, 280])), Some(s(80)));
        // a 2000 s stop between stints (more than 5 × the median 60) is left out
        assert_eq!(
            pace(&at(&[0, 60, 120, 2120, 2180, 2270])),
            Some(Duration::from_millis(67_500))
        );
        // only the last 30 intervals count: 40 intervals of 600 s, then 30 of 10 s
        let mut slow: Vec<u64> = (0..=40).map(|k| 600 * k).collect();
        slow.extend((1..=30).map(|k| 24_000 + 10 * k));
        assert_eq!(pace(&at(&slow)), Some(s(10)));
    }

    #[test]
    fn status_of_a_stopped_then_finished_experiment() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        for r in &result.runs[..3] {
            store.save(r).unwrap();
        }
        drop(store);
        // saved at 0, 60 and 180 s (runs 0, 1 of arm a, run 0 of arm b), looked at 200 s
        let t0 = SystemTime::UNIX_EPOCH + s(1_000_000);
        for (k, (arm, run)) in [(0, 0), (0, 1), (1, 0)].into_iter().enumerate() {
            saved_at(tmp.path(), arm, run, t0 + s([0, 60, 180][k]));
        }
        let st = status_at::<String>(tmp.path(), t0 + s(200)).unwrap();
        assert_eq!(st.config, cfg);
        assert_eq!((st.saved, st.total, st.state), (3, 4, State::Stopped));
        assert_eq!(st.last_saved, Some(s(20)));
        // intervals 60 and 120: a run every 90 s, one run to go
        assert_eq!((st.pace, st.left), (Some(s(90)), Some(s(90))));
        let expected = ExperimentResult::from_runs(cfg.labels(), result.runs[..3].to_vec());
        assert_eq!(st.result, expected);
        let runs: Vec<usize> = st.result.curves.iter().map(|c| c.runs).collect();
        assert_eq!(runs, [2, 1]);

        let (store, _) = RunStore::open(tmp.path(), &cfg).unwrap();
        store.save(&result.runs[3]).unwrap();
        drop(store);
        let st = status_at::<String>(tmp.path(), SystemTime::now()).unwrap();
        // every run saved, but no outputs yet
        assert_eq!(
            (st.saved, st.total, st.state),
            (4, 4, State::Incomplete(Gap::Unmarked))
        );
        assert_eq!(st.left, Some(Duration::ZERO));
        assert_eq!(
            st.result,
            ExperimentResult::from_runs(cfg.labels(), result.runs.clone())
        );
        mark_complete(tmp.path(), &cfg, &result);
        assert_eq!(state(tmp.path()), State::Finished);
    }

    /// Writes the outputs of `result` into `out` and marks them complete, as
    /// `run_in_folder` does.
    fn mark_complete(out: &Path, cfg: &ExperimentConfig<String>, result: &ExperimentResult) {
        let written = crate::output::write_experiment(out, cfg, result, None).unwrap();
        let runs: Vec<(usize, usize)> =
            result.runs.iter().map(|r| (r.arm, r.history.run)).collect();
        complete::write(out, &runs, &written).unwrap();
    }

    /// The state of the experiment in `out` now.
    fn state(out: &Path) -> State {
        status::<String>(out).unwrap().state
    }

    #[test]
    fn finished_only_while_the_outputs_match_the_runs() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path();
        let store = RunStore::create(out, &cfg).unwrap();
        for r in &result.runs {
            store.save(r).unwrap();
        }
        drop(store);
        mark_complete(out, &cfg, &result);
        assert_eq!(state(out), State::Finished);
        let incomplete = |gap: Gap| State::Incomplete(gap);
        // a runs.csv cut to 0 bytes by a kill (of an older writer) or by hand
        let runs_csv = std::fs::read(out.join(super::super::RUNS_CSV)).unwrap();
        std::fs::write(out.join(super::super::RUNS_CSV), "").unwrap();
        assert_eq!(state(out), incomplete(Gap::Changed("runs.csv".into())));
        std::fs::write(out.join(super::super::RUNS_CSV), &runs_csv).unwrap();
        assert_eq!(state(out), State::Finished);
        // summary.json missing
        std::fs::remove_file(out.join(super::super::SUMMARY_JSON)).unwrap();
        assert_eq!(state(out), incomplete(Gap::Missing("summary.json".into())));
        mark_complete(out, &cfg, &result);
        assert_eq!(state(out), State::Finished);
        // a writer that opens the store removes the mark until it has written the outputs
        let (store, _) = RunStore::open(out, &cfg).unwrap();
        drop(store);
        assert_eq!(state(out), incomplete(Gap::Unmarked));
        mark_complete(out, &cfg, &result);
        // a run file replaced after the outputs were written (another seed's run)
        let path = out.join(RUNS_DIR).join(run_file_name(1, 0));
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, text.replacen("\"values\": [", "\"values\": [ ", 1)).unwrap();
        assert_eq!(state(out), incomplete(Gap::Stale));
    }

    #[test]
    fn status_of_a_running_experiment_names_the_writer_and_its_runs() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        store.save(&result.runs[0]).unwrap();
        store.save(&result.runs[1]).unwrap();
        let since = RunStore::writer(tmp.path()).unwrap().since.unwrap();
        // one run saved by an earlier stint, one by this one
        saved_at(tmp.path(), 0, 0, since - s(100));
        saved_at(tmp.path(), 0, 1, since + s(30));
        let st = status_at::<String>(tmp.path(), since + s(600)).unwrap();
        let stint = Stint {
            elapsed: s(600),
            saved: 1,
        };
        let running = State::Running {
            pid: Some(std::process::id()),
            stint: Some(stint),
        };
        assert_eq!((st.saved, st.state), (2, running));
        assert_eq!(st.last_saved, Some(s(570)));
        assert_eq!((st.pace, st.left), (Some(s(130)), Some(s(260))));
        drop(store);
        let st = status_at::<String>(tmp.path(), since + s(600)).unwrap();
        assert_eq!(st.state, State::Stopped);
    }

    #[test]
    fn a_folder_without_a_store_or_with_a_damaged_one_is_named() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join(RUNS_DIR).join(EXPERIMENT_JSON);
        match status::<String>(tmp.path()).unwrap_err() {
            Error::Io { path: p, source } => {
                assert_eq!(p, path);
                assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("expected Error::Io, got {other:?}"),
        }
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, "{\"name\": 3}").unwrap();
        match status::<String>(tmp.path()).unwrap_err() {
            Error::Parse { path: p, .. } => assert_eq!(p, path),
            other => panic!("expected Error::Parse, got {other:?}"),
        }
    }

    #[test]
    fn the_partial_folder_holds_the_saved_curves() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        for r in &result.runs[..3] {
            store.save(r).unwrap();
        }
        drop(store);
        let st = status::<String>(tmp.path()).unwrap();
        let out = write_partial(tmp.path(), &st).unwrap();
        assert_eq!(out, tmp.path().join(PARTIAL_DIR));
        assert_eq!(
            read_curves(&out.join(CURVES_CSV)).unwrap(),
            st.result.curves
        );
        if cfg!(feature = "plot") {
            let svg = std::fs::read_to_string(out.join(super::super::CURVES_SVG)).unwrap();
            assert!(
                svg.contains("sample (partial: 3 of 4 runs)"),
                "title missing"
            );
            assert!(svg.contains("a (2 of 2 runs)"), "legend of a missing");
            assert!(svg.contains("(1 of 2 runs)"), "legend of b missing");
            assert!(out.join(super::super::CURVES_PNG).is_file());
        }
    }
}
