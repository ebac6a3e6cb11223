//! Steps per second of the cart-pole, single-threaded, with a linear controller.
//!
//! `cargo run --release -p pgpe-envs --example cartpole_speed`

use std::hint::black_box;
use std::time::Instant;

use pgpe::env::{Env, MakeEnv};
use pgpe_envs::{CartPole, CartPoleConfig, Dynamics, EnvConfig};

/// A stabilising linear controller, so that episodes last the full 200 steps.
const W: [f64; 4] = [4.0, 1.0, 0.5, 0.6];

/// Runs `episodes` episodes and returns (steps, seconds, sum of returns).
fn run(env: &mut dyn Env, episodes: u64) -> (u64, f64, f64) {
    let mut obs = [0.0; 4];
    let mut steps = 0;
    let mut total = 0.0;
    let start = Instant::now();
    for seed in 0..episodes {
        env.reset(Some(seed), &mut obs);
        loop {
            let w = black_box(W);
            let a: f64 = w.iter().zip(&obs).map(|(w, o)| w * o).sum();
            let t = env.step(&[a], &mut obs);
            steps += 1;
            total += t.reward;
            if t.done() {
                break;
            }
        }
    }
    (steps, start.elapsed().as_secs_f64(), total)
}

fn report(name: &str, (steps, secs, total): (u64, f64, f64)) {
    println!(
        "{name:<34} {:>6.1} M steps/s  ({:.1} ns/step, {steps} steps, mean return {:.1})",
        steps as f64 / secs / 1e6,
        secs / steps as f64 * 1e9,
        total / (steps / 200) as f64,
    );
}

fn main() {
    let episodes = 50_000;
    for dynamics in [Dynamics::Correct, Dynamics::Pybrain2008] {
        let config = CartPoleConfig {
            dynamics,
            ..CartPoleConfig::default()
        };
        let mut direct = CartPole::new(config.clone()).expect("valid config");
        report(
            &format!("{dynamics:?}, CartPole"),
            run(&mut direct, episodes),
        );
        let mut boxed = EnvConfig::Cartpole(config).make().expect("valid config");
        report(
            &format!("{dynamics:?}, Box<dyn Env>"),
            run(boxed.as_mut(), episodes),
        );
    }
}
