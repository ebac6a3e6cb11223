//! An experiment built in code: two arms × a few runs, an observer, the output files, and
//! a two-stage run (one strategy carried from an easy task to a harder one).
//!
//! ```text
//! cargo run -p pgpe --example experiment_in_code
//! ```
//!
//! The task is `pgpe::testing::Quadratic` (one step, return −‖θ − target‖²) behind an
//! environment config of our own, `Target`: a config type only needs `MakeEnv` (to make
//! environments), `Clone` and, for the output files, `Serialize`. The output folder is a
//! fresh folder under the system's temporary directory, removed at the end.

use std::path::PathBuf;

use pgpe::observe::JsonLog;
use pgpe::prelude::*;
use pgpe::testing::Quadratic;
use serde::Serialize;

/// Our environment config: where the best action is.
#[derive(Clone, Debug, Serialize)]
struct Target {
    target: Vec<f64>,
}

impl MakeEnv for Target {
    fn make(&self) -> Result<Box<dyn Env>> {
        Ok(Box::new(Quadratic::new(self.target.clone())))
    }
    fn label(&self) -> String {
        format!("target {:?}", self.target)
    }
}

/// A fresh, empty folder under the temporary directory.
fn temp_folder(name: &str) -> PathBuf {
    let unique = format!("pgpe-example-{name}-{}", std::process::id());
    let dir = std::env::temp_dir().join(unique);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    // Two arms: the paper's PGPE, and PGPE without symmetric sampling (one sample).
    let no_sys = PgpeConfig {
        sampling: PgpeSampling::Plain,
        samples: 1,
        ..PgpeConfig::default()
    };
    let cfg = ExperimentConfig {
        name: "sphere in code".into(),
        runs: 4,
        seed: 2010, // run r of every arm derives its seeds from (2010, r)
        episodes: 600,
        record_every: 50,
        window: 20,
        init: ParamInit::Normal,
        env: Target {
            target: vec![0.5, -1.0, 0.25],
        },
        policy: PolicySpec::default(), // the action is θ (constant observation 1)
        arms: vec![
            Arm {
                label: "PGPE (SyS)".into(),
                strategy: StrategyConfig::default(),
            },
            Arm {
                label: "PGPE (no SyS)".into(),
                strategy: StrategyConfig::Pgpe(no_sys),
            },
        ],
        // `log = "FILE"` in an experiment file: `pgpe run` writes this log itself
        log: None,
        checkpoint_every: None,
        eval_every: None,
        eval_episodes: None,
    };

    // 1. Run it, with a per-generation JSON log as observer (one line per generation).
    let dir = temp_folder("experiment");
    std::fs::create_dir_all(&dir)?;
    let log_path = dir.join("generations.jsonl");
    let log = JsonLog::create(&log_path, cfg.labels())?;
    let result = run_experiment(&cfg, &log).map_err(|failure| failure.error)?;
    log.finish()?;
    let lines = std::fs::read_to_string(&log_path)?.lines().count() as u64;
    // SyS spends two episodes per generation, no SyS one: 4 runs × (300 + 600) lines.
    assert_eq!(lines, 4 * (cfg.episodes / 2 + cfg.episodes));
    println!("{lines} generations logged to {}", log_path.display());

    // 2. The output files, as `pgpe run` writes them.
    pgpe::output::write_experiment(&dir, &cfg, &result, None)?;
    for file in ["curves.csv", "runs.csv", "summary.json"] {
        assert!(dir.join(file).is_file(), "{file} missing");
    }
    for curve in &result.curves {
        let last = curve.mean.len() - 1;
        println!(
            "{:14} final mean {:8.4} ± {:.4} (½ std) over {} runs",
            curve.label,
            curve.mean[last],
            0.5 * curve.std[last],
            curve.runs
        );
        assert!(
            curve.mean[last] > -0.1,
            "{} did not reach the target",
            curve.label
        );
    }

    // 3. Two stages: every run carries one learner from the near target to a far one.
    //    A stage continues from the strategy's whole state (μ, σ, baseline, best return):
    //    a first stage run to convergence leaves σ tiny and the second hardly moves, so
    //    the first stage here is short. The second seeds its episodes on its own (Stage(1)).
    let near = Stage {
        name: "near".into(),
        train: TrainConfig {
            episodes: 100,
            ..cfg.train_config()
        },
        ..cfg.stage()
    };
    let far = Stage {
        name: "far".into(),
        env: Target {
            target: vec![2.0, 0.5, -0.5],
        },
        train: TrainConfig {
            episodes: 1000,
            ..cfg.train_config()
        },
        seeds: EpisodeSeeds::Stage(1),
        restart_sigma: None,
    };
    let stages = run_stages(&cfg, &[near, far], Vec::new(), &()).map_err(|f| f.error)?;
    for (k, stage) in stages.iter().enumerate() {
        let finals: Vec<String> = stage
            .curves
            .iter()
            .map(|c| format!("{} {:.4}", c.label, c.mean.last().unwrap()))
            .collect();
        println!("stage {k}: final means {}", finals.join(", "));
    }
    // The far stage starts where the near one ended and still reaches its target.
    for curve in &stages[1].curves {
        let (first, last) = (curve.mean[0], *curve.mean.last().unwrap());
        assert!(
            last > first && last > -0.01,
            "{}: {first} → {last}",
            curve.label
        );
    }

    std::fs::remove_dir_all(&dir)?;
    println!("ok: outputs written and removed");
    Ok(())
}
