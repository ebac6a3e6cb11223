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
