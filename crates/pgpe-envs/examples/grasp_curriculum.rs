//! # The grasping curriculum (paper §3.5)
//!
//! `cargo run --release -p pgpe-envs --example grasp_curriculum -- FILE OUT`
//!
//! FILE is an experiment TOML with a `grasp` environment. Every arm × run trains
//! through the four phases (`env.phase` = 1, 2, 3, 4), `episodes` episodes each, with
//! **one** strategy object: each phase is one more [`train`] call that continues from
//! the previous phase's state (centre, σ, baseline). Phase p of run r uses the run seed
//! `derive_seed(run_seed(r), Episode, 1000 + p)`, so phases see fresh episode seeds.
//!
//! Writes `OUT/phaseP/` (curves.csv, runs.csv, summary.json, plots, as `pgpe run`) per
//! phase and `OUT/success.md`: per arm and phase the success rate of each run's
//! end-of-phase controller over 100 fresh episodes of that phase, and for phase 4 on
//! 100 fresh uniform object positions (seeds never used in training).

use std::path::PathBuf;
use std::sync::Arc;

use pgpe::env::MakeEnv;
use pgpe::eval::SequentialEvaluator;
use pgpe::experiment::{Curve, ExperimentConfig, ExperimentResult, RunResult, start_run};
use pgpe::output::write_experiment;
use pgpe::rng::{Stream, derive_seed};
use pgpe::train::train;
use pgpe_envs::EnvConfig;
use pgpe_envs::rigid::arm::success_rate;
use rayon::prelude::*;

/// Seeds of the success-rate episodes (far from the training episodes' derived seeds).
const TEST_SEED: u64 = 9_000_000;
/// Episodes per success rate.
const TEST_EPISODES: u64 = 100;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [file, out] = &args[..] else {
        return Err("usage: grasp_curriculum FILE OUT".into());
    };
    let cfg: ExperimentConfig<EnvConfig> = toml::from_str(&std::fs::read_to_string(file)?)?;
    let EnvConfig::Grasp(base) = &cfg.env else {
        return Err("the curriculum needs env.kind = \"grasp\"".into());
    };
    cfg.validate()?;
    let out = PathBuf::from(out);
    let start = std::time::Instant::now();
    let phase_cfg = |p: u8| {
        let mut c = cfg.clone();
        c.env = EnvConfig::Grasp(pgpe_envs::rigid::arm::GraspConfig {
            phase: p,
            ..base.clone()
        });
        c
    };
    let jobs: Vec<(usize, usize)> = (0..cfg.arms.len())
        .flat_map(|a| (0..cfg.runs).map(move |r| (a, r)))
        .collect();
    // Per job: one RunHistory per phase.
    let histories: Vec<Vec<pgpe::train::RunHistory>> = jobs
        .par_iter()
        .with_max_len(1)
        .map(|&(arm, run)| {
            let run_seed = cfg.run_seed(run);
            let (mut strategy, mut rng) = start_run(&cfg, arm, run).expect("validated");
            (1..=4u8)
                .map(|p| {
                    let c = phase_cfg(p);
                    let make: Arc<dyn MakeEnv> = Arc::new(c.env.clone());
                    let mut evaluator = SequentialEvaluator::from_arc(&make, &c.policy);
                    let seed = derive_seed(run_seed, Stream::Episode, 1000 + u64::from(p));
                    train(
                        strategy.as_mut(),
                        &mut evaluator,
                        &c.train_config(),
                        run,
                        seed,
                        &mut rng,
                        &mut (),
                    )
                    .expect("validated")
                })
                .collect()
        })
        .collect();
    let wall = start.elapsed().as_secs_f64();
    let mut table = format!(
        "# {}: success rates\n\n{} arms × {} runs × 4 phases × {} episodes in {wall:.0} s\n\n\
         | arm | phase | final mean return | success (own phase) | runs' rates |\n\
         |---|---|---:|---:|---|\n",
        cfg.name,
        cfg.arms.len(),
        cfg.runs,
        cfg.episodes
    );
    for p in 1..=4u8 {
        let c = phase_cfg(p);
        let EnvConfig::Grasp(g) = &c.env else {
            unreachable!()
        };
        let runs: Vec<RunResult> = jobs
            .iter()
            .zip(&histories)
            .map(|(&(arm, _), h)| RunResult {
                arm,
                history: h[usize::from(p - 1)].clone(),
            })
            .collect();
        let curves = (0..cfg.arms.len())
            .map(|a| {
                let hs: Vec<_> = runs
                    .iter()
                    .filter(|r| r.arm == a)
                    .map(|r| &r.history)
                    .collect();
                Curve::from_runs(&cfg.arms[a].label, &hs)
            })
            .collect::<Vec<_>>();
        for (a, curve) in curves.iter().enumerate() {
            let rates: Vec<f64> = runs
                .par_iter()
                .filter(|r| r.arm == a)
                .map(|r| {
                    success_rate(
                        g,
                        &c.policy,
                        &r.history.final_center,
                        TEST_SEED,
                        TEST_EPISODES,
                    )
                    .expect("validated")
                })
                .collect();
            let mean = rates.iter().sum::<f64>() / rates.len() as f64;
            let list: Vec<String> = rates.iter().map(|v| format!("{:.2}", v)).collect();
            table += &format!(
                "| {} | {p} | {:.3} | {:.3} | {} |\n",
                curve.label,
                curve.summary().final_mean,
                mean,
                list.join(", ")
            );
        }
        let result = ExperimentResult {
            labels: cfg.arms.iter().map(|a| a.label.clone()).collect(),
            runs,
            curves,
        };
        let mut named = c.clone();
        named.name = format!("{} phase {p}", cfg.name);
        write_experiment(&out.join(format!("phase{p}")), &named, &result, None)?;
    }
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("success.md"), &table)?;
    // The best final controller of the last phase, for `pgpe render`.
    if let Some((h, _)) = histories
        .iter()
        .map(|h| (&h[3], h[3].final_value()))
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.total_cmp(&b.1))
    {
        for p in [1u8, 4] {
            let saved = pgpe_envs::render::SavedController {
                env: phase_cfg(p).env,
                policy: cfg.policy.clone(),
                seed: cfg.seed,
                run: h.run,
                center: h.final_center.clone(),
                final_mean: Some(h.final_value()),
                episodes: 4 * h.episodes,
            };
            std::fs::write(
                out.join(format!("best_phase{p}.json")),
                serde_json::to_string_pretty(&saved)? + "\n",
            )?;
        }
    }
    print!("{table}");
    Ok(())
}
