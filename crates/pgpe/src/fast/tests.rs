//! Tests of [`Engine`]: each step by hand, convergence, determinism, the two modes, the
//! former fast PGPE's numbers bit for bit.

use super::shaping::RankShaping;
use super::*;

fn sphere_fitness(pop: &[f32], dim: usize, out: &mut [f64]) {
    for (f, row) in out.iter_mut().zip(pop.chunks_exact(dim)) {
        *f = -row
            .iter()
            .map(|&x| f64::from(x) * f64::from(x))
            .sum::<f64>();
    }
}

fn clipup(learning_rate: f64, max_speed: f64) -> EngineSettings {
    EngineSettings {
        center: CenterStep::ClipUp {
            learning_rate,
            max_speed,
            momentum: 0.9,
        },
        ..EngineSettings::default()
    }
}

fn adam(learning_rate: f64) -> EngineSettings {
    EngineSettings {
        center: CenterStep::Adam {
            learning_rate,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
        },
        ..EngineSettings::default()
    }
}

fn plain(sigma: SigmaStep) -> EngineSettings {
    EngineSettings {
        center: CenterStep::Plain,
        sigma,
        sigma_max_change: None,
        sigma_min: 1e-3,
        ..EngineSettings::default()
    }
}

/// The normals zₖ of pairs 0 and 1 of a generation, coordinates 0 and 1.
fn normals(key: u64, generation: u64) -> [[f64; 2]; 2] {
    let stream = NoiseStream::new(key, generation);
    let (mut z0, mut z1) = ([0f32; 2], [0f32; 2]);
    stream.fill(0, 0, &mut z0);
    stream.fill(1, 0, &mut z1);
    [z0.map(f64::from), z1.map(f64::from)]
}

/// `gens` generations of the peers' flavour (centred ranks, α_σ) on the sphere, the
/// key fixed (as the former seeded fast PGPE drew its noise).
fn run_generations(es: &mut Engine, key: u64, sigma_lr: f64, gens: usize) {
    let mut shaping = RankShaping::new(es.pairs(), sigma_lr).unwrap();
    let mut pop = es.new_population();
    let mut fit = vec![0.0; es.popsize()];
    for _ in 0..gens {
        es.ask(key, &mut pop).unwrap();
        sphere_fitness(&pop, es.dim(), &mut fit);
        let (a, b) = shaping.shape(&fit).unwrap();
        es.tell(Some(&pop), a, b).unwrap();
    }
}

fn bits(x: &[f32]) -> Vec<u32> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn one_clipup_update_by_hand() {
    // 2 parameters, 2 pairs; α = 0.3 > v_max = 0.15 so the velocity is clipped.
    let mu0 = [0.5f32, -1.0];
    let mut es = Engine::new(clipup(0.3, 0.15), &mu0, 0.1, 2).unwrap();
    let mut pop = es.new_population();
    es.ask(11, &mut pop).unwrap();
    let z = normals(11, 0);
    let s0 = 0.1f32;
    for i in 0..2 {
        let z = [z[0][i] as f32, z[1][i] as f32];
        assert_eq!(pop[i], mu0[i] + s0 * z[0]);
        assert_eq!(pop[2 + i], mu0[i] - s0 * z[0]);
        assert_eq!(pop[4 + i], mu0[i] + s0 * z[1]);
        assert_eq!(pop[6 + i], mu0[i] - s0 * z[1]);
    }
    // Fitness 4, 3, 1, 2 → w = ½, 1/6, −½, −1/6 → a = 1/12, −1/12; b = α_σ·(1/6, −1/6).
    let mut shaping = RankShaping::new(2, 0.1).unwrap();
    let (a, b) = shaping.shape(&[4.0, 3.0, 1.0, 2.0]).unwrap();
    es.tell(None, a, b).unwrap();
    let (a, b) = ([1.0 / 12.0, -1.0 / 12.0], [1.0 / 60.0, -1.0 / 60.0]);
    let s = 0.1f64;
    // (ε̃ = half the pair's difference equals σz up to f32 rounding.)
    let g: Vec<f64> = (0..2)
        .map(|i| s * (a[0] * z[0][i] + a[1] * z[1][i]))
        .collect();
    let gn = (g[0] * g[0] + g[1] * g[1]).sqrt();
    // v = 0.9·0 + 0.3·g/‖g‖ has ‖v‖ = 0.3 > 0.15 ⇒ v = 0.15·g/‖g‖.
    for i in 0..2 {
        let v = 0.15 * g[i] / gn;
        assert!((f64::from(es.velocity()[i]) - v).abs() < 1e-6);
        assert!((f64::from(es.center()[i]) - (f64::from(mu0[i]) + v)).abs() < 1e-6);
        // σ + Σ b (ε̃² − σ²)/σ = σ + σ Σ b (z² − 1), clipped to ±20 %.
        let ds = s * (b[0] * (z[0][i].powi(2) - 1.0) + b[1] * (z[1][i].powi(2) - 1.0));
        let sigma = (s + ds).clamp(0.8 * s, 1.2 * s);
        assert!((f64::from(es.sigma()[i]) - sigma).abs() < 1e-7, "σ{i}");
    }
    assert_eq!(es.generation(), 1);
    // Second step: momentum without clipping when the gradient reverses (‖v‖ ≤ v_max).
    let v1 = es.velocity().to_vec();
    es.ask(11, &mut pop).unwrap();
    let (a, b) = shaping.shape(&[1.0, 2.0, 3.0, 4.0]).unwrap();
    es.tell(Some(&pop), a, b).unwrap();
    assert!(es.velocity().iter().zip(&v1).any(|(a, b)| a != b));
    let speed = es.velocity().iter().map(|v| v * v).sum::<f32>().sqrt();
    assert!(speed <= 0.15 + 1e-6);
}

#[test]
fn plain_additive_step_with_weight_decay_by_hand() {
    // μ ← μ + Σ a ε̃ − λμ; σ ← clip(σ + Σ b (ε̃² − σ²)/σ, σ_min, σ_max).
    let settings = EngineSettings {
        weight_decay: 0.5,
        sigma_max: 0.105,
        ..plain(SigmaStep::Additive)
    };
    let mu0 = [0.5f32, -1.0];
    let mut es = Engine::new(settings, &mu0, 0.1, 2).unwrap();
    let mut pop = es.new_population();
    es.ask(3, &mut pop).unwrap();
    let z = normals(3, 0);
    let (a, b) = ([2.0f32, -1.0], [0.25f32, 0.5]);
    es.tell(Some(&pop), &a, &b).unwrap();
    let s = 0.1f64;
    for i in 0..2 {
        let (a, b) = (a.map(f64::from), b.map(f64::from));
        let m0 = f64::from(mu0[i]);
        let mu = m0 + s * (a[0] * z[0][i] + a[1] * z[1][i]) - 0.5 * m0;
        assert!((f64::from(es.center()[i]) - mu).abs() < 1e-6, "μ{i}");
        let sigma = s + s * (b[0] * (z[0][i].powi(2) - 1.0) + b[1] * (z[1][i].powi(2) - 1.0));
        let sigma = sigma.clamp(1e-3, 0.105);
        assert!((f64::from(es.sigma()[i]) - sigma).abs() < 1e-7, "σ{i}");
    }
    assert!(es.velocity().is_empty());
    // Zero coefficients: only the decay acts, μ ← μ − λμ exactly as f32 computes it,
    // and σ stays (ε̃ enters with weight 0).
    let (mu1, s1) = (es.center().to_vec(), es.sigma().to_vec());
    es.ask(4, &mut pop).unwrap();
    es.tell(None, &[0.0; 2], &[0.0; 2]).unwrap();
    for i in 0..2 {
        assert_eq!(es.center()[i], mu1[i] + (0.0 - 0.5 * mu1[i]));
        assert_eq!(es.sigma()[i], s1[i]);
    }
    // The lower bound: a large negative b drives σ + Σ b(ε̃² − σ²)/σ below σ_min.
    es.ask(5, &mut pop).unwrap();
    es.tell(None, &[0.0; 2], &[-1e6; 2]).unwrap();
    let z = normals(5, 2);
    for i in 0..2 {
        let free = s1[i] as f64 * (1.0 - 1e6 * (z[0][i].powi(2) + z[1][i].powi(2) - 2.0));
        assert!(!(1e-3..=0.105).contains(&free), "not a bound test: {free}");
        assert!(es.sigma()[i] == 1e-3 || es.sigma()[i] == 0.105);
    }
}

#[test]
fn multiplicative_sigma_step_by_hand() {
    // σ ← σ·exp(½ Σ b (ε̃²/σ² − 1)) = σ·exp(½ Σ b (z² − 1)), then the relative clip.
    for (max_change, b) in [(None, [0.3f32, -0.2]), (Some(0.01), [3.0, 3.0])] {
        let settings = EngineSettings {
            sigma_max_change: max_change,
            ..plain(SigmaStep::Multiplicative)
        };
        let mut es = Engine::new(settings, &[0.0, 0.0], 0.2, 2).unwrap();
        let mut pop = es.new_population();
        es.ask(8, &mut pop).unwrap();
        es.tell(Some(&pop), &[0.0; 2], &b).unwrap();
        let z = normals(8, 0);
        let b = b.map(f64::from);
        for (i, &got) in es.sigma().iter().enumerate() {
            let x = 0.5 * (b[0] * (z[0][i].powi(2) - 1.0) + b[1] * (z[1][i].powi(2) - 1.0));
            let mut sigma = 0.2 * x.exp();
            if let Some(c) = max_change {
                assert!((sigma / 0.2 - 1.0).abs() > c, "not a clip test");
                sigma = sigma.clamp(0.2 * (1.0 - c), 0.2 * (1.0 + c));
            }
            let got = f64::from(got);
            assert!((got - sigma).abs() < 1e-6 * sigma, "σ{i}: {got} vs {sigma}");
        }
        assert_eq!(bits(es.center()), bits(&[0.0, 0.0]));
    }
}

#[test]
fn weight_decay_enters_the_gradient_of_adam_and_clipup() {
    // Zero μ coefficients ⇒ g = −λμ: Adam's first step is α·g/(|g| + ϵ) ≈ −α·sign(μ);
    // ClipUp's is v = α·g/‖g‖ (‖v‖ = α ≤ v_max).
    let init = [0.3f32, -0.2, 1.0];
    let decayed = |s: EngineSettings| {
        let mut es = Engine::new(
            EngineSettings {
                weight_decay: 0.1,
                ..s
            },
            &init,
            0.1,
            4,
        )
        .unwrap();
        let mut pop = es.new_population();
        es.ask(1, &mut pop).unwrap();
        es.tell(Some(&pop), &[0.0; 4], &[0.0; 4]).unwrap();
        es
    };
    let a = decayed(adam(0.01));
    let c = decayed(clipup(0.05, 0.15));
    let norm = init.iter().map(|m| f64::from(m * m)).sum::<f64>().sqrt();
    for (i, &m0) in init.iter().enumerate() {
        let step = f64::from(a.center()[i] - m0);
        assert!(
            (step + 0.01 * f64::from(m0.signum())).abs() < 1e-6,
            "Adam {i}: {step}"
        );
        let v = -0.05 * f64::from(m0) / norm;
        assert!((f64::from(c.velocity()[i]) - v).abs() < 1e-7, "ClipUp {i}");
        assert_eq!(c.center()[i], m0 + c.velocity()[i]);
    }
    assert_eq!(bits(a.sigma()), bits(&[0.1; 3]));
}

#[test]
fn converges_on_the_sphere() {
    let mut es = Engine::new(clipup(0.02, 0.04), &[1.0; 10], 0.1, 20).unwrap();
    let mut shaping = RankShaping::new(20, 0.1).unwrap();
    let mut pop = es.new_population();
    let mut fit = vec![0.0; es.popsize()];
    for key in 0..400 {
        es.ask(key, &mut pop).unwrap();
        sphere_fitness(&pop, es.dim(), &mut fit);
        let (a, b) = shaping.shape(&fit).unwrap();
        es.tell(Some(&pop), a, b).unwrap();
    }
    let f: f32 = es.center().iter().map(|m| m * m).sum();
    assert!(f < 0.01 * 10.0, "‖μ‖² = {f} after 400 generations");
    // Adam too.
    let mut es = Engine::new(adam(0.02), &[1.0; 10], 0.1, 20).unwrap();
    run_generations(&mut es, 3, 0.1, 300);
    let f: f32 = es.center().iter().map(|m| m * m).sum();
    assert!(f < 0.1, "Adam: ‖μ‖² = {f}");
}

/// FNV-1a (64 bit) of the bits of μ, σ and the velocity.
fn state_hash(es: &Engine) -> [u64; 3] {
    [es.center(), es.sigma(), es.velocity()].map(|x| {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for b in x.iter().flat_map(|v| v.to_bits().to_le_bytes()) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x100_0000_01b3);
        }
        h
    })
}

#[test]
fn reproduces_the_former_fast_pgpe_bit_for_bit() {
    // Hashes of (μ, σ, v) after 5 generations on the sphere from μ = (i mod 7)/10,
    // seed (now: fixed key) 5, recorded with the former `FastPgpe`, whose tell formed
    // the same coefficients from centred ranks and stepped σ + α_σ·(Σ b̂ₖ(ε̃²−σ²))/σ.
    // The engine takes α_σ inside bₖ = α_σ b̂ₖ: for α_σ = ½ that is the same bits.
    let recorded = [
        (
            "clipup",
            7,
            6,
            [
                0x49a5_2487_5ede_055f,
                0x8d45_5b9c_469e_3179,
                0x8356_e0b3_a3b3_b091,
            ],
        ),
        (
            "clipup",
            10_000,
            20,
            [
                0x4117_915f_84f4_7eef,
                0xfb08_13b9_4ed0_7005,
                0xe5cd_8ace_17ca_eb1e,
            ],
        ),
        (
            "adam",
            7,
            6,
            [
                0x5585_bfa5_cc9f_6e63,
                0x635f_56ea_63a9_2c91,
                0x6d3e_f0df_b77c_aa6a,
            ],
        ),
        (
            "adam",
            10_000,
            20,
            [
                0xb517_d932_157c_9b43,
                0x3d27_a84a_7d49_6b7e,
                0xa5ba_982e_a181_29c9,
            ],
        ),
    ];
    for (center, dim, popsize, want) in recorded {
        let settings = match center {
            "clipup" => EngineSettings::default(),
            _ => adam(0.01),
        };
        let init: Vec<f32> = (0..dim).map(|i| (i % 7) as f32 * 0.1).collect();
        let mut es = Engine::new(settings, &init, 0.1, popsize / 2).unwrap();
        run_generations(&mut es, 5, 0.5, 5);
        assert_eq!(state_hash(&es), want, "{center} {dim}×{popsize}");
    }
    const { assert!(10_000 * 20 >= PARALLEL_MIN) };
    // With the default α_σ = 0.1 the rounding of α_σ·Σ differs from Σ α_σ·: the former
    // μ and σ of the 7 × 6 run (recorded bits) agree to 1 ulp, but not all bit for bit.
    let former_mu = [
        0x3c8f_828a,
        0xbd02_0ff6,
        0x3eab_ff5a,
        0x3e33_e87f,
        0x3e25_5ce3,
        0x3e18_6ab6,
        0x3e80_ec9a,
    ];
    let former_sigma = [
        0x3dcd_157f,
        0x3dc6_56d3,
        0x3dcd_83ec,
        0x3dc8_de9a,
        0x3dcb_5254,
        0x3dcf_7b73,
        0x3dcb_e069,
    ];
    let init: Vec<f32> = (0..7).map(|i| i as f32 * 0.1).collect();
    let mut es = Engine::new(EngineSettings::default(), &init, 0.1, 3).unwrap();
    run_generations(&mut es, 5, 0.1, 5);
    let now: Vec<u32> = bits(es.center())
        .into_iter()
        .chain(bits(es.sigma()))
        .collect();
    let former: Vec<u32> = former_mu.into_iter().chain(former_sigma).collect();
    assert_ne!(now, former);
    for (a, b) in now.iter().zip(&former) {
        assert!(a.abs_diff(*b) <= 1, "{a:#x} vs {b:#x}");
    }
}

#[test]
fn identical_for_one_and_two_threads() {
    let init: Vec<f32> = (0..10_000).map(|i| (i % 7) as f32 * 0.1).collect();
    let run = |threads: usize, settings: EngineSettings| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut es = Engine::new(settings, &init, 0.1, 10).unwrap();
            run_generations(&mut es, 5, 0.1, 3);
            let mut pop = es.new_population();
            es.ask(6, &mut pop).unwrap();
            (
                bits(es.center()),
                bits(es.sigma()),
                bits(es.velocity()),
                bits(&pop),
            )
        })
    };
    assert!(20 * init.len() >= PARALLEL_MIN);
    let decayed_plain = EngineSettings {
        weight_decay: 0.01,
        ..plain(SigmaStep::Multiplicative)
    };
    let table = EngineSettings {
        noise: EngineNoise::Table { size: 1 << 16 },
        ..EngineSettings::default()
    };
    for settings in [EngineSettings::default(), adam(0.01), decayed_plain, table] {
        assert_eq!(run(1, settings), run(2, settings), "{settings:?}");
    }
}

#[test]
fn materialised_equals_streamed() {
    let noises = [EngineNoise::Counter, EngineNoise::Table { size: 1 << 14 }];
    for ((dim, popsize), noise) in [(3, 6), (5000, 10)]
        .into_iter()
        .flat_map(|cell| noises.map(|n| (cell, n)))
    {
        let init = vec![1.0f32; dim];
        let settings = EngineSettings {
            weight_decay: 0.01,
            noise,
            ..EngineSettings::default()
        };
        let mut a = Engine::new(settings, &init, 0.1, popsize / 2).unwrap();
        let mut b = a.clone();
        let mut shaping = RankShaping::new(popsize / 2, 0.1).unwrap();
        let mut pop = a.new_population();
        let mut row = vec![0.0f32; dim];
        let (mut fa, mut fb) = (vec![0.0; popsize], vec![0.0; popsize]);
        for key in [9, 1 << 40, u64::MAX] {
            a.ask(key, &mut pop).unwrap();
            sphere_fitness(&pop, dim, &mut fa);
            let mut c = a.clone();
            let cands = b.ask_streamed(key);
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
            // The owned generator, also through serde (the table rebuilt from its key).
            let owned = cands.to_owned();
            let sent: StreamedCandidates =
                serde_json::from_str(&serde_json::to_string(&owned).unwrap()).unwrap();
            assert_eq!(sent, owned);
            let mut wide = vec![0.0f64; dim];
            for g in [&owned, &sent] {
                g.fill(popsize - 1, &mut wide);
                let narrow: Vec<f32> = wide.iter().map(|&x| x as f32).collect();
                assert_eq!(bits(&narrow), bits(&pop[(popsize - 1) * dim..]));
            }
            let (cm, cs) = shaping.shape(&fa).unwrap();
            c.tell(None, cm, cs).unwrap();
            a.tell(Some(&pop), cm, cs).unwrap();
            let (cm, cs) = shaping.shape(&fb).unwrap();
            b.tell(None, cm, cs).unwrap();
            for other in [&b, &c] {
                assert_eq!(bits(a.center()), bits(other.center()));
                assert_eq!(bits(a.sigma()), bits(other.sigma()));
                assert_eq!(bits(a.velocity()), bits(other.velocity()));
            }
        }
    }
}

#[test]
fn the_key_selects_the_noise_and_tell_uses_the_last_asks() {
    let mut es = Engine::new(EngineSettings::default(), &[0.0; 8], 0.1, 2).unwrap();
    let (mut p1, mut p2, mut again) = (
        es.new_population(),
        es.new_population(),
        es.new_population(),
    );
    es.ask(1, &mut p1).unwrap();
    es.ask(2, &mut p2).unwrap();
    assert_ne!(bits(&p1), bits(&p2));
    es.ask(1, &mut again).unwrap();
    assert_eq!(bits(&p1), bits(&again));
    // Ask with 2 after 1: tell regenerates generation 0 of key 2 (as an engine that
    // only asked with 2).
    let mut only2 = es.clone();
    es.ask(2, &mut p2).unwrap();
    only2.ask(2, &mut again).unwrap();
    let (a, b) = ([0.5f32, -0.25], [0.1f32, 0.2]);
    es.tell(None, &a, &b).unwrap();
    only2.tell(Some(&again), &a, &b).unwrap();
    assert_eq!(state_hash(&es), state_hash(&only2));
    // The same key in the next generation draws new noise (the generation counter).
    es.ask(1, &mut again).unwrap();
    let z = normals(1, 1);
    let z0: Vec<f32> = (0..2)
        .map(|i| es.center()[i] + es.sigma()[i] * z[0][i] as f32)
        .collect();
    assert_eq!(bits(&again[..2]), bits(&z0));
    assert_ne!(bits(&again), bits(&p1));
}

#[test]
fn errors_name_fields_and_leave_state() {
    let field = |s: EngineSettings| s.validate().unwrap_err().to_string();
    let ok = EngineSettings::default();
    assert!(field(clipup(0.0, 0.15)).contains("learning_rate"));
    assert!(field(clipup(0.1, f64::NAN)).contains("max_speed"));
    let bad_adam = EngineSettings {
        center: CenterStep::Adam {
            learning_rate: 0.1,
            beta1: 0.9,
            beta2: 1.0,
            epsilon: 1e-8,
        },
        ..ok
    };
    assert!(field(bad_adam).contains("beta2"));
    let cases = [
        (
            EngineSettings {
                weight_decay: -0.1,
                ..ok
            },
            "weight_decay",
        ),
        (
            EngineSettings {
                sigma_min: -1.0,
                ..ok
            },
            "sigma_min",
        ),
        (
            EngineSettings {
                sigma_min: 2.0,
                sigma_max: 1.0,
                ..ok
            },
            "sigma_max",
        ),
        (
            EngineSettings {
                sigma_max_change: Some(1.0),
                ..ok
            },
            "sigma_max_change",
        ),
        (
            EngineSettings {
                sigma_max_change: None,
                ..ok
            },
            "sigma_min",
        ),
    ];
    for (s, name) in cases {
        assert!(field(s).contains(name), "{name}: {}", field(s));
    }
    let new_err = |init: &[f32], sigma: f32, pairs: usize| {
        Engine::new(ok, init, sigma, pairs).unwrap_err().to_string()
    };
    assert!(new_err(&[], 0.1, 2).contains("init"));
    assert!(new_err(&[f32::NAN], 0.1, 2).contains("init"));
    assert!(new_err(&[0.0], 0.0, 2).contains("sigma_init"));
    assert!(new_err(&[0.0], 0.1, 0).contains("pairs"));
    let bounded = EngineSettings {
        sigma_max: 0.05,
        ..ok
    };
    assert!(
        Engine::new(bounded, &[0.0], 0.1, 1)
            .unwrap_err()
            .to_string()
            .contains("sigma_init")
    );

    let mut es = Engine::new(ok, &[0.0; 4], 0.1, 3).unwrap();
    assert!(matches!(
        es.tell(None, &[0.0; 3], &[0.0; 3]),
        Err(Error::TellBeforeAsk)
    ));
    let mut pop = vec![0.0; 3];
    assert!(matches!(
        es.ask(0, &mut pop),
        Err(Error::BatchMismatch { .. })
    ));
    let mut pop = es.new_population();
    es.ask(0, &mut pop).unwrap();
    let before = es.clone();
    let tell_err = |es: &mut Engine, pop: Option<&[f32]>, a: &[f32], b: &[f32]| {
        es.tell(pop, a, b).unwrap_err().to_string()
    };
    assert!(tell_err(&mut es, None, &[0.0; 2], &[0.0; 3]).contains("coef_mu"));
    assert!(tell_err(&mut es, None, &[0.0; 3], &[0.0, f32::INFINITY, 0.0]).contains("coef_sigma"));
    assert!(matches!(
        es.tell(Some(&pop[1..]), &[0.0; 3], &[0.0; 3]),
        Err(Error::BatchMismatch { .. })
    ));
    assert_eq!(state_hash(&es), state_hash(&before));
    assert_eq!(es.generation(), 0);
    es.tell(Some(&pop), &[0.0; 3], &[0.0; 3]).unwrap();
    assert_eq!(es.generation(), 1);
    assert!(matches!(
        es.tell(None, &[0.0; 3], &[0.0; 3]),
        Err(Error::TellBeforeAsk)
    ));
}

#[test]
fn table_noise_is_unbiased_on_a_linear_objective() {
    // f(θ) = c·θ; with aₖ = (f₊ − f₋)/(2Kσ²) the step g = Σₖ aₖ ε̃ₖ has mean c, the true
    // gradient. The tables are small (8241 normals for 8 pairs of 50: each run of 50
    // generations reads 20000 normals from them), so the steps of one run are not
    // independent: the standard error is taken between 80 runs, each with its own table
    // (drawn from its first key), and the mean step matches c within it.
    let (dim, pairs, gens, runs) = (50usize, 8usize, 50usize, 80usize);
    let c: Vec<f64> = (0..dim)
        .map(|i| ((i * 37 % 11) as f64 - 5.0) / 5.0)
        .collect();
    let settings = EngineSettings {
        noise: EngineNoise::Table {
            size: dim - 1 + pairs * table::MIN_STRATUM,
        },
        ..plain(SigmaStep::Additive)
    };
    let sigma = 0.5f32;
    let s2 = f64::from(sigma) * f64::from(sigma);
    let f = |row: &[f32]| -> f64 { row.iter().zip(&c).map(|(&x, c)| f64::from(x) * c).sum() };
    let (mut a, b) = (vec![0f32; pairs], vec![0f32; pairs]);
    let (mut sum, mut sum_sq) = (vec![0.0f64; dim], vec![0.0f64; dim]);
    for run in 0..runs as u64 {
        let mut es = Engine::new(settings, &vec![0.0; dim], sigma, pairs).unwrap();
        let mut pop = es.new_population();
        let mut mean = vec![0.0f64; dim];
        for g in 0..gens as u64 {
            es.ask(run << 32 | g, &mut pop).unwrap();
            for (a, rows) in a.iter_mut().zip(pop.chunks_exact(2 * dim)) {
                *a = ((f(&rows[..dim]) - f(&rows[dim..])) / (2.0 * pairs as f64 * s2)) as f32;
            }
            let before = es.center().to_vec();
            es.tell(Some(&pop), &a, &b).unwrap();
            for ((m, &x), &x0) in mean.iter_mut().zip(es.center()).zip(&before) {
                *m += f64::from(x - x0) / gens as f64;
            }
        }
        assert_eq!(es.sigma(), vec![sigma; dim], "σ is not stepped (b = 0)");
        for ((s, q), m) in sum.iter_mut().zip(sum_sq.iter_mut()).zip(&mean) {
            *s += m;
            *q += m * m;
        }
    }
    let r = runs as f64;
    let mut chi2 = 0.0;
    for ((s, q), c) in sum.iter().zip(&sum_sq).zip(&c) {
        let mean = s / r;
        let se = ((q / r - mean * mean) * r / (r - 1.0) / r).sqrt();
        let z = (mean - c) / se;
        assert!(z.abs() < 4.5, "coordinate off by {z} standard errors");
        chi2 += z * z;
    }
    // Σ z² over 50 coordinates (t with 79 degrees of freedom): mean ≈ 51, sd ≈ 10.5
    // when the estimate is unbiased.
    assert!(chi2 < 95.0, "χ² = {chi2}");
}

#[test]
fn table_state_round_trips_without_the_table() {
    let settings = EngineSettings {
        noise: EngineNoise::Table { size: 1 << 15 },
        ..EngineSettings::default()
    };
    let mut es = Engine::new(settings, &[0.5; 40], 0.1, 6).unwrap();
    run_generations(&mut es, 3, 0.1, 4);
    let json = serde_json::to_string(&es).unwrap();
    assert!(
        json.len() < 4000,
        "the table is not written: {} bytes",
        json.len()
    );
    let mut back: Engine = serde_json::from_str(&json).unwrap();
    run_generations(&mut es, 4, 0.1, 3);
    run_generations(&mut back, 4, 0.1, 3);
    assert_eq!(state_hash(&es), state_hash(&back));
    // Read back between ask and tell: the offsets are recomputed.
    let mut pop = es.new_population();
    es.ask(8, &mut pop).unwrap();
    let mut back: Engine = serde_json::from_str(&serde_json::to_string(&es).unwrap()).unwrap();
    let (a, b) = ([0.1f32; 6], [0.01f32; 6]);
    es.tell(Some(&pop), &a, &b).unwrap();
    back.tell(None, &a, &b).unwrap();
    assert_eq!(state_hash(&es), state_hash(&back));
    // Counter noise writes neither field (older checkpoints read back unchanged).
    let counter = Engine::new(EngineSettings::default(), &[0.5; 4], 0.1, 2).unwrap();
    let json = serde_json::to_string(&counter).unwrap();
    assert!(!json.contains("table") && !json.contains("noise"), "{json}");
    // Too small a table is refused, naming the field.
    let small = EngineSettings {
        noise: EngineNoise::Table { size: 1000 },
        ..EngineSettings::default()
    };
    let err = Engine::new(small, &[0.5; 4], 0.1, 2)
        .unwrap_err()
        .to_string();
    assert!(err.contains("table_size"), "{err}");
}
