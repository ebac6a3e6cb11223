//! Writing to stdout: a full stdout ends the command with a one-line error (exit 2), a
//! closed pipe ends it quietly; never a panic.

use std::process::{Command, Stdio};

mod common;

use common::*;

#[cfg(target_os = "linux")]
#[test]
fn a_full_stdout_is_a_one_line_error() {
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let tmp = tempfile::tempdir().unwrap();
    let saved = tmp.path().join("c.json");
    let saved = saved.to_str().unwrap();
    ok(&pgpe(&[
        "train",
        "--episodes",
        "40",
        "--quiet",
        "--save",
        saved,
    ]));
    let commands: [&[&str]; 4] = [
        &["list"],
        &["train", "--episodes", "40", "--quiet"],
        &["train", "--episodes", "40", "--quiet", "--json"],
        &["eval", saved, "--episodes", "3", "--quiet"],
    ];
    for args in commands {
        let o = Command::new(env!("CARGO_BIN_EXE_pgpe"))
            .args(args)
            .current_dir(repo_root())
            .stdout(full())
            .output()
            .unwrap();
        assert_bad(&o, "stdout: ");
    }
}

#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_command_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pgpe"))
        .arg("list")
        .current_dir(repo_root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert_ne!(o.status.code(), Some(101), "{err}");
}
