//! `pgpe bbob`: the strategies on COCO's `bbob` suite (crate `pgpe-bbob`), with COCO's
//! observer output under `OUT/exdata/ARM/` for `python -m cocopp`, our summary and ECDF
//! pictures in `OUT`.
//!
//! COCO's observer admits one observed problem per process at a time, so `--threads N`
//! runs N worker processes of this binary (`--worker K`: the jobs j with j mod N = K);
//! each job is one arm × function × dimension, written by one process alone, so every
//! file is the same for any N. Without the cargo feature `bbob` (COCO's C code, whose
//! bindings need libclang) the command checks its flags and then says how to build it.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use pgpe_bbob::arms::{parse_arms_toml, parse_strategies};
use pgpe_bbob::optimise::Restarts;
use pgpe_bbob::run::BbobConfig;
use pgpe_bbob::suite::{DEFAULT_INSTANCES, Selection};

/// Arguments of `pgpe bbob`.
#[derive(Args, Debug)]
pub struct BbobArgs {
    /// The COCO suite (only `bbob`).
    #[arg(long, default_value = "bbob")]
    suite: String,
    /// Function numbers, a list with ranges.
    #[arg(long, default_value = "1-24")]
    functions: String,
    /// Dimensions, among 2, 3, 5, 10, 20, 40.
    #[arg(long, default_value = "2,3,5,10,20,40")]
    dims: String,
    /// Instances (COCO's current default set).
    #[arg(long, default_value = DEFAULT_INSTANCES)]
    instances: String,
    /// Evaluations per dimension per problem, all restarts together.
    #[arg(long, default_value_t = 10_000)]
    budget: u64,
    /// Built-in arms, comma-separated: pgpe, clipup, supersym, snes, es, es-derandom, spsa.
    #[arg(
        long,
        default_value = "pgpe,clipup,supersym,snes,es,spsa",
        conflicts_with = "arms"
    )]
    strategy: String,
    /// A TOML file of `[[arms]]` (name, strategy) instead of `--strategy`.
    #[arg(long)]
    arms: Option<PathBuf>,
    /// Independent restarts after the first run (on stagnation), within the budget.
    #[arg(long, default_value_t = 0)]
    restarts: usize,
    /// Double the population at each restart (IPOP).
    #[arg(long)]
    ipop: bool,
    /// Worker processes (results are the same for any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// The output folder (must not hold a bbob run yet).
    #[arg(long)]
    out: PathBuf,
    /// The run's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Internal: run as worker K of --threads.
    #[arg(long, hide = true)]
    worker: Option<usize>,
}

/// The settings from the flags; errors name the flag.
fn config(args: &BbobArgs) -> Result<BbobConfig> {
    if args.suite != "bbob" {
        bail!("--suite: only \"bbob\" is supported, got {:?}", args.suite);
    }
    let selection = Selection::parse(&args.functions, &args.dims, &args.instances)?;
    let arms = match &args.arms {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| anyhow::anyhow!("--arms: {}: {e}", path.display()))?;
            parse_arms_toml("--arms", &text)?
        }
        None => parse_strategies(&args.strategy)?,
    };
    if args.threads == 0 || args.threads > 256 {
        bail!("--threads: must lie in [1, 256], got {}", args.threads);
    }
    if let Some(k) = args.worker
        && k >= args.threads
    {
        bail!(
            "--worker: must be below --threads = {}, got {k}",
            args.threads
        );
    }
    let cfg = BbobConfig {
        selection,
        budget_per_dim: args.budget,
        arms,
        restarts: Restarts {
            max: args.restarts,
            ipop: args.ipop,
        },
        seed: args.seed,
    };
    cfg.validate()?;
    Ok(cfg)
}

/// `pgpe bbob`.
pub fn run(args: BbobArgs) -> Result<()> {
    let cfg = config(&args)?;
    imp::run(&args, &cfg)
}

#[cfg(not(feature = "bbob"))]
mod imp {
    use super::*;

    pub fn run(_args: &BbobArgs, _cfg: &BbobConfig) -> Result<()> {
        bail!(
            "pgpe bbob needs COCO: build with `cargo build -p pgpe-cli --features bbob` (needs libclang: apt-get install libclang-dev)"
        )
    }
}

#[cfg(feature = "bbob")]
mod imp {
    use std::io::{BufRead, BufReader, Read};
    use std::path::Path;
    use std::process::{Command, Stdio};
    use std::time::Instant;

    use anyhow::Context;

    use super::*;
    use crate::cmd::progress_bar;
    use pgpe_bbob::coco::run_job;
    use pgpe_bbob::run::{Job, finish, write_job};

    /// Runs the jobs of worker `k` of `n` in order, calling `done` after each.
    fn run_jobs(
        cfg: &BbobConfig,
        out: &Path,
        k: usize,
        n: usize,
        mut done: impl FnMut(&Job) -> Result<()>,
    ) -> Result<()> {
        for (j, job) in cfg.jobs().iter().enumerate() {
            if j % n != k {
                continue;
            }
            let results = run_job(cfg, job, out)?;
            write_job(out, cfg, job, &results)?;
            done(job)?;
        }
        Ok(())
    }

    pub fn run(args: &BbobArgs, cfg: &BbobConfig) -> Result<()> {
        if let Some(k) = args.worker {
            let out = args.out.canonicalize().context("--out")?;
            return run_jobs(cfg, &out, k, args.threads, |_| {
                outln!("done");
                crate::flush_stdout()
            });
        }
        if args.out.join("exdata").exists() {
            bail!("--out: {} holds a bbob run already", args.out.display());
        }
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("--out: {}", args.out.display()))?;
        let out = args.out.canonicalize().context("--out")?;
        // COCO's paths start at `exdata/` of the working directory: one made for this run
        // goes when every worker is done (if empty)
        let exdata = std::env::current_dir()
            .context("the working directory")?
            .join("exdata");
        let had_exdata = exdata.exists();
        let started = Instant::now();
        let jobs = cfg.jobs().len();
        let bar = progress_bar(jobs as u64, args.quiet, "jobs");
        if args.threads == 1 {
            run_jobs(cfg, &out, 0, 1, |_| {
                bar.inc(1);
                Ok(())
            })?;
        } else {
            let exe = std::env::current_exe().context("the pgpe binary")?;
            let forwarded: Vec<String> = std::env::args()
                .skip(1)
                .filter(|a| a != "--quiet")
                .collect();
            let mut children = Vec::new();
            for k in 0..args.threads {
                let child = Command::new(&exe)
                    .args(&forwarded)
                    .args(["--worker", &k.to_string(), "--quiet"])
                    .stdin(Stdio::null())
                    .stdout(Stdio::piped())
                    .stderr(Stdio::piped())
                    .spawn()
                    .context("starting a worker")?;
                children.push(child);
            }
            std::thread::scope(|scope| -> Result<()> {
                let mut handles = Vec::new();
                for child in &mut children {
                    let stdout = child.stdout.take().context("worker stdout")?;
                    let mut stderr = child.stderr.take().context("worker stderr")?;
                    let bar = bar.clone();
                    handles.push(scope.spawn(move || {
                        for line in BufReader::new(stdout).lines().map_while(|l| l.ok()) {
                            if line == "done" {
                                bar.inc(1);
                            }
                        }
                        let mut err = String::new();
                        let _ = stderr.read_to_string(&mut err);
                        err
                    }));
                }
                let errors: Vec<String> = handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_default())
                    .collect();
                for (child, err) in children.iter_mut().zip(errors) {
                    let status = child.wait().context("waiting for a worker")?;
                    if !status.success() {
                        let line = err
                            .lines()
                            .last()
                            .unwrap_or("a worker failed")
                            .trim_start_matches("error: ");
                        bail!("{line}");
                    }
                }
                Ok(())
            })?;
        }
        bar.finish_and_clear();
        if !had_exdata {
            let _ = std::fs::remove_dir(&exdata);
        }
        let summary = finish(&out, cfg)?;
        let seconds = started.elapsed().as_secs_f64();
        outln!(
            "{} jobs ({} problems × {} arms) in {seconds:.1} s; {}",
            jobs,
            cfg.selection.len(),
            summary.arms.len(),
            args.out.join("summary.md").display()
        );
        for a in &summary.arms {
            let fractions: Vec<String> = a
                .solved_within
                .iter()
                .map(|s| format!("n={}: {:.3}", s.dim, s.at_budget))
                .collect();
            outln!("  {:<12} {}", a.name, fractions.join("  "));
        }
        Ok(())
    }
}
