//! PGPE with and without symmetric sampling learns the extended pole-balancing task from
//! the paper's defaults (a shortened Figure 1: 8 runs × 2000 episodes).

use pgpe::experiment::{ExperimentConfig, run_experiment};
use pgpe::policy::{ParamInit, PolicySpec};
use pgpe_envs::EnvConfig;

#[test]
fn both_columns_of_algorithm_1_learn_to_balance() {
    let cfg = ExperimentConfig {
        name: "fig01-short".into(),
        runs: 8,
        seed: 11,
        episodes: 2000,
        record_every: 50,
        window: 50,
        init: ParamInit::Normal,
        env: EnvConfig::default(),
        policy: PolicySpec::default(),
        arms: pgpe::testing::sys_and_no_sys(),
        log: None,
        checkpoint_every: None,
        eval_every: None,
        eval_episodes: None,
    };
    let result = run_experiment(&cfg, &()).unwrap();
    for curve in &result.curves {
        let first = curve.mean[0];
        let last = *curve.mean.last().unwrap();
        // random linear controllers fail almost at once (return ≈ −350); a balancing
        // controller that never centres the cart scores ≈ −200
        assert!(first < -200.0, "{}: starts at {first}", curve.label);
        assert!(last > -150.0, "{}: ends at {last}", curve.label);
        assert!(last > first + 80.0, "{}: {first} → {last}", curve.label);
    }
}

/// eNAC with its defaults (damped natural gradient, capped steps) balances in every run
/// of two seeds (4 runs × 4000 episodes each, Fig. 1's task), while the undamped,
/// uncapped least squares with the earlier step size (α = 0.1) loses at least one run of
/// each seed to the plateau near −340 (module doc of `pgpe::strategy::enac`).
#[test]
fn enac_balances_in_every_run() {
    use pgpe::experiment::Arm;
    use pgpe::strategy::{EnacConfig, StrategyConfig};
    let undamped = EnacConfig {
        learning_rate: 0.1,
        damping: 0.0,
        max_step: f64::INFINITY,
        ..EnacConfig::default()
    };
    for seed in [2010, 7] {
        let cfg = ExperimentConfig {
            name: "fig01-enac".into(),
            runs: 4,
            seed,
            episodes: 4000,
            record_every: 50,
            window: 50,
            init: ParamInit::Normal,
            env: EnvConfig::default(),
            policy: PolicySpec::default(),
            arms: vec![
                Arm {
                    label: "eNAC".into(),
                    strategy: StrategyConfig::Enac(EnacConfig::default()),
                },
                Arm {
                    label: "eNAC undamped".into(),
                    strategy: StrategyConfig::Enac(undamped.clone()),
                },
            ],
            log: None,
            checkpoint_every: None,
            eval_every: None,
            eval_episodes: None,
        };
        let result = run_experiment(&cfg, &()).unwrap();
        let finals = |arm: usize| -> Vec<f64> {
            let runs = result.runs.iter().filter(|r| r.arm == arm);
            runs.map(|r| r.history.final_value()).collect()
        };
        // a controller that balances for the whole episode scores ≥ −200
        let damped = finals(0);
        assert!(
            damped.iter().all(|&v| v >= -200.0),
            "seed {seed}: {damped:?}"
        );
        let plain = finals(1);
        assert!(plain.iter().any(|&v| v < -200.0), "seed {seed}: {plain:?}");
    }
}
