//! `pgpe bbob`: bad flags give one line naming the flag (exit 2) with or without COCO;
//! without the cargo feature `bbob` the command says how to build it; with it, a smoke
//! run writes the summary, the pictures and COCO's data, the same bytes for any
//! `--threads`.

mod common;

use common::{assert_bad, pgpe};

#[test]
fn bad_flags_name_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let out = out.to_str().unwrap();
    for (args, flag) in [
        (vec!["--functions", "25"], "--functions"),
        (vec!["--functions", "0-2"], "--functions"),
        (vec!["--functions", "x"], "--functions"),
        (vec!["--dims", "4"], "--dims"),
        (vec!["--instances", "0"], "--instances"),
        (vec!["--budget", "0"], "--budget"),
        (vec!["--budget=-3"], "--budget"),
        (vec!["--strategy", "nope"], "--strategy"),
        (vec!["--threads", "0"], "--threads"),
        (vec!["--suite", "bbob-noisy"], "--suite"),
        (vec!["--arms", "/nonexistent/arms.toml"], "--arms"),
    ] {
        let mut all = vec!["bbob", "--out", out];
        all.extend(args);
        assert_bad(&pgpe(&all), flag);
    }
    assert!(
        !dir.path().join("o").exists(),
        "nothing written on a bad flag"
    );
}

#[cfg(not(feature = "bbob"))]
#[test]
fn without_coco_it_says_how_to_build_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = pgpe(&[
        "bbob",
        "--functions",
        "1",
        "--dims",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_bad(&o, "--features bbob");
}

#[cfg(feature = "bbob")]
#[test]
fn smoke_run_is_the_same_for_any_thread_count() {
    use std::path::Path;

    fn files(root: &Path) -> Vec<(String, Vec<u8>)> {
        let mut out = Vec::new();
        let mut stack = vec![root.to_path_buf()];
        while let Some(dir) = stack.pop() {
            for e in std::fs::read_dir(&dir).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    let rel = p.strip_prefix(root).unwrap().display().to_string();
                    out.push((rel, std::fs::read(&p).unwrap()));
                }
            }
        }
        out.sort();
        out
    }

    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, threads: &str| {
        let out = dir.path().join(name);
        let o = pgpe(&[
            "bbob",
            "--functions",
            "1,8",
            "--dims",
            "2",
            "--instances",
            "1-3",
            "--budget",
            "30",
            "--strategy",
            "snes,pgpe,es",
            "--restarts",
            "2",
            "--ipop",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        let text = common::ok(&o);
        assert!(text.contains("6 jobs"), "{text}");
        files(&out)
    };
    let one = run("t1", "1");
    let three = run("t3", "3");
    let names: Vec<&str> = one.iter().map(|(n, _)| n.as_str()).collect();
    for f in [
        "summary.json",
        "summary.md",
        "ecdf_d02_all.png",
        "ecdf_d02_separable.svg",
        "jobs/es/f08_d02.json",
    ] {
        assert!(names.contains(&f), "{f} missing: {names:?}");
    }
    assert!(
        names
            .iter()
            .any(|n| n.starts_with("exdata/pgpe/f08_d02/") && n.ends_with(".info"))
    );
    assert_eq!(one.len(), three.len());
    for ((a, x), (b, y)) in one.iter().zip(&three) {
        assert_eq!(a, b);
        assert!(x == y, "{a} differs between 1 and 3 threads");
    }
    // a second run into the same folder is refused (COCO would write beside it)
    let o = pgpe(&[
        "bbob",
        "--functions",
        "1",
        "--dims",
        "2",
        "--out",
        dir.path().join("t1").to_str().unwrap(),
    ]);
    assert_bad(&o, "--out");
}
