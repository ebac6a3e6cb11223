//! Evaluating a saved controller of the paper's tasks: episode e is the plain rollout from
//! seed + e, the result does not depend on the thread count, a trained grasp controller's
//! success and held metrics come out as the curriculum's `grasp_rates` reports them, and
//! bad input is refused by field.

use pgpe::env::MakeEnv;
use pgpe::eval::{Scratch, rollout};
use pgpe::policy::{Activation, PolicySpec};
use pgpe_envs::curriculum::grasp_rates;
use pgpe_envs::render::SavedController;
use pgpe_envs::rigid::arm::{HELD, SUCCESS};
use pgpe_envs::{CartPoleConfig, EnvConfig, ShipConfig};

fn ship() -> SavedController {
    SavedController {
        env: EnvConfig::Ship(ShipConfig {
            max_steps: 60,
            noise: true,
        }),
        policy: PolicySpec::Linear {
            bias: true,
            output: Activation::Tanh,
        },
        seed: 7,
        run: 0,
        center: vec![0.3, -1.2, 0.8, 0.05, 2.0, -0.4, 0.9, 0.1],
        final_mean: None,
        episodes: 0,
    }
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn episode_e_is_the_rollout_from_seed_plus_e() {
    let saved = ship();
    let eval = saved.evaluate(u64::MAX - 1, 4, &|_| ()).unwrap();
    let seeds: Vec<u64> = eval.episodes.iter().map(|o| o.seed).collect();
    assert_eq!(seeds, [u64::MAX - 1, u64::MAX, 0, 1], "seed + e wraps");
    let mut env = saved.env.make().unwrap();
    let mut policy = saved.policy.build(3, 2);
    let mut scratch = Scratch::for_env(env.as_ref());
    for o in &eval.episodes {
        let e = rollout(
            env.as_mut(),
            policy.as_mut(),
            &saved.center,
            o.seed,
            None,
            &mut scratch,
            |_| (),
        );
        assert_eq!((o.ret.to_bits(), o.steps), (e.ret.to_bits(), e.steps));
        assert!(o.metrics.is_empty());
    }
    // The noisy ship gives a different return from each seed.
    assert_ne!(eval.episodes[0].ret, eval.episodes[1].ret);
    assert_eq!(eval.metric_mean(SUCCESS), None);
}

#[test]
fn the_result_does_not_depend_on_the_thread_count() {
    let saved = ship();
    let count = std::sync::atomic::AtomicU64::new(0);
    let tick = |_| {
        count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    };
    let one = in_pool(1, || saved.evaluate(3, 25, &tick).unwrap());
    let three = in_pool(3, || saved.evaluate(3, 25, &tick).unwrap());
    assert_eq!(one, three);
    assert_eq!(count.into_inner(), 50, "one tick per episode");
}

#[test]
fn a_trained_grasp_controller_succeeds_as_grasp_rates_says() {
    // The best phase-1 controller of the paper-scale curriculum (results/grasp), saved by
    // `pgpe run experiments/grasp_curriculum.toml`.
    let text = include_str!("data/grasp_phase1.json");
    let saved: SavedController = serde_json::from_str(text).unwrap();
    let EnvConfig::Grasp(config) = &saved.env else {
        panic!("not a grasp controller")
    };
    let eval = saved.evaluate(11, 2, &|_| ()).unwrap();
    let rates = grasp_rates(config, &saved.policy, &saved.center, 11, 2).unwrap();
    assert_eq!(eval.metric_names(), [SUCCESS, HELD]);
    assert_eq!(eval.metric_mean(SUCCESS), Some(rates.success));
    assert_eq!(eval.metric_mean(HELD), Some(rates.held));
    assert_eq!(eval.metric_mean(SUCCESS), Some(1.0), "it grasps and lifts");
    assert!(eval.stats().mean > 2.0, "return {}", eval.stats().mean);
}

#[test]
fn bad_input_names_the_field() {
    let message = |saved: &SavedController, episodes| {
        saved
            .evaluate(0, episodes, &|_| ())
            .unwrap_err()
            .to_string()
    };
    assert!(
        message(&ship(), 0).contains("episodes"),
        "{}",
        message(&ship(), 0)
    );
    let mut short = ship();
    short.center.pop();
    assert!(
        message(&short, 3).contains("center"),
        "{}",
        message(&short, 3)
    );
    let mut bad_env = ship();
    bad_env.env = EnvConfig::Cartpole(CartPoleConfig {
        max_steps: 0,
        ..CartPoleConfig::default()
    });
    assert!(
        message(&bad_env, 3).contains("max_steps"),
        "{}",
        message(&bad_env, 3)
    );
}
