//! The rigid-body robots (biped standing, grasping): conformance, physics sanity,
//! determinism, pushes, sensor dimensions and signs, pictures. Short episodes keep the
//! physics tests to seconds.

use pgpe::env::{Env, MakeEnv};
use pgpe::rng::rng_from_seed;
use pgpe_envs::EnvConfig;
use pgpe_envs::render::{RenderOptions, SavedController, render};
use pgpe_envs::rigid::arm::{self, Grasp, GraspConfig, REGION};
use pgpe_envs::rigid::biped::{self, Biped, BipedConfig};
use pgpe_envs::testing::{Actions, check_env, run_episode};

fn biped(max_steps: u32, perturb: bool) -> Biped {
    Biped::new(BipedConfig {
        max_steps,
        perturb,
        ..BipedConfig::default()
    })
    .unwrap()
}

fn grasp(phase: u8, max_steps: u32) -> Grasp {
    Grasp::new(GraspConfig {
        phase,
        max_steps,
        ..GraspConfig::default()
    })
    .unwrap()
}

/// Runs `steps` steps with a constant action; returns the last observation.
fn hold(env: &mut dyn Env, action: &[f64], steps: usize) -> Vec<f64> {
    let mut obs = vec![0.0; env.observation_space().dim()];
    for _ in 0..steps {
        if env.step(action, &mut obs).done() {
            break;
        }
    }
    obs
}

#[test]
fn short_variants_conform() {
    let b = EnvConfig::Biped(BipedConfig {
        max_steps: 150,
        throw_interval: [0.3, 0.6],
        ..BipedConfig::default()
    });
    check_env(&b, 2);
    for phase in 1..=4 {
        check_env(
            &EnvConfig::Grasp(GraspConfig {
                phase,
                max_steps: 40,
                ..GraspConfig::default()
            }),
            2,
        );
    }
}

#[test]
fn dimensions_and_default_controllers() {
    for (config, label, obs, act, params) in [
        (
            EnvConfig::Biped(BipedConfig::default()),
            "biped",
            41,
            11,
            1291,
        ),
        (
            EnvConfig::Grasp(GraspConfig::default()),
            "grasp-phase1",
            35,
            8,
            528,
        ),
    ] {
        let env = config.make().unwrap();
        assert_eq!(config.label(), label);
        let (o, a) = (env.observation_space().dim(), env.action_space().dim());
        assert_eq!((o, a), (obs, act), "{label}");
        assert_eq!(config.default_policy().num_params(o, a), params, "{label}");
    }
    assert_eq!(biped(10, false).max_return(), Some(1.0));
    assert_eq!(grasp(1, 10).max_return(), Some(4.0));
}

/// With mid-range servo targets and no balls the biped still topples (standing needs
/// control): the episode terminates on the fall, every observation finite.
#[test]
fn uncontrolled_biped_falls_and_stays_finite() {
    let mut env = biped(1000, false);
    let ep = run_episode(&mut env, Some(3), Actions::Zero);
    assert!(ep.observations.iter().all(|v| v.is_finite()));
    let last = ep.transitions.last().unwrap();
    assert!(last.terminated, "{} steps", ep.transitions.len());
    assert!(env.head_height() < biped::FALLEN * biped::UPRIGHT_HEIGHT);
    assert!(ep.episode_return() < 0.7, "{}", ep.episode_return());
}

#[test]
fn joint_limits_hold_under_maximal_torque() {
    for a in [1.0, -1.0] {
        let mut env = biped(120, false);
        let mut obs = vec![0.0; 41];
        env.reset(Some(1), &mut obs);
        for _ in 0..120 {
            if env.step(&[a; 11], &mut obs).done() {
                break;
            }
            for j in 0..biped::JOINTS {
                let q = env.scene().joint_angle(j);
                let [lo, hi] = biped::LIMITS[j];
                assert!(q > lo - 0.05 && q < hi + 0.05, "biped joint {j}: {q}");
            }
        }
        let mut env = grasp(1, 120);
        let mut obs = vec![0.0; 35];
        env.reset(Some(1), &mut obs);
        for _ in 0..120 {
            env.step(&[a; 8], &mut obs);
            for j in 0..arm::JOINTS {
                let q = env.scene().joint_angle(j);
                let [lo, hi] = arm::LIMITS[j];
                assert!(q > lo - 0.05 && q < hi + 0.05, "arm joint {j}: {q}");
            }
        }
    }
}

#[test]
fn same_seed_and_actions_give_bitwise_equal_trajectories() {
    let run = |seed| {
        let mut env = biped(200, true);
        run_episode(&mut env, Some(seed), Actions::Uniform(5)).bits()
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
    let run = || run_episode(&mut grasp(4, 60), Some(2), Actions::Uniform(6)).bits();
    assert_eq!(run(), run());
}

#[test]
fn a_thrown_ball_moves_the_robot() {
    let torso_after = |throw: bool| {
        let mut env = biped(100, false);
        let mut obs = vec![0.0; 41];
        env.reset(Some(4), &mut obs);
        if throw {
            env.throw_ball();
        }
        hold(&mut env, &[0.0; 11], 100);
        (env.scene().position(env.torso()), env.throws())
    };
    let (still, n0) = torso_after(false);
    let (hit, n1) = torso_after(true);
    assert_eq!((n0, n1), (0, 1));
    let moved = (0..3)
        .map(|k| (hit[k] - still[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(moved > 0.2, "the ball moved the torso by {moved}");
    // With perturbation on, balls fly at the documented rate (every 1–2 s).
    let mut env = biped(500, true);
    let mut obs = vec![0.0; 41];
    env.reset(Some(4), &mut obs);
    hold(&mut env, &[0.0; 11], 500);
    assert!((2..=5).contains(&env.throws()), "{}", env.throws());
}

/// A joint bent positive reads positive, in the documented direction: the left shoulder
/// swings the arm forwards (+z, where the toes point), the gripper closes its finger
/// towards the fixed one (−x).
#[test]
fn sensors_have_documented_signs() {
    let mut env = biped(120, false);
    let mut obs = vec![0.0; 41];
    env.reset(Some(1), &mut obs);
    assert!(obs[..11].iter().all(|v| v.abs() <= 1.0));
    let mut action = [0.0; 11];
    action[0] = 1.0; // left shoulder to 1.0 rad
    // Body 2 is the left arm, body 9 of the arm scene the hinged finger (insertion order).
    let h0 = env.scene().point(2, [0.0, -3.75, 0.0]);
    // τ_max = 20 barely holds the arm against gravity: it rises slowly.
    let obs = hold(&mut env, &action, 100);
    let q = env.scene().joint_angle(0);
    assert!(q > 0.4, "shoulder {q}");
    assert_eq!(obs[0], 2.0 * (q + 0.5) / 1.5 - 1.0);
    assert!(obs[11].abs() < 1.0);
    let h1 = env.scene().point(2, [0.0, -3.75, 0.0]);
    assert!(h1[2] > h0[2] + 1.0, "hand {h0:?} → {h1:?}");
    // Foot pressure: at rest, both feet press on the floor, and the floor carries the
    // robot's weight (within 3 %): the contact forces are forces, not substep impulses.
    // With zero targets the robot settles into a crouch with its shanks on the floor
    // too, so the feet carry only part of the weight.
    let mut env = biped(60, false);
    let mut obs = vec![0.0; 41];
    env.reset(Some(1), &mut obs);
    let obs = hold(&mut env, &[0.0; 11], 50);
    assert!(obs[33] > 0.1 && obs[34] > 0.1, "{:?}", &obs[33..35]);
    let weight = biped::ROBOT_MASS * 9.81;
    let floor = env.scene().contact_force(0);
    assert!(
        (floor / weight - 1.0).abs() < 0.03,
        "floor {floor} vs {weight}"
    );
    assert!(obs[33] + obs[34] <= floor / weight + 1e-9);
    let mut env = grasp(1, 60);
    let mut obs = vec![0.0; 35];
    env.reset(Some(1), &mut obs);
    let f0 = env.scene().position(9);
    let mut action = [0.0; 8];
    action[7] = 1.0;
    let obs = hold(&mut env, &action, 40);
    let q = env.scene().joint_angle(7);
    assert!(q > 0.2, "gripper {q}");
    assert_eq!(obs[7], 2.0 * q / 0.9 - 1.0);
    assert!(
        env.scene().position(9)[0] < f0[0] - 0.05,
        "finger did not close"
    );
    // Object position observation matches the placement.
    assert!((obs[32] * 10.0 + arm::SHOULDER[0] - arm::EDGE[0]).abs() < 0.05);
}

#[test]
fn phases_place_the_object_as_documented() {
    let mut rng = rng_from_seed(1);
    assert_eq!(arm::placement(1, &mut rng), arm::EDGE);
    assert_eq!(arm::placement(2, &mut rng), arm::CENTRE);
    for phase in [3, 4] {
        let ps: Vec<[f64; 2]> = (0..300).map(|_| arm::placement(phase, &mut rng)).collect();
        for p in &ps {
            assert!((REGION[0][0]..=REGION[0][1]).contains(&p[0]), "{p:?}");
            assert!((REGION[1][0]..=REGION[1][1]).contains(&p[1]), "{p:?}");
        }
        let spread = ps.iter().map(|p| p[0]).fold(f64::NAN, f64::max)
            - ps.iter().map(|p| p[0]).fold(f64::NAN, f64::min);
        assert!(spread > 1.5, "phase {phase}: {spread}");
    }
    let mut env = grasp(4, 10);
    let mut obs = vec![0.0; 35];
    env.reset(Some(1), &mut obs);
    let a = env.scene().position(env.object());
    env.reset(Some(2), &mut obs);
    assert_ne!(a, env.scene().position(env.object()));
    assert!(!env.success() && env.lift().abs() < 0.05);
}

#[test]
fn configs_parse_and_validation_names_fields() {
    let c: EnvConfig = toml::from_str("kind = \"biped\"\nmax_steps = 50").unwrap();
    assert_eq!(c.label(), "biped");
    let c: EnvConfig = toml::from_str("kind = \"grasp\"\nphase = 3").unwrap();
    assert_eq!(c.label(), "grasp-phase3");
    assert!(toml::from_str::<EnvConfig>("kind = \"grasp\"\nphse = 3").is_err());
    for (config, field) in [
        (
            EnvConfig::Grasp(GraspConfig {
                phase: 5,
                ..GraspConfig::default()
            }),
            "env.phase",
        ),
        (
            EnvConfig::Biped(BipedConfig {
                throw_interval: [2.0, 1.0],
                ..BipedConfig::default()
            }),
            "env.throw_interval",
        ),
        (
            EnvConfig::Biped(BipedConfig {
                dt: 0.0,
                ..BipedConfig::default()
            }),
            "env.dt",
        ),
    ] {
        assert!(matches!(
            config.validate(),
            Err(pgpe::Error::InvalidConfig { field: f, .. }) if f == field
        ));
    }
}

#[test]
fn pictures_of_both_robots() {
    let dir = tempfile::tempdir().unwrap();
    for (env, kind) in [
        (
            EnvConfig::Biped(BipedConfig {
                max_steps: 40,
                throw_interval: [0.1, 0.2],
                ..BipedConfig::default()
            }),
            "biped",
        ),
        (
            EnvConfig::Grasp(GraspConfig {
                max_steps: 30,
                ..GraspConfig::default()
            }),
            "grasp",
        ),
    ] {
        let policy = env.default_policy();
        let e = env.make().unwrap();
        let p = policy.num_params(e.observation_space().dim(), e.action_space().dim());
        let saved = SavedController {
            env,
            policy,
            seed: 1,
            run: 0,
            center: vec![0.1; p],
            final_mean: None,
            episodes: 0,
        };
        let options = RenderOptions {
            frames: 5,
            strip: 3,
            ..RenderOptions::default()
        };
        let out = render(&saved, 1, dir.path(), &options).unwrap();
        assert_eq!(out.gif, dir.path().join(format!("{kind}.gif")));
        assert!(out.strip.exists() && out.gif.exists());
        assert_eq!((out.frames, out.panels), (5, 3));
    }
}

/// Physics speed (steps per second on one core), for RESULTS.md:
/// `cargo test --release -p pgpe-envs --test rigid -- --ignored --nocapture physics_speed`.
#[test]
#[ignore = "a measurement, not a check"]
fn physics_speed() {
    let mut envs: Vec<(&str, Box<dyn Env>)> = vec![
        ("biped", Box::new(biped(1000, true))),
        ("grasp", Box::new(grasp(4, 300))),
    ];
    for (label, env) in &mut envs {
        let start = std::time::Instant::now();
        let mut steps = 0;
        for seed in 0..5 {
            steps += run_episode(env.as_mut(), Some(seed), Actions::Uniform(seed))
                .transitions
                .len();
        }
        let rate = steps as f64 / start.elapsed().as_secs_f64();
        println!("{label}: {steps} steps, {rate:.0} steps/s");
    }
}
