//! `pgpe plot DIR [--x episodes|updates]`: re-draw the figures of an output folder from
//! its curves.csv.
//!
//! Per episode (the default) it writes `curves.svg`/`curves.png` and, when the file has
//! evaluated curves, `evaluated.svg`/`evaluated.png`, as `pgpe run` drew them. Per
//! update (`--x updates`) it writes `curves_updates.*` (and `evaluated_updates.*`), each
//! arm's points at x = ⌈episode / B⌉ for its B episodes per strategy update (its
//! popsize), which it finds by building the arms of the folder's experiment
//! (`summary.json`'s config, or `runs/experiment.json`).

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use pgpe::experiment::{Curve, CurveKind};
use pgpe::output::{
    CURVES_CSV, DEFAULT_Y_LABEL, EVALUATED_Y_LABEL, EXPERIMENT_JSON, RUNS_DIR, SUMMARY_JSON,
    UPDATES_X_LABEL, X_LABEL, plot_curves_on, read_curves_of,
};

use crate::config::Experiment;

/// What the x axis counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum XAxis {
    /// Training episodes (the paper's axis).
    #[default]
    Episodes,
    /// Strategy updates (generations): episodes / episodes per update of each arm.
    Updates,
}

/// `pgpe plot` arguments.
#[derive(Args, Debug)]
pub struct PlotArgs {
    /// An output folder of `pgpe run`.
    pub dir: std::path::PathBuf,
    /// The x axis: training episodes, or strategy updates (curves_updates.svg/png).
    #[arg(long = "x", value_enum, default_value_t = XAxis::Episodes)]
    pub x: XAxis,
}

/// Reads DIR/curves.csv and draws its figures into DIR (see the module docs).
pub fn run(args: &PlotArgs) -> Result<()> {
    let dir = &args.dir;
    let csv = dir.join(CURVES_CSV);
    let summary = std::fs::read_to_string(dir.join(SUMMARY_JSON))
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok());
    let title = summary
        .as_ref()
        .and_then(|v| v["name"].as_str().map(str::to_string))
        .unwrap_or_else(|| dir.display().to_string());
    let batches = match args.x {
        XAxis::Episodes => None,
        XAxis::Updates => Some(episodes_per_update(dir, summary.as_ref())?),
    };
    let figures = [
        (CurveKind::Sampled, "curves", DEFAULT_Y_LABEL),
        (CurveKind::Evaluated, "evaluated", EVALUATED_Y_LABEL),
    ];
    for (kind, stem, y_label) in figures {
        let curves = read_curves_of(&csv, kind)?;
        if kind == CurveKind::Evaluated && curves.is_empty() {
            continue;
        }
        let (curves, stem, x_label) = match &batches {
            None => (curves, stem.to_string(), X_LABEL),
            Some(b) => (
                per_update(&curves, b)?,
                format!("{stem}_updates"),
                UPDATES_X_LABEL,
            ),
        };
        let (svg, png) = (
            dir.join(format!("{stem}.svg")),
            dir.join(format!("{stem}.png")),
        );
        plot_curves_on(&curves, &title, (x_label, y_label), &svg, &png)?;
    }
    Ok(())
}

/// Each curve on the per-update axis of its arm (`batches`: label → episodes per update).
fn per_update(curves: &[Curve], batches: &[(String, u64)]) -> Result<Vec<Curve>> {
    curves
        .iter()
        .map(
            |c| match batches.iter().find(|(label, _)| *label == c.label) {
                Some(&(_, b)) => Ok(c.per_update(b)),
                None => bail!(
                    "arm {:?} of curves.csv is not an arm of the experiment",
                    c.label
                ),
            },
        )
        .collect()
}

/// The arms' labels with their episodes per update, from the experiment of the folder
/// `dir`: `summary.json`'s config, or else `runs/experiment.json`.
fn episodes_per_update(
    dir: &Path,
    summary: Option<&serde_json::Value>,
) -> Result<Vec<(String, u64)>> {
    let stored = dir.join(RUNS_DIR).join(EXPERIMENT_JSON);
    let cfg: Experiment = match summary.map(|v| serde_json::from_value(v["config"].clone())) {
        Some(Ok(cfg)) => cfg,
        _ => {
            let text = std::fs::read_to_string(&stored).map_err(|e| {
                anyhow!(
                    "--x updates needs the experiment's arms: neither {} has a config nor {} \
                     can be read ({e})",
                    dir.join(SUMMARY_JSON).display(),
                    stored.display()
                )
            })?;
            serde_json::from_str(&text).with_context(|| stored.display().to_string())?
        }
    };
    let batches = cfg
        .episodes_per_update()
        .with_context(|| format!("{}: the experiment's arms", dir.display()))?;
    Ok(cfg.labels().into_iter().zip(batches).collect())
}
