//! Same seed → bitwise-identical results, for any thread count and evaluator.

use std::sync::Arc;

use pgpe::experiment::{ExperimentConfig, ExperimentResult, run_experiment};
use pgpe::prelude::*;
use pgpe::rng::rng_from_seed;
use pgpe::testing::{NanAfter, Quadratic, sys_and_no_sys};

fn config() -> ExperimentConfig<Quadratic> {
    ExperimentConfig {
        name: "determinism".into(),
        runs: 4,
        seed: 99,
        episodes: 200,
        record_every: 20,
        window: 10,
        init: ParamInit::Normal,
        env: Quadratic::new(vec![0.5, -0.5, 2.0]),
        policy: PolicySpec::default(),
        arms: sys_and_no_sys(),
        log: None,
        checkpoint_every: None,
        eval_every: None,
        eval_episodes: None,
    }
}

fn run_with_threads(threads: usize) -> ExperimentResult {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| run_experiment(&config(), &()).unwrap())
}

fn bits(r: &ExperimentResult) -> Vec<u64> {
    r.runs
        .iter()
        .flat_map(|run| {
            run.history
                .values
                .iter()
                .chain(&run.history.final_center)
                .map(|v| v.to_bits())
        })
        .collect()
}

#[test]
fn one_and_two_threads_give_bitwise_equal_curves() {
    let a = run_with_threads(1);
    let b = run_with_threads(2);
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
    // and the same seed twice
    assert_eq!(bits(&a), bits(&run_with_threads(2)));
    // a different seed changes the result
    let mut other = config();
    other.seed = 100;
    let c = run_experiment(&other, &()).unwrap();
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn arms_of_one_run_share_start_and_initial_mean() {
    let r = run_with_threads(2);
    let cfg = config();
    for run in 0..cfg.runs {
        let seeds: Vec<u64> = r
            .runs
            .iter()
            .filter(|x| x.history.run == run)
            .map(|x| x.history.seed)
            .collect();
        assert_eq!(seeds.len(), 2);
        assert_eq!(seeds[0], seeds[1]);
    }
}

#[test]
fn rayon_and_sequential_evaluators_agree() {
    let env = Quadratic::new(vec![1.0, 2.0]);
    let spec = PolicySpec::default();
    let mut strategy = StrategyConfig::Pgpe(PgpeConfig {
        samples: 64,
        ..PgpeConfig::default()
    })
    .build(&[0.0, 0.0], &TaskInfo::default())
    .unwrap();
    let mut pop = Population::new();
    strategy.ask(&mut rng_from_seed(3), &mut pop);
    let seeds: Vec<u64> = (0..64).collect();
    let mut seq = vec![0.0; 64];
    let mut par = vec![0.0; 64];
    SequentialEvaluator::new(&env, &spec)
        .unwrap()
        .evaluate(&pop, &seeds, &mut seq)
        .unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut rayon_eval = RayonEvaluator::new(Arc::new(env), spec).unwrap();
    pool.install(|| rayon_eval.evaluate(&pop, &seeds, &mut par))
        .unwrap();
    assert_eq!(
        seq.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        par.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
}

#[test]
fn a_nan_return_stops_the_run_naming_run_and_episode() {
    let cfg = ExperimentConfig {
        name: "nan".into(),
        runs: 2,
        seed: 1,
        episodes: 100,
        record_every: 10,
        window: 10,
        init: ParamInit::Zeros,
        env: NanAfter::new(2, 37),
        policy: PolicySpec::default(),
        arms: vec![Arm {
            label: "PGPE".into(),
            strategy: StrategyConfig::default(),
        }],
        log: None,
        checkpoint_every: None,
        eval_every: None,
        eval_episodes: None,
    };
    let failure = run_experiment(&cfg, &()).unwrap_err();
    let msg = failure.error.to_string();
    assert!(msg.contains("PGPE"), "{msg}");
    assert!(msg.contains("run 0, episode 37"), "{msg}");
    assert!(failure.partial.runs.is_empty());
}
