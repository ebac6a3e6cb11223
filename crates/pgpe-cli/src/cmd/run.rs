//! `pgpe run FILE`: an experiment written to an output folder
//! ([`pgpe::output::run_in_folder`]; each finished run is kept in `OUT/runs/` as it
//! finishes, and `--resume` finishes an interrupted experiment from there), or, for a
//! file with a `[curriculum]` table, the grasping curriculum
//! ([`pgpe_envs::curriculum::run_curriculum`], written phase by phase).

use pgpe::checkpoint::CheckpointEvery;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use pgpe::eval::{Local, MakeEvaluator};
use pgpe::observe::Progress;
use pgpe::output::{Start, run_in_folder_with};
use pgpe_envs::curriculum::{CurriculumConfig, run_curriculum, total_episodes};

use super::Bar;
use super::nats::{CoordinatorFlags, job_name};
use crate::config::{Experiment, load_experiment};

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
    /// Worker threads (default: all cores, at most 1024). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar and no table on stdout.
    #[arg(long)]
    quiet: bool,
    /// Finish an interrupted run into the same --out DIR: keep the runs saved in DIR/runs/
    /// and play only the missing ones (the file and overrides must give the same
    /// experiment). The outputs equal those of one uninterrupted run; the progress bar
    /// counts the missing runs.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Replace the runs an earlier experiment saved in the --out DIR (without it, a
    /// folder holding saved runs is refused, so that they are never lost by accident).
    #[arg(long)]
    force: bool,
    /// Write a per-generation log (JSON lines: arm, run, stage, generation, episodes,
    /// mean and best return, mean σ, centre norm, seconds) to FILE; overrides the file's
    /// `log` (which lies inside the output folder when relative).
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// When each run saves a checkpoint into DIR/runs/, so that --resume goes on inside
    /// an interrupted run: "off", every N generations, or every so long ("90s", "5m");
    /// overrides the file's `checkpoint_every` (default: every 60 s of a run).
    #[arg(long, value_name = "EVERY", value_parser = parse_every)]
    checkpoint_every: Option<CheckpointEvery>,
    /// Play the episodes on `pgpe worker`s through this NATS server (the outputs are
    /// the bytes of a local run); --threads then counts runs in flight (default: every
    /// run, at most 64).
    #[command(flatten)]
    dist: CoordinatorFlags,
}

fn parse_every(text: &str) -> std::result::Result<CheckpointEvery, String> {
    CheckpointEvery::parse(text).map_err(|e| e.to_string())
}

/// Runs the experiment (or the curriculum) and prints its table.
pub fn run(args: RunArgs) -> Result<()> {
    super::check_threads(args.threads)?;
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
    if let Some(every) = args.checkpoint_every {
        cfg.checkpoint_every = Some(every);
    }
    if let Some(log) = &args.log {
        cfg.log =
            Some(std::path::absolute(log).with_context(|| format!("--log {}", log.display()))?);
    }
    let file = args.file.display().to_string();
    cfg.validate().with_context(|| file.clone())?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    match curriculum {
        Some(c) => curriculum_run(&args, &cfg, &c, &out),
        None => plain_run(&args, &cfg, &out),
    }
}

/// What `--resume` and `--force` ask for.
fn start_of(args: &RunArgs) -> Start {
    match (args.resume, args.force) {
        (true, _) => Start::Resume,
        (false, true) => Start::Replace,
        (false, false) => Start::Fresh,
    }
}

fn plain_run(args: &RunArgs, cfg: &Experiment, out: &Path) -> Result<()> {
    let start = start_of(args);
    let bar = Bar::runs(args.quiet);
    let clock = std::time::Instant::now();
    // the job's name leaves out what a resume may change
    let settings = pgpe::experiment::ExperimentConfig {
        log: None,
        checkpoint_every: None,
        ..cfg.clone()
    };
    let coordinator = args.dist.connect(&job_name(&cfg.name, &settings)?)?;
    let (evaluators, threads): (&dyn MakeEvaluator<_>, _) = match &coordinator {
        // each run in flight waits on its workers: many runs keep them busy
        Some(c) => (
            c,
            args.threads
                .or(Some((cfg.runs * cfg.arms.len()).clamp(1, 64))),
        ),
        None => (&Local, args.threads),
    };
    let done = super::with_threads(threads, || {
        run_in_folder_with(out, cfg, start, &bar, evaluators)
    })?;
    bar.finish();
    let done = match done {
        Err(pgpe::Error::Stopped { dir, source }) => {
            let file = args.file.display();
            let kept = format!("{file} (finished runs kept in {})", dir.display());
            return Err(anyhow::Error::new(*source).context(kept));
        }
        Err(e) => {
            let context = match start {
                Start::Resume => "--resume".to_string(),
                Start::Fresh | Start::Replace => format!("--out {}", out.display()),
            };
            return Err(e).context(context);
        }
        Ok(done) => done,
    };
    if args.quiet {
        return Ok(());
    }
    let wall = clock.elapsed().as_secs_f64();
    let total = cfg.runs * cfg.arms.len();
    let resumed = match done.resumed {
        0 => String::new(),
        n => format!(
            " ({n} of {total} runs were done before, in {})",
            done.store.display()
        ),
    };
    outln!(
        "{}: {} arms × {} runs × {} episodes in {wall:.1} s{resumed} → {}",
        cfg.name,
        cfg.arms.len(),
        cfg.runs,
        cfg.episodes,
        out.display()
    );
    outln!(
        "{:<28} {:>12} {:>10} {:>12}",
        "arm",
        "final mean",
        "½ std",
        "auc"
    );
    let rows = |curves: &[pgpe::experiment::Curve]| -> Result<()> {
        for curve in curves {
            let s = curve.summary();
            outln!(
                "{:<28} {:>12.2} {:>10.2} {:>12.2}",
                s.label,
                s.final_mean,
                0.5 * s.final_std,
                s.auc
            );
        }
        Ok(())
    };
    rows(&done.result.curves)?;
    if !done.result.evaluated.is_empty() {
        outln!(
            "evaluated: the centre on {} held-out starts, no exploration",
            cfg.train_config().eval.map_or(0, |e| e.episodes)
        );
        rows(&done.result.evaluated)?;
    }
    super::print_paired(&done.result.paired(), "the last point", 2)?;
    Ok(())
}

fn curriculum_run(
    args: &RunArgs,
    cfg: &Experiment,
    c: &CurriculumConfig,
    out: &Path,
) -> Result<()> {
    let file = args.file.display();
    if args.dist.nats.nats.is_some() {
        anyhow::bail!("--nats: a curriculum plays on this machine only (drop --nats)");
    }
    c.stages(cfg).with_context(|| file.to_string())?;
    // Fail on an unwritable folder before spending the compute.
    std::fs::create_dir_all(out).with_context(|| format!("--out {}", out.display()))?;
    // episodes over all arms, runs and phases: a run of a phase can take minutes
    let bar = super::progress_bar(total_episodes(cfg, c), args.quiet, "episodes");
    let progress = Progress::new(|n| bar.set_position(n));
    let outcome = super::with_threads(args.threads, || {
        run_curriculum(cfg, c, Some(out), start_of(args), &progress)
    })?;
    bar.finish_and_clear();
    let result = outcome.map_err(|f| {
        let context = match f.phase() {
            Some(phase) => format!(
                "{file} phase {phase} (finished phases and runs kept in {})",
                out.display()
            ),
            None => file.to_string(),
        };
        anyhow::Error::new(f.error).context(context)
    })?;
    if !args.quiet {
        out!("{}", result.success_markdown());
        outln!("\n→ {}", out.display());
    }
    Ok(())
}
