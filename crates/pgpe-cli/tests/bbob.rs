//! `pgpe bbob`: bad flags give one line naming the flag (exit 2) with or without COCO;
//! without the cargo feature `bbob` the command says how to build it; with it, a smoke
//! run writes the summary, the pictures and COCO's data, the same bytes for any
//! `--threads`, and for jobs played by `pgpe worker`s through a real `nats-server` with
//! one of the workers killed on the way.

mod common;

use common::{assert_bad, pgpe};

/// Every file under `root` (relative name, bytes), in name order.
#[cfg(feature = "bbob")]
fn files(root: &std::path::Path) -> Vec<(String, Vec<u8>)> {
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

/// Asserts that two runs wrote the same files with the same bytes.
#[cfg(feature = "bbob")]
fn assert_same_files(a: &[(String, Vec<u8>)], b: &[(String, Vec<u8>)], what: &str) {
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}: not the same files");
    for ((name, x), (_, y)) in a.iter().zip(b) {
        assert!(x == y, "{name} differs: {what}");
    }
}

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
        (vec!["--nats", "http://127.0.0.1:4222"], "--nats"),
        (
            vec!["--nats", "nats://127.0.0.1:4222", "--threads", "2"],
            "--threads",
        ),
        (vec!["--ack-wait", "1s"], "--nats"),
        (
            vec!["--nats", "nats://127.0.0.1:4222", "--ack-wait", "1"],
            "--ack-wait",
        ),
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
    assert_same_files(&one, &three, "1 and 3 threads");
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

/// `pgpe bbob --nats`: the jobs played by two `pgpe worker`s, the first killed (SIGKILL)
/// while it holds a job, write the local run's bytes — COCO's files, the results, the
/// summary and the pictures; the survivor says it took the killed worker's job over.
#[cfg(feature = "bbob")]
#[test]
fn jobs_on_workers_write_the_local_bytes_with_a_worker_killed_on_the_way() {
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    use common::nats::{Killed, Server, worker};

    let dir = tempfile::tempdir().unwrap();
    let Some(server) = Server::start(dir.path()) else {
        return;
    };
    // eight jobs of about 0.2 s each (the budget of the functions not solved is spent)
    let args = |out: &std::path::Path| -> Vec<String> {
        [
            "bbob",
            "--functions",
            "8,15,20,21",
            "--dims",
            "5",
            "--instances",
            "1-2",
            "--budget",
            "20000",
            "--strategy",
            "snes,pgpe",
            "--quiet",
            "--out",
        ]
        .iter()
        .map(|a| a.to_string())
        .chain([out.display().to_string()])
        .collect()
    };
    let local = dir.path().join("local");
    let o = Command::new(env!("CARGO_BIN_EXE_pgpe"))
        .args(args(&local))
        .current_dir(dir.path())
        .output()
        .unwrap();
    common::ok(&o);
    let mut doomed = worker(&server, dir.path(), "doomed");
    let out = dir.path().join("dist");
    let coordinator = Command::new(env!("CARGO_BIN_EXE_pgpe"))
        .args(args(&out))
        .args(["--nats", &server.url(), "--ack-wait", "1s"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut coordinator = Killed(coordinator);
    // once the first job's files are in, the worker is playing the next one
    let start = Instant::now();
    while !out.join("jobs").exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no job came back"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        coordinator.0.try_wait().unwrap().is_none(),
        "the run ended too soon to test"
    );
    doomed.0.kill().unwrap();
    doomed.0.wait().unwrap();
    let _survivor = worker(&server, dir.path(), "survivor");
    let status = coordinator.0.wait().unwrap();
    assert!(status.success());
    assert_same_files(&files(&local), &files(&out), "local and on workers");
    // (a worker writes its notes once a second)
    let took_over = || {
        std::fs::read_to_string(dir.path().join("survivor.log"))
            .unwrap()
            .contains("took over a bbob job")
    };
    let start = Instant::now();
    while !took_over() && start.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(took_over(), "the survivor did not take a job over");
    // the job processes went with their workers: nothing but the server's store, the
    // logs and the two runs was left in the working folder
    let mut left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["dist", "doomed.log", "local", "nats-store", "survivor.log"]
    );
}
