//! `pgpe compare DIR [--reference LABEL] [--at EPISODE] [--curve sampled|evaluated]`:
//! one arm against each other arm of a finished experiment, run by run, from
//! `DIR/runs.csv` (every `pgpe run` writes it, also the older folders that keep no
//! `runs/`). Prints pairs, how often the reference ends ahead and behind, the mean
//! difference and Wilcoxon's signed-rank p, on the sampled curves (default) or on the
//! evaluated ones (`eval_every`: every arm of run r plays the same held-out starts).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use pgpe::experiment::CurveKind;
use pgpe::output::{RUNS_CSV, read_runs};

/// Which curve `--curve` pairs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum CurveArg {
    /// The mean of the last episodes each run explored with (the paper's curves).
    #[default]
    Sampled,
    /// The centre without exploration on the held-out starts (`eval_every`).
    Evaluated,
}

/// `pgpe compare` arguments.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// An output folder of `pgpe run` (its runs.csv is read).
    pub dir: PathBuf,
    /// The arm the others are compared with, by label [default: the first arm].
    #[arg(long)]
    pub reference: Option<String>,
    /// Compare at the first grid point at or after this episode [default: the last].
    #[arg(long)]
    pub at: Option<u64>,
    /// The curve to pair: sampled, or evaluated (needs `eval_every`).
    #[arg(long, value_enum, default_value_t = CurveArg::Sampled)]
    pub curve: CurveArg,
}

/// Reads DIR/runs.csv and prints the paired table.
pub fn run(args: CompareArgs) -> Result<()> {
    let path = args.dir.join(RUNS_CSV);
    let result = read_runs(&path)?;
    if result.labels.len() < 2 {
        bail!("{}: one arm only, nothing to compare", path.display());
    }
    let reference = match &args.reference {
        None => 0,
        Some(label) => match result.labels.iter().position(|l| l == label) {
            Some(i) => i,
            None => bail!(
                "--reference: no arm {label:?} in {} (arms: {})",
                path.display(),
                result.labels.join(", ")
            ),
        },
    };
    let kind = match args.curve {
        CurveArg::Sampled => CurveKind::Sampled,
        CurveArg::Evaluated => CurveKind::Evaluated,
    };
    let Some(curve) = result.curves_of(kind).get(reference) else {
        bail!(
            "--curve evaluated: {} has no evaluated curves (set eval_every in the experiment)",
            path.display()
        );
    };
    if curve.episodes.is_empty() {
        bail!("{}: arm {:?} has no points", path.display(), curve.label);
    }
    let i = match args.at {
        None => curve.episodes.len() - 1,
        Some(e) => match curve.index_at(e) {
            Some(i) => i,
            None => bail!(
                "--at: no grid point at or after episode {e} in {} (the last is {})",
                path.display(),
                curve.episodes[curve.episodes.len() - 1]
            ),
        },
    };
    let point = curve.episodes[i];
    let runs: Vec<String> = result.curves.iter().map(|c| c.runs.to_string()).collect();
    let arms = result.labels.len();
    outln!("{}: {arms} arms, runs {}", path.display(), runs.join("/"));
    let paired = result.paired_on(kind, reference, Some(point));
    let at = match kind {
        CurveKind::Sampled => format!("episode {point}"),
        CurveKind::Evaluated => format!("episode {point}, evaluated"),
    };
    super::print_paired(&paired, &at, 3)?;
    Ok(())
}
