//! `pgpe bench`: the optimiser's own cost (ask + tell of [`pgpe::fast::FastPgpe`] on the
//! sphere) and environment steps per second.
//!
//! `bench optimizer --peers-json` speaks the JSON-lines protocol of
//! `shared/bench/peers/README.md`: for every cell of `PEERS_SIZES` and every variant
//! (1 thread / all threads × materialised / streamed) it re-executes this binary, so
//! that each variant's peak RSS (VmHWM) is its own.

use std::hint::black_box;
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use pgpe::env::MakeEnv;
use pgpe::eval::{Scratch, rollout};
use pgpe::fast::{FastPgpe, FastPgpeConfig};
use pgpe::rng::{Stream, derive_seed, rng_from_seed, standard_normal};
use pgpe_envs::EnvConfig;
use rayon::prelude::*;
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
    /// Time ask + tell of the fast PGPE (ClipUp, f32) on the sphere, evaluation excluded.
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

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Materialised => "materialised",
            Mode::Streamed => "streamed",
        }
    }
}

#[derive(Args, Debug)]
struct OptimizerArgs {
    /// Number of parameters N.
    #[arg(long, default_value_t = 10_000)]
    dim: usize,
    /// Population size P (even).
    #[arg(long, default_value_t = 200)]
    popsize: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Materialised matrix or streamed candidates.
    #[arg(long, value_enum, default_value_t = Mode::Materialised)]
    mode: Mode,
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

/// The repetition settings of the peers' harness (environment, with its defaults).
#[derive(Clone, Copy, Debug)]
struct Reps {
    warmup: usize,
    min_reps: usize,
    max_reps: usize,
    budget_s: f64,
    large_reps: usize,
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> Result<T> {
    match std::env::var(name) {
        Ok(v) if !v.trim().is_empty() => v
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("{name}: cannot parse {v:?}")),
        _ => Ok(default),
    }
}

impl Reps {
    fn from_env() -> Result<Self> {
        Ok(Reps {
            warmup: env_or("PEERS_WARMUP", 2)?,
            min_reps: env_or("PEERS_MIN_REPS", 5)?,
            max_reps: env_or("PEERS_MAX_REPS", 200)?,
            budget_s: env_or("PEERS_BUDGET_S", 3.0)?,
            large_reps: env_or("PEERS_LARGE_REPS", 3)?,
        })
    }
}

/// Median of a non-empty sample, in milliseconds.
fn median_ms(xs: &mut [f64]) -> f64 {
    xs.sort_unstable_by(f64::total_cmp);
    let n = xs.len();
    1e3 * if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// Peak resident set size of this process (VmHWM of /proc/self/status), in MB.
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn load1() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The sphere's fitness (maximised: −Σx²), in f64.
fn neg_sphere(x: &[f32]) -> f64 {
    -x.iter().map(|&v| f64::from(v * v)).sum::<f64>()
}

/// Cells with fewer population entries than this generate streamed candidates on the
/// calling thread (the library's own threshold for its parallel loops).
const PARALLEL_MIN: usize = 1 << 15;

/// Median ask, tell, ask+tell times (ms) and repetitions of one cell.
struct Timing {
    ask_ms: f64,
    tell_ms: f64,
    gen_ms: f64,
    eval_ms: f64,
    reps: usize,
}

/// One generation: (ask, eval, tell) seconds.
type GenFn<'a> = dyn FnMut() -> Result<(f64, f64, f64)> + 'a;

/// The peers' timing protocol: warm-up, calibration, clamp(budget/t, min, max) timed
/// generations; cells with N·P ≥ 5·10⁷ get one warm-up and exactly `large_reps`.
fn time_cell(n: usize, p: usize, reps: Reps, one: &mut GenFn<'_>) -> Result<Timing> {
    let large = (n * p) as f64 >= 5e7;
    let warmup = if large {
        reps.warmup.min(1)
    } else {
        reps.warmup
    };
    for _ in 0..warmup {
        one()?;
    }
    let count = if large {
        reps.large_reps
    } else {
        let (a, _, t) = one()?;
        let per_gen = (a + t).max(1e-9);
        ((reps.budget_s / per_gen) as usize).clamp(reps.min_reps, reps.max_reps.max(1))
    };
    let (mut asks, mut evals, mut tells, mut gens) = (vec![], vec![], vec![], vec![]);
    for _ in 0..count.max(1) {
        let (a, e, t) = one()?;
        asks.push(a);
        evals.push(e);
        tells.push(t);
        gens.push(a + t);
    }
    Ok(Timing {
        ask_ms: median_ms(&mut asks),
        tell_ms: median_ms(&mut tells),
        gen_ms: median_ms(&mut gens),
        eval_ms: median_ms(&mut evals),
        reps: gens.len(),
    })
}

/// Times one cell in this process (on the current rayon pool).
fn time_optimizer(n: usize, p: usize, mode: Mode, reps: Reps) -> Result<Timing> {
    let cfg = FastPgpeConfig {
        popsize: p,
        ..FastPgpeConfig::default()
    };
    if n == 0 {
        anyhow::bail!("--dim: must be at least 1");
    }
    let mut es = FastPgpe::new(cfg, &vec![1.0; n], 0)?;
    let mut fitness = vec![0.0; p];
    match mode {
        Mode::Materialised => {
            let mut pop = es.new_population();
            time_cell(n, p, reps, &mut || {
                let t0 = Instant::now();
                es.ask(&mut pop)?;
                let t1 = Instant::now();
                fitness
                    .par_iter_mut()
                    .zip(pop.par_chunks(n))
                    .for_each(|(f, x)| *f = neg_sphere(x));
                let t2 = Instant::now();
                es.tell_population(&pop, &fitness)?;
                let t3 = Instant::now();
                Ok((
                    (t1 - t0).as_secs_f64(),
                    (t2 - t1).as_secs_f64(),
                    (t3 - t2).as_secs_f64(),
                ))
            })
        }
        Mode::Streamed => {
            // One pair of candidate buffers per pool thread (plus one for an outside
            // caller): memory O(threads · dim).
            let slots: Vec<Mutex<Vec<f32>>> = (0..=rayon::current_num_threads())
                .map(|_| Mutex::new(vec![0.0; 2 * n]))
                .collect();
            let slot = || {
                let i = rayon::current_thread_index().unwrap_or(slots.len() - 1);
                slots[i].lock().unwrap_or_else(|e| e.into_inner())
            };
            time_cell(n, p, reps, &mut || {
                let t0 = Instant::now();
                let cands = es.ask_streamed();
                let make = |k: usize| {
                    let mut buf = slot();
                    let (plus, minus) = buf.split_at_mut(n);
                    cands.fill_pair(k, plus, minus);
                    black_box(&*buf);
                };
                // Small cells on the calling thread (a rayon hand-off costs more).
                if n * p >= PARALLEL_MIN {
                    (0..p / 2).into_par_iter().for_each(make);
                } else {
                    (0..p / 2).for_each(make);
                }
                let t1 = Instant::now();
                // The evaluation regenerates each candidate (untimed, like the sphere).
                fitness.par_chunks_mut(2).enumerate().for_each(|(k, f)| {
                    let mut buf = slot();
                    let (plus, minus) = buf.split_at_mut(n);
                    cands.fill_pair(k, plus, minus);
                    f[0] = neg_sphere(plus);
                    f[1] = neg_sphere(minus);
                });
                let t2 = Instant::now();
                es.tell(&fitness)?;
                let t3 = Instant::now();
                Ok((
                    (t1 - t0).as_secs_f64(),
                    (t2 - t1).as_secs_f64(),
                    (t3 - t2).as_secs_f64(),
                ))
            })
        }
    }
}

fn variant(mode: Mode, threads: usize) -> String {
    let t = if threads == 1 {
        "1 thread".to_string()
    } else {
        format!("{threads} threads")
    };
    format!("ClipUp f32 {}, {t}", mode.name())
}

fn optimizer(a: &OptimizerArgs) -> Result<()> {
    let reps = Reps::from_env()?;
    let (n, p, mode) = (a.dim, a.popsize, a.mode);
    let (threads, timing) = with_threads(a.threads, || {
        (
            rayon::current_num_threads(),
            time_optimizer(n, p, mode, reps),
        )
    })?;
    let t = timing?;
    if a.cell_json {
        let rec = json!({
            "lib": "pgpe-rs",
            "variant": variant(mode, threads),
            "n": n, "p": p, "dtype": "float32",
            "reps": t.reps,
            "ask_ms": t.ask_ms, "tell_ms": t.tell_ms, "gen_ms": t.gen_ms, "eval_ms": t.eval_ms,
            "peak_rss_mb": peak_rss_mb(),
            "load1": load1(),
        });
        println!("{rec}");
    } else {
        println!(
            "{} N={n} P={p}: ask {:.4} ms, tell {:.4} ms, ask+tell {:.4} ms (median of {}), \
             peak RSS {:.0} MB",
            variant(mode, threads),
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
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    };
    let mut thread_counts = vec![1];
    if all > 1 {
        thread_counts.push(all);
    }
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
        for mode in [Mode::Materialised, Mode::Streamed] {
            for &t in &thread_counts {
                run_cell(&exe, n, p, mode, t)?;
            }
        }
    }
    Ok(())
}

fn run_cell(exe: &Path, n: usize, p: usize, mode: Mode, threads: usize) -> Result<()> {
    let out = Command::new(exe)
        .args(["bench", "optimizer", "--cell-json", "--mode", mode.name()])
        .args(["--dim", &n.to_string(), "--popsize", &p.to_string()])
        .args(["--threads", &threads.to_string()])
        .output()
        .context("running a benchmark cell")?;
    if !out.status.success() {
        bail!(
            "cell {n}x{p} {} {threads} threads failed: {}",
            mode.name(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    print!("{}", String::from_utf8_lossy(&out.stdout));
    Ok(())
}

fn rollout_bench(a: &RolloutArgs) -> Result<()> {
    let env: EnvConfig =
        toml::from_str(&format!("kind = {:?}", a.env)).map_err(|e: toml::de::Error| {
            anyhow::anyhow!("--env {:?}: {}", a.env, e.message().trim())
        })?;
    env.validate()?;
    let spec = env.default_policy();
    let probe = env.make();
    let (obs, act) = (probe.observation_space().dim(), probe.action_space().dim());
    let dim = spec.num_params(obs, act);
    // 64 controllers drawn as fig01 does (μ_init ~ N(0, 1)), cycled over episodes.
    let mut rng = rng_from_seed(7);
    let params: Vec<Vec<f64>> = (0..64)
        .map(|_| (0..dim).map(|_| standard_normal(&mut rng)).collect())
        .collect();
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut counts = vec![1];
    if all > 1 {
        counts.push(all);
    }
    for threads in counts {
        let steps_per_s = with_threads(Some(threads), || {
            steps_per_second(&env, &spec, &params, threads, a.seconds)
        })?;
        if a.json {
            println!(
                "{}",
                json!({"env": a.env, "threads": threads, "steps_per_s": steps_per_s})
            );
        } else {
            println!(
                "{}: {threads} thread(s): {:.3e} steps/s",
                a.env, steps_per_s
            );
        }
    }
    Ok(())
}

/// Steps per second of `threads` workers, each with its own environment and policy,
/// playing episodes for about `seconds`.
fn steps_per_second(
    env: &EnvConfig,
    spec: &pgpe::policy::PolicySpec,
    params: &[Vec<f64>],
    threads: usize,
    seconds: f64,
) -> f64 {
    let start = Instant::now();
    let steps: u64 = (0..threads)
        .into_par_iter()
        .map(|w| {
            let mut e = env.make();
            let mut policy = spec.build(e.observation_space().dim(), e.action_space().dim());
            let mut scratch = Scratch::for_env(e.as_ref());
            let (mut steps, mut episode) = (0u64, 0u64);
            while start.elapsed().as_secs_f64() < seconds {
                for _ in 0..64 {
                    let seed = derive_seed(w as u64, Stream::Episode, episode);
                    let theta = &params[(episode % params.len() as u64) as usize];
                    steps += u64::from(
                        rollout(e.as_mut(), policy.as_mut(), theta, seed, &mut scratch).steps,
                    );
                    episode += 1;
                }
            }
            steps
        })
        .sum();
    steps as f64 / start.elapsed().as_secs_f64()
}
