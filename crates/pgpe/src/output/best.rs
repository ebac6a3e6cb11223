//! Each arm's best run, kept as a [`SavedController`] in `best_<arm>.json` beside the
//! experiment's other files (`<arm>` is the [`slug`] of the arm's label).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::SavedController;
use crate::Result;
use crate::experiment::{ExperimentConfig, ExperimentResult, RunResult, slug};

/// The run with the highest finite final mean among `runs` (the last of equals); `None`
/// when no run has a finite final mean.
pub fn best_run<'a>(runs: impl IntoIterator<Item = &'a RunResult>) -> Option<&'a RunResult> {
    runs.into_iter()
        .filter(|r| r.history.final_value().is_finite())
        .max_by(|a, b| a.history.final_value().total_cmp(&b.history.final_value()))
}

/// The file name of the best controller of the arm labelled `label`: `best_<slug>.json`.
pub fn best_file_name(label: &str) -> String {
    format!("best_{}.json", slug(label))
}

/// Writes [`best_file_name`] per arm into `dir`: the final centre of the arm's
/// [`best_run`] as a [`SavedController`] ([`SavedController::of_run`]); `episodes` gives
/// the episodes a run played. Arms without a finite final mean get no file. Returns the
/// files written, in arm order.
///
/// Errors: [`crate::Error::Io`] naming the file that could not be written.
pub fn save_best_runs<E: Serialize + Clone>(
    dir: &Path,
    cfg: &ExperimentConfig<E>,
    result: &ExperimentResult,
    episodes: &dyn Fn(&RunResult) -> u64,
) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (arm, label) in result.labels.iter().enumerate() {
        if let Some(r) = best_run(result.runs.iter().filter(|r| r.arm == arm)) {
            let path = dir.join(best_file_name(label));
            SavedController::of_run(cfg, r, episodes(r)).save(&path)?;
            written.push(path);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::tests::sample;

    #[test]
    fn slugs() {
        assert_eq!(slug("PGPE (SyS)"), "pgpe-sys");
        assert_eq!(slug("v1 SyS norm 2"), "v1-sys-norm-2");
        assert_eq!(slug("  ES!"), "es");
        assert_eq!(slug("()"), "arm");
        assert_eq!(slug("Größe"), "gr-e");
        assert_eq!(best_file_name("PGPE (SyS)"), "best_pgpe-sys.json");
    }

    #[test]
    fn best_run_is_the_highest_finite_final_mean_and_the_last_of_equals() {
        let (_, mut result) = sample();
        let finals: Vec<f64> = result
            .runs
            .iter()
            .map(|r| r.history.final_value())
            .collect();
        let best = best_run(&result.runs).unwrap();
        let top = finals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(best.history.final_value(), top);
        // a tie: the later run wins
        let last = result.runs.len() - 1;
        for r in &mut result.runs {
            *r.history.values.last_mut().unwrap() = 1.0;
        }
        let best = best_run(&result.runs).unwrap();
        assert!(std::ptr::eq(best, &result.runs[last]));
        // non-finite finals are skipped, and none finite gives None
        *result.runs[last].history.values.last_mut().unwrap() = f64::INFINITY;
        assert!(std::ptr::eq(
            best_run(&result.runs).unwrap(),
            &result.runs[last - 1]
        ));
        for r in &mut result.runs {
            *r.history.values.last_mut().unwrap() = f64::NAN;
        }
        assert!(best_run(&result.runs).is_none());
    }

    #[test]
    fn writes_one_file_per_arm_with_its_best_run() {
        let (cfg, result) = sample();
        let dir = tempfile::tempdir().unwrap();
        save_best_runs(dir.path(), &cfg, &result, &|r| 100 + r.history.run as u64).unwrap();
        for (arm, label) in result.labels.iter().enumerate() {
            let path = dir.path().join(best_file_name(label));
            let saved = SavedController::<String>::load(&path).unwrap();
            let best = best_run(result.runs.iter().filter(|r| r.arm == arm)).unwrap();
            assert_eq!(
                saved,
                SavedController::of_run(&cfg, best, 100 + best.history.run as u64)
            );
        }
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["best_a.json", "best_b-quoted.json"]);
    }
}
