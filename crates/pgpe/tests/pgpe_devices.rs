//! Hand-computed single updates of every device of the one PGPE beyond the paper: the
//! rank-type shapings, the batch-mean and optimal baselines, the mean reduction, ClipUp,
//! Adam, weight decay, the multiplicative σ rule and σ bounds, super-symmetric sampling,
//! IW-PGPE sample reuse, counter-based noise and the f32 engine. Each test reads the
//! perturbations off the asked candidates and recomputes the step from the equations.

use pgpe::rng::{Rng, rng_from_seed};
use pgpe::strategy::{
    Baseline, Noise, Numbers, Optimizer, Pgpe, PgpeConfig, PgpeSampling, Population, Preset,
    Reduction, Shaping, SigmaUpdate, StepScale, Strategy,
};

fn close(a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol * (1.0 + y.abs()), "{a:?} != {b:?}");
    }
}

fn pgpe(config: PgpeConfig, mu: &[f64]) -> Pgpe {
    Pgpe::new(config, mu.to_vec(), None).unwrap()
}

/// Asks once; the rows of the population.
fn ask(p: &mut Pgpe, rng: &mut Rng) -> Vec<Vec<f64>> {
    let mut pop = Population::new();
    p.ask(rng, &mut pop);
    pop.rows().map(<[f64]>::to_vec).collect()
}

fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

fn norm(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn clipup_preset_first_step_by_hand() {
    // One pair, r⁺ > r⁻: centred ranks w = (½, −½), c = (w⁺ − w⁻)/2 = ½, g = ½ε;
    // ClipUp from v = 0: v = α·g/‖g‖ = 0.075·ε/‖ε‖ (below v_max = 0.15).
    // σ: the pair's mean utility 0 equals the batch mean, so σ does not move.
    let cfg = PgpeConfig {
        samples: 2,
        ..Preset::ClipUp.config()
    };
    let mu = [0.5, -1.0, 2.0];
    let mut p = pgpe(cfg, &mu);
    assert!((p.sigma()[0] - 2.25 / 3f64.sqrt()).abs() < 1e-15);
    let sigma = p.sigma().to_vec();
    let mut rng = rng_from_seed(3);
    let rows = ask(&mut p, &mut rng);
    let eps = sub(&rows[0], &mu);
    p.tell(&[1.0, 0.0]).unwrap();
    let n = norm(&eps);
    let want: Vec<f64> = mu
        .iter()
        .zip(&eps)
        .map(|(m, e)| m + 0.075 * e / n)
        .collect();
    close(p.center(), &want, 1e-14);
    assert_eq!(p.sigma(), &sigma[..]);
}

#[test]
fn clipup_in_units_of_sigma_steps_by_mean_sigma_over_sigma_init() {
    // While σ = σ_init (one pair: σ never moves, as above) the σ-relative step is the
    // absolute one; after σ has shrunk, ClipUp's α and v_max shrink with mean(σ).
    let absolute = PgpeConfig {
        samples: 2,
        ..Preset::ClipUp.config()
    };
    let relative = PgpeConfig {
        step_scale: StepScale::Sigma,
        ..absolute.clone()
    };
    let mu = [0.5, -1.0, 2.0];
    let (mut a, mut r) = (pgpe(absolute, &mu), pgpe(relative, &mu));
    let (mut rng_a, mut rng_r) = (rng_from_seed(3), rng_from_seed(3));
    for _ in 0..3 {
        ask(&mut a, &mut rng_a);
        ask(&mut r, &mut rng_r);
        a.tell(&[1.0, 0.0]).unwrap();
        r.tell(&[1.0, 0.0]).unwrap();
        close(r.center(), a.center(), 1e-14);
    }
    // On the sphere the σ-relative centre settles far closer than ClipUp's α = 0.075.
    let sphere = |x: &[f64]| -x.iter().map(|v| v * v).sum::<f64>();
    let run = |step_scale| {
        let cfg = PgpeConfig {
            step_scale,
            ..Preset::ClipUp.config()
        };
        let mut p = pgpe(cfg, &[1.0, -2.0, 0.5, 3.0, -1.5]);
        let mut rng = rng_from_seed(11);
        for _ in 0..2500 {
            let returns: Vec<f64> = ask(&mut p, &mut rng).iter().map(|x| sphere(x)).collect();
            p.tell(&returns).unwrap();
        }
        norm(p.center())
    };
    let (far, near) = (run(StepScale::Absolute), run(StepScale::Sigma));
    assert!(near < 1e-5 && far > 1e-3, "absolute {far}, sigma {near}");
}

#[test]
fn clipup_never_moves_faster_than_v_max_and_sigma_change_is_clipped() {
    let cfg = PgpeConfig {
        max_speed: Some(0.05),
        learning_rate: 0.2,
        ..Preset::ClipUp.config()
    };
    let mut p = pgpe(cfg, &[0.0; 6]);
    let mut rng = rng_from_seed(4);
    let mut noise = rng_from_seed(5);
    for _ in 0..200 {
        let before = p.center().to_vec();
        let sigma = p.sigma().to_vec();
        let rows = ask(&mut p, &mut rng);
        let returns: Vec<f64> = rows
            .iter()
            .map(|_| pgpe::rng::standard_normal(&mut noise).abs())
            .collect();
        p.tell(&returns).unwrap();
        assert!(norm(&sub(p.center(), &before)) <= 0.05 * (1.0 + 1e-12));
        for (s, s0) in p.sigma().iter().zip(&sigma) {
            assert!(*s >= 0.8 * s0 * (1.0 - 1e-12) && *s <= 1.2 * s0 * (1.0 + 1e-12));
        }
    }
}

#[test]
fn adam_first_step_by_hand() {
    // One pair, shaping none, batch-mean baseline, Adam: g = (r⁺ − r⁻)/2·ε; step t = 1
    // moves each coordinate by α·g/(|g| + ϵ).
    let cfg = PgpeConfig {
        optimizer: Optimizer::Adam,
        learning_rate: 0.01,
        shaping: Shaping::None,
        baseline: Baseline::BatchMean,
        ..PgpeConfig::default()
    };
    let mu = [1.0, 2.0];
    let mut p = pgpe(cfg, &mu);
    let mut rng = rng_from_seed(6);
    let rows = ask(&mut p, &mut rng);
    let eps = sub(&rows[0], &mu);
    p.tell(&[3.0, 1.0]).unwrap();
    let want: Vec<f64> = mu
        .iter()
        .zip(&eps)
        .map(|(m, e)| {
            let g = 1.0 * e;
            m + 0.01 * g / (g.abs() + 1e-8)
        })
        .collect();
    close(p.center(), &want, 1e-14);
}

/// One update seen from outside: μ₀, the ε rows, σ₀, then μ₁, σ₁.
struct Step {
    mu: Vec<f64>,
    eps: Vec<Vec<f64>>,
    sigma: Vec<f64>,
    new_mu: Vec<f64>,
    new_sigma: Vec<f64>,
}

/// A plain-sampling PGPE of three samples with the given shaping and baseline, one tell of
/// `returns`.
fn plain_step(shaping: Shaping, baseline: Baseline, reduction: Reduction, returns: &[f64]) -> Step {
    let cfg = PgpeConfig {
        sampling: PgpeSampling::Plain,
        samples: returns.len(),
        shaping,
        baseline,
        reduction,
        sigma_update: SigmaUpdate::Always,
        sigma_init: 1.0,
        ..PgpeConfig::default()
    };
    let mu = vec![0.5, -0.5];
    let mut p = pgpe(cfg, &mu);
    let sigma = p.sigma().to_vec();
    let mut rng = rng_from_seed(7);
    let eps: Vec<Vec<f64>> = ask(&mut p, &mut rng).iter().map(|r| sub(r, &mu)).collect();
    p.tell(returns).unwrap();
    Step {
        mu,
        eps,
        sigma,
        new_mu: p.center().to_vec(),
        new_sigma: p.sigma().to_vec(),
    }
}

/// μ + α Σ fₙ εₙ and σ + α_σ Σ fₙ (εₙ² − σ²)/σ for signals f (α = 0.2, α_σ = 0.1).
fn expected(mu: &[f64], eps: &[Vec<f64>], sigma: &[f64], f: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut m = mu.to_vec();
    let mut s = sigma.to_vec();
    for (e, f) in eps.iter().zip(f) {
        for i in 0..m.len() {
            m[i] += 0.2 * f * e[i];
            s[i] += 0.1 * f * (e[i] * e[i] - sigma[i] * sigma[i]) / sigma[i];
        }
    }
    (m, s)
}

#[test]
fn centred_ranks_z_scores_and_nes_utilities_by_hand() {
    let returns = [5.0, -1.0, 2.0];
    // ranks: −1 → 0, 2 → 1, 5 → 2; w = rank/2 − ½ = (½, −½, 0); batch-mean baseline 0.
    let Step {
        mu,
        eps,
        sigma,
        new_mu: m,
        new_sigma: s,
    } = plain_step(
        Shaping::CentredRanks,
        Baseline::BatchMean,
        Reduction::Sum,
        &returns,
    );
    let (wm, ws) = expected(&mu, &eps, &sigma, &[0.5, -0.5, 0.0]);
    close(&m, &wm, 1e-14);
    close(&s, &ws, 1e-14);
    // z-scores: mean 2, population std √6: (3, −3, 0)/√6, mean 0.
    let Step {
        mu,
        eps,
        sigma,
        new_mu: m,
        new_sigma: s,
    } = plain_step(
        Shaping::ZScore,
        Baseline::BatchMean,
        Reduction::Sum,
        &returns,
    );
    let r6 = 6f64.sqrt();
    let (wm, ws) = expected(&mu, &eps, &sigma, &[3.0 / r6, -3.0 / r6, 0.0]);
    close(&m, &wm, 1e-14);
    close(&s, &ws, 1e-14);
    // NES, λ = 3: raw max(0, ln 2.5 − ln k) for ranks k = 1, 2, 3 of (5, 2, −1):
    // ln 2.5, ln 1.25, 0; normalised to sum 1, minus 1/3.
    let (a, b) = (2.5f64.ln(), 1.25f64.ln());
    let u = [a / (a + b) - 1.0 / 3.0, -1.0 / 3.0, b / (a + b) - 1.0 / 3.0];
    let Step {
        mu,
        eps,
        sigma,
        new_mu: m,
        new_sigma: s,
    } = plain_step(
        Shaping::NesUtilities,
        Baseline::BatchMean,
        Reduction::Sum,
        &returns,
    );
    let mean = u.iter().sum::<f64>() / 3.0;
    let f: Vec<f64> = u.iter().map(|x| x - mean).collect();
    let (wm, ws) = expected(&mu, &eps, &sigma, &f);
    close(&m, &wm, 1e-13);
    close(&s, &ws, 1e-13);
}

#[test]
fn mean_reduction_divides_by_the_batch() {
    let returns = [5.0, -1.0, 2.0];
    let Step {
        mu,
        eps,
        sigma,
        new_mu: m,
        new_sigma: s,
    } = plain_step(
        Shaping::CentredRanks,
        Baseline::BatchMean,
        Reduction::Mean,
        &returns,
    );
    let (wm, ws) = expected(&mu, &eps, &sigma, &[0.5 / 3.0, -0.5 / 3.0, 0.0]);
    close(&m, &wm, 1e-14);
    close(&s, &ws, 1e-14);
}

#[test]
fn optimal_baseline_against_its_formula() {
    // b* = Σ rₙgₙ/Σ gₙ, gₙ = ‖εₙ‖² + ‖(εₙ² − σ²)/σ‖², then f = r − b* (no scaling).
    let returns = [5.0, -1.0, 2.0];
    let Step {
        mu,
        eps,
        sigma,
        new_mu: m,
        new_sigma: s,
    } = plain_step(Shaping::None, Baseline::Optimal, Reduction::Sum, &returns);
    let g: Vec<f64> = eps
        .iter()
        .map(|e| {
            e.iter()
                .zip(&sigma)
                .map(|(e, s)| e * e + ((e * e - s * s) / s).powi(2))
                .sum::<f64>()
        })
        .collect();
    let b = returns.iter().zip(&g).map(|(r, g)| r * g).sum::<f64>() / g.iter().sum::<f64>();
    let f: Vec<f64> = returns.iter().map(|r| r - b).collect();
    let (wm, ws) = expected(&mu, &eps, &sigma, &f);
    close(&m, &wm, 1e-13);
    close(&s, &ws, 1e-13);
    assert!((m[0] - mu[0]).abs() > 1e-3, "the step is not trivial");
}

#[test]
fn weight_decay_pulls_toward_zero_by_alpha_lambda() {
    // Equal returns: every signal is 0, so the only step is −α·λ·μ.
    let cfg = PgpeConfig {
        weight_decay: 0.5,
        baseline: Baseline::BatchMean,
        ..PgpeConfig::default()
    };
    let mut p = pgpe(cfg, &[1.0, -2.0]);
    let mut rng = rng_from_seed(8);
    ask(&mut p, &mut rng);
    p.tell(&[1.0, 1.0]).unwrap();
    close(
        p.center(),
        &[1.0 - 0.2 * 0.5, -2.0 + 0.2 * 0.5 * 2.0],
        1e-15,
    );
}

#[test]
fn multiplicative_sigma_by_hand() {
    // One pair, no scaling, batch-mean baseline over the pair itself gives f_σ = 0, so use
    // the moving average after a seeding batch: b = 0, then r̄ = 2: f_σ = 2;
    // σ ← σ·exp(½·α_σ·f_σ·(z² − 1)).
    let cfg = PgpeConfig {
        shaping: Shaping::None,
        sigma_update: SigmaUpdate::Multiplicative,
        sigma_init: 0.5,
        ..PgpeConfig::default()
    };
    let mu = [0.0, 0.0];
    let mut p = pgpe(cfg, &mu);
    let mut rng = rng_from_seed(9);
    ask(&mut p, &mut rng);
    p.tell(&[0.0, 0.0]).unwrap();
    let rows = ask(&mut p, &mut rng);
    let eps = sub(&rows[0], &mu);
    p.tell(&[3.0, 1.0]).unwrap();
    let want: Vec<f64> = eps
        .iter()
        .map(|e| {
            let z = e / 0.5;
            0.5 * (0.5 * 0.1 * 2.0 * (z * z - 1.0)).exp()
        })
        .collect();
    close(p.sigma(), &want, 1e-14);
}

#[test]
fn sigma_stays_inside_its_bounds() {
    for rule in [
        SigmaUpdate::Always,
        SigmaUpdate::Multiplicative,
        SigmaUpdate::PositiveOnly,
    ] {
        let cfg = PgpeConfig {
            sigma_update: rule,
            sigma_learning_rate: 0.9,
            shaping: Shaping::None,
            sigma_min: 0.3,
            sigma_max: Some(1.5),
            sigma_init: 1.0,
            samples: 6,
            ..PgpeConfig::default()
        };
        let mut p = pgpe(cfg, &[0.0; 4]);
        let mut rng = rng_from_seed(10);
        let mut noise = rng_from_seed(11);
        for _ in 0..300 {
            let rows = ask(&mut p, &mut rng);
            let r: Vec<f64> = rows
                .iter()
                .map(|_| 100.0 * pgpe::rng::standard_normal(&mut noise).abs())
                .collect();
            p.tell(&r).unwrap();
            assert!(
                p.sigma().iter().all(|s| (0.3..=1.5).contains(s)),
                "{rule:?}: {:?}",
                p.sigma()
            );
        }
    }
}

#[test]
fn super_symmetric_quadruple_by_hand() {
    // Candidates μ ± ε, μ ± ε*; Δμ = α(f₁ε + f₂ε*) with the pairs' Eq. 15 signals and
    // Δσ = α_σ f_σ (ε² − ε*²)/σ, f_σ = (r₁ + r₂ − r₃ − r₄)/(4m − r₁ − r₂ − r₃ − r₄).
    let cfg = PgpeConfig {
        sampling: PgpeSampling::SuperSymmetric,
        samples: 4,
        ..PgpeConfig::default()
    };
    let mu = [0.25, -0.75];
    let mut p = pgpe(cfg, &mu);
    let mut rng = rng_from_seed(12);
    let rows = ask(&mut p, &mut rng);
    assert_eq!(rows.len(), 4);
    let eps = sub(&rows[0], &mu);
    let eps_star = sub(&rows[2], &mu);
    close(&rows[1], &sub(&mu, &eps), 1e-15);
    close(&rows[3], &sub(&mu, &eps_star), 1e-15);
    // |ε*| is the mirror of |ε| through the median of the half-normal, same sign.
    for (e, es) in eps.iter().zip(&eps_star) {
        assert!(e.signum() == es.signum());
        assert!((e.abs() / 2.0 > 0.6745) != (es.abs() / 2.0 > 0.6745));
    }
    let r = [-2.0, -6.0, -3.0, -4.0];
    p.tell(&r).unwrap();
    let m = -2.0;
    let f1 = (r[0] - r[1]) / (2.0 * m - r[0] - r[1]);
    let f2 = (r[2] - r[3]) / (2.0 * m - r[2] - r[3]);
    let fs = (r[0] + r[1] - r[2] - r[3]) / (4.0 * m - r[0] - r[1] - r[2] - r[3]);
    let want_mu: Vec<f64> = (0..2)
        .map(|i| mu[i] + 0.2 * (f1 * eps[i] + f2 * eps_star[i]))
        .collect();
    let want_sigma: Vec<f64> = (0..2)
        .map(|i| 2.0 + 0.1 * fs * (eps[i] * eps[i] - eps_star[i] * eps_star[i]) / 2.0)
        .collect();
    close(p.center(), &want_mu, 1e-14);
    close(p.sigma(), &want_sigma, 1e-14);
}

#[test]
fn reuse_window_of_one_is_plain_pgpe_bit_for_bit() {
    let base = PgpeConfig {
        sampling: PgpeSampling::Plain,
        samples: 3,
        ..PgpeConfig::default()
    };
    let reuse = PgpeConfig {
        reuse_window: 1,
        reuse_power: 0.5,
        reuse_max_weight: Some(2.0),
        ..base.clone()
    };
    let run = |cfg: PgpeConfig| {
        let mut p = pgpe(cfg, &[0.0; 3]);
        let mut rng = rng_from_seed(13);
        for g in 0..50 {
            let rows = ask(&mut p, &mut rng);
            let r: Vec<f64> = rows
                .iter()
                .map(|x| -x.iter().map(|v| (v - 1.0).powi(2)).sum::<f64>() + g as f64)
                .collect();
            p.tell(&r).unwrap();
        }
        (p.center().to_vec(), p.sigma().to_vec())
    };
    assert_eq!(run(base), run(reuse));
}

#[test]
fn reuse_weights_are_one_for_the_current_generation() {
    // The first batch: the window holds only the current generation, every weight is 1
    // and ESS = N; later windows hold older samples (ESS < N·K).
    let cfg = PgpeConfig {
        sampling: PgpeSampling::Plain,
        samples: 4,
        reuse_window: 3,
        baseline: Baseline::BatchMean,
        shaping: Shaping::None,
        ..PgpeConfig::default()
    };
    let mut p = pgpe(cfg, &[0.0; 2]);
    let mut rng = rng_from_seed(14);
    ask(&mut p, &mut rng);
    p.tell(&[1.0, 2.0, 3.0, 4.0]).unwrap();
    assert_eq!(p.stats().ess, Some(4.0));
    for _ in 0..5 {
        ask(&mut p, &mut rng);
        p.tell(&[1.0, 2.0, 3.0, 4.0]).unwrap();
    }
    let ess = p.stats().ess.unwrap();
    assert!(ess > 1.0 && ess < 12.0, "{ess}");
}

#[test]
fn counter_noise_candidates_are_reproducible_and_mirror() {
    let cfg = PgpeConfig {
        noise: Noise::Counter,
        samples: 4,
        ..PgpeConfig::default()
    };
    let mu = [0.0; 5];
    let mut a = pgpe(cfg.clone(), &mu);
    let mut b = pgpe(cfg, &mu);
    let (ra, rb) = (
        ask(&mut a, &mut rng_from_seed(15)),
        ask(&mut b, &mut rng_from_seed(15)),
    );
    assert_eq!(ra, rb);
    for k in 0..2 {
        close(&ra[2 * k + 1], &sub(&mu, &ra[2 * k]), 0.0);
    }
    assert_ne!(ra[0], ra[2]);
}

#[test]
fn f32_engine_asks_the_same_candidates_three_ways() {
    // Strategy::ask (f64 population), ask_f32 (the caller's f32 matrix) and the streamed
    // candidates are the same numbers, and tell learns the same bits from each.
    let cfg = PgpeConfig {
        numbers: Numbers::F32,
        noise: Noise::Counter,
        samples: 6,
        ..Preset::ClipUp.config()
    };
    let init = [0.5; 7];
    let fitness = |x: &[f64]| -x.iter().map(|v| v * v).sum::<f64>();
    let mut a = pgpe(cfg.clone(), &init);
    let mut b = pgpe(cfg.clone(), &init);
    let mut c = pgpe(cfg, &init);
    let (mut ra, mut rb, mut rc) = (rng_from_seed(16), rng_from_seed(16), rng_from_seed(16));
    let mut pop = Population::new();
    let mut m = vec![0f32; 6 * 7];
    let mut buf = vec![0f32; 7];
    for _ in 0..20 {
        a.ask(&mut ra, &mut pop);
        let returns: Vec<f64> = pop.rows().map(fitness).collect();
        a.tell(&returns).unwrap();
        b.ask_f32(&mut rb, &mut m).unwrap();
        let wide: Vec<f64> = m.iter().map(|&x| f64::from(x)).collect();
        assert_eq!(wide, pop.as_slice());
        b.tell_f32(&m, &returns).unwrap();
        let cands = c.ask_streamed(&mut rc).unwrap();
        for i in 0..6 {
            cands.fill(i, &mut buf);
            let row: Vec<f64> = buf.iter().map(|&x| f64::from(x)).collect();
            assert_eq!(row, pop.row(i));
        }
        c.tell(&returns).unwrap();
        assert_eq!(a.center(), b.center());
        assert_eq!(a.center(), c.center());
    }
    assert!(fitness(a.center()) > fitness(&init));
}

#[test]
fn f32_calls_on_an_f64_strategy_name_numbers() {
    let mut p = pgpe(PgpeConfig::default(), &[0.0; 2]);
    let err = p.ask_f32(&mut rng_from_seed(1), &mut [0.0; 4]).unwrap_err();
    assert!(err.to_string().contains("numbers"), "{err}");
}

#[test]
fn streamed_population_plays_the_same_episodes_as_the_materialised_one() {
    // Through the ordinary evaluator path: a streamed population (a generator, no matrix)
    // gives the same returns and the same learning, bit for bit; it reads back from JSON.
    use pgpe::prelude::{Evaluator, PolicySpec, RayonEvaluator, SequentialEvaluator};
    use pgpe::strategy::PopulationMode;
    use pgpe::testing::Quadratic;
    let env = Quadratic::new(vec![1.0, -2.0, 0.5, 3.0]);
    let spec = PolicySpec::default();
    let cfg = PgpeConfig {
        numbers: Numbers::F32,
        noise: Noise::Counter,
        ..Preset::ClipUp.config()
    };
    let streamed = PgpeConfig {
        population: PopulationMode::Streamed,
        ..cfg.clone()
    };
    let mut a = pgpe(cfg, &[0.0; 4]);
    let mut b = pgpe(streamed, &[0.0; 4]);
    let (mut ra, mut rb) = (rng_from_seed(17), rng_from_seed(17));
    let mut seq = SequentialEvaluator::new(&env, &spec).unwrap();
    let mut par = RayonEvaluator::new(std::sync::Arc::new(env.clone()), spec.clone()).unwrap();
    let (mut pa, mut pb) = (Population::new(), Population::new());
    let seeds: Vec<u64> = (0..20).collect();
    let (mut fa, mut fb) = (vec![0.0; 20], vec![0.0; 20]);
    for _ in 0..30 {
        a.ask(&mut ra, &mut pa);
        b.ask(&mut rb, &mut pb);
        assert!(pb.streamed().is_some() && pb.as_slice().is_empty());
        assert_eq!(pb.len(), 20);
        let mut buf = Vec::new();
        for i in 0..20 {
            assert_eq!(pb.candidate(i, &mut buf), pa.row(i));
        }
        seq.evaluate(&pa, &seeds, &mut fa).unwrap();
        par.evaluate(&pb, &seeds, &mut fb).unwrap();
        assert_eq!(fa, fb);
        a.tell(&fa).unwrap();
        b.tell(&fb).unwrap();
        assert_eq!(a.center(), b.center());
    }
    let text = serde_json::to_string(&pb).unwrap();
    assert!(text.len() < 1000, "{text}");
    let back: Population = serde_json::from_str(&text).unwrap();
    assert_eq!(back, pb);
}

#[test]
fn f32_and_f64_take_the_same_steps() {
    // The same devices in f64 and in f32 (counter noise in both): the candidates agree to
    // f32 rounding, and after 20 updates so do μ and σ, for each optimiser and σ rule.
    for (optimizer, sigma_update, weight_decay) in [
        (Optimizer::Plain, SigmaUpdate::Always, 0.1),
        (Optimizer::ClipUp, SigmaUpdate::Multiplicative, 0.0),
        (Optimizer::Adam, SigmaUpdate::PositiveOnly, 0.05),
    ] {
        let f64_cfg = PgpeConfig {
            noise: Noise::Counter,
            samples: 8,
            shaping: Shaping::CentredRanks,
            baseline: Baseline::BatchMean,
            optimizer,
            sigma_update,
            weight_decay,
            learning_rate: 0.05,
            sigma_init: 0.5,
            ..PgpeConfig::default()
        };
        let f32_cfg = PgpeConfig {
            numbers: Numbers::F32,
            ..f64_cfg.clone()
        };
        let mu0 = [0.5, -0.25, 1.0];
        let (mut a, mut b) = (pgpe(f64_cfg, &mu0), pgpe(f32_cfg, &mu0));
        let (mut ra, mut rb) = (rng_from_seed(18), rng_from_seed(18));
        for _ in 0..20 {
            let (pa, pb) = (ask(&mut a, &mut ra), ask(&mut b, &mut rb));
            for (x, y) in pa.iter().zip(&pb) {
                close(x, y, 1e-5);
            }
            let r: Vec<f64> = pa
                .iter()
                .map(|x| -x.iter().map(|v| v * v).sum::<f64>())
                .collect();
            a.tell(&r).unwrap();
            b.tell(&r).unwrap();
        }
        close(a.center(), b.center(), 1e-4);
        close(a.sigma(), b.sigma(), 1e-4);
    }
}
