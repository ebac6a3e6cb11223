//! `pgpe status DIR`: how far the experiment in an output folder has got, also while
//! `pgpe run` is still writing it. Prints the runs saved per arm in `DIR/runs/` with
//! each arm's final mean ± ½ std over them, says whether a process is writing the folder
//! (with its pace and the time left at that pace), compares the first arm with each
//! other run by run over the runs both saved (Wilcoxon signed-rank), and draws the curves
//! of the saved runs to `DIR/partial/` (curves.csv, curves.svg, curves.png; legends give
//! each arm's number of runs). A folder whose runs are all saved is "finished" only when
//! its outputs are complete; otherwise it says which file is missing or changed and what
//! to run. Reads only; takes no lock.

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use pgpe::output::{EXPERIMENT_JSON, RUNS_DIR, State, Status, status, write_partial};
use pgpe_envs::EnvConfig;

/// Prints the state of the experiment in `dir` and writes `dir/partial/`.
pub fn run(dir: &Path) -> Result<()> {
    check_config(dir)?;
    let st = status::<EnvConfig>(dir).map_err(|e| with_hint(dir, e))?;
    print_status(dir, &st)?;
    let out = write_partial(dir, &st)?;
    outln!("partial curves → {}", out.display());
    Ok(())
}

/// Validates `dir/runs/experiment.json` as `pgpe run` validates an experiment file (a
/// hand-edited `record_every = 0` is an error naming the file and the field, not a
/// division by zero). A file that cannot be read or parsed is left to [`status`], which
/// names it.
fn check_config(dir: &Path) -> Result<()> {
    let path = dir.join(RUNS_DIR).join(EXPERIMENT_JSON);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let Ok(cfg) = serde_json::from_str::<crate::config::Experiment>(&text) else {
        return Ok(());
    };
    cfg.validate()
        .with_context(|| format!("{}", path.display()))
}

/// `e`, and when it is the failure to read `dir/runs/experiment.json`, which folders
/// have one.
fn with_hint(dir: &Path, e: pgpe::Error) -> anyhow::Error {
    match e {
        pgpe::Error::Io { path, source } if path == dir.join(RUNS_DIR).join(EXPERIMENT_JSON) => {
            anyhow::Error::new(source).context(format!(
                "{} (status reads the runs/ that a plain `pgpe run` keeps; a curriculum keeps none)",
                path.display()
            ))
        }
        e => e.into(),
    }
}

/// Prints `st`: the runs saved, the state, the writer and its pace, the arms' table and
/// the first arm against each other run by run.
fn print_status(dir: &Path, st: &Status<EnvConfig>) -> Result<()> {
    let (saved, total) = (st.saved, st.total);
    let state = match &st.state {
        State::Running { .. } => "running".to_string(),
        State::Finished => "finished".to_string(),
        State::Stopped => format!(
            "stopped; finish with `pgpe run FILE --out {} --resume`",
            dir.display()
        ),
        State::Incomplete(gap) => format!(
            "outputs incomplete ({gap}); write them with `pgpe run FILE --out {} --resume`",
            dir.display()
        ),
    };
    let checkpointed = match st.checkpointed {
        0 => String::new(),
        n => format!(" ({n} more checkpointed)"),
    };
    outln!(
        "{}: {saved} of {total} runs saved{checkpointed}, {state}",
        st.config.name
    );
    if let Some(ago) = st.last_saved {
        outln!("last run saved {} ago", short_duration(ago));
    }
    if let State::Running { pid, stint } = st.state {
        let pid = pid.map_or("a process".to_string(), |p| format!("process {p}"));
        match stint {
            Some(stint) => {
                let new = stint.saved;
                let runs = if new == 1 { "run" } else { "runs" };
                let running = short_duration(stint.elapsed);
                out!("{pid} has saved {new} {runs} in {running}");
            }
            None => out!("{pid} is writing it"),
        }
        match (st.pace, st.left) {
            (Some(every), Some(left)) => outln!(
                "; about {} to go at the recent pace (a run every {})",
                short_duration(left),
                short_duration(every)
            ),
            _ => outln!(),
        }
    }
    outln!(
        "{:<28} {:>7} {:>12} {:>10} {:>12}",
        "arm",
        "runs",
        "final mean",
        "½ std",
        "auc"
    );
    for curve in &st.result.curves {
        let s = curve.summary();
        let runs = format!("{}/{}", s.runs, st.config.runs);
        if s.runs == 0 {
            outln!(
                "{:<28} {runs:>7} {:>12} {:>10} {:>12}",
                s.label,
                "-",
                "-",
                "-"
            );
            continue;
        }
        outln!(
            "{:<28} {runs:>7} {:>12.3} {:>10.3} {:>12.3}",
            s.label,
            s.final_mean,
            0.5 * s.final_std,
            s.auc
        );
    }
    super::print_paired(&st.result.paired(), "the last point", 3)
}

/// `d` as `"42 s"`, `"1 min 56 s"` (under ten minutes), `"17 min"` or `"3 h 05 min"`
/// (whole units, rounded down).
fn short_duration(d: Duration) -> String {
    let secs = d.as_secs();
    match secs {
        0..60 => format!("{secs} s"),
        60..600 => format!("{} min {:02} s", secs / 60, secs % 60),
        600..3600 => format!("{} min", secs / 60),
        _ => format!("{} h {:02} min", secs / 3600, secs % 3600 / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_naturally() {
        let s = Duration::from_secs;
        assert_eq!(short_duration(s(42)), "42 s");
        assert_eq!(short_duration(s(116)), "1 min 56 s");
        assert_eq!(short_duration(s(17 * 60 + 59)), "17 min");
        assert_eq!(short_duration(s(3 * 3600 + 5 * 60 + 1)), "3 h 05 min");
    }
}
