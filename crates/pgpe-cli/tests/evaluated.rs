//! Noise-free evaluation through the binary: the smoke experiment with `eval_every`
//! writes the evaluated curves beside the sampled ones (which keep their bytes), `pgpe
//! compare --curve evaluated` pairs them, and `pgpe plot --x updates` draws both per
//! strategy update.

mod common;

use std::path::Path;

use common::*;

/// The smoke experiment with the centre evaluated every 50 episodes on 4 starts.
fn evaluated_smoke(dir: &Path) -> String {
    let text = std::fs::read_to_string(smoke()).unwrap();
    let text = text.replace(
        "window = 20\n",
        "window = 20\neval_every = 50\neval_episodes = 4\n",
    );
    let path = dir.join("evaluated.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// The rows of a CSV text whose `curve` column (field `at`) is `kind`, without it.
fn rows_of(text: &str, at: usize, kind: &str) -> Vec<String> {
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let mut fields: Vec<&str> = l.split(',').collect();
            (fields[at] == kind).then(|| {
                fields.remove(at);
                fields.join(",")
            })
        })
        .collect()
}

#[test]
fn evaluated_curves_ride_beside_the_sampled_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let (plain, with) = (tmp.path().join("plain"), tmp.path().join("with"));
    ok(&run_smoke(&plain, &[]));
    let file = evaluated_smoke(tmp.path());
    let printed = ok(&pgpe(&["run", &file, "--out", with.to_str().unwrap()]));
    assert!(
        printed.contains("evaluated: the centre on 4 held-out starts"),
        "{printed}"
    );
    let read = |dir: &Path, name: &str| std::fs::read_to_string(dir.join(name)).unwrap();

    // the sampled curves are the very bytes of the run without evaluation
    let curves = read(&with, "curves.csv");
    assert!(curves.starts_with("arm,curve,episode,mean,std,runs\n"));
    let old: Vec<String> = read(&plain, "curves.csv")
        .lines()
        .skip(1)
        .map(String::from)
        .collect();
    assert_eq!(rows_of(&curves, 1, "sampled"), old);
    // 2 arms × points 0, 50, 100, 150, 200
    let evaluated = rows_of(&curves, 1, "evaluated");
    assert_eq!(evaluated.len(), 2 * 5);
    assert!(evaluated[0].starts_with("PGPE (SyS),0,"), "{evaluated:?}");
    let runs = read(&with, "runs.csv");
    let old: Vec<String> = read(&plain, "runs.csv")
        .lines()
        .skip(1)
        .map(String::from)
        .collect();
    assert_eq!(rows_of(&runs, 3, "sampled"), old);
    assert_eq!(rows_of(&runs, 3, "evaluated").len(), 2 * 3 * 5);
    for f in ["evaluated.svg", "evaluated.png"] {
        assert!(with.join(f).is_file(), "{f}");
        assert!(!plain.join(f).exists(), "{f}");
    }
    let summary = json(&with.join("summary.json"));
    assert!(summary["arms"][0]["evaluated"]["final_mean"].is_f64());
    let paired = &summary["paired_evaluated"][0];
    assert_eq!(paired["pairs"], 3);
    assert!(
        json(&plain.join("summary.json"))
            .get("paired_evaluated")
            .is_none()
    );

    // compare pairs the evaluated values as summary.json does
    let d = with.to_str().unwrap();
    let out = ok(&pgpe(&["compare", d, "--curve", "evaluated"]));
    assert!(out.contains("at episode 200, evaluated:\n"), "{out}");
    let cells: Vec<&str> = out
        .lines()
        .find(|l| l.starts_with("PGPE (no SyS)"))
        .unwrap()["PGPE (no SyS)".len()..]
        .split_whitespace()
        .collect();
    assert_eq!(cells[1], paired["ahead"].to_string(), "{out}");
    let out = ok(&pgpe(&["compare", d, "--curve", "evaluated", "--at", "1"]));
    assert!(out.contains("at episode 50, evaluated:\n"), "{out}");
    let o = pgpe(&["compare", plain.to_str().unwrap(), "--curve", "evaluated"]);
    assert_bad(&o, "has no evaluated curves");

    // per update: SyS spends a pair per update, so its axis ends at 100, no SyS at 200
    let before = std::fs::read(with.join("evaluated.svg")).unwrap();
    ok(&pgpe(&["plot", d, "--x", "updates"]));
    for f in [
        "curves_updates.svg",
        "curves_updates.png",
        "evaluated_updates.svg",
    ] {
        assert!(with.join(f).is_file(), "{f}");
    }
    assert!(read(&with, "curves_updates.svg").contains("strategy updates"));
    // per episode the figures are redrawn as they were, and the folder stays complete
    ok(&pgpe(&["plot", d]));
    assert_eq!(std::fs::read(with.join("evaluated.svg")).unwrap(), before);
    let status = ok(&pgpe(&["status", d]));
    assert!(status.contains("finished"), "{status}");
    let o = pgpe(&["plot", d, "--x", "generations"]);
    assert!(!o.status.success());
}

#[test]
fn train_reports_the_evaluated_centre_only_when_asked() {
    let train = |extra: &[&str]| {
        let mut args = vec!["train", "--env", "cartpole", "--episodes", "100", "--json"];
        args.extend(extra);
        let v: serde_json::Value = serde_json::from_str(&ok(&pgpe(&args))).unwrap();
        v
    };
    let plain = train(&[]);
    assert!(plain.get("evaluated_final").is_none());
    let with = train(&["--set", "eval_every=50", "--set", "eval_episodes=3"]);
    assert!(with["evaluated_final"].is_f64(), "{with}");
    // the training itself is the same
    assert_eq!(with["final_mean"], plain["final_mean"]);
    assert_eq!(with["center"], plain["center"]);
    assert_eq!(with["config"]["eval_every"], 50);
    let o = pgpe(&[
        "train",
        "--env",
        "cartpole",
        "--set",
        "eval_episodes=0",
        "--set",
        "eval_every=5",
    ]);
    assert_bad(&o, "eval_episodes");
}
