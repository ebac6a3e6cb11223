//! Loading experiment files with one-line errors that name the file, line and field.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use pgpe::experiment::ExperimentConfig;
use pgpe_envs::EnvConfig;

/// An experiment over the benchmark environments.
pub type Experiment = ExperimentConfig<EnvConfig>;

/// Line and column (1-based) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

/// The key of the `key = value` whose value starts at `offset`, if any.
fn key_before(text: &str, offset: usize) -> Option<&str> {
    let before = text[..offset.min(text.len())].trim_end();
    let before = before.strip_suffix('=')?.trim_end();
    let start = before
        .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |i| i + 1);
    let key = &before[start..];
    (!key.is_empty()).then_some(key)
}

/// Parses TOML text into `T`; the error is one line: `path:line:col: message`.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let msg = e.message().trim().replace('\n', " ");
        match e.span() {
            Some(span) => {
                let (line, col) = line_col(text, span.start);
                match key_before(text, span.start) {
                    Some(key) => anyhow!("{}:{line}:{col}: `{key}`: {msg}", path.display()),
                    None => anyhow!("{}:{line}:{col}: {msg}", path.display()),
                }
            }
            None => anyhow!("{}: {msg}", path.display()),
        }
    })
}

/// Reads and parses an experiment file (not yet validated).
pub fn load_experiment(path: &Path) -> Result<Experiment> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    parse_toml(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column() {
        assert_eq!(line_col("ab\ncd", 0), (1, 1));
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
        let t = "runs = \"x\"\nenv = { kind = 3 }";
        assert_eq!(key_before(t, 7), Some("runs"));
        assert_eq!(key_before(t, t.len() - 3), Some("kind"));
        assert_eq!(key_before(t, 0), None);
    }
}
