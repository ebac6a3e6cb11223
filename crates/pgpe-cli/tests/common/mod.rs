//! Helpers shared by the CLI's integration tests: run the `pgpe` binary from the
//! repository root and read what it printed or wrote.

// Each test crate compiles this module on its own and uses only some of it.
#![allow(dead_code)]

pub mod nats;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (where the experiment files are).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `pgpe ARGS` in the repository root.
pub fn pgpe(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pgpe"))
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("run pgpe")
}

/// What the run printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts success and returns stdout.
pub fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", stderr(o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Asserts a clean failure: exit 2, one line on stderr mentioning `needle`.
pub fn assert_bad(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "{needle:?} not in {err}");
}

/// A JSON file, parsed.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The files every plain experiment writes into its output folder (README).
pub const EXPERIMENT_FILES: [&str; 5] = [
    "curves.csv",
    "runs.csv",
    "summary.json",
    "curves.svg",
    "curves.png",
];

/// experiments/smoke.toml, as an argument.
pub fn smoke() -> String {
    repo_root()
        .join("experiments/smoke.toml")
        .display()
        .to_string()
}

/// `pgpe run smoke.toml --out DIR --quiet EXTRA…`.
pub fn run_smoke(out: &Path, extra: &[&str]) -> Output {
    let smoke = smoke();
    let mut args = vec!["run", &smoke, "--out", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    pgpe(&args)
}
