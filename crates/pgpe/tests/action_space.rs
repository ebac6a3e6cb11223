//! REINFORCE and eNAC: the noisy rollout by hand, sequential ≡ parallel evaluation with
//! action noise, hand-computed single updates on a two-parameter problem (one controller
//! weight w and one exploration parameter s), and bad configurations named by field.

use std::sync::Arc;

use pgpe::eval::{Explore, Scratch, rollout};
use pgpe::prelude::*;
use pgpe::rng::{Stream, derive_seed, rng_from_seed, standard_normal};
use pgpe::strategy::{ActionNoise, Unperturbed};
use pgpe::testing::{LinearSystem, Quadratic};

#[test]
fn one_step_noisy_rollout_by_hand() {
    // Quadratic with the bias-free linear policy: μ = θ, obs = 1, p = 1 (no uniform draw).
    let target = [1.0, -2.0];
    let theta = [0.3, 0.4];
    let std = [0.5, 2.0];
    let mut env = Quadratic::new(target.to_vec());
    let mut policy = PolicySpec::default().build(1, 2);
    let mut scratch = Scratch::for_env(&env);
    let noise = ActionNoise {
        std: std.to_vec(),
        prob: 1.0,
        unperturbed: Unperturbed::Mean,
    };
    let mut score = [9.0; 4];
    let explore = Explore {
        noise: &noise,
        score: &mut score,
    };
    let ep = rollout(
        &mut env,
        policy.as_mut(),
        &theta,
        77,
        Some(explore),
        &mut scratch,
        |_| (),
    );
    let mut rng = rng_from_seed(derive_seed(77, Stream::ActionNoise, 0));
    let n: Vec<f64> = std.iter().map(|s| s * standard_normal(&mut rng)).collect();
    let ret: f64 = -(0..2)
        .map(|j| (theta[j] + n[j] - target[j]).powi(2))
        .sum::<f64>();
    assert_eq!(ep.ret, ret);
    assert_eq!(ep.steps, 1);
    for j in 0..2 {
        assert_eq!(score[j], n[j] / (std[j] * std[j]));
        assert_eq!(
            score[2 + j],
            (n[j] * n[j] - std[j] * std[j]) / (std[j] * std[j] * std[j])
        );
    }
}

/// One action dimension, observation 1, `steps` steps: remembers every action it is given.
#[derive(Clone)]
struct Recorder {
    steps: u32,
    actions: Vec<f64>,
    space: BoxSpace,
}

impl Env for Recorder {
    fn observation_space(&self) -> &BoxSpace {
        &self.space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.space
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) {
        self.actions.clear();
        obs[0] = 1.0;
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Transition {
        self.actions.push(action[0]);
        obs[0] = 1.0;
        Transition {
            reward: 0.0,
            terminated: false,
            truncated: self.actions.len() as u32 >= self.steps,
        }
    }
    fn max_steps(&self) -> u32 {
        self.steps
    }
}

#[test]
fn unperturbed_steps_play_the_mean_or_hold_the_last_noise() {
    use rand::RngExt;
    // μ = θ·1 = 0.7; p = 0.3 over 40 steps; σ = 0.5.
    let (theta, sigma, prob) = ([0.7], 0.5, 0.3);
    for unperturbed in [Unperturbed::Mean, Unperturbed::Hold] {
        let mut env = Recorder {
            steps: 40,
            actions: Vec::new(),
            space: BoxSpace::unbounded(1),
        };
        let mut policy = PolicySpec::default().build(1, 1);
        let mut scratch = Scratch::for_env(&env);
        let noise = ActionNoise {
            std: vec![sigma],
            prob,
            unperturbed,
        };
        let mut score = [0.0; 2];
        let explore = Explore {
            noise: &noise,
            score: &mut score,
        };
        rollout(
            &mut env,
            policy.as_mut(),
            &theta,
            5,
            Some(explore),
            &mut scratch,
            |_| (),
        );
        // The same draws by hand: a uniform per step, a normal on the perturbed ones.
        let mut rng = rng_from_seed(derive_seed(5, Stream::ActionNoise, 0));
        let (mut held, mut perturbed, mut expected) = (0.0, 0, [0.0; 2]);
        for &a in &env.actions {
            if rng.random::<f64>() < prob {
                let n = sigma * standard_normal(&mut rng);
                held = n;
                perturbed += 1;
                expected[0] += n / (sigma * sigma);
                expected[1] += (n * n - sigma * sigma) / (sigma * sigma * sigma);
                assert_eq!(a, 0.7 + n);
            } else if unperturbed == Unperturbed::Hold {
                assert_eq!(a, 0.7 + held);
            } else {
                assert_eq!(a, 0.7);
            }
        }
        assert!((5..35).contains(&perturbed), "{perturbed} perturbed steps");
        // Held steps add nothing to the score: only the perturbed steps count.
        assert_eq!(score, expected, "{unperturbed:?}");
    }
}

#[test]
fn rayon_and_sequential_agree_with_action_noise() {
    let env = LinearSystem::new(2, 30);
    let spec = PolicySpec::Jordan {
        hidden: 3,
        output: Activation::Tanh,
        feedback: true,
    };
    let dim = spec.num_params(2, 2);
    let cfg = StrategyConfig::Reinforce(ReinforceConfig {
        batch_size: 24,
        perturb_prob: 0.5,
        ..ReinforceConfig::default()
    });
    let mut strategy = cfg.build(&vec![0.3; dim], &TaskInfo::of(&env)).unwrap();
    let mut pop = Population::new();
    strategy.ask(&mut rng_from_seed(3), &mut pop);
    assert_eq!(pop.score_dim(), dim + 2);
    let seeds: Vec<u64> = (100..124).collect();
    let (mut r_seq, mut r_par) = (vec![0.0; 24], vec![0.0; 24]);
    let (mut g_seq, mut g_par) = (vec![0.0; 24 * (dim + 2)], vec![0.0; 24 * (dim + 2)]);
    SequentialEvaluator::new(&env, &spec)
        .unwrap()
        .evaluate_scored(&pop, &seeds, &mut r_seq, &mut g_seq)
        .unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut par = RayonEvaluator::new(Arc::new(env.clone()), spec.clone()).unwrap();
    pool.install(|| par.evaluate_scored(&pop, &seeds, &mut r_par, &mut g_par))
        .unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&r_seq), bits(&r_par));
    assert_eq!(bits(&g_seq), bits(&g_par));
    // p = 0.5 over 30 steps: every episode was perturbed somewhere and scored
    assert!(
        g_seq
            .chunks(dim + 2)
            .all(|row| row.iter().any(|g| *g != 0.0))
    );
    // the plain `evaluate` refuses a noisy population (no score buffer)
    let err = SequentialEvaluator::new(&env, &spec)
        .unwrap()
        .evaluate(&pop, &seeds, &mut r_seq)
        .unwrap_err();
    assert!(err.to_string().contains("score"), "{err}");
    // a wrong action dimension is caught before any episode
    let mut strategy = cfg.build(&vec![0.3; dim], &TaskInfo::default()).unwrap();
    strategy.ask(&mut rng_from_seed(3), &mut pop);
    let mut g = vec![0.0; 24 * pop.score_dim()];
    let err = SequentialEvaluator::new(&env, &spec)
        .unwrap()
        .evaluate_scored(&pop, &seeds, &mut r_seq, &mut g)
        .unwrap_err();
    assert!(err.to_string().contains("2 actions"), "{err}");
}

/// Builds a strategy at w = 0 with one action, asks once, and tells the given returns
/// and (w, σ) score rows; returns (w, σ) afterwards.
fn one_update(cfg: StrategyConfig, returns: &[f64], scores: &[f64]) -> (f64, f64) {
    let mut s = cfg.build(&[0.0], &TaskInfo::default()).unwrap();
    let mut pop = Population::new();
    s.ask(&mut rng_from_seed(0), &mut pop);
    assert_eq!(pop.len(), returns.len());
    assert!(pop.rows().all(|r| r == [0.0]));
    let sigma0 = pop.action_noise().unwrap().std[0];
    assert_eq!(pop.action_noise().unwrap().prob, 1.0);
    assert!((sigma0 - (-2.0f64).exp()).abs() < 1e-15, "{sigma0}");
    s.tell_scored(returns, scores).unwrap();
    s.ask(&mut rng_from_seed(0), &mut pop);
    (s.center()[0], pop.action_noise().unwrap().std[0])
}

#[test]
fn reinforce_single_update_by_hand() {
    // θ = [w, s], s = −2 (σ = e^−2), c = expln′(−2) = e^−2. Scores w.r.t. (w, σ):
    // G = [[1, 2], [3, 1]], R = [10, 20]; w.r.t. s the σ column is [2c, c].
    // w: b = (1·10 + 9·20)/10 = 19, g = (1·(10 − 19) + 3·(20 − 19))/2 = −3
    // s: b = (4c²·10 + c²·20)/(5c²) = 12, g = (2c·(10 − 12) + c·(20 − 12))/2 = 2c
    let c = (-2.0f64).exp();
    let cfg = |normalize| {
        StrategyConfig::Reinforce(ReinforceConfig {
            learning_rate: 0.5,
            batch_size: 2,
            sigma_init: c,
            perturb_prob: 1.0,
            unperturbed: Unperturbed::Mean,
            normalize,
        })
    };
    let (returns, scores) = ([10.0, 20.0], [1.0, 2.0, 3.0, 1.0]);
    let (w, sigma) = one_update(cfg(false), &returns, &scores);
    assert!((w - (-1.5)).abs() < 1e-12, "{w}");
    assert!(
        (sigma - (-2.0 + 0.5 * 2.0 * c).exp()).abs() < 1e-12,
        "{sigma}"
    );
    // normalised: the step α·g/‖g‖
    let norm = (9.0 + 4.0 * c * c).sqrt();
    let (w, sigma) = one_update(cfg(true), &returns, &scores);
    assert!((w - 0.5 * -3.0 / norm).abs() < 1e-12, "{w}");
    assert!(
        (sigma - (-2.0 + 0.5 * 2.0 * c / norm).exp()).abs() < 1e-12,
        "{sigma}"
    );
}

#[test]
fn enac_single_update_by_hand() {
    // Scores w.r.t. (w, s) G = [[1, 0], [0, 1], [1, 1], [2, −1]] and R = 2G₀ − G₁ + 5
    // exactly (N = 4 ≥ K + 1 = 3, no ridge): β = [2, −1], c = 5 discarded.
    // The rows are passed w.r.t. (w, σ), i.e. with the s column divided by expln′(−2).
    let c = (-2.0f64).exp();
    let g = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, -1.0]];
    let returns: Vec<f64> = g.iter().map(|r| 2.0 * r[0] - r[1] + 5.0).collect();
    let scores: Vec<f64> = g.iter().flat_map(|r| [r[0], r[1] / c]).collect();
    // Undamped (damping = 0), without a step limit unless `max_step` says.
    let cfg = |normalize, max_step| {
        StrategyConfig::Enac(EnacConfig {
            learning_rate: 0.5,
            batch_size: 4,
            sigma_init: c,
            perturb_prob: 1.0,
            unperturbed: Unperturbed::Mean,
            normalize,
            ridge: 1e-3,
            damping: 0.0,
            max_step,
        })
    };
    let (w, sigma) = one_update(cfg(false, f64::INFINITY), &returns, &scores);
    assert!((w - 1.0).abs() < 1e-9, "{w}");
    assert!((sigma - (-2.5f64).exp()).abs() < 1e-9, "{sigma}");
    let r5 = 5.0f64.sqrt();
    let (w, sigma) = one_update(cfg(true, f64::INFINITY), &returns, &scores);
    assert!((w - 0.5 * 2.0 / r5).abs() < 1e-9, "{w}");
    assert!((sigma - (-2.0 - 0.5 / r5).exp()).abs() < 1e-9, "{sigma}");
    // The plain step α·β = [1, −0.5] has length √5/2 > 0.5: shortened to length 0.5, the
    // same step as the normalised one above.
    let (w, sigma) = one_update(cfg(false, 0.5), &returns, &scores);
    assert!((w - 0.5 * 2.0 / r5).abs() < 1e-9, "{w}");
    assert!((sigma - (-2.0 - 0.5 / r5).exp()).abs() < 1e-9, "{sigma}");
}

#[test]
fn bad_configs_name_the_field() {
    let r = ReinforceConfig::default;
    let e = EnacConfig::default;
    let cases = [
        (
            StrategyConfig::Reinforce(ReinforceConfig {
                perturb_prob: 0.0,
                ..r()
            }),
            "strategy.perturb_prob",
        ),
        (
            StrategyConfig::Reinforce(ReinforceConfig {
                perturb_prob: 1.5,
                ..r()
            }),
            "strategy.perturb_prob",
        ),
        (
            StrategyConfig::Reinforce(ReinforceConfig {
                batch_size: 0,
                ..r()
            }),
            "strategy.batch_size",
        ),
        (
            StrategyConfig::Reinforce(ReinforceConfig {
                learning_rate: -0.1,
                ..r()
            }),
            "strategy.learning_rate",
        ),
        (
            StrategyConfig::Reinforce(ReinforceConfig {
                sigma_init: 0.0,
                ..r()
            }),
            "strategy.sigma_init",
        ),
        (
            StrategyConfig::Enac(EnacConfig {
                perturb_prob: f64::NAN,
                ..e()
            }),
            "strategy.perturb_prob",
        ),
        (
            StrategyConfig::Enac(EnacConfig {
                batch_size: 0,
                ..e()
            }),
            "strategy.batch_size",
        ),
        (
            StrategyConfig::Enac(EnacConfig {
                learning_rate: 0.0,
                ..e()
            }),
            "strategy.learning_rate",
        ),
        (
            StrategyConfig::Enac(EnacConfig { ridge: 0.0, ..e() }),
            "strategy.ridge",
        ),
    ];
    for (cfg, field) in cases {
        let err = cfg
            .build(&[0.0; 2], &TaskInfo::default())
            .err()
            .expect("rejected");
        let msg = err.to_string();
        assert!(msg.contains(field), "{msg}");
        assert_eq!(msg.lines().count(), 1, "{msg}");
    }
}
