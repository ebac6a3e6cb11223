//! Tests of [`FastPgpe`]: one update by hand, convergence, determinism, the two modes.

use super::*;

fn sphere_fitness(pop: &[f32], dim: usize, out: &mut [f64]) {
    for (f, row) in out.iter_mut().zip(pop.chunks_exact(dim)) {
        *f = -row
            .iter()
            .map(|&x| f64::from(x) * f64::from(x))
            .sum::<f64>();
    }
}

#[test]
fn one_update_by_hand() {
    // 2 parameters, 2 pairs; α = 0.3 > v_max = 0.15 so the velocity is clipped.
    let cfg = FastPgpeConfig {
        popsize: 4,
        center_learning_rate: 0.3,
        ..FastPgpeConfig::default()
    };
    let mu0 = [0.5f32, -1.0];
    let mut es = FastPgpe::new(cfg, &mu0, 11).unwrap();
    let mut pop = es.new_population();
    es.ask(&mut pop).unwrap();
    let stream = NoiseStream::new(11, 0);
    let (mut z0, mut z1) = ([0f32; 2], [0f32; 2]);
    stream.fill(0, 0, &mut z0);
    stream.fill(1, 0, &mut z1);
    let s0 = 0.1f32;
    for i in 0..2 {
        assert_eq!(pop[i], mu0[i] + s0 * z0[i]);
        assert_eq!(pop[2 + i], mu0[i] - s0 * z0[i]);
        assert_eq!(pop[4 + i], mu0[i] + s0 * z1[i]);
        assert_eq!(pop[6 + i], mu0[i] - s0 * z1[i]);
    }
    // Fitness 4, 3, 1, 2 → ranks 3, 2, 0, 1 → w = ½, 1/6, −½, −1/6 (mean 0).
    es.tell(&[4.0, 3.0, 1.0, 2.0]).unwrap();
    // c = (w⁺ − w⁻)/2 = 1/6, −1/6;  d = (w⁺ + w⁻)/2 − 0 = 1/3, −1/3;  K = 2.
    let (c, d) = ([1.0 / 6.0, -1.0 / 6.0], [1.0 / 3.0, -1.0 / 3.0]);
    let z = [z0.map(f64::from), z1.map(f64::from)];
    let s = 0.1f64;
    let g: Vec<f64> = (0..2)
        .map(|i| s * (c[0] * z[0][i] + c[1] * z[1][i]) / 2.0)
        .collect();
    // (ε̃ = half the pair's difference equals σz up to f32 rounding.)
    let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
    // v = 0.9·0 + 0.3·g/‖g‖ has ‖v‖ = 0.3 > 0.15 ⇒ v = 0.15·g/‖g‖.
    for i in 0..2 {
        let v = 0.15 * g[i] / gn;
        assert!((f64::from(es.velocity()[i]) - v).abs() < 1e-6);
        assert!((f64::from(es.center()[i]) - (f64::from(mu0[i]) + v)).abs() < 1e-6);
        let gs = s * (d[0] * (z[0][i].powi(2) - 1.0) + d[1] * (z[1][i].powi(2) - 1.0)) / 2.0;
        let sigma = (s + 0.1 * gs).clamp(0.8 * s, 1.2 * s);
        assert!((f64::from(es.sigma()[i]) - sigma).abs() < 1e-7, "σ{i}");
    }
    assert_eq!(es.generation(), 1);
    // Second step: momentum without clipping when the gradient reverses (‖v‖ ≤ v_max).
    let v1 = es.velocity().to_vec();
    es.ask(&mut pop).unwrap();
    es.tell(&[1.0, 2.0, 3.0, 4.0]).unwrap();
    assert!(es.velocity().iter().zip(&v1).any(|(a, b)| a != b));
    let speed = es.velocity().iter().map(|v| v * v).sum::<f32>().sqrt();
    assert!(speed <= 0.15 + 1e-6);
}

#[test]
fn converges_on_the_sphere() {
    let cfg = FastPgpeConfig {
        popsize: 40,
        center_learning_rate: 0.02,
        max_speed: 0.04,
        ..FastPgpeConfig::default()
    };
    let mut es = FastPgpe::new(cfg, &[1.0; 10], 3).unwrap();
    let mut pop = es.new_population();
    let mut fit = vec![0.0; es.popsize()];
    let start = 10.0;
    for _ in 0..400 {
        es.ask(&mut pop).unwrap();
        sphere_fitness(&pop, es.dim(), &mut fit);
        es.tell(&fit).unwrap();
    }
    let f: f32 = es.center().iter().map(|m| m * m).sum();
    assert!(f < 0.01 * start, "‖μ‖² = {f} after 400 generations");
}

fn run_generations(es: &mut FastPgpe, gens: usize) {
    let mut pop = es.new_population();
    let mut fit = vec![0.0; es.popsize()];
    for _ in 0..gens {
        es.ask(&mut pop).unwrap();
        sphere_fitness(&pop, es.dim(), &mut fit);
        es.tell(&fit).unwrap();
    }
}

fn bits(x: &[f32]) -> Vec<u32> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn identical_for_one_and_two_threads() {
    let cfg = FastPgpeConfig {
        popsize: 20,
        ..FastPgpeConfig::default()
    };
    let init: Vec<f32> = (0..10_000).map(|i| (i % 7) as f32 * 0.1).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut es = FastPgpe::new(cfg.clone(), &init, 5).unwrap();
            run_generations(&mut es, 3);
            let mut pop = es.new_population();
            es.ask(&mut pop).unwrap();
            (
                bits(es.center()),
                bits(es.sigma()),
                bits(es.velocity()),
                bits(&pop),
            )
        })
    };
    assert!(cfg.popsize * init.len() >= PARALLEL_MIN);
    assert_eq!(run(1), run(2));
}

#[test]
fn materialised_equals_streamed() {
    for (dim, popsize) in [(3, 6), (5000, 10)] {
        let cfg = FastPgpeConfig {
            popsize,
            ..FastPgpeConfig::default()
        };
        let init = vec![1.0f32; dim];
        let mut a = FastPgpe::new(cfg.clone(), &init, 9).unwrap();
        let mut b = FastPgpe::new(cfg, &init, 9).unwrap();
        let mut pop = a.new_population();
        let mut row = vec![0.0f32; dim];
        let (mut fa, mut fb) = (vec![0.0; popsize], vec![0.0; popsize]);
        for _ in 0..3 {
            a.ask(&mut pop).unwrap();
            sphere_fitness(&pop, dim, &mut fa);
            let mut c = a.clone();
            let cands = b.ask_streamed();
            for (i, f) in fb.iter_mut().enumerate() {
                cands.fill(i, &mut row);
                assert_eq!(bits(&row), bits(&pop[i * dim..(i + 1) * dim]));
                sphere_fitness(&row, dim, std::slice::from_mut(f));
            }
            let (mut p, mut m) = (vec![0.0f32; dim], vec![0.0f32; dim]);
            cands.fill_pair(popsize / 2 - 1, &mut p, &mut m);
            assert_eq!(
                bits(&p),
                bits(&pop[(popsize - 2) * dim..(popsize - 1) * dim])
            );
            assert_eq!(bits(&m), bits(&pop[(popsize - 1) * dim..]));
            c.tell(&fa).unwrap();
            a.tell_population(&pop, &fa).unwrap();
            b.tell(&fb).unwrap();
            for other in [&b, &c] {
                assert_eq!(bits(a.center()), bits(other.center()));
                assert_eq!(bits(a.sigma()), bits(other.sigma()));
                assert_eq!(bits(a.velocity()), bits(other.velocity()));
            }
        }
    }
}

#[test]
fn errors_name_fields_and_leave_state() {
    let bad = FastPgpeConfig {
        popsize: 3,
        ..FastPgpeConfig::default()
    };
    assert!(bad.validate().unwrap_err().to_string().contains("popsize"));
    let bad = FastPgpeConfig {
        sigma_max_change: 1.0,
        ..FastPgpeConfig::default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("sigma_max_change")
    );
    let toml_err = toml::from_str::<FastPgpeConfig>("popsize = 4\nspeed = 1.0").unwrap_err();
    assert!(toml_err.to_string().contains("speed"));
    let cfg: FastPgpeConfig = toml::from_str("popsize = 8").unwrap();
    assert_eq!(cfg.max_speed, 0.15);

    let mut es = FastPgpe::new(FastPgpeConfig::default(), &[0.0; 4], 1).unwrap();
    assert!(matches!(es.tell(&[0.0; 100]), Err(Error::TellBeforeAsk)));
    let mut pop = vec![0.0; 3];
    assert!(matches!(es.ask(&mut pop), Err(Error::BatchMismatch { .. })));
    let mut pop = es.new_population();
    es.ask(&mut pop).unwrap();
    let before = es.clone();
    let mut fit = vec![0.0; 100];
    fit[7] = f64::NAN;
    assert!(matches!(
        es.tell(&fit),
        Err(Error::NonFiniteReturn { index: 7, .. })
    ));
    assert_eq!(bits(es.center()), bits(before.center()));
    assert!(matches!(
        es.tell(&[0.0; 99]),
        Err(Error::BatchMismatch { .. })
    ));
}

#[test]
fn adam_first_step_moves_each_coordinate_by_the_step_size() {
    // Adam's first bias-corrected step is α·g/(|g| + ϵ) ≈ α·sign(g) per coordinate; the
    // gradient is the one ClipUp sees (same pass 1), so the directions agree.
    let adam = FastPgpeConfig {
        popsize: 8,
        optimizer: CenterOptimizer::Adam,
        center_learning_rate: 0.01,
        ..FastPgpeConfig::default()
    };
    let clipup = FastPgpeConfig {
        optimizer: CenterOptimizer::ClipUp,
        ..adam.clone()
    };
    let init = [0.3f32, -0.2, 1.0];
    let (mut a, mut c) = (
        FastPgpe::new(adam, &init, 4).unwrap(),
        FastPgpe::new(clipup, &init, 4).unwrap(),
    );
    let mut pop = a.new_population();
    let mut fit = vec![0.0; 8];
    a.ask(&mut pop).unwrap();
    sphere_fitness(&pop, 3, &mut fit);
    a.tell_population(&pop, &fit).unwrap();
    c.ask(&mut pop).unwrap();
    c.tell_population(&pop, &fit).unwrap();
    for (i, ((&m, &m0), &v)) in a.center().iter().zip(&init).zip(c.velocity()).enumerate() {
        let step = m - m0;
        assert!((step.abs() - 0.01).abs() < 1e-5, "coordinate {i}: {step}");
        assert_eq!(step.signum(), v.signum());
    }
    assert_eq!(bits(a.sigma()), bits(c.sigma()));
    // Adam converges on the sphere too.
    let mut es = FastPgpe::new(
        FastPgpeConfig {
            popsize: 40,
            optimizer: CenterOptimizer::Adam,
            center_learning_rate: 0.02,
            ..FastPgpeConfig::default()
        },
        &[1.0; 10],
        3,
    )
    .unwrap();
    run_generations(&mut es, 300);
    let f: f32 = es.center().iter().map(|m| m * m).sum();
    assert!(f < 0.1, "‖μ‖² = {f}");
    let bad = FastPgpeConfig {
        adam_beta2: 1.0,
        ..FastPgpeConfig::default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("adam_beta2")
    );
}
