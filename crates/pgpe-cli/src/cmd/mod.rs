//! One module per subcommand, and the progress bar they share (an observer).

pub mod bbob;
pub mod bench;
pub mod compare;
pub mod eval;
pub mod list;
pub mod nats;
pub mod plot;
pub mod render;
pub mod run;
pub mod status;
pub mod train;
pub mod worker;

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};
use pgpe::observe::{GenerationRecord, Observer, RunDone};

/// A progress bar on stderr, hidden with `--quiet` or when stderr is not a terminal.
pub fn progress_bar(total: u64, quiet: bool, unit: &str) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    let template = format!("{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} (eta {{eta}})");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// The progress bar as an observer: runs finished of the runs to play (`pgpe run`), or
/// episodes played of a budget (`pgpe train`, `pgpe eval`).
pub struct Bar {
    bar: ProgressBar,
    episodes: bool,
}

impl Bar {
    /// A bar of finished runs; its length comes with the first finished run.
    pub fn runs(quiet: bool) -> Self {
        Bar {
            bar: progress_bar(0, quiet, "runs"),
            episodes: false,
        }
    }

    /// A bar of episodes played out of `total`.
    pub fn episodes(total: u64, quiet: bool) -> Self {
        Bar {
            bar: progress_bar(total, quiet, "episodes"),
            episodes: true,
        }
    }

    /// Sets the episodes played (for work that is not a run: `pgpe eval`).
    pub fn set(&self, episodes: u64) {
        self.bar.set_position(episodes);
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Observer for Bar {
    fn on_generation(&self, record: &GenerationRecord<'_>) {
        if self.episodes {
            self.bar.set_position(record.episodes);
        }
    }

    fn on_run(&self, done: &RunDone<'_>) -> pgpe::Result<()> {
        if !self.episodes {
            self.bar.set_length(done.total as u64);
            self.bar.set_position(done.done as u64);
        }
        Ok(())
    }
}

/// The most worker threads `--threads` may ask for.
pub const MAX_THREADS: usize = 1024;

/// Checks a `--threads` value: from 1 to [`MAX_THREADS`] (or none: all cores).
pub fn check_threads(threads: Option<usize>) -> anyhow::Result<()> {
    match threads {
        Some(0) => anyhow::bail!("--threads: must be at least 1"),
        Some(n) if n > MAX_THREADS => {
            anyhow::bail!("--threads: must be at most {MAX_THREADS}, got {n}")
        }
        _ => Ok(()),
    }
}

/// Runs `f` on a rayon pool of `threads` threads (all cores when `None`); the count is
/// checked by [`check_threads`] first.
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> anyhow::Result<T> {
    check_threads(threads)?;
    match threads {
        None => Ok(f()),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
            Ok(pool.install(f))
        }
    }
}

/// Prints one arm against each other arm, run by run at the grid point described by `at`
/// ([`pgpe::experiment::ExperimentResult::paired_at`]), with differences to `digits`
/// decimals; nothing when no two arms share a finished run.
pub fn print_paired(
    paired: &[pgpe::experiment::Paired],
    at: &str,
    digits: usize,
) -> anyhow::Result<()> {
    let Some(first) = paired.iter().find(|p| p.pairs > 0) else {
        return Ok(());
    };
    outln!(
        "{} against each arm, run by run (same seeds) at {at}:",
        first.label
    );
    outln!(
        "{:<28} {:>7} {:>7} {:>7} {:>12} {:>10}",
        "vs",
        "pairs",
        "ahead",
        "behind",
        "mean diff",
        "p (W)"
    );
    for p in paired.iter().filter(|p| p.pairs > 0) {
        let diff = p.mean_difference.unwrap_or(f64::NAN);
        // three decimals, or two significant digits below 0.001
        let pv = if p.p_value >= 1e-3 {
            format!("{:.3}", p.p_value)
        } else {
            format!("{:.1e}", p.p_value)
        };
        outln!(
            "{:<28} {:>7} {:>7} {:>7} {diff:>12.digits$} {pv:>10}",
            p.against,
            p.pairs,
            p.ahead,
            p.behind
        );
    }
    Ok(())
}
