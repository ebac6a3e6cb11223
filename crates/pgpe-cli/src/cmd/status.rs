//! `pgpe status DIR`: how far the experiment in an output folder has got, also while
//! `pgpe run` is still writing it. Prints the runs saved per arm in `DIR/runs/` with
//! each arm's final mean ± ½ std over them, says whether a process is writing the folder
//! (with its pace and the time left at that pace), compares the first arm with each
//! other run by run over the runs both saved (Wilcoxon signed-rank), and draws the curves
//! of the saved runs to `DIR/partial/` (curves.csv, curves.svg, curves.png; legends give
//! each arm's number of runs). Reads only; takes no lock.

use std::path::Path;
use std::time::{Duration, SystemTime};

use anyhow::{Context, Result};
use pgpe::experiment::ExperimentResult;
use pgpe::output::{
    CURVES_CSV, CURVES_PNG, CURVES_SVG, EXPERIMENT_JSON, RUNS_DIR, RunStore, Writer, plot_curves,
    run_file_name, write_curves_csv,
};

use crate::config::Experiment;

/// The folder `pgpe status` draws into, inside the output folder.
pub const PARTIAL_DIR: &str = "partial";

/// Prints the state of the experiment in `dir` and writes `dir/partial/`.
pub fn run(dir: &Path) -> Result<()> {
    let runs_dir = dir.join(RUNS_DIR);
    let path = runs_dir.join(EXPERIMENT_JSON);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{} (status reads the runs/ that a plain `pgpe run` keeps; a curriculum keeps none)",
            path.display()
        )
    })?;
    let cfg: Experiment =
        serde_json::from_str(&text).with_context(|| format!("{}", path.display()))?;
    let runs = RunStore::peek(dir, &cfg)?;
    let saved_at: Vec<SystemTime> = runs
        .iter()
        .filter_map(|r| modified(&runs_dir, r.arm, r.history.run))
        .collect();
    let (saved, total) = (runs.len(), cfg.runs * cfg.arms.len());
    let result = ExperimentResult::from_runs(cfg.labels(), runs);
    let now = SystemTime::now();
    let ago = |t: SystemTime| now.duration_since(t).unwrap_or_default();

    let writer = RunStore::writer(dir);
    let state = match writer {
        Some(_) => "running".to_string(),
        None if saved == total => "finished".to_string(),
        None => format!(
            "stopped; finish with `pgpe run FILE --out {} --resume`",
            dir.display()
        ),
    };
    println!("{}: {saved} of {total} runs saved, {state}", cfg.name);
    if let Some(last) = saved_at.iter().max() {
        println!("last run saved {} ago", short_duration(ago(*last)));
    }
    if let Some(Writer { pid, since }) = writer {
        let pid = pid.map_or("a process".to_string(), |p| format!("process {p}"));
        match since {
            Some(since) => {
                let new = saved_at.iter().filter(|&&t| t >= since).count();
                let runs = if new == 1 { "run" } else { "runs" };
                let running = short_duration(ago(since));
                print!("{pid} has saved {new} {runs} in {running}");
            }
            None => print!("{pid} is writing it"),
        }
        match pace(&saved_at) {
            Some(every) => println!(
                "; about {} to go at the recent pace (a run every {})",
                short_duration(every.mul_f64((total - saved) as f64)),
                short_duration(every)
            ),
            None => println!(),
        }
    }
    println!(
        "{:<28} {:>7} {:>12} {:>10} {:>12}",
        "arm", "runs", "final mean", "½ std", "auc"
    );
    for curve in &result.curves {
        let s = curve.summary();
        let runs = format!("{}/{}", s.runs, cfg.runs);
        if s.runs == 0 {
            println!(
                "{:<28} {runs:>7} {:>12} {:>10} {:>12}",
                s.label, "-", "-", "-"
            );
            continue;
        }
        println!(
            "{:<28} {runs:>7} {:>12.3} {:>10.3} {:>12.3}",
            s.label,
            s.final_mean,
            0.5 * s.final_std,
            s.auc
        );
    }
    super::print_paired(&result.paired(), "the last point", 3);

    let out = dir.join(PARTIAL_DIR);
    std::fs::create_dir_all(&out).with_context(|| format!("{}", out.display()))?;
    write_curves_csv(&out.join(CURVES_CSV), &result.curves)?;
    let mut curves = result.curves;
    for c in &mut curves {
        c.label = format!("{} ({} of {} runs)", c.label, c.runs, cfg.runs);
    }
    let title = format!("{} (partial: {saved} of {total} runs)", cfg.name);
    plot_curves(
        &curves,
        &title,
        &out.join(CURVES_SVG),
        &out.join(CURVES_PNG),
    )?;
    println!("partial curves → {}", out.display());
    Ok(())
}

/// When the file of run `run` of arm `arm` in the store folder `runs` was written.
fn modified(runs: &Path, arm: usize, run: usize) -> Option<SystemTime> {
    std::fs::metadata(runs.join(run_file_name(arm, run)))
        .and_then(|m| m.modified())
        .ok()
}

/// The recent time per run from the times runs were saved: the mean interval between
/// consecutive saves over the last [`PACE_RUNS`] saves, without intervals longer than five
/// times their median (the writer stopped for a while). `None` before two saves.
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

/// How many of the last saves [`pace`] looks at.
const PACE_RUNS: usize = 30;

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

    #[test]
    fn the_pace_is_the_recent_mean_interval_without_stops() {
        let s = Duration::from_secs;
        let at = |secs: &[u64]| -> Vec<SystemTime> {
            secs.iter()
                .map(|&t| SystemTime::UNIX_EPOCH + s(t))
                .collect()
        };
        assert_eq!(pace(&at(&[])), None);
        assert_eq!(pace(&at(&[100])), None);
        // saved out of order; intervals 60, 120, 60: mean 80
        assert_eq!(pace(&at(&[340, 100, 160, 280])), Some(s(80)));
        // a 2000 s stop of the writer (more than 5 × the median 60) is left out
        assert_eq!(
            pace(&at(&[0, 60, 120, 2120, 2180, 2270])),
            Some(Duration::from_millis(67_500))
        );
        // only the last 30 intervals count: 40 intervals of 600 s, then 30 of 10 s
        let mut slow: Vec<u64> = (0..=40).map(|k| 600 * k).collect();
        slow.extend((1..=30).map(|k| 24_000 + 10 * k));
        assert_eq!(pace(&at(&slow)), Some(s(10)));
    }
}
