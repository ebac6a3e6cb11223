//! `pgpe compare DIR`: the arms of a finished experiment paired by run, from runs.csv,
//! agreeing with summary.json's `paired`, with one-line errors for bad arguments.

mod common;

use common::*;

/// The cells of the table row that starts with `label` after the header naming `reference`.
fn row(out: &str, reference: &str, label: &str) -> Vec<String> {
    let header = format!("{reference} against each arm, run by run (same seeds) at ");
    out.lines()
        .skip_while(|l| !l.starts_with(&header))
        .find(|l| l.starts_with(label))
        .unwrap_or_else(|| panic!("no row {label} under {reference} in {out}"))[label.len()..]
        .split_whitespace()
        .map(str::to_string)
        .collect()
}

#[test]
fn compare_reads_runs_csv_and_agrees_with_the_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    // the old folders keep no runs/: runs.csv is enough
    std::fs::remove_dir_all(dir.join("runs")).unwrap();
    let d = dir.to_str().unwrap();
    let out = ok(&pgpe(&["compare", d]));
    assert!(out.contains("runs.csv: 2 arms, runs 3/3\n"), "{out}");
    assert!(out.contains("at episode 200:\n"), "{out}");
    let cells = row(&out, "PGPE (SyS)", "PGPE (no SyS)");
    let summary = json(&dir.join("summary.json"));
    let paired = &summary["paired"][0];
    for (cell, key) in cells.iter().zip(["pairs", "ahead", "behind"]) {
        assert_eq!(cell, &paired[key].to_string(), "{key}: {out}");
    }
    let diff: f64 = cells[3].parse().unwrap();
    let want = paired["mean_difference"].as_f64().unwrap();
    assert!((diff - want).abs() <= 5e-4, "{diff} vs {want}");
    let p: f64 = cells[4].parse().unwrap();
    assert!(
        (p - paired["p_value"].as_f64().unwrap()).abs() <= 5e-4,
        "{out}"
    );

    // the other arm as the reference: the same pairs the other way round
    let out = ok(&pgpe(&["compare", d, "--reference", "PGPE (no SyS)"]));
    let back = row(&out, "PGPE (no SyS)", "PGPE (SyS)");
    assert_eq!((&back[1], &back[2]), (&cells[2], &cells[1]), "{out}");
    assert_eq!(back[4], cells[4]);
    // an earlier point: the first grid point at or after episode 55 is 60
    let out = ok(&pgpe(&["compare", d, "--at", "55"]));
    assert!(out.contains("at episode 60:\n"), "{out}");
}

#[test]
fn bad_compare_arguments_fail_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    let d = dir.to_str().unwrap();
    assert_bad(
        &pgpe(&["compare", d, "--reference", "ES"]),
        "--reference: no arm \"ES\"",
    );
    assert_bad(
        &pgpe(&["compare", d, "--at", "201"]),
        "--at: no grid point at or after episode 201",
    );
    let empty = tmp.path().join("empty");
    assert_bad(&pgpe(&["compare", empty.to_str().unwrap()]), "runs.csv");
}
