//! `pgpe`: run the paper's experiments, train one controller, list the defaults, re-plot,
//! watch a long experiment, compare arms run by run, draw a learned controller and
//! evaluate it on fresh episodes.
//!
//! The binary holds no logic of its own: it parses arguments, loads files with one-line
//! errors and calls the `pgpe` library. Every error prints one line on stderr and exits
//! with code 2.

/// `print!` to stdout whose write error ends the command with the usual one-line error
/// (`stdout: No space left on device`) instead of a panic; use it in functions that
/// return `anyhow::Result`.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::write_stdout(format_args!($($arg)*))?
    };
}

/// `println!` to stdout as [`out!`] does.
macro_rules! outln {
    () => {
        out!("\n")
    };
    ($($arg:tt)*) => {
        out!("{}\n", format_args!($($arg)*))
    };
}

mod cmd;
mod config;

use std::fmt;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Parameter-exploring Policy Gradients (Sehnke et al. 2010).
#[derive(Parser, Debug)]
#[command(name = "pgpe", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run an experiment file (arms × runs × episodes) and write curves, tables and plots.
    Run(cmd::run::RunArgs),
    /// Train one controller (one run) and print its result.
    Train(cmd::train::TrainArgs),
    /// List environments, controllers and strategies with their defaults, as TOML.
    List,
    /// Re-draw curves.svg and curves.png of an output folder from its curves.csv (and
    /// evaluated.svg/png with evaluated curves); `--x updates`: per strategy update.
    Plot(cmd::plot::PlotArgs),
    /// How far an experiment folder is (also while it runs): runs saved per arm, final
    /// means so far, the arms paired by run, and the curves of the saved runs in
    /// DIR/partial/.
    Status {
        /// An output folder of `pgpe run` (finished, stopped or still running).
        dir: PathBuf,
    },
    /// One arm against each other arm of a finished experiment, run by run (Wilcoxon
    /// signed-rank), from DIR/runs.csv.
    Compare(cmd::compare::CompareArgs),
    /// Replay a saved controller (`train --save`, `best_*.json`) and draw it: GIF + PNG strip.
    Render(cmd::render::RenderArgs),
    /// Play a saved controller without exploration on many fresh episodes: the returns'
    /// mean, std, min, median, max (and the grasping success rate).
    Eval(cmd::eval::EvalArgs),
    /// Benchmarks: the fast optimiser's ask + tell, environment steps per second.
    Bench(cmd::bench::BenchArgs),
    /// The strategies on COCO's bbob suite: COCO's data for cocopp, a summary, ECDF
    /// pictures (needs the cargo feature `bbob`).
    Bbob(Box<cmd::bbob::BbobArgs>),
    /// Play the episodes of distributed runs (`run`/`train` with `--nats`) from a NATS
    /// JetStream queue, until stopped.
    Worker(cmd::worker::WorkerArgs),
}

/// Restores the default action of SIGPIPE (Rust ignores it, so a closed pipe such as
/// `pgpe bench … | head` would make the next `println!` panic); with the default the
/// process ends quietly, as command-line tools do.
#[cfg(unix)]
fn default_sigpipe() {
    // SAFETY: called once at the start of `main`, before any other thread exists; it only
    // sets the disposition of one signal to its default.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Writes `args` to stdout; a failed write (a full disk, a closed descriptor) is an error
/// naming stdout. (A closed pipe ends the process quietly first: see [`default_sigpipe`].)
fn write_stdout(args: fmt::Arguments<'_>) -> anyhow::Result<()> {
    std::io::stdout()
        .lock()
        .write_fmt(args)
        .map_err(|e| anyhow::Error::new(e).context("stdout"))
}

/// Flushes what stdout still buffers (text after the last newline) with the same error.
fn flush_stdout() -> anyhow::Result<()> {
    std::io::stdout()
        .lock()
        .flush()
        .map_err(|e| anyhow::Error::new(e).context("stdout"))
}

/// The error and its causes on one line, joined by `: ` (as `{:#}` does), skipping a cause
/// whose text already ends the line: the library's errors print their source themselves
/// (`path: No such file or directory`).
fn one_line(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string().replace('\n', " ");
        if msg.ends_with(&text) {
            continue;
        }
        if !msg.is_empty() {
            msg.push_str(": ");
        }
        msg.push_str(&text);
    }
    msg
}

/// A usage error of clap's on one line: its first paragraph (the error and, for missing
/// arguments, the list of them that follows), without the usage and the tips.
fn usage_line(text: &str) -> String {
    let first: Vec<&str> = text
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    match first.is_empty() {
        true => "error: bad arguments".into(),
        false => first.join(" "),
    }
}

fn main() -> ExitCode {
    #[cfg(unix)]
    default_sigpipe();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // usage errors in one line; help and version print as usual
        Err(e) if e.use_stderr() => {
            eprintln!("{}", usage_line(&e.render().to_string()));
            return ExitCode::from(2);
        }
        Err(e) => e.exit(),
    };
    let result = match cli.command {
        Command::Run(args) => cmd::run::run(args),
        Command::Train(args) => cmd::train::run(args),
        Command::List => cmd::list::run(),
        Command::Plot(args) => cmd::plot::run(&args),
        Command::Status { dir } => cmd::status::run(&dir),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Render(args) => cmd::render::run(args),
        Command::Eval(args) => cmd::eval::run(args),
        Command::Bench(args) => cmd::bench::run(args),
        Command::Bbob(args) => cmd::bbob::run(*args),
        Command::Worker(args) => cmd::worker::run(args),
    };
    match result.and_then(|()| flush_stdout()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_usage_error_is_one_line_that_names_what_is_missing() {
        let e = Cli::try_parse_from(["pgpe", "bbob", "--out", "o", "--ack-wait", "1s"])
            .err()
            .unwrap();
        let line = usage_line(&e.render().to_string());
        assert!(line.starts_with("error: "), "{line}");
        assert!(line.contains("--nats"), "{line}");
        assert!(!line.contains("Usage"), "{line}");
        let e = Cli::try_parse_from(["pgpe", "run", "--bogus"])
            .err()
            .unwrap();
        let line = usage_line(&e.render().to_string());
        assert!(line.contains("--bogus") && !line.contains('\n'), "{line}");
        assert_eq!(usage_line(""), "error: bad arguments");
    }

    #[test]
    fn one_line_joins_the_chain_without_repeating_a_source() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let e = anyhow::Error::new(pgpe::Error::io("a/b.csv", io)).context("--resume");
        assert_eq!(one_line(&e), "--resume: a/b.csv: gone");
        let e = anyhow::anyhow!("two\nlines").context("outer");
        assert_eq!(one_line(&e), "outer: two lines");
    }
}
