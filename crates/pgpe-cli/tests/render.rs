//! `pgpe train --save` → `pgpe render`, the environment's default controller, and the
//! best controller per arm that `pgpe run` keeps.

use std::path::PathBuf;
mod common;

use common::*;

#[test]
fn train_save_then_render() {
    let tmp = tempfile::tempdir().unwrap();
    let saved = tmp.path().join("ship.json");
    let out = ok(&pgpe(&[
        "train",
        "--env",
        "ship",
        "--episodes",
        "40",
        "--set",
        "env.max_steps=30",
        "--save",
        saved.to_str().unwrap(),
        "--quiet",
    ]));
    assert!(out.contains("on ship"), "{out}");
    let v = json(&saved);
    assert_eq!(v["env"]["kind"], "ship");
    // The ship's own controller: linear 3 → 2 with bias and tanh (P = 8).
    assert_eq!(v["policy"]["kind"], "linear");
    assert_eq!(v["policy"]["bias"], true);
    assert_eq!(v["policy"]["output"], "tanh");
    assert_eq!(v["center"].as_array().unwrap().len(), 8);
    assert_eq!(v["seed"], 2010);
    assert!(v["episodes"].as_u64().unwrap() >= 40);

    let pictures = tmp.path().join("pictures");
    let out = ok(&pgpe(&[
        "render",
        saved.to_str().unwrap(),
        "--out",
        pictures.to_str().unwrap(),
        "--seed",
        "4",
        "--frames",
        "8",
    ]));
    assert!(out.contains("30 steps from seed 4"), "{out}");
    for f in ["ship.gif", "ship_strip.png"] {
        assert!(pictures.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn flexcube_default_controller_and_policy_overrides() {
    let o = pgpe(&[
        "train",
        "--env",
        "flexcube",
        "--episodes",
        "4",
        "--set",
        "env.max_steps=20",
        "--set",
        "policy.hidden=3",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&ok(&o)).unwrap();
    // Jordan (the default kind for FlexCube) with 3 hidden units: 3·32 + 3 + 12·3 + 12.
    assert_eq!(v["config"]["policy"]["kind"], "jordan");
    assert_eq!(v["center"].as_array().unwrap().len(), 3 * 32 + 3 + 36 + 12);
}

#[test]
fn run_keeps_the_best_controller_of_each_arm() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("ship.toml");
    std::fs::write(
        &file,
        "name = \"ship-smoke\"\nruns = 3\nepisodes = 20\nrecord_every = 10\nwindow = 10\n\
         env = { kind = \"ship\", max_steps = 20 }\n\
         policy = { kind = \"linear\", bias = true, output = \"tanh\" }\n\
         [[arms]]\nlabel = \"v1 SyS norm 2\"\nstrategy = { kind = \"pgpe\" }\n\
         [[arms]]\nlabel = \"v4 SyS rmax 2\"\n\
         strategy = { kind = \"pgpe\", normalization = \"known_max\" }\n",
    )
    .unwrap();
    let out: PathBuf = tmp.path().join("out");
    ok(&pgpe(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    for slug in ["v1-sys-norm-2", "v4-sys-rmax-2"] {
        let v = json(&out.join(format!("best_{slug}.json")));
        assert_eq!(v["env"]["kind"], "ship");
        assert_eq!(v["center"].as_array().unwrap().len(), 8);
        assert!(v["run"].as_u64().unwrap() < 3);
        assert!(v["final_mean"].is_f64());
    }
    assert!(runs.contains("v1 SyS norm 2"));
    let o = pgpe(&[
        "render",
        out.join("best_v1-sys-norm-2.json").to_str().unwrap(),
        "--out",
        tmp.path().join("pic").to_str().unwrap(),
    ]);
    ok(&o);
}

#[test]
fn render_errors_are_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.json");
    std::fs::write(&bad, "{\"env\": {\"kind\": \"ship\"}}").unwrap();
    let o = pgpe(&["render", bad.to_str().unwrap(), "--out", "/tmp/unused"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.json") && err.trim_end().lines().count() == 1,
        "{err}"
    );
}
