//! `pgpe eval FILE [--episodes N] [--seed S] [--csv OUT]`: a saved controller played
//! without exploration on N episodes it never trained on (seeds S, S + 1, …), with the
//! returns' mean, spread and range, and for the grasping arm the success and held rates
//! (`pgpe_envs::evaluate`).

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use pgpe_envs::evaluate::{Evaluation, evaluate};

use super::{progress_bar, render, with_threads};

/// Arguments of `pgpe eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// A saved controller (JSON of `pgpe train --save` or an experiment's best_*.json).
    file: PathBuf,
    /// Episodes to play.
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// Seed of the first episode; episode e uses seed + e (default: the saved seed, so
    /// episode 0 is the one `pgpe render` draws).
    #[arg(long)]
    seed: Option<u64>,
    /// Also write every episode (episode, seed, return, steps, success, held) as CSV.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Worker threads (default: all cores); the result does not depend on it.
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
    let saved = render::load(&args.file)?;
    let seed = args.seed.unwrap_or(saved.seed);
    let bar = progress_bar(args.episodes, args.quiet, "episodes");
    let tick = || bar.inc(1);
    let eval = with_threads(args.threads, || {
        evaluate(&saved, seed, args.episodes, &tick)
    })?
    .with_context(|| format!("{}", args.file.display()))?;
    bar.finish_and_clear();
    if let Some(path) = &args.csv {
        std::fs::write(path, csv(&eval)).with_context(|| format!("{}", path.display()))?;
    }
    print!("{}", report(&eval, &args.file.display().to_string(), seed));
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
    if let (Some(success), Some(held)) = (eval.success_rate(), eval.held_rate()) {
        let _ = writeln!(out, "grasp    success {success:.3}   held {held:.3}");
    }
    out
}

/// One row per episode; floats in Rust's shortest round-trip form.
fn csv(eval: &Evaluation) -> String {
    let flag = |f: Option<bool>| f.map_or(String::new(), |b| u8::from(b).to_string());
    let mut out = String::from("episode,seed,return,steps,success,held\n");
    for (e, o) in eval.episodes.iter().enumerate() {
        let _ = writeln!(
            out,
            "{e},{},{},{},{},{}",
            o.seed,
            o.ret,
            o.steps,
            flag(o.success),
            flag(o.held)
        );
    }
    out
}
