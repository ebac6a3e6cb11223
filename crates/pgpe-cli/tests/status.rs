//! `pgpe status DIR` and the store's lock: the status of a stopped, running or finished
//! experiment, its partial curves, and one writer per output folder.

use std::io::Write as _;

mod common;

use common::*;

#[test]
fn status_counts_the_saved_runs_and_draws_their_curves() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    let d = dir.to_str().unwrap();
    // finished: the partial curves are the experiment's curves
    let out = ok(&pgpe(&["status", d]));
    assert!(
        out.starts_with("smoke: 6 of 6 runs saved, finished\n"),
        "{out}"
    );
    // the arms paired by run: three pairs, ahead + behind ≤ 3, a p-value in (0, 1]
    let line = out
        .lines()
        .skip_while(|l| !l.starts_with("PGPE (SyS) against each arm, run by run"))
        .nth(2)
        .unwrap_or_else(|| panic!("no paired table in {out}"));
    let cells: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(cells[..4], ["PGPE", "(no", "SyS)", "3"], "{line}");
    let (ahead, behind): (u32, u32) = (cells[4].parse().unwrap(), cells[5].parse().unwrap());
    let p: f64 = cells[7].parse().unwrap();
    assert!(ahead + behind <= 3 && p > 0.0 && p <= 1.0, "{line}");
    assert_eq!(
        std::fs::read_to_string(dir.join("partial/curves.csv")).unwrap(),
        std::fs::read_to_string(dir.join("curves.csv")).unwrap()
    );
    for f in ["curves.svg", "curves.png"] {
        assert!(
            dir.join("partial").join(f).metadata().unwrap().len() > 0,
            "{f}"
        );
    }
    // stopped after three runs, none of the second arm
    for name in ["a0-r2.json", "a1-r0.json", "a1-r1.json", "a1-r2.json"] {
        std::fs::remove_file(dir.join("runs").join(name)).unwrap();
    }
    let out = ok(&pgpe(&["status", d]));
    assert!(out.contains("2 of 6 runs saved, stopped"), "{out}");
    assert!(out.contains("--resume"), "{out}");
    assert!(
        !out.contains("against each arm"),
        "no pairs, yet a table: {out}"
    );
    let row = |label: &str| {
        out.lines()
            .find(|l| l.starts_with(label))
            .unwrap_or_else(|| panic!("no row {label} in {out}"))
            .split_whitespace()
            .rev()
            .take(4)
            .collect::<Vec<_>>()
    };
    assert_eq!(row("PGPE (no SyS)"), ["-", "-", "-", "0/3"]);
    assert_eq!(row("PGPE (SyS)")[3], "2/3");
    let csv = std::fs::read_to_string(dir.join("partial/curves.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.ends_with(",2")), "{csv}");
    let svg = std::fs::read_to_string(dir.join("partial/curves.svg")).unwrap();
    assert!(svg.contains("partial: 2 of 6 runs"), "title missing");
    assert!(svg.contains("(2 of 3 runs)"), "legend missing");
}

#[test]
fn a_folder_being_written_is_reported_and_not_written_twice() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    std::fs::remove_file(dir.join("runs/a1-r1.json")).unwrap();
    // another process, started ten minutes ago, writes the folder and holds the lock
    let mut lock = std::fs::File::options()
        .write(true)
        .open(dir.join("runs/.lock"))
        .unwrap();
    lock.lock().unwrap();
    let start = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs()
        - 600;
    lock.set_len(0).unwrap();
    writeln!(lock, "4242 {start}").unwrap();
    // it saved a run every two minutes, the last 20 s ago
    let now = std::time::SystemTime::now();
    for (k, name) in ["a0-r0", "a0-r1", "a0-r2", "a1-r0", "a1-r2"]
        .iter()
        .enumerate()
    {
        let file = std::fs::File::options()
            .write(true)
            .open(dir.join("runs").join(format!("{name}.json")))
            .unwrap();
        let ago = std::time::Duration::from_secs(500 - 120 * k as u64);
        file.set_modified(now - ago).unwrap();
    }
    let d = dir.to_str().unwrap();
    let out = ok(&pgpe(&["status", d]));
    assert!(out.contains("5 of 6 runs saved, running\n"), "{out}");
    assert!(
        out.contains(
            "last run saved 20 s ago\nprocess 4242 has saved 5 runs in 10 min; \
             about 2 min 00 s to go at the recent pace (a run every 2 min 00 s)\n"
        ),
        "{out}"
    );
    let lock_path = dir.join("runs/.lock").display().to_string();
    for extra in [&["--resume"][..], &["--force"]] {
        let o = run_smoke(&dir, extra);
        assert_bad(&o, &lock_path);
        assert!(
            stderr(&o).contains("another pgpe process"),
            "{}",
            stderr(&o)
        );
    }
    // nothing was cleared by the refused new run
    assert!(dir.join("runs/a0-r0.json").is_file());
    drop(lock);
    ok(&run_smoke(&dir, &["--resume"]));
    assert!(dir.join("runs/a1-r1.json").is_file());
}

#[test]
fn status_of_a_folder_without_runs_names_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let o = pgpe(&["status", tmp.path().to_str().unwrap()]);
    assert_bad(&o, "runs/experiment.json");
}

#[test]
fn status_says_finished_only_when_the_outputs_are_complete() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    let d = dir.to_str().unwrap();
    let first_line = || {
        ok(&pgpe(&["status", d]))
            .lines()
            .next()
            .unwrap()
            .to_string()
    };
    assert_eq!(first_line(), "smoke: 6 of 6 runs saved, finished");
    let bytes = |name: &str| std::fs::read(dir.join(name)).unwrap();
    let (runs_csv, summary) = (bytes("runs.csv"), bytes("summary.json"));
    // a runs.csv cut to 0 bytes: incomplete, and what to run
    std::fs::write(dir.join("runs.csv"), "").unwrap();
    let line = first_line();
    assert!(
        line.contains("outputs incomplete (runs.csv changed after it was written)"),
        "{line}"
    );
    assert!(line.contains(&format!("--out {d} --resume")), "{line}");
    // a missing summary.json, and no mark (a kill before the outputs were all written)
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    std::fs::remove_file(dir.join("runs/complete.json")).unwrap();
    let line = first_line();
    assert!(
        line.contains("outputs incomplete (runs/complete.json is missing)"),
        "{line}"
    );
    // --resume plays nothing and writes the outputs again, byte for byte
    let out = ok(&pgpe(&["run", &smoke(), "--out", d, "--resume"]));
    assert!(out.contains("6 of 6 runs were done before"), "{out}");
    assert_eq!(
        (bytes("runs.csv"), bytes("summary.json")),
        (runs_csv, summary)
    );
    assert_eq!(first_line(), "smoke: 6 of 6 runs saved, finished");
    // no temporary file anywhere
    for sub in ["", "runs", "partial"] {
        for entry in std::fs::read_dir(dir.join(sub)).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.contains(".tmp"), "{sub}/{name}");
        }
    }
}
