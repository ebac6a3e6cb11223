//! Fault injection through the binary: `pgpe run` killed (SIGKILL) at pseudo-random
//! points — during generations, during checkpoint and run-file writes, during the final
//! outputs — then `--resume`d (on one thread or two) writes the very bytes of an
//! uninterrupted run, and a run that was checkpointed goes on from its checkpoint instead
//! of its start. The centre is evaluated too (`eval_every`): its values so far ride in
//! the checkpoints.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::*;

/// A long enough experiment (seconds) with checkpoints after every 5 generations.
const EXPERIMENT: &str = r#"
name = "kills"
runs = 2
seed = 11
episodes = 3000
record_every = 100
window = 50
checkpoint_every = 5
eval_every = 500
eval_episodes = 3
log = "log.jsonl"
env = { kind = "cartpole" }
policy = { kind = "linear", bias = false }

[[arms]]
label = "PGPE (SyS)"
strategy = { kind = "pgpe" }

[[arms]]
label = "PGPE ClipUp f32"
strategy = { kind = "pgpe", preset = "clipup", samples = 10, numbers = "f32", noise = "counter" }

[[arms]]
label = "ES"
strategy = { kind = "es" }
"#;

/// Every file under `dir` except the lock and the log (relative path → bytes).
fn outputs(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if path.is_dir() {
                walk(root, &path, out);
            } else if name != ".lock" && name != "log.jsonl" {
                let rel = path.strip_prefix(root).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn run_args<'a>(file: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["run", file, "--out", out, "--quiet"];
    args.extend_from_slice(extra);
    args
}

/// `pgpe run FILE --out OUT` in the background, silent.
fn spawn(file: &str, out: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_pgpe"))
        .args(run_args(file, out, &[]))
        .current_dir(repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// (arm, run, generation) of every checkpoint in `runs/`.
fn checkpoints(dir: &Path) -> Vec<(usize, usize, u64)> {
    let Ok(entries) = std::fs::read_dir(dir.join("runs")) else {
        return Vec::new();
    };
    let mut found = Vec::new();
    for e in entries {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !(name.starts_with("checkpoint-") && name.ends_with(".json")) {
            continue;
        }
        // a checkpoint being replaced right now may be gone: skip it
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            continue;
        };
        let s = &v["state"];
        found.push((
            s["run"]["arm"].as_u64().unwrap() as usize,
            s["run"]["index"].as_u64().unwrap() as usize,
            s["progress"]["generation"].as_u64().unwrap(),
        ));
    }
    found.sort();
    found
}

/// A small deterministic generator of kill points (no draw of the tool's own).
fn kill_points(n: usize, max_ms: u64) -> Vec<u64> {
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % max_ms
        })
        .collect()
}

#[test]
fn killed_at_random_points_a_resumed_run_writes_the_bytes_of_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("kills.toml");
    std::fs::write(&file, EXPERIMENT).unwrap();
    let file = file.display().to_string();
    let reference = tmp.path().join("reference");
    let clock = Instant::now();
    ok(&pgpe(&run_args(&file, reference.to_str().unwrap(), &[])));
    let full_ms = clock.elapsed().as_millis() as u64;
    let want = outputs(&reference);
    assert!(
        !want
            .keys()
            .any(|k| k.to_string_lossy().contains("checkpoint-")),
        "finished runs leave no checkpoint: {:?}",
        want.keys().collect::<Vec<_>>()
    );

    let mut inside = 0;
    for (i, ms) in kill_points(5, full_ms.max(20)).into_iter().enumerate() {
        let dir = tmp.path().join(format!("killed{i}"));
        let out = dir.to_str().unwrap();
        let mut child = spawn(&file, out);
        std::thread::sleep(Duration::from_millis(ms));
        child.kill().unwrap(); // SIGKILL: no chance to clean up
        child.wait().unwrap();
        let held = checkpoints(&dir);
        let logged = std::fs::read_to_string(dir.join("log.jsonl"))
            .unwrap_or_default()
            .lines()
            .count();
        // a kill before the store exists leaves nothing to resume: start afresh then
        let resume = dir.join("runs/experiment.json").is_file();
        let start = if resume { "--resume" } else { "--force" };
        // the first part ran on every core; every other resume on one thread
        let threads = if i % 2 == 0 { "1" } else { "2" };
        ok(&pgpe(&run_args(&file, out, &[start, "--threads", threads])));
        let got = outputs(&dir);
        let differ: Vec<_> = want
            .keys()
            .chain(got.keys())
            .filter(|k| want.get(*k) != got.get(*k))
            .collect();
        assert!(differ.is_empty(), "kill after {ms} ms: {differ:?} differ");
        // a checkpointed run went on from its checkpoint: its first log line after the
        // resume is the checkpoint's generation, not generation 0
        let log = std::fs::read_to_string(dir.join("log.jsonl")).unwrap();
        let after: Vec<serde_json::Value> = log
            .lines()
            .skip(logged)
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        for &(arm, run, generation) in &held {
            let label = ["PGPE (SyS)", "PGPE ClipUp f32", "ES"][arm];
            let first = after
                .iter()
                .find(|v| v["arm"] == label && v["run"] == run as u64)
                .map(|v| v["generation"].as_u64().unwrap());
            if let Some(first) = first {
                assert_eq!(first, generation, "arm {arm} run {run} after {ms} ms");
                inside += 1;
            }
        }
    }
    // at least one kill caught a run between two checkpoints
    assert!(inside > 0, "no kill landed inside a checkpointed run");
}

#[test]
fn an_edited_checkpoint_is_refused_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("kills.toml");
    std::fs::write(&file, EXPERIMENT.replace("runs = 2", "runs = 1")).unwrap();
    let file = file.display().to_string();
    let dir = tmp.path().join("edited");
    let out = dir.to_str().unwrap();
    // play until a checkpoint exists, then stop the process
    let mut child = spawn(&file, out);
    let clock = Instant::now();
    while checkpoints(&dir).is_empty() && clock.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let (arm, run, _) = checkpoints(&dir)[0];
    let status = ok(&pgpe(&["status", out]));
    assert!(status.contains("more checkpointed"), "{status}");
    let path = dir.join(format!("runs/checkpoint-a{arm}-r{run}.json"));
    let text = std::fs::read_to_string(&path).unwrap();
    // one digit of the state changed, still valid JSON
    let at = text.find("\"generation\":").unwrap() + "\"generation\":".len();
    let digit = text.as_bytes()[at];
    let other = if digit == b'1' { "2" } else { "1" };
    let edited = format!("{}{}{}", &text[..at], other, &text[at + 1..]);
    std::fs::write(&path, edited).unwrap();
    let o = pgpe(&run_args(&file, out, &["--resume"]));
    assert_bad(&o, "checksum");
    assert!(stderr(&o).contains(&format!("checkpoint-a{arm}-r{run}.json")));
    // forgetting --resume keeps the checkpoints
    std::fs::write(&path, text).unwrap();
    let o = pgpe(&run_args(&file, out, &[]));
    assert_bad(&o, "checkpoints");
    assert!(path.is_file());
}

#[test]
fn a_write_that_fails_stops_with_one_line_naming_the_file_and_keeps_the_runs() {
    let tmp = tempfile::tempdir().unwrap();
    // a full disk under the log: the runs and outputs are written, the log is named
    let dir = tmp.path().join("full");
    let o = run_smoke(&dir, &["--log", "/dev/full"]);
    assert_bad(&o, "/dev/full");
    assert!(stderr(&o).contains("No space left"), "{}", stderr(&o));
    assert_eq!(pgpe::output::saved_runs(&dir).unwrap(), 6);
    // a checkpoint that cannot be written (a folder in its place): that run stops, the
    // others finish and are kept, and the error names the file
    let file = tmp.path().join("kills.toml");
    let short = EXPERIMENT
        .replace("episodes = 3000", "episodes = 200")
        .replace("checkpoint_every = 5", "checkpoint_every = 1");
    std::fs::write(&file, short).unwrap();
    let file = file.display().to_string();
    let dir = tmp.path().join("blocked");
    std::fs::create_dir_all(dir.join("runs/checkpoint-a1-r0.json")).unwrap();
    let o = pgpe(&run_args(&file, dir.to_str().unwrap(), &[]));
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("checkpoint-a1-r0.json"), "{err}");
    assert_eq!(pgpe::output::saved_runs(&dir).unwrap(), 5);
}
