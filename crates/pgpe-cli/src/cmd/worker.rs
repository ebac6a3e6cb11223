//! `pgpe worker`: plays the episodes of distributed runs (`pgpe run … --nats URL`,
//! `pgpe train … --nats URL`) pulled from a NATS JetStream queue
//! ([`pgpe_dist::run_worker`]), and, when built with the feature `bbob`, the jobs of
//! `pgpe bbob … --nats URL`.

use anyhow::Result;
use clap::Args;
use pgpe_dist::{WorkerOptions, run_worker};
use pgpe_envs::EnvConfig;

use super::nats::NatsFlags;

/// Arguments of `pgpe worker`.
#[derive(Args, Debug)]
pub struct WorkerArgs {
    #[command(flatten)]
    nats: NatsFlags,
    /// Tasks played at once (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// The worker's name in the server's client list (default: HOST-PID).
    #[arg(long)]
    name: Option<String>,
}

/// Plays tasks until stopped.
pub fn run(args: WorkerArgs) -> Result<()> {
    super::check_threads(args.threads)?;
    let Some(opts) = args.nats.options() else {
        anyhow::bail!("--nats: the worker needs the server's URL");
    };
    let mut worker = WorkerOptions::new();
    worker.threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if let Some(name) = args.name {
        worker.name = name;
    }
    let log = |line: &str| eprintln!("{line}");
    run_worker::<EnvConfig>(&opts, &worker, &super::bbob::job_runners(), &log)?;
    Ok(())
}
