//! Section 4.1: "SPSA LocExp" (Gaussian perturbations, likelihood gradient, learned
//! per-parameter σ) is PGPE. From one seed, SPSA LocExp with c = σ_init and PGPE's default
//! configuration produce bitwise-equal candidates, μ and σ after every tell, on the
//! quadratic task and on random returns.

use pgpe::rng::rng_from_seed;
use pgpe::strategy::{Pgpe, PgpeConfig, Population, Spsa, SpsaConfig, Strategy};
use rand::RngExt;

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Runs both strategies for `generations` steps with returns from `returns_of`, asserting
/// bitwise equality of everything observable after every ask and tell.
fn assert_same_trajectory(generations: usize, mut returns_of: impl FnMut(&Population) -> Vec<f64>) {
    let init = vec![0.3, -1.2, 2.0, 0.0];
    let pgpe_config = PgpeConfig::default();
    let spsa_config = SpsaConfig {
        c: pgpe_config.sigma_init,
        ..SpsaConfig::loc_exp()
    };
    let mut pgpe = Pgpe::new(pgpe_config, init.clone(), None).unwrap();
    let mut spsa = Spsa::new(spsa_config, init, None).unwrap();
    let (mut rng_p, mut rng_s) = (rng_from_seed(2010), rng_from_seed(2010));
    let (mut pop_p, mut pop_s) = (Population::new(), Population::new());
    let mut moved = 0;
    for g in 0..generations {
        pgpe.ask(&mut rng_p, &mut pop_p);
        spsa.ask(&mut rng_s, &mut pop_s);
        assert_eq!(pop_p.len(), pop_s.len());
        assert_eq!(
            bits(pop_p.as_slice()),
            bits(pop_s.as_slice()),
            "candidates, gen {g}"
        );
        let returns = returns_of(&pop_p);
        let before = pgpe.sigma().to_vec();
        pgpe.tell(&returns).unwrap();
        spsa.tell(&returns).unwrap();
        assert_eq!(bits(pgpe.center()), bits(spsa.center()), "μ, gen {g}");
        assert_eq!(bits(pgpe.sigma()), bits(spsa.sigma()), "σ, gen {g}");
        assert_eq!(pgpe.stats(), spsa.stats(), "b, m, gen {g}");
        moved += usize::from(before != pgpe.sigma());
    }
    // the test is not vacuous: σ was learned along the way
    assert!(
        moved > generations / 10,
        "σ changed in only {moved} generations"
    );
}

#[test]
fn locexp_equals_pgpe_on_the_quadratic() {
    let target = [1.0, -2.0, 0.5, 3.0];
    assert_same_trajectory(200, |pop| {
        pop.rows()
            .map(|x| {
                -x.iter()
                    .zip(&target)
                    .map(|(a, t)| (a - t).powi(2))
                    .sum::<f64>()
            })
            .collect()
    });
}

#[test]
fn locexp_equals_pgpe_on_random_returns() {
    let mut rng = rng_from_seed(99);
    assert_same_trajectory(200, |pop| {
        (0..pop.len())
            .map(|_| rng.random_range(-400.0..0.0))
            .collect()
    });
}
