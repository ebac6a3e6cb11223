//! `pgpe bbob`: the strategies on COCO's `bbob` suite (crate `pgpe-bbob`), with COCO's
//! observer output under `OUT/exdata/ARM/` for `python -m cocopp`, our summary and ECDF
//! pictures in `OUT`.
//!
//! COCO's observer admits one observed problem per process at a time, so `--threads N`
//! runs N worker processes of this binary (`--worker K`: the jobs j with j mod N = K);
//! each job is one arm × function × dimension, written by one process alone, so every
//! file is the same for any N. With `--nats URL` the jobs go to `pgpe worker`s built
//! with the feature (each plays a job in a process of its own, `--run-job`, and sends its
//! files back), and this process only writes what they send and the summary: the same
//! bytes again. Without the cargo feature `bbob` (COCO's C code, whose bindings need
//! libclang) the command checks its flags and then says how to build it, unless the
//! jobs go to workers.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;

use pgpe::output::write_atomic;
use pgpe_bbob::arms::{parse_arms_toml, parse_strategies};
use pgpe_bbob::optimise::Restarts;
use pgpe_bbob::run::{BbobConfig, JobSpec, finish, is_job_file};
use pgpe_bbob::suite::{DEFAULT_INSTANCES, Selection};
use pgpe_dist::{Coordinator, JobRunner, NatsOptions, Tuning};

use super::nats::{NatsFlags, job_name, parse_duration};
use crate::cmd::progress_bar;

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
    #[arg(long, default_value_t = 1, conflicts_with = "nats")]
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
    /// Internal: play the one job of this file (a `pgpe worker`'s job) into --out.
    #[arg(long, hide = true, value_name = "FILE")]
    run_job: Option<PathBuf>,
    /// The jobs go to `pgpe worker`s (built with `--features bbob`) on this server.
    #[command(flatten)]
    nats: NatsFlags,
    /// With --nats: how long a worker may hold a job without a word before it goes to
    /// another worker ("30s", "500ms", "2m"; default: 30s).
    #[arg(long, value_name = "TIME", value_parser = parse_duration, requires = "nats")]
    ack_wait: Option<Duration>,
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
    if let Some(file) = &args.run_job {
        return imp::run_job_file(file, &args.out);
    }
    let cfg = config(&args)?;
    match args.nats.options() {
        Some(nats) => distributed(&args, &cfg, &nats),
        None => imp::run(&args, &cfg),
    }
}

/// What `pgpe worker` can play of bbob: the jobs of `pgpe bbob --nats`, when built with
/// COCO.
pub fn job_runners() -> Vec<JobRunner> {
    imp::job_runners()
}

/// Refuses an output folder that holds a bbob run.
fn check_out(args: &BbobArgs) -> Result<()> {
    if args.out.join("exdata").exists() {
        bail!("--out: {} holds a bbob run already", args.out.display());
    }
    Ok(())
}

/// The output folder, made, as an absolute path; refused if it holds a bbob run.
fn prepare_out(args: &BbobArgs) -> Result<PathBuf> {
    check_out(args)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("--out: {}", args.out.display()))?;
    args.out.canonicalize().context("--out")
}

/// Writes the summary and prints the arms' fractions of targets reached.
fn report(args: &BbobArgs, cfg: &BbobConfig, out: &Path, started: Instant) -> Result<()> {
    let summary = finish(out, cfg)?;
    let seconds = started.elapsed().as_secs_f64();
    outln!(
        "{} jobs ({} problems × {} arms) in {seconds:.1} s; {}",
        cfg.jobs().len(),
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

/// `pgpe bbob --nats`: every job to the workers, their files written as they come.
fn distributed(args: &BbobArgs, cfg: &BbobConfig, nats: &NatsOptions) -> Result<()> {
    let mut tuning = Tuning::default();
    if let Some(w) = args.ack_wait {
        tuning.ack_wait = w;
    }
    check_out(args)?;
    let coordinator = Coordinator::connect(nats, &job_name("bbob", cfg)?, tuning)?;
    let out = prepare_out(args)?;
    let started = Instant::now();
    let jobs = cfg.jobs();
    let specs = (0..jobs.len())
        .map(|job| {
            serde_json::to_value(JobSpec {
                config: cfg.clone(),
                job,
            })
        })
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let bar = progress_bar(jobs.len() as u64, args.quiet, "jobs");
    coordinator.run_jobs("bbob", &specs, |k, files| {
        for (name, bytes) in files {
            if !is_job_file(cfg, &jobs[k], &name) {
                return Err(pgpe::Error::Distributed {
                    message: format!("a worker sent {name:?} as a file of bbob job {k}"),
                });
            }
            let path = out.join(&name);
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).map_err(|e| pgpe::Error::io(dir, e))?;
            }
            write_atomic(&path, bytes)?;
        }
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
    report(args, cfg, &out, started)
}

#[cfg(not(feature = "bbob"))]
mod imp {
    use super::*;

    const NEEDS_COCO: &str = "pgpe bbob needs COCO: build with `cargo build -p pgpe-cli --features bbob` (needs libclang: apt-get install libclang-dev), or give the jobs to workers built so with --nats";

    pub fn run(_args: &BbobArgs, _cfg: &BbobConfig) -> Result<()> {
        bail!("{NEEDS_COCO}")
    }

    pub fn run_job_file(_file: &Path, _out: &Path) -> Result<()> {
        bail!("{NEEDS_COCO}")
    }

    pub fn job_runners() -> Vec<JobRunner> {
        Vec::new()
    }
}

#[cfg(feature = "bbob")]
mod imp {
    use std::io::{BufRead, BufReader, Read};
    use std::process::{Command, Stdio};

    use super::*;
    use pgpe_bbob::coco::run_job;
    use pgpe_bbob::run::{Job, job_files, write_job};
    use pgpe_dist::wire::Files;

    /// The one-line error a child process of this binary ended with (its last stderr
    /// line without `error: `), or `otherwise`.
    fn last_error(stderr: &str, otherwise: &str) -> String {
        let line = stderr.lines().last().unwrap_or(otherwise);
        line.trim_start_matches("error: ").to_string()
    }

    /// The bbob jobs a `pgpe worker` plays.
    pub fn job_runners() -> Vec<JobRunner> {
        vec![JobRunner {
            kind: "bbob",
            run: play_job,
        }]
    }

    /// Plays a worker's job in a process of its own (COCO's observer admits one problem
    /// per process, and the process's `exdata/` goes with its temporary folder) and
    /// returns the files it wrote.
    fn play_job(spec: &serde_json::Value) -> std::result::Result<Files, String> {
        let parsed: JobSpec =
            serde_json::from_value(spec.clone()).map_err(|e| format!("a bbob job: {e}"))?;
        let job = parsed.job().map_err(|e| e.to_string())?;
        let tmp = tempfile::Builder::new()
            .prefix("pgpe-bbob-")
            .tempdir()
            .map_err(|e| format!("a temporary folder: {e}"))?;
        let file = tmp.path().join("job.json");
        std::fs::write(&file, spec.to_string()).map_err(|e| format!("{}: {e}", file.display()))?;
        let out = tmp.path().join("out");
        let exe = std::env::current_exe().map_err(|e| format!("the pgpe binary: {e}"))?;
        let mut cmd = Command::new(exe);
        cmd.args(["bbob", "--quiet", "--run-job"])
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .current_dir(tmp.path())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        #[cfg(target_os = "linux")]
        {
            use std::os::unix::process::CommandExt;
            // SAFETY: prctl is async-signal-safe; the child dies with the worker's thread
            // that waits for it, so a killed worker leaves no job process behind
            unsafe {
                cmd.pre_exec(|| {
                    libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                    Ok(())
                });
            }
        }
        let o = cmd.output().map_err(|e| format!("starting a job: {e}"))?;
        if !o.status.success() {
            return Err(last_error(
                &String::from_utf8_lossy(&o.stderr),
                "the job failed",
            ));
        }
        job_files(&out, &parsed.config, &job).map_err(|e| e.to_string())
    }

    /// `--run-job FILE`: the one job of FILE into `out`.
    pub fn run_job_file(file: &Path, out: &Path) -> Result<()> {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("--run-job: {}", file.display()))?;
        let spec: JobSpec = serde_json::from_str(&text)
            .with_context(|| format!("--run-job: {}", file.display()))?;
        let job = spec.job()?;
        std::fs::create_dir_all(out).with_context(|| format!("--out: {}", out.display()))?;
        let out = out.canonicalize().context("--out")?;
        let results = run_job(&spec.config, &job, &out)?;
        write_job(&out, &spec.config, &job, &results)?;
        Ok(())
    }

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
        let out = prepare_out(args)?;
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
                        bail!("{}", last_error(&err, "a worker failed"));
                    }
                }
                Ok(())
            })?;
        }
        bar.finish_and_clear();
        if !had_exdata {
            let _ = std::fs::remove_dir(&exdata);
        }
        report(args, cfg, &out, started)
    }
}
