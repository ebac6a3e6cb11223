//! End to end: run a small experiment (2 arms × 3 runs × 100 episodes on the quadratic
//! task) and check the five output files of `pgpe::output::write_experiment`.
//!
//! Set `PGPE_TEST_OUTPUT_DIR` to keep the files (e.g. to look at `curves.png`).

use std::path::PathBuf;

use pgpe::experiment::{ExperimentConfig, run_experiment};
use pgpe::output::{self, read_curves, write_experiment};
use pgpe::prelude::*;
use pgpe::testing::Quadratic;
use serde::Serialize;

/// The quadratic task as a serialisable environment config.
#[derive(Clone, Debug, Serialize)]
struct Sphere {
    target: Vec<f64>,
}

impl MakeEnv for Sphere {
    fn make(&self) -> pgpe::Result<Box<dyn Env>> {
        Ok(Box::new(Quadratic::new(self.target.clone())))
    }
    fn label(&self) -> String {
        format!("sphere({})", self.target.len())
    }
}

const LABELS: [&str; 2] = ["PGPE (SyS)", "PGPE, α_μ = 0.05"];

fn config() -> ExperimentConfig<Sphere> {
    let paper = StrategyConfig::default();
    let slow = StrategyConfig::Pgpe(PgpeConfig {
        learning_rate: 0.05,
        ..PgpeConfig::default()
    });
    ExperimentConfig {
        name: "sphere, 2 arms".into(),
        runs: 3,
        seed: 2010,
        episodes: 100,
        record_every: 10,
        window: 10,
        init: ParamInit::default(),
        env: Sphere {
            target: vec![0.5, -1.0],
        },
        policy: PolicySpec::default(),
        arms: LABELS
            .iter()
            .zip([paper, slow])
            .map(|(label, strategy)| Arm {
                label: label.to_string(),
                strategy,
            })
            .collect(),
        log: None,
        checkpoint_every: None,
        eval_every: None,
        eval_episodes: None,
    }
}

#[test]
fn writes_all_five_files() {
    let cfg = config();
    let result = run_experiment(&cfg, &()).expect("experiment runs");
    assert_eq!(result.runs.len(), 6);

    let tmp = tempfile::tempdir().unwrap();
    let dir = match std::env::var_os("PGPE_TEST_OUTPUT_DIR") {
        Some(d) => PathBuf::from(d),
        None => tmp.path().join("results").join("sphere"),
    };
    write_experiment(&dir, &cfg, &result, None).unwrap();

    let mut names = vec![output::CURVES_CSV, output::RUNS_CSV, output::SUMMARY_JSON];
    if cfg!(feature = "plot") {
        names.extend([output::CURVES_SVG, output::CURVES_PNG]);
    }
    for name in names {
        let meta = std::fs::metadata(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(meta.len() > 0, "{name} is empty");
    }

    // curves.csv reads back bit for bit.
    let curves = read_curves(&dir.join(output::CURVES_CSV)).unwrap();
    assert_eq!(curves, result.curves);
    assert_eq!(curves.len(), 2);
    assert!(curves.iter().all(|c| c.runs == 3 && c.episodes.len() == 10));

    // runs.csv: header + 2 arms × 3 runs × 10 grid points; the comma label is quoted.
    let runs = std::fs::read_to_string(dir.join(output::RUNS_CSV)).unwrap();
    let lines: Vec<&str> = runs.lines().collect();
    assert_eq!(lines[0], "arm,run,seed,episode,value");
    assert_eq!(lines.len(), 1 + 2 * 3 * 10);
    assert!(lines[1].starts_with(&format!("PGPE (SyS),0,{},10,", cfg.run_seed(0))));
    assert!(lines[31].starts_with("\"PGPE, α_μ = 0.05\",0,"));

    // summary.json
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(output::SUMMARY_JSON)).unwrap())
            .unwrap();
    assert_eq!(summary["name"], "sphere, 2 arms");
    assert_eq!(summary["seed"], 2010);
    assert_eq!(
        summary["config"]["env"]["target"],
        serde_json::json!([0.5, -1.0])
    );
    let seeds: Vec<u64> = (0..3).map(|r| cfg.run_seed(r)).collect();
    assert_eq!(summary["run_seeds"], serde_json::json!(seeds));
    assert_eq!(summary["error"], serde_json::Value::Null);
    for (arm, label) in summary["arms"].as_array().unwrap().iter().zip(LABELS) {
        assert_eq!(arm["label"], label);
        assert_eq!(arm["runs"], 3);
        assert!(arm["final_mean"].is_f64() && arm["best_return"].is_f64());
    }

    #[cfg(feature = "plot")]
    check_figures(&dir);
}

#[test]
fn failure_is_recorded_and_existing_files_survive() {
    let cfg = config();
    let result = run_experiment(&cfg, &()).expect("experiment runs");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("config.toml"), "name = \"kept\"\n").unwrap();
    let failure = Error::invalid("arms[1].strategy.samples", "must be at least 1");
    write_experiment(dir, &cfg, &result, Some(&failure)).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["error"], failure.to_string());
    assert_eq!(
        std::fs::read_to_string(dir.join("config.toml")).unwrap(),
        "name = \"kept\"\n"
    );
}

/// `curves.png` is a real PNG of the expected size; `curves.svg` has the labels, the axis
/// descriptions and the title as text.
#[cfg(feature = "plot")]
fn check_figures(dir: &std::path::Path) {
    // curves.png: a real PNG of the expected size.
    let png = std::fs::read(dir.join(output::CURVES_PNG)).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(
        png.len() > 10_000,
        "suspiciously small PNG: {} bytes",
        png.len()
    );
    assert_eq!(&png[12..16], b"IHDR");
    let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(png[20..24].try_into().unwrap());
    assert_eq!((width, height), (900, 560));
    // The chunks chain from the signature to IEND at the very end, with some image data.
    let (mut at, mut idat) = (8, 0);
    loop {
        let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
        let kind = &png[at + 4..at + 8];
        if kind == b"IDAT" {
            idat += len;
        }
        at += 12 + len;
        if kind == b"IEND" {
            break;
        }
    }
    assert_eq!(at, png.len(), "bytes after IEND");
    assert!(idat > 10_000, "little image data: {idat} bytes");

    // curves.svg: labels, axis descriptions and title as text.
    let svg = std::fs::read_to_string(dir.join(output::CURVES_SVG)).unwrap();
    assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"));
    for text in
        LABELS
            .iter()
            .copied()
            .chain([output::X_LABEL, output::DEFAULT_Y_LABEL, "sphere, 2 arms"])
    {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
}
