//! `pgpe train`: one run of one strategy on one environment.
//!
//! The run is run 0 of an experiment with the given seed (same seeds, same result), with
//! the candidates of each generation evaluated in parallel.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use pgpe::env::MakeEnv as _;
use pgpe::eval::{Evaluator, RayonEvaluator};
use pgpe::experiment::{RunResult, run_one};
use pgpe::observe::JsonLog;
use pgpe::output::SavedController;
use serde_json::json;

use crate::config::{TrainFlags, experiment_from_flags};

/// Arguments of `pgpe train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Environment kind (see `pgpe list`).
    #[arg(long, default_value = "cartpole")]
    env: String,
    /// Strategy kind (see `pgpe list`).
    #[arg(long, default_value = "pgpe")]
    strategy: String,
    /// Episode budget.
    #[arg(long, default_value_t = 4000)]
    episodes: u64,
    /// Seed.
    #[arg(long, default_value_t = 2010)]
    seed: u64,
    /// Override a setting: `KEY=VALUE` with KEY a strategy field (`learning_rate`,
    /// `strategy.samples`), `env.FIELD`, `policy.FIELD`, or one of `init`, `window`,
    /// `record_every`, `eval_every`, `eval_episodes`; VALUE in TOML syntax (strings may be
    /// bare). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Save the final center with its environment, controller and seed as JSON (for
    /// `pgpe render`).
    #[arg(long, value_name = "FILE")]
    save: Option<PathBuf>,
    /// Print one JSON object (final_mean, best_return, episodes, center, …) on stdout.
    #[arg(long)]
    json: bool,
    /// Also print the final center (the controller's parameters) as `center = [...]`.
    #[arg(long)]
    print_center: bool,
    /// Worker threads for evaluating candidates (default: all cores, at most 1024).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Write a per-generation log (JSON lines: generation, episodes, mean and best
    /// return, mean σ, centre norm, seconds) to FILE.
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// Play the episodes on `pgpe worker`s through this NATS server (the result is the
    /// same bytes).
    #[command(flatten)]
    dist: super::nats::CoordinatorFlags,
}

/// Trains and prints the result.
pub fn run(args: TrainArgs) -> Result<()> {
    let flags = TrainFlags {
        env: &args.env,
        strategy: &args.strategy,
        episodes: args.episodes,
        seed: args.seed,
        sets: &args.sets,
    };
    super::check_threads(args.threads)?;
    let cfg = experiment_from_flags(&flags)?;
    let coordinator = args.dist.connect(&super::nats::job_name("train", &cfg)?)?;
    let mut evaluator: Box<dyn Evaluator> = match &coordinator {
        Some(c) => Box::new(c.evaluator(&cfg.env, &cfg.policy)?),
        None => Box::new(RayonEvaluator::new(
            Arc::new(cfg.env.clone()),
            cfg.policy.clone(),
        )?),
    };
    let bar = super::Bar::episodes(cfg.episodes, args.quiet || args.json);
    let log = match &args.log {
        Some(path) => Some(JsonLog::create(path, cfg.labels()).context("--log")?),
        None => None,
    };
    let start = Instant::now();
    let history = super::with_threads(args.threads, || match &log {
        Some(log) => run_one(&cfg, 0, 0, evaluator.as_mut(), &(&bar, log)),
        None => run_one(&cfg, 0, 0, evaluator.as_mut(), &bar),
    })??;
    bar.finish();
    if let Some(log) = log {
        log.finish().context("--log")?;
    }
    let run = RunResult { arm: 0, history };
    let wall = start.elapsed().as_secs_f64();
    if let Some(path) = &args.save {
        SavedController::of_run(&cfg, &run, run.history.episodes)
            .save(path)
            .context("--save")?;
    }
    let history = &run.history;
    // what was trained: the built config (`--set env.kind=…` may replace `--env`)
    let env = cfg.env.label();
    let strategy = cfg.arms[0].strategy.kind();
    let evaluated = history.eval_values.last().copied();
    if args.json {
        let mut out = json!({
            "env": env,
            "strategy": strategy,
            "seed": cfg.seed,
            "episodes": history.episodes,
            "final_mean": history.final_value(),
            "best_return": history.best_return,
            "center": history.final_center,
            "window": cfg.window,
            "wall_s": wall,
            "config": cfg,
        });
        if let Some(value) = evaluated {
            out["evaluated_final"] = json!(value);
        }
        outln!("{out}");
    } else {
        outln!(
            "{strategy} on {env}: {} episodes in {wall:.2} s; mean return of the last {} episodes {:.3}, best {:.3}",
            history.episodes,
            cfg.window,
            history.final_value(),
            history.best_return
        );
        if let Some(value) = evaluated {
            let starts = cfg.train_config().eval.map_or(0, |e| e.episodes);
            outln!("the centre on {starts} held-out starts, no exploration: {value:.3}");
        }
        if args.print_center {
            outln!("center = {:?}", history.final_center);
        }
    }
    Ok(())
}
