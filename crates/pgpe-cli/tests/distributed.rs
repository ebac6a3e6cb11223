//! Distributed runs against a real `nats-server` on loopback: `pgpe run --nats` with
//! workers writes the bytes of the local run — with two workers, with one of them killed
//! (SIGKILL) while it plays, with the coordinator killed and resumed, with the server
//! stopped for a few seconds, and with every reply delivered twice; wrong credentials,
//! a bad URL and an unreachable server are one-line errors with exit code 2, without a
//! hang.
//!
//! Each test starts its own server (token auth, a free port on 127.0.0.1, its store in a
//! temporary folder) and stops it and every process it started when it ends, also when
//! it fails. Without `nats-server` on the PATH the tests say so and pass, unless
//! `PGPE_REQUIRE_NATS` is set (CI installs the server and sets it).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::nats::*;
use common::*;

/// A few seconds of work in every search space: a matrix PGPE, a streamed f32 PGPE
/// (tasks carry a range of a stored population), REINFORCE (action noise and scores).
const EXPERIMENT: &str = r#"
name = "dist"
runs = 2
seed = 5
episodes = 1200
record_every = 100
window = 50
checkpoint_every = 5
env = { kind = "cartpole" }
policy = { kind = "linear", bias = false }

[[arms]]
label = "PGPE (SyS)"
strategy = { kind = "pgpe", samples = 4 }

[[arms]]
label = "PGPE f32 streamed"
strategy = { kind = "pgpe", samples = 6, numbers = "f32", noise = "counter" }

[[arms]]
label = "REINFORCE"
strategy = { kind = "reinforce" }
"#;

/// `pgpe run FILE --out OUT --quiet` with `extra` flags.
fn run_cmd(file: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_pgpe"));
    cmd.arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("--quiet");
    cmd.args(extra);
    cmd
}

/// The experiment file and the local run's outputs (curves.csv, runs.csv).
fn local(dir: &Path) -> (PathBuf, [Vec<u8>; 2]) {
    let file = dir.join("dist.toml");
    std::fs::write(&file, EXPERIMENT).unwrap();
    let out = dir.join("local");
    let o = run_cmd(&file, &out, &[]).output().unwrap();
    ok(&o);
    (file, outputs(&out))
}

fn outputs(out: &Path) -> [Vec<u8>; 2] {
    let read = |name: &str| std::fs::read(out.join(name)).unwrap();
    [read("curves.csv"), read("runs.csv")]
}

fn assert_same(out: &Path, want: &[Vec<u8>; 2]) {
    let got = outputs(out);
    assert!(got[0] == want[0], "curves.csv differs from the local run's");
    assert!(got[1] == want[1], "runs.csv differs from the local run's");
}

#[test]
fn two_workers_write_the_local_runs_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let Some(server) = Server::start(dir.path()) else {
        return;
    };
    let (file, want) = local(dir.path());
    let _w = [
        worker(&server, dir.path(), "w1"),
        worker(&server, dir.path(), "w2"),
    ];
    let out = dir.path().join("dist");
    let o = run_cmd(&file, &out, &["--nats", &server.url()])
        .output()
        .unwrap();
    ok(&o);
    assert_same(&out, &want);
    // both workers reached the server (which of them played what is not visible)
    for name in ["w1", "w2"] {
        let log = std::fs::read_to_string(dir.path().join(format!("{name}.log"))).unwrap();
        assert!(log.contains("connected"), "{name}: {log}");
    }
}

#[test]
fn a_worker_killed_while_it_plays_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let Some(server) = Server::start(dir.path()) else {
        return;
    };
    let (file, want) = local(dir.path());
    let mut doomed = worker(&server, dir.path(), "doomed");
    let _w = worker(&server, dir.path(), "survivor");
    let out = dir.path().join("dist");
    let coordinator = run_cmd(&file, &out, &["--nats", &server.url(), "--ack-wait", "1s"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut coordinator = Killed(coordinator);
    // kill it once the run is well under way: a worker always holds a task then
    std::thread::sleep(Duration::from_millis(800));
    assert!(
        coordinator.0.try_wait().unwrap().is_none(),
        "the run ended too soon to test"
    );
    doomed.0.kill().unwrap();
    doomed.0.wait().unwrap();
    let status = coordinator.0.wait().unwrap();
    assert!(status.success());
    assert_same(&out, &want);
}

#[test]
fn a_killed_coordinator_resumed_writes_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let Some(server) = Server::start(dir.path()) else {
        return;
    };
    let (file, want) = local(dir.path());
    let _w = [
        worker(&server, dir.path(), "w1"),
        worker(&server, dir.path(), "w2"),
    ];
    let out = dir.path().join("dist");
    let url = server.url();
    let mut first = Killed(
        run_cmd(&file, &out, &["--nats", &url])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    // wait for a checkpoint, then kill the coordinator
    let start = Instant::now();
    while !has_checkpoint(&out) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no checkpoint was written"
        );
        assert!(
            first.0.try_wait().unwrap().is_none(),
            "the run ended before a checkpoint"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    first.0.kill().unwrap();
    first.0.wait().unwrap();
    let o = run_cmd(&file, &out, &["--nats", &url, "--resume"])
        .output()
        .unwrap();
    ok(&o);
    assert_same(&out, &want);
}

fn has_checkpoint(out: &Path) -> bool {
    std::fs::read_dir(out.join("runs")).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with("checkpoint-"))
    })
}

#[test]
fn the_server_away_for_seconds_delays_the_run_and_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let Some(mut server) = Server::start(dir.path()) else {
        return;
    };
    let (file, want) = local(dir.path());
    let _w = [
        worker(&server, dir.path(), "w1"),
        worker(&server, dir.path(), "w2"),
    ];
    let out = dir.path().join("dist");
    let mut coordinator = Killed(
        run_cmd(&file, &out, &["--nats", &server.url()])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(800));
    assert!(
        coordinator.0.try_wait().unwrap().is_none(),
        "the run ended too soon to test"
    );
    server.stop();
    std::thread::sleep(Duration::from_secs(3));
    server.restart();
    let status = coordinator.0.wait().unwrap();
    assert!(status.success());
    assert_same(&out, &want);
}

#[test]
fn wrong_credentials_are_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let Some(server) = Server::start(dir.path()) else {
        return;
    };
    let url = format!("nats://wrong@127.0.0.1:{}", server.port);
    let o = pgpe(&["worker", "--nats", &url]);
    assert_bad(&o, "refused the credentials");
    assert!(
        !stderr(&o).contains("wrong@"),
        "the token is printed: {}",
        stderr(&o)
    );
    let o = pgpe(&["run", &smoke(), "--out", "/nonexistent", "--nats", &url]);
    assert_bad(&o, "refused the credentials");
}

#[test]
fn a_bad_url_or_an_unreachable_server_is_an_error_not_a_hang() {
    let o = pgpe(&["worker", "--nats", "http://127.0.0.1:4222"]);
    assert_bad(&o, "--nats");
    let unreachable = format!("nats://127.0.0.1:{}", free_port());
    let start = Instant::now();
    let o = pgpe(&["worker", "--nats", &unreachable]);
    assert_bad(&o, "cannot connect");
    assert!(
        start.elapsed() < Duration::from_secs(15),
        "{:?}",
        start.elapsed()
    );
    let o = pgpe(&["train", "--episodes", "10", "--nats", &unreachable]);
    assert_bad(&o, "--nats");
}

/// `pgpe train --nats` gives the bytes of `pgpe train --save`.
#[test]
fn a_distributed_train_saves_the_local_controller() {
    let dir = tempfile::tempdir().unwrap();
    let Some(server) = Server::start(dir.path()) else {
        return;
    };
    let _w = worker(&server, dir.path(), "w1");
    let save = |name: &str, extra: &[&str]| -> Output {
        let path = dir.path().join(name);
        let mut args = vec!["train", "--episodes", "300", "--quiet", "--save"];
        let path = path.to_string_lossy().into_owned();
        args.push(&path);
        args.extend_from_slice(extra);
        pgpe(&args)
    };
    ok(&save("local.json", &[]));
    let url = server.url();
    ok(&save("dist.json", &["--nats", &url]));
    let read = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
    assert!(read("local.json") == read("dist.json"));
}

/// Every reply arrives twice (as after a worker's publish that is retried, or a task
/// played again after a redelivery), and once more as a reply to the generation before,
/// with garbage (NaN returns): the coordinator fills each task once and ignores the
/// stale copies, so the bytes are those of the local run. (A copy is not always stored
/// after the reply it copies: JetStream may store a message published on seeing another
/// before that other, so the duplicates carry the reply's own values, as real ones do.)
#[test]
fn duplicate_and_late_replies_are_ignored() {
    use futures_util::StreamExt;
    use pgpe_dist::wire::{Reply, decode, encode};

    let dir = tempfile::tempdir().unwrap();
    let Some(server) = Server::start(dir.path()) else {
        return;
    };
    let (file, want) = local(dir.path());
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let url = format!("nats://127.0.0.1:{}", server.port);
    let copies = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let counted = copies.clone();
    let (client, mut replies) = runtime.block_on(async move {
        let client = async_nats::ConnectOptions::new()
            .token(TOKEN.into())
            .connect(url)
            .await
            .unwrap();
        let replies = client.subscribe("pgpe.replies.>").await.unwrap();
        (client, replies)
    });
    let echo = runtime.spawn(async move {
        while let Some(m) = replies.next().await {
            let Ok((reply, values)) = decode::<Reply>(&m.payload) else {
                continue;
            };
            if m.headers.is_some() {
                continue; // one of ours
            }
            let mut late = reply.clone();
            late.id.call = late.id.call.saturating_sub(1);
            let garbage = vec![f64::NAN; values.len()];
            for frame in [m.payload.to_vec(), encode(&late, &garbage)] {
                let mut mark = async_nats::HeaderMap::new();
                mark.insert("echo", "1");
                client
                    .publish_with_headers(m.subject.clone(), mark, frame.into())
                    .await
                    .unwrap();
            }
            client.flush().await.unwrap();
            counted.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
    });
    let _w = [
        worker(&server, dir.path(), "w1"),
        worker(&server, dir.path(), "w2"),
    ];
    let out = dir.path().join("dist");
    let o = run_cmd(&file, &out, &["--nats", &server.url()])
        .output()
        .unwrap();
    ok(&o);
    echo.abort();
    assert!(
        copies.load(std::sync::atomic::Ordering::Relaxed) > 100,
        "the echo saw no replies"
    );
    assert_same(&out, &want);
}
