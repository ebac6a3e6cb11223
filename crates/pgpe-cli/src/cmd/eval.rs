//! `pgpe eval FILE [--episodes N] [--seed S] [--csv OUT] [--json]`: a saved controller played
//! without exploration on N fresh episodes (seeds S, S + 1, …), with the
//! returns' mean, spread and range, and the means of the environment's episode metrics
//! (the grasping arm's success and held rates): [`pgpe::output::SavedController::evaluate`].

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use pgpe::eval::Evaluation;
use pgpe_envs::render::SavedController;
use serde_json::json;

use super::{Bar, with_threads};

/// The most episodes `--episodes` may ask for (every episode is kept for the CSV).
pub const MAX_EPISODES: u64 = 10_000_000;

/// Arguments of `pgpe eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// A saved controller (JSON of `pgpe train --save` or an experiment's best_*.json).
    file: PathBuf,
    /// Episodes to play (at most 10⁷).
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// Seed of the first episode; episode e uses seed + e (default: the saved seed, so
    /// episode 0 is the one `pgpe render` draws).
    #[arg(long)]
    seed: Option<u64>,
    /// Also write every episode (episode, seed, return, steps, then the environment's
    /// episode metrics, e.g. success and held for the grasping arm) as CSV.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Print one JSON object (seed, episodes, mean, std, min, median, max, mean_steps,
    /// metrics) instead of the table.
    #[arg(long)]
    json: bool,
    /// Worker threads (default: all cores, at most 1024); the result does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Plays and prints.
pub fn run(args: EvalArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes: must be at least 1");
    }
    if args.episodes > MAX_EPISODES {
        bail!("--episodes: must be at most {MAX_EPISODES}");
    }
    super::check_threads(args.threads)?;
    let saved = SavedController::load(&args.file)?;
    let seed = args.seed.unwrap_or(saved.seed);
    // Open the CSV before playing, so a bad path fails before the work, not after it.
    let csv_out = match &args.csv {
        Some(path) => {
            let file =
                std::fs::File::create(path).with_context(|| format!("{}", path.display()))?;
            Some((file, path))
        }
        None => None,
    };
    let bar = Bar::episodes(args.episodes, args.quiet || args.json);
    let eval = with_threads(args.threads, || {
        saved.evaluate(seed, args.episodes, &|n| bar.set(n))
    })?
    .with_context(|| format!("{}", args.file.display()))?;
    bar.finish();
    if let Some((mut file, path)) = csv_out {
        file.write_all(csv(&eval).as_bytes())
            .with_context(|| format!("{}", path.display()))?;
    }
    if args.json {
        outln!("{}", summary_json(&eval, seed));
    } else {
        out!("{}", report(&eval, &args.file.display().to_string(), seed));
    }
    Ok(())
}

/// The printed summary.
fn report(eval: &Evaluation, file: &str, seed: u64) -> String {
    let s = eval.stats();
    let n = eval.episodes.len();
    let last = seed.wrapping_add(n as u64 - 1);
    let mut out = format!("{file}: {n} episodes, seeds {seed}..={last}\n");
    let _ = writeln!(
        out,
        "return   mean {:.4}   std {:.4}   min {:.4}   median {:.4}   max {:.4}",
        s.mean, s.std, s.min, s.median, s.max
    );
    let _ = writeln!(out, "steps    mean {:.1}", s.mean_steps);
    let metrics: Vec<String> = eval
        .metric_names()
        .iter()
        .filter_map(|&name| Some(format!("{name} {:.3}", eval.metric_mean(name)?)))
        .collect();
    if !metrics.is_empty() {
        let _ = writeln!(out, "metrics  {}", metrics.join("   "));
    }
    out
}

/// The summary as JSON (floats bit for bit; NaN as null; `metrics`: the mean of each of
/// the environment's episode metrics, e.g. the grasping arm's success and held rates).
fn summary_json(eval: &Evaluation, seed: u64) -> serde_json::Value {
    let s = eval.stats();
    let metrics: serde_json::Map<String, serde_json::Value> = eval
        .metric_names()
        .iter()
        .map(|&name| (name.to_string(), json!(eval.metric_mean(name))))
        .collect();
    json!({
        "seed": seed,
        "episodes": eval.episodes.len(),
        "mean": s.mean,
        "std": s.std,
        "min": s.min,
        "median": s.median,
        "max": s.max,
        "mean_steps": s.mean_steps,
        "metrics": metrics,
    })
}

/// One row per episode (episode, seed, return, steps, then each episode metric); floats
/// in Rust's shortest round-trip form.
fn csv(eval: &Evaluation) -> String {
    let names = eval.metric_names();
    let mut out = String::from("episode,seed,return,steps");
    for name in &names {
        out.push(',');
        out.push_str(name);
    }
    out.push('\n');
    for (e, o) in eval.episodes.iter().enumerate() {
        let _ = write!(out, "{e},{},{},{}", o.seed, o.ret, o.steps);
        for name in &names {
            let value = o.metric(name).map_or(String::new(), |v| v.to_string());
            let _ = write!(out, ",{value}");
        }
        out.push('\n');
    }
    out
}
