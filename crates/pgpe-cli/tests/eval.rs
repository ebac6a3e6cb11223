//! `pgpe eval FILE`: a saved controller on fresh episodes; episode 0 is the episode
//! `pgpe render` draws, the CSV does not depend on `--threads`, bad input fails in one line.

mod common;

use common::*;

/// The value after `key ` in a line of `out` that starts with `line`.
fn field(out: &str, line: &str, key: &str) -> f64 {
    let l = out
        .lines()
        .find(|l| l.starts_with(line))
        .unwrap_or_else(|| panic!("no line {line} in {out}"));
    let mut words = l.split_whitespace();
    words
        .find(|w| *w == key)
        .unwrap_or_else(|| panic!("{key}?"));
    words.next().unwrap().parse().unwrap()
}

/// The mean of the CSV rows' returns, summed in episode order as the library does.
fn mean_of(rows: &[Vec<&str>]) -> f64 {
    rows.iter()
        .map(|r| r[2].parse::<f64>().unwrap())
        .sum::<f64>()
        / rows.len() as f64
}

#[test]
fn eval_replays_what_render_draws_and_summarises_the_csv() {
    let tmp = tempfile::tempdir().unwrap();
    let saved = tmp.path().join("ship.json");
    let s = saved.to_str().unwrap();
    let train = ["train", "--env", "ship", "--episodes", "40"];
    let set = ["--set", "env.max_steps=30", "--save", s, "--quiet"];
    ok(&pgpe(&[&train[..], &set[..]].concat()));
    let pictures = tmp.path().join("pictures");
    let drawn = ok(&pgpe(&["render", s, "--out", pictures.to_str().unwrap()]));
    // "episode of 30 steps from seed 2010, return R: …"
    let after = drawn.split("return ").nth(1).unwrap();
    let drawn_return: f64 = after.split(':').next().unwrap().parse().unwrap();

    let csv = tmp.path().join("eval.csv");
    let c = csv.to_str().unwrap();
    let out = ok(&pgpe(&[
        "eval",
        s,
        "--episodes",
        "7",
        "--csv",
        c,
        "--quiet",
    ]));
    assert!(out.contains("7 episodes, seeds 2010..=2016\n"), "{out}");
    assert!(!out.contains("metrics"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(
        text.lines().next(),
        Some("episode,seed,return,steps"),
        "no episode metrics for this environment"
    );
    assert_eq!(rows.len(), 7);
    assert_eq!((rows[0][1], rows[6][1], rows[0][3]), ("2010", "2016", "30"));
    let returns: Vec<f64> = rows.iter().map(|r| r[2].parse().unwrap()).collect();
    assert!(
        (returns[0] - drawn_return).abs() <= 5e-4,
        "{} vs {drawn}",
        returns[0]
    );
    let mean = mean_of(&rows);
    assert!(
        (field(&out, "return", "mean") - mean).abs() <= 5e-5,
        "{out}"
    );
    let max = returns.iter().copied().fold(f64::MIN, f64::max);
    assert!((field(&out, "return", "max") - max).abs() <= 5e-5, "{out}");

    let again = tmp.path().join("again.csv");
    let a = again.to_str().unwrap();
    let seed = ["--seed", "2010", "--threads", "1", "--quiet"];
    ok(&pgpe(
        &[&["eval", s, "--episodes", "7", "--csv", a][..], &seed[..]].concat(),
    ));
    assert_eq!(
        std::fs::read(&again).unwrap(),
        text.as_bytes(),
        "threads change nothing"
    );

    let out = ok(&pgpe(&["eval", s, "--episodes", "7", "--json"]));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (v["seed"].as_u64(), v["episodes"].as_u64()),
        (Some(2010), Some(7))
    );
    assert_eq!(
        v["mean"].as_f64(),
        Some(mean_of(&rows)),
        "the CSV's returns, bit for bit"
    );
    assert_eq!(v["metrics"], serde_json::json!({}), "{out}");
}

#[test]
fn a_grasp_controller_reports_its_success_and_held_metrics() {
    // The best phase-1 controller of the paper-scale curriculum, which grasps and lifts.
    let saved = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../pgpe-envs/tests/data/grasp_phase1.json"
    );
    let tmp = tempfile::tempdir().unwrap();
    let csv = tmp.path().join("grasp.csv");
    let args = ["eval", saved, "--episodes", "2", "--seed", "11", "--quiet"];
    let out = ok(&pgpe(
        &[&args[..], &["--csv", csv.to_str().unwrap()]].concat(),
    ));
    assert!(out.contains("metrics  success 1.000   held 1.000"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("episode,seed,return,steps,success,held"));
    assert!(lines.all(|l| l.ends_with(",1,1")), "{text}");
    let out = ok(&pgpe(&[&args[..], &["--json"]].concat()));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        v["metrics"],
        serde_json::json!({"success": 1.0, "held": 1.0}),
        "{out}"
    );
}

#[test]
fn bad_eval_arguments_fail_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("none.json");
    let m = missing.to_str().unwrap();
    assert_bad(&pgpe(&["eval", m]), "none.json");
    let saved = tmp.path().join("cart.json");
    let s = saved.to_str().unwrap();
    ok(&pgpe(&[
        "train",
        "--episodes",
        "20",
        "--save",
        s,
        "--quiet",
    ]));
    assert_bad(
        &pgpe(&["eval", s, "--episodes", "0"]),
        "--episodes: must be at least 1",
    );
    assert_bad(&pgpe(&["eval", s, "--threads", "0"]), "--threads");
    let csv = tmp.path().join("no/such/dir/e.csv");
    assert_bad(&pgpe(&["eval", s, "--csv", csv.to_str().unwrap()]), "e.csv");
}
