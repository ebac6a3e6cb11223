//! The library's one error type. Every variant names what went wrong in one line,
//! with structured fields (the config field, the expected and received lengths, the
//! run and episode of a non-finite return), so callers can act on it.

use std::path::PathBuf;

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is out of range or inconsistent with another one.
    #[error("invalid value for `{field}`: {reason}")]
    InvalidConfig {
        /// The field, spelled as in the TOML files (`strategy.learning_rate`).
        field: String,
        /// Why the value was rejected.
        reason: String,
    },
    /// `tell` received a different number of outcomes than the last `ask` produced.
    #[error("tell received {got} outcomes but the last ask produced {expected} candidates")]
    BatchMismatch {
        /// Number of candidates of the last `ask`.
        expected: usize,
        /// Number of outcomes passed to `tell`.
        got: usize,
    },
    /// `tell` was called without a preceding `ask`.
    #[error("tell called before ask")]
    TellBeforeAsk,
    /// `tell_scored` received a score matrix of the wrong size (or `tell` none) for a
    /// strategy that learns from scores.
    #[error(
        "tell received {got} score entries but the last ask needs {expected} \
         (one row of {row} per candidate; use tell_scored)"
    )]
    ScoreMismatch {
        /// Entries needed: candidates × row length.
        expected: usize,
        /// Entries received.
        got: usize,
        /// Length of one score row.
        row: usize,
    },
    /// A score entry passed to `tell_scored` was NaN or infinite.
    #[error("non-finite score {value} for candidate {index}")]
    NonFiniteScore {
        /// Position of the candidate in the batch.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The strategy diverged: its centre or σ is NaN or infinite after an update (step
    /// sizes too large for the task, usually).
    #[error(
        "diverged in run {run}, generation {generation}: the {what} is no longer finite \
         (lower the step sizes)"
    )]
    Diverged {
        /// The run (0-based).
        run: usize,
        /// The generation (0-based, within the stage) whose update diverged.
        generation: u64,
        /// What is no longer finite: `"centre"` or `"σ"`.
        what: &'static str,
    },
    /// An episode return (or reward) was NaN or infinite.
    #[error("non-finite episode return {value} in run {run}, episode {episode}")]
    NonFinite {
        /// The run (0-based) in which it happened.
        run: usize,
        /// The global episode index (0-based) within the run.
        episode: u64,
        /// The offending value.
        value: f64,
    },
    /// A return passed to `tell` was NaN or infinite.
    #[error("non-finite return {value} for candidate {index}")]
    NonFiniteReturn {
        /// Position of the candidate in the batch.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// An error inside one arm of an experiment.
    #[error("arm {label:?}: {source}")]
    Arm {
        /// The arm's label.
        label: String,
        /// What went wrong.
        source: Box<Error>,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file could not be parsed.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// One line saying where and what.
        message: String,
    },
    /// A file was written for another configuration than the one now requested.
    #[error(
        "{} was written for a different experiment ({field}: was {stored}, now {requested})",
        path.display()
    )]
    ConfigMismatch {
        /// The file.
        path: PathBuf,
        /// The first field that differs (`episodes`, `arms[1].strategy.samples`).
        field: String,
        /// Its value in the file (compact JSON, shortened), or `absent`.
        stored: String,
        /// Its value now (compact JSON, shortened), or `absent`.
        requested: String,
    },
    /// An experiment stopped at an error after some runs finished; they are kept in `dir`.
    #[error("finished runs kept in {}", dir.display())]
    Stopped {
        /// The output folder that keeps the finished runs.
        dir: PathBuf,
        /// The first error of the runs, in (arm, run) order.
        #[source]
        source: Box<Error>,
    },
    /// Episodes played elsewhere (another process or machine) could not be had: the
    /// message system failed for longer than the caller allows, or a worker answered
    /// with something that does not fit the task.
    #[error("distributed evaluation: {message}")]
    Distributed {
        /// What failed, in one line.
        message: String,
    },
    /// Plotting failed.
    #[error("plot {}: {message}", path.display())]
    Plot {
        /// The image being written.
        path: PathBuf,
        /// What the plotting backend said.
        message: String,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidConfig`].
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidConfig {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// Prefixes the field of an [`Error::InvalidConfig`] with `prefix.` (other errors pass through).
    pub fn in_field(self, prefix: &str) -> Self {
        match self {
            Error::InvalidConfig { field, reason } => Error::InvalidConfig {
                field: format!("{prefix}.{field}"),
                reason,
            },
            other => other,
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// `Result` with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that `value` is finite and strictly positive.
pub fn check_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("must be finite and > 0, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and ≥ 0.
pub fn check_non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("must be finite and ≥ 0, got {value}"),
        ))
    }
}

/// Checks that `value` lies in the closed interval `[lo, hi]` (and is not NaN).
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("must lie in [{lo}, {hi}], got {value}"),
        ))
    }
}
