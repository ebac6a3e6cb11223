//! The NATS flags of the commands that reach a server (`worker`, and `run`, `train`,
//! `bbob` with `--nats`), the name of a coordinator's job, and durations on the command
//! line.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Result;
use clap::Args;
use pgpe_dist::{Coordinator, NatsOptions, Tuning};
use serde::Serialize;

/// How to reach the NATS server (shared by `worker`, `run`, `train`).
#[derive(Args, Debug, Clone)]
pub struct NatsFlags {
    /// A NATS server with JetStream (`nats-server -js`): nats://[TOKEN@ | USER:PASSWORD@]HOST:PORT,
    /// or tls://…; the credentials are never printed.
    #[arg(long, value_name = "URL")]
    pub nats: Option<String>,
    /// A NATS credentials file (JWT and NKEY seed).
    #[arg(long, value_name = "FILE", requires = "nats")]
    nats_creds: Option<PathBuf>,
    /// A root certificate to trust; TLS is then required.
    #[arg(long, value_name = "FILE", requires = "nats")]
    nats_ca: Option<PathBuf>,
    /// A client certificate (with --nats-key) for servers that verify clients.
    #[arg(long, value_name = "FILE", requires_all = ["nats", "nats_key"])]
    nats_cert: Option<PathBuf>,
    /// The client certificate's key.
    #[arg(long, value_name = "FILE", requires_all = ["nats", "nats_cert"])]
    nats_key: Option<PathBuf>,
}

impl NatsFlags {
    /// The connection options, when `--nats` is given.
    pub fn options(&self) -> Option<NatsOptions> {
        let url = self.nats.as_ref()?;
        let mut opts = NatsOptions::new(url.clone());
        opts.creds = self.nats_creds.clone();
        opts.ca = self.nats_ca.clone();
        opts.cert = self.nats_cert.clone().zip(self.nats_key.clone());
        Some(opts)
    }
}

/// The coordinator's knobs (`run`, `train` with `--nats`).
#[derive(Args, Debug, Clone)]
pub struct CoordinatorFlags {
    #[command(flatten)]
    pub nats: NatsFlags,
    /// Candidates per task with --nats (default: 8).
    #[arg(long, value_name = "N", requires = "nats")]
    nats_batch: Option<usize>,
    /// With --nats: how long a worker may hold a task without a word before it goes to
    /// another worker ("30s", "500ms", "2m"; default: 30s).
    #[arg(long, value_name = "TIME", value_parser = parse_duration, requires = "nats")]
    ack_wait: Option<Duration>,
}

impl CoordinatorFlags {
    /// Connects a coordinator for `job` (a name of the experiment that stays the same
    /// when it is resumed), when `--nats` is given.
    pub fn connect(&self, job: &str) -> Result<Option<Coordinator>> {
        let Some(opts) = self.nats.options() else {
            return Ok(None);
        };
        let mut tuning = Tuning::default();
        if let Some(b) = self.nats_batch {
            tuning.batch = b;
        }
        if let Some(w) = self.ack_wait {
            tuning.ack_wait = w;
        }
        Ok(Some(Coordinator::connect(&opts, job, tuning)?))
    }
}

/// The job name of an experiment: its name made safe for a subject, and a hash of its
/// settings, so a resume finds the tasks its first part left.
pub fn job_name(name: &str, settings: &impl Serialize) -> Result<String> {
    let json = serde_json::to_vec(settings)?;
    let slug: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .take(40)
        .collect();
    let key = pgpe_dist::wire::setup_key(&json);
    Ok(format!("{slug}-{}", key.trim_start_matches("setup-")))
}

/// "30s", "500ms", "2m", "1h".
pub fn parse_duration(text: &str) -> std::result::Result<Duration, String> {
    let t = text.trim();
    let split = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (n, unit) = t.split_at(split);
    let n: u64 = n
        .parse()
        .map_err(|_| format!("{text:?}: a whole number and a unit (ms, s, m, h)"))?;
    match unit {
        "ms" => Ok(Duration::from_millis(n)),
        "s" => Ok(Duration::from_secs(n)),
        "m" => Ok(Duration::from_secs(60 * n)),
        "h" => Ok(Duration::from_secs(3600 * n)),
        _ => Err(format!("{text:?}: the unit must be ms, s, m or h")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_with_their_unit() {
        assert_eq!(parse_duration("30s"), Ok(Duration::from_secs(30)));
        assert_eq!(parse_duration("500ms"), Ok(Duration::from_millis(500)));
        assert_eq!(parse_duration("2m"), Ok(Duration::from_secs(120)));
        assert!(parse_duration("30").is_err());
        assert!(parse_duration("s").is_err());
        assert!(parse_duration("1.5s").is_err());
    }

    #[test]
    fn a_job_name_is_safe_for_a_subject_and_follows_the_settings() {
        let a = job_name("fig 1.cart", &[1, 2]).unwrap();
        assert!(a.starts_with("fig_1_cart-"), "{a}");
        assert!(
            a.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        );
        assert_ne!(a, job_name("fig 1.cart", &[1, 3]).unwrap());
    }
}
