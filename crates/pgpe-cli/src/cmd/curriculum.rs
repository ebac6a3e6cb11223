//! `pgpe run FILE` on a file with a `[curriculum]` table: the grasping curriculum
//! ([`pgpe_envs::curriculum`]), written phase by phase as each phase finishes.
//!
//! | file | contents |
//! |---|---|
//! | `phaseP/` | the phase as a plain run writes it: curves.csv, runs.csv, summary.json, plots, `best_<arm>.json` |
//! | `best_phaseP.json` | the end-of-phase-P controller with the highest success rate, then held rate, then return, over all arms (for `pgpe render`) |
//! | `success.md`, `success.json` | per arm and phase: final mean return, success rates |
//! | `curves.csv`, `curves.svg`, `curves.png` | all phases end to end |

use std::path::Path;

use anyhow::Result;
use pgpe::experiment::RunResult;
use pgpe::output::{SavedController, save_best_runs, write_experiment};
use pgpe_envs::curriculum::{Curriculum, CurriculumResult, PhaseResult, write_curriculum};

/// Writes `out/phaseP/` and `out/best_phaseP.json` of a phase that finished; `before`
/// holds the phases finished before it.
fn write_phase(out: &Path, phase: &PhaseResult, before: &CurriculumResult) -> Result<()> {
    let dir = out.join(format!("phase{}", phase.phase));
    write_experiment(&dir, &phase.config, &phase.result, None)?;
    let stages = before.phases.len();
    let episodes =
        |r: &RunResult| before.episodes_played(r.arm, r.history.run, stages) + r.history.episodes;
    save_best_runs(&dir, &phase.config, &phase.result, &episodes)?;
    if let Some(r) = phase.best_run() {
        let path = out.join(format!("best_phase{}.json", phase.phase));
        SavedController::of_run(&phase.config, r, episodes(r)).save(&path)?;
    }
    Ok(())
}

/// Runs the phases of `runner` on `threads` threads, writing each phase's output into
/// `out` as soon as it is done (so a later error loses nothing written), and prints the
/// success table unless `quiet`.
pub fn run(
    mut runner: Curriculum,
    file: &Path,
    out: &Path,
    threads: Option<usize>,
    quiet: bool,
) -> Result<()> {
    let bar = super::progress_bar(runner.total_episodes(), quiet, "episodes");
    let mut result = runner.empty_result();
    let outcome = super::with_threads(threads, || -> Result<()> {
        while let Some(step) = runner.next_phase(&|episodes| bar.set_position(episodes)) {
            match step {
                Ok(phase) => {
                    write_phase(out, &phase, &result)?;
                    result.phases.push(phase);
                    write_curriculum(out, &result)?;
                }
                Err(failure) => {
                    let phase = failure.partial.phase;
                    let dir = out.join(format!("phase{phase}"));
                    write_experiment(
                        &dir,
                        &failure.partial.config,
                        &failure.partial.result,
                        Some(&failure.error),
                    )?;
                    write_curriculum(out, &result)?;
                    return Err(anyhow::Error::new(failure.error).context(format!(
                        "{} phase {phase} (finished phases and runs kept in {})",
                        file.display(),
                        out.display()
                    )));
                }
            }
        }
        Ok(())
    })
    .and_then(|r| r);
    bar.finish_and_clear();
    outcome?;
    if !quiet {
        print!("{}", result.success_markdown());
        println!("\n→ {}", out.display());
    }
    Ok(())
}
