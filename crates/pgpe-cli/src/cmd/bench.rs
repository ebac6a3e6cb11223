//! `pgpe bench`: the optimiser's own cost (ask + tell of the `pgpe` strategy with the
//! peers' flavour, [`pgpe::bench::optimizer_config`], on the sphere) and environment steps per second, measured by
//! [`pgpe::bench`](mod@pgpe::bench).
//!
//! `bench optimizer --peers-json` speaks the JSON-lines protocol of
//! `shared/bench/peers/README.md`: for every cell of `PEERS_SIZES` and every variant
//! (counter noise / the shared table × materialised / streamed × 1 thread / all
//! threads) it re-executes this binary, so that each variant's peak RSS (VmHWM) is its
//! own.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use pgpe::bench::{
    Mode as BenchMode, Reps, RolloutBench, available_threads, load1, peak_rss_mb, thread_counts,
    time_optimizer, variant,
};
use pgpe::strategy::Noise;
use pgpe_envs::EnvConfig;
use serde_json::json;

use super::with_threads;

/// Arguments of `pgpe bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchCommand,
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// Time ask + tell of the pgpe strategy with the peers' flavour (the clipup preset in
    /// f32) on the sphere, evaluation excluded.
    Optimizer(OptimizerArgs),
    /// Environment steps per second with the environment's default controller.
    Rollout(RolloutArgs),
}

/// How the population is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Mode {
    /// `ask` fills a popsize × dim f32 matrix.
    Materialised,
    /// Candidate pairs generated on demand into one buffer pair per thread.
    Streamed,
}

/// Where the normals come from (the strategy's `noise`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum NoiseArg {
    /// Philox counters, a normal drawn per coordinate.
    Counter,
    /// Slices of the shared noise table (of its default size).
    Table,
}

impl NoiseArg {
    const ALL: [NoiseArg; 2] = [NoiseArg::Counter, NoiseArg::Table];

    fn noise(self) -> Noise {
        match self {
            NoiseArg::Counter => Noise::Counter,
            NoiseArg::Table => Noise::Table,
        }
    }

    fn name(self) -> &'static str {
        match self {
            NoiseArg::Counter => "counter",
            NoiseArg::Table => "table",
        }
    }
}

impl From<Mode> for BenchMode {
    fn from(mode: Mode) -> Self {
        match mode {
            Mode::Materialised => BenchMode::Materialised,
            Mode::Streamed => BenchMode::Streamed,
        }
    }
}

#[derive(Args, Debug)]
struct OptimizerArgs {
    /// Number of parameters N (at most 2³¹, and N × P at most 2³⁰).
    #[arg(long, default_value_t = 10_000)]
    dim: usize,
    /// Population size P (even).
    #[arg(long, default_value_t = 200)]
    popsize: usize,
    /// Worker threads (default: all cores, at most 1024).
    #[arg(long)]
    threads: Option<usize>,
    /// Materialised matrix or streamed candidates.
    #[arg(long, value_enum, default_value_t = Mode::Materialised)]
    mode: Mode,
    /// Counter noise or the shared noise table.
    #[arg(long, value_enum, default_value_t = NoiseArg::Counter)]
    noise: NoiseArg,
    /// Print the peers' JSON lines for every cell of PEERS_SIZES and every variant.
    #[arg(long)]
    peers_json: bool,
    /// One JSON line for this cell only (used by `--peers-json` in a fresh process).
    #[arg(long, hide = true)]
    cell_json: bool,
}

#[derive(Args, Debug)]
struct RolloutArgs {
    /// Environment kind (see `pgpe list`).
    #[arg(long, default_value = "cartpole")]
    env: String,
    /// Seconds of stepping per measurement.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// One JSON object per line (`env`, `threads`, `steps_per_s`).
    #[arg(long)]
    json: bool,
}

/// Runs `pgpe bench …`.
pub fn run(args: BenchArgs) -> Result<()> {
    match args.what {
        BenchCommand::Optimizer(a) if a.peers_json => peers_json(),
        BenchCommand::Optimizer(a) => optimizer(&a),
        BenchCommand::Rollout(a) => rollout_bench(&a),
    }
}

/// An environment variable parsed as `T`, or `default` when unset or blank.
fn env_or<T: std::str::FromStr>(name: &str, default: T) -> Result<T> {
    match std::env::var(name) {
        Ok(v) if !v.trim().is_empty() => v
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("{name}: cannot parse {v:?}")),
        _ => Ok(default),
    }
}

/// The repetition settings of the peers' harness: the environment's `PEERS_*`, with
/// [`Reps::default`] for those unset.
fn reps_from_env() -> Result<Reps> {
    let d = Reps::default();
    Ok(Reps {
        warmup: env_or("PEERS_WARMUP", d.warmup)?,
        min_reps: env_or("PEERS_MIN_REPS", d.min_reps)?,
        max_reps: env_or("PEERS_MAX_REPS", d.max_reps)?,
        budget_s: env_or("PEERS_BUDGET_S", d.budget_s)?,
        large_reps: env_or("PEERS_LARGE_REPS", d.large_reps)?,
    })
}

/// The most values (`--dim` × `--popsize`) a benchmarked population may hold: 2³⁰
/// (8 GiB of `f64`), four times the largest cell of the peers' table.
pub const MAX_CELLS: usize = 1 << 30;

fn optimizer(a: &OptimizerArgs) -> Result<()> {
    let reps = reps_from_env()?;
    let (n, p, mode, noise) = (a.dim, a.popsize, BenchMode::from(a.mode), a.noise.noise());
    if n == 0 {
        bail!("--dim: must be at least 1");
    }
    if n > pgpe::policy::MAX_PARAMS {
        bail!("--dim: must be at most {}", pgpe::policy::MAX_PARAMS);
    }
    if n.checked_mul(p).is_none_or(|cells| cells > MAX_CELLS) {
        bail!("--dim × --popsize: must be at most {MAX_CELLS} (the population's values)");
    }
    let (threads, timing) = with_threads(a.threads, || {
        (
            rayon::current_num_threads(),
            time_optimizer(n, p, mode, noise, reps),
        )
    })?;
    let t = timing?;
    if a.cell_json {
        let rec = json!({
            "lib": "pgpe-rs",
            "variant": variant(mode, noise, threads),
            "n": n, "p": p, "dtype": "float32",
            "reps": t.reps,
            "ask_ms": t.ask_ms, "tell_ms": t.tell_ms, "gen_ms": t.gen_ms, "eval_ms": t.eval_ms,
            "peak_rss_mb": peak_rss_mb(),
            "load1": load1(),
        });
        outln!("{rec}");
    } else {
        outln!(
            "{} N={n} P={p}: ask {:.4} ms, tell {:.4} ms, ask+tell {:.4} ms (median of {}), \
             peak RSS {:.0} MB",
            variant(mode, noise, threads),
            t.ask_ms,
            t.tell_ms,
            t.gen_ms,
            t.reps,
            peak_rss_mb().unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

/// `--peers-json`: one fresh process per (cell, variant), JSON lines forwarded.
fn peers_json() -> Result<()> {
    let sizes = std::env::var("PEERS_SIZES")
        .ok()
        .filter(|s| !s.trim().is_empty())
        .unwrap_or_else(|| "100x100,10000x200,1000000x256".to_string());
    let all = match env_or("PEERS_THREADS", 0usize)? {
        0 => available_threads(),
        t => t,
    };
    let exe = std::env::current_exe().context("locating the pgpe binary")?;
    for cell in sizes.split(',').map(str::trim).filter(|c| !c.is_empty()) {
        let (n, p) = cell
            .to_lowercase()
            .split_once('x')
            .and_then(|(n, p)| {
                Some((
                    n.parse::<f64>().ok()? as usize,
                    p.parse::<f64>().ok()? as usize,
                ))
            })
            .with_context(|| format!("PEERS_SIZES: cannot parse cell {cell:?} (want NxP)"))?;
        for noise in NoiseArg::ALL {
            for mode in BenchMode::ALL {
                for t in thread_counts(all) {
                    run_cell(&exe, n, p, mode, noise, t)?;
                }
            }
        }
    }
    Ok(())
}

fn run_cell(
    exe: &Path,
    n: usize,
    p: usize,
    mode: BenchMode,
    noise: NoiseArg,
    threads: usize,
) -> Result<()> {
    let out = Command::new(exe)
        .args(["bench", "optimizer", "--cell-json", "--mode", mode.name()])
        .args(["--noise", noise.name()])
        .args(["--dim", &n.to_string(), "--popsize", &p.to_string()])
        .args(["--threads", &threads.to_string()])
        .output()
        .context("running a benchmark cell")?;
    if !out.status.success() {
        bail!(
            "cell {n}x{p} {} {} {threads} threads failed: {}",
            noise.name(),
            mode.name(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    out!("{}", String::from_utf8_lossy(&out.stdout));
    Ok(())
}

fn rollout_bench(a: &RolloutArgs) -> Result<()> {
    let env: EnvConfig =
        toml::from_str(&format!("kind = {:?}", a.env)).map_err(|e: toml::de::Error| {
            anyhow::anyhow!("--env {:?}: {}", a.env, e.message().trim())
        })?;
    let spec = env.default_policy();
    let bench = RolloutBench::new(&env, &spec)?;
    for threads in thread_counts(available_threads()) {
        let steps_per_s =
            with_threads(Some(threads), || bench.steps_per_second(threads, a.seconds))??;
        if a.json {
            outln!(
                "{}",
                json!({"env": a.env, "threads": threads, "steps_per_s": steps_per_s})
            );
        } else {
            outln!(
                "{}: {threads} thread(s): {:.3e} steps/s",
                a.env,
                steps_per_s
            );
        }
    }
    Ok(())
}
