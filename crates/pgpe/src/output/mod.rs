//! # Output files of an experiment
//!
//! [`write_experiment`] puts everything an experiment produced into one folder:
//!
//! | file | contents |
//! |---|---|
//! | `curves.csv` | `arm,episode,mean,std,runs`: one row per arm × grid point |
//! | `runs.csv` | `arm,run,seed,episode,value`: one row per arm × run × grid point |
//! | `summary.json` | name, resolved config, seeds, per-arm final mean/std, AUC, best return, the first arm against each other run by run, error |
//! | `curves.svg`, `curves.png` | mean ± ½ std per arm, the paper's figure style (feature `plot`) |
//! | `evaluated.svg`, `evaluated.png` | the same of the evaluated curves (only with `eval_every`) |
//!
//! With `eval_every` the CSV files gain a `curve` column (`sampled` or `evaluated`):
//! `arm,curve,episode,mean,std,runs` and `arm,run,seed,curve,episode,value`, and each arm
//! of `summary.json` an `evaluated` entry; without it every file keeps its old form.
//!
//! Floats are written with Rust's `{}` (the shortest representation that reads back bit
//! for bit), so [`read_curves`] recovers exactly the curves that were written; `pgpe plot
//! DIR` uses it to redraw the figures. Non-finite numbers appear as `NaN`/`inf` in CSV and
//! as `null` in JSON. Existing files other than these five are never touched. Every file
//! the library writes goes through [`write_atomic`] (a temporary file beside it, flushed,
//! renamed over it, the folder flushed): a kill leaves the old file or the new one.
//!
//! [`RunStore`] keeps each finished run in `runs/` of the same folder as it finishes
//! (`runs/experiment.json`, `runs/a{arm}-r{run}.json`), so that an interrupted
//! experiment can be resumed, and holds `runs/.lock` while it writes there.
//! [`run_in_folder`] writes `summary.json` as the last output and then `runs/complete.json`
//! ([`COMPLETE_JSON`]), the mark that the outputs are complete for those runs.
//!
//! A trained controller is kept as a [`SavedController`] (`pgpe train --save`), and
//! [`save_best_runs`] writes each arm's [`best_run`] as one (`best_<arm>.json`, named by
//! [`best_file_name`]).
//!
//! [`status`] tells how far the experiment in a folder has got from its `runs/`, also
//! while another process writes it, and [`write_partial`] draws the saved runs to
//! `partial/` (`pgpe status DIR`).

mod atomic;
mod best;
mod checkpoints;
mod complete;
mod csv;
mod folder;
pub(crate) mod hash;
mod json;
#[cfg(feature = "plot")]
mod plot;
mod saved;
mod status;
mod store;

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::experiment::{ExperimentConfig, ExperimentResult};
use crate::{Error, Result};

pub use crate::TOOL;
pub use crate::experiment::slug;
pub use atomic::{temp_path, write_atomic, write_atomic_with};
pub use best::{best_file_name, best_run, save_best_runs};
pub use checkpoints::{CHECKPOINTS_DIR, CheckpointDir};
pub use complete::Gap;
pub use csv::{
    read_curves, read_curves_of, read_runs, write_curves_csv, write_curves_csv_with, write_runs_csv,
};
pub use folder::{FolderRun, Start, log_path, run_in_folder, run_in_folder_with};
pub use json::{Summary, SummaryArm, SummaryCurve, write_summary_json};
#[cfg(feature = "plot")]
pub use plot::{
    DEFAULT_Y_LABEL, EVALUATED_Y_LABEL, UPDATES_X_LABEL, X_LABEL, ensure_font, plot_curves,
    plot_curves_on, plot_curves_with,
};
pub use saved::SavedController;
pub use status::{PACE_RUNS, PARTIAL_DIR, State, Status, Stint, status, status_at, write_partial};
pub use store::{
    COMPLETE_JSON, EXPERIMENT_JSON, FolderLock, LOCK_FILE, LOCK_PATIENCE, RUNS_DIR, RunStore,
    Writer, checkpoint_file_name, lock_folder, read_checkpoints, run_file_name, saved_checkpoints,
    saved_runs,
};

/// File name of the aggregated curves.
pub const CURVES_CSV: &str = "curves.csv";
/// File name of the per-run curves.
pub const RUNS_CSV: &str = "runs.csv";
/// File name of the summary.
pub const SUMMARY_JSON: &str = "summary.json";
/// File name of the vector figure.
pub const CURVES_SVG: &str = "curves.svg";
/// File name of the raster figure.
pub const CURVES_PNG: &str = "curves.png";
/// File name of the vector figure of the evaluated curves.
pub const EVALUATED_SVG: &str = "evaluated.svg";
/// File name of the raster figure of the evaluated curves.
pub const EVALUATED_PNG: &str = "evaluated.png";

/// Writes the output files of an experiment into `dir`, creating it (and its parents)
/// if needed: `curves.csv`, `runs.csv`, with feature `plot` `curves.svg` and
/// `curves.png` (titled with `cfg.name`; with evaluated curves also `evaluated.svg` and
/// `evaluated.png`), and last `summary.json`, each atomically
/// ([`write_atomic`]). `failure` is the error that stopped the experiment, if any
/// (`result` then holds the finished runs); it is recorded in `summary.json`. Returns
/// the files written, in that order.
///
/// Errors: [`Error::Io`] naming the folder or file that could not be created or written,
/// [`Error::Plot`] naming the figure that could not be drawn.
pub fn write_experiment<E: Serialize>(
    dir: &Path,
    cfg: &ExperimentConfig<E>,
    result: &ExperimentResult,
    failure: Option<&Error>,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut written = Vec::new();
    let path = dir.join(CURVES_CSV);
    write_curves_csv_with(&path, &result.curves, &result.evaluated)?;
    written.push(path);
    let path = dir.join(RUNS_CSV);
    write_runs_csv(&path, &result.labels, &result.runs)?;
    written.push(path);
    #[cfg(feature = "plot")]
    {
        let (svg, png) = (dir.join(CURVES_SVG), dir.join(CURVES_PNG));
        plot_curves(&result.curves, &cfg.name, &svg, &png)?;
        written.extend([svg, png]);
        if !result.evaluated.is_empty() {
            let (svg, png) = (dir.join(EVALUATED_SVG), dir.join(EVALUATED_PNG));
            let y = EVALUATED_Y_LABEL;
            plot_curves_with(&result.evaluated, &cfg.name, y, &svg, &png)?;
            written.extend([svg, png]);
        }
    }
    // last: a summary.json beside the other outputs says they are all written
    let path = dir.join(SUMMARY_JSON);
    write_summary_json(&path, cfg, result, failure)?;
    written.push(path);
    Ok(written)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::experiment::{Arm, Curve, RunResult};
    use crate::history::RunHistory;
    use crate::policy::{ParamInit, PolicySpec};
    use crate::rng::{Stream, derive_seed};
    use crate::strategy::StrategyConfig;

    /// The file names in `dir`, sorted.
    pub(crate) fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// A hand-made result: arms `"a"` and `"b, \"quoted\""`, two runs each, 3 grid points.
    pub(crate) fn sample() -> (ExperimentConfig<String>, ExperimentResult) {
        let labels = vec!["a".to_string(), "b, \"quoted\"".to_string()];
        let cfg = ExperimentConfig {
            name: "sample".into(),
            runs: 2,
            seed: 7,
            episodes: 30,
            record_every: 10,
            window: 5,
            init: ParamInit::default(),
            env: "toy".to_string(),
            policy: PolicySpec::default(),
            arms: labels
                .iter()
                .map(|l| Arm {
                    label: l.clone(),
                    strategy: StrategyConfig::default(),
                })
                .collect(),
            log: None,
            checkpoint_every: None,
            eval_every: None,
            eval_episodes: None,
        };
        let mut runs = Vec::new();
        for arm in 0..2 {
            for run in 0..2 {
                let k = (arm * 2 + run) as f64;
                runs.push(RunResult {
                    arm,
                    history: RunHistory {
                        run,
                        seed: derive_seed(cfg.seed, Stream::Run, run as u64),
                        grid: vec![10, 20, 30],
                        values: vec![-3.0 + k, -2.0 + k * 0.1, -1.0 / 3.0 + k],
                        best_return: -0.5 + k,
                        episodes: 30,
                        final_center: vec![0.0],
                        eval_grid: vec![],
                        eval_values: vec![],
                    },
                });
            }
        }
        let curves = (0..2)
            .map(|arm| {
                let hs: Vec<&RunHistory> = runs
                    .iter()
                    .filter(|r| r.arm == arm)
                    .map(|r| &r.history)
                    .collect();
                Curve::from_runs(&labels[arm], &hs)
            })
            .collect();
        (
            cfg,
            ExperimentResult {
                labels,
                runs,
                curves,
                evaluated: Vec::new(),
            },
        )
    }

    #[test]
    fn writes_all_files_and_keeps_others() {
        let (cfg, result) = sample();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("nested/out");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("notes.txt"), "keep me").unwrap();
        write_experiment(&out, &cfg, &result, None).unwrap();
        let mut names = vec![CURVES_CSV, RUNS_CSV, SUMMARY_JSON];
        if cfg!(feature = "plot") {
            names.extend([CURVES_SVG, CURVES_PNG]);
        }
        for name in names {
            assert!(out.join(name).is_file(), "{name} missing");
        }
        assert_eq!(
            std::fs::read_to_string(out.join("notes.txt")).unwrap(),
            "keep me"
        );
        let back = read_curves(&out.join(CURVES_CSV)).unwrap();
        assert_eq!(back, result.curves);
    }

    #[test]
    fn unwritable_folder_names_the_path() {
        let (cfg, result) = sample();
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("plain-file");
        std::fs::write(&file, "x").unwrap();
        let out = file.join("out");
        let err = write_experiment(&out, &cfg, &result, None).unwrap_err();
        match &err {
            Error::Io { path, .. } => assert_eq!(path, &out),
            other => panic!("expected Error::Io, got {other:?}"),
        }
        assert!(err.to_string().contains(&*out.to_string_lossy()));
    }
}
