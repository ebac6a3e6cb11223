//! `Policy::backprop` against central finite differences of d_action · F_θ(obs), for
//! random θ, observations and output weights: the linear controller with and without
//! bias, with linear and tanh outputs, and the Jordan network (one-step truncation: the
//! fed-back context is held fixed by cloning the network after a first step).

use pgpe::policy::{Activation, Jordan, Linear, Policy};
use pgpe::rng::{fill_standard_normal, rng_from_seed};

const H: f64 = 1e-6;

/// Max relative error between the analytic gradient of `policy` at its current state and
/// central differences taken on clones of `before` (the policy before this step's act).
fn check<P: Policy + Clone>(before: &P, theta: &[f64], obs: &[f64], d_action: &[f64]) -> f64 {
    let act_dim = d_action.len();
    let mut policy = before.clone();
    let mut y = vec![0.0; act_dim];
    policy.act(theta, obs, &mut y);
    let mut grad = vec![0.5; theta.len()]; // accumulates onto what is there
    policy.backprop(theta, obs, &y, d_action, &mut grad);
    let f = |t: &[f64]| -> f64 {
        let mut p = before.clone();
        let mut y = vec![0.0; act_dim];
        p.act(t, obs, &mut y);
        y.iter().zip(d_action).map(|(a, d)| a * d).sum()
    };
    let mut worst: f64 = 0.0;
    let mut t = theta.to_vec();
    for i in 0..theta.len() {
        t[i] = theta[i] + H;
        let up = f(&t);
        t[i] = theta[i] - H;
        let down = f(&t);
        t[i] = theta[i];
        let numeric = (up - down) / (2.0 * H);
        let analytic = grad[i] - 0.5;
        let err = (analytic - numeric).abs() / numeric.abs().max(analytic.abs()).max(1e-3);
        worst = worst.max(err);
    }
    worst
}

fn random(seed: u64, n: usize, scale: f64) -> Vec<f64> {
    let mut v = vec![0.0; n];
    fill_standard_normal(&mut rng_from_seed(seed), &mut v);
    v.iter().map(|x| x * scale).collect()
}

#[test]
fn linear_gradients_match_finite_differences() {
    for (case, (bias, output)) in [
        (false, Activation::Linear),
        (true, Activation::Linear),
        (false, Activation::Tanh),
        (true, Activation::Tanh),
    ]
    .into_iter()
    .enumerate()
    {
        for seed in 0..5u64 {
            let (o, a) = (4, 3);
            let policy = Linear::new(o, a, bias, output);
            let s = 100 * case as u64 + seed;
            let theta = random(s, policy.num_params(), 0.7);
            let err = check(
                &policy,
                &theta,
                &random(s + 1000, o, 1.0),
                &random(s + 2000, a, 1.0),
            );
            assert!(
                err < 1e-6,
                "bias {bias}, {output:?}, seed {seed}: rel. error {err}"
            );
        }
    }
}

#[test]
fn jordan_gradients_match_finite_differences_with_fixed_context() {
    for (output, feedback) in [
        (Activation::Tanh, true),
        (Activation::Linear, true),
        (Activation::Tanh, false),
    ] {
        for seed in 0..5u64 {
            let (o, a, h) = (3, 2, 4);
            let mut net = Jordan::new(o, a, h, output, feedback);
            let theta = random(seed, net.num_params(), 0.5);
            // first step of an episode: the context is 0
            let err0 = check(
                &net,
                &theta,
                &random(seed + 10, o, 1.0),
                &random(seed + 20, a, 1.0),
            );
            assert!(
                err0 < 1e-6,
                "{output:?} feedback {feedback}, seed {seed}, step 0: rel. error {err0}"
            );
            // a later step: a non-zero context, held constant
            let mut y = vec![0.0; a];
            net.act(&theta, &random(seed + 30, o, 1.0), &mut y);
            assert!(y.iter().any(|v| *v != 0.0));
            let err1 = check(
                &net,
                &theta,
                &random(seed + 40, o, 1.0),
                &random(seed + 50, a, 1.0),
            );
            assert!(
                err1 < 1e-6,
                "{output:?} feedback {feedback}, seed {seed}, step 1: rel. error {err1}"
            );
        }
    }
}
