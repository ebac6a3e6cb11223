//! `pgpe run FILE`: an experiment, written to an output folder (a curriculum:
//! [`super::curriculum`]). Each finished run is also kept in `OUT/runs/`
//! ([`pgpe::output::RunStore`]) as it finishes, and `--resume` finishes an interrupted
//! experiment from there.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use pgpe::experiment::resume_experiment;
use pgpe::output::{RunStore, save_best_runs, write_experiment};
use pgpe_envs::curriculum::Curriculum;

use crate::config::load_experiment;

/// Arguments of `pgpe run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// The experiment file (TOML).
    file: PathBuf,
    /// Output folder (default: results/NAME).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the number of runs per arm.
    #[arg(long)]
    runs: Option<usize>,
    /// Override the episode budget per run.
    #[arg(long)]
    episodes: Option<u64>,
    /// Override the experiment seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar and no table on stdout.
    #[arg(long)]
    quiet: bool,
    /// Finish an interrupted run into the same --out DIR: keep the runs saved in DIR/runs/
    /// and play only the missing ones (the file and overrides must give the same
    /// experiment). The outputs equal those of one uninterrupted run; the progress bar
    /// counts the missing runs.
    #[arg(long)]
    resume: bool,
}

/// Runs the experiment and writes curves.csv, runs.csv, summary.json, the plots and each
/// arm's best controller (`best_<arm>.json`), saving each run in `runs/` as it finishes;
/// with `--resume`, only the runs not yet in `runs/`. A file with a `[curriculum]` table
/// runs the curriculum instead ([`super::curriculum`]; no `--resume`).
pub fn run(args: RunArgs) -> Result<()> {
    if args.threads == Some(0) {
        anyhow::bail!("--threads: must be at least 1");
    }
    let (mut cfg, curriculum) = load_experiment(&args.file)?;
    if let Some(runs) = args.runs {
        cfg.runs = runs;
    }
    if let Some(episodes) = args.episodes {
        cfg.episodes = episodes;
    }
    if let Some(seed) = args.seed {
        cfg.seed = seed;
    }
    cfg.validate()
        .with_context(|| format!("{}", args.file.display()))?;
    if args.resume && curriculum.is_some() {
        anyhow::bail!(
            "--resume: not supported for a curriculum ({} has a [curriculum] table)",
            args.file.display()
        );
    }
    let curriculum = curriculum
        .map(|c| Curriculum::new(&cfg, &c))
        .transpose()
        .with_context(|| format!("{}", args.file.display()))?;
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    // Fail on an unwritable folder before spending the compute.
    let create_out =
        || std::fs::create_dir_all(&out).with_context(|| format!("--out {}", out.display()));
    if let Some(runner) = curriculum {
        create_out()?;
        return super::curriculum::run(runner, &args.file, &out, args.threads, args.quiet);
    }
    // Every run is saved in OUT/runs/ as it finishes; a new experiment first clears what
    // an older one saved there, `--resume` reads it back.
    let (store, finished) = if args.resume {
        RunStore::open(&out, &cfg).context("--resume")?
    } else {
        create_out()?;
        (RunStore::create(&out, &cfg)?, Vec::new())
    };
    let total = cfg.runs * cfg.arms.len();
    let resumed = finished.len();
    let bar = super::progress_bar((total - resumed) as u64, args.quiet, "runs");
    let start = Instant::now();
    let outcome = super::with_threads(args.threads, || {
        resume_experiment(&cfg, finished, &|r| store.save(r), &|p| {
            bar.set_position(p.done as u64)
        })
    })?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    match outcome {
        Ok(result) => {
            write_experiment(&out, &cfg, &result, None)?;
            save_best_runs(&out, &cfg, &result, &|r| r.history.episodes)?;
            if !args.quiet {
                let resumed = match resumed {
                    0 => String::new(),
                    n => format!(
                        " ({n} of {total} runs were done before, in {})",
                        store.dir().display()
                    ),
                };
                println!(
                    "{}: {} arms × {} runs × {} episodes in {wall:.1} s{resumed} → {}",
                    cfg.name,
                    cfg.arms.len(),
                    cfg.runs,
                    cfg.episodes,
                    out.display()
                );
                println!(
                    "{:<28} {:>12} {:>10} {:>12}",
                    "arm", "final mean", "½ std", "auc"
                );
                for curve in &result.curves {
                    let s = curve.summary();
                    println!(
                        "{:<28} {:>12.2} {:>10.2} {:>12.2}",
                        s.label,
                        s.final_mean,
                        0.5 * s.final_std,
                        s.auc
                    );
                }
                super::print_paired(&result.paired(), "the last point", 2);
            }
            Ok(())
        }
        Err(failure) => {
            write_experiment(&out, &cfg, &failure.partial, Some(&failure.error))?;
            Err(anyhow::Error::new(failure.error).context(format!(
                "{} (finished runs kept in {})",
                args.file.display(),
                out.display()
            )))
        }
    }
}
