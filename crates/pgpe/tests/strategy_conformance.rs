//! Every strategy's default configuration honours the ask/tell contract and improves the
//! quadratic task from its defaults.

use pgpe::prelude::*;
use pgpe::rng::rng_from_seed;
use pgpe::testing::Quadratic;

fn variants() -> Vec<StrategyConfig> {
    let mut v = StrategyConfig::all_defaults();
    // PGPE without symmetric sampling is not here: with Eq. 15 normalisation its signal
    // f = (r − b)/(m − b) is unbounded below, and on this task's unbounded returns one bad
    // sample throws μ far away (measured: the centre's return falls from −14 to −2·10⁴).
    // Its learning is checked on the paper's pole balancing (pgpe-envs tests).
    v.push(StrategyConfig::Pgpe(PgpeConfig {
        sigma_update: SigmaUpdate::Always,
        ..PgpeConfig::default()
    }));
    v
}

#[test]
fn every_strategy_improves_the_quadratic() {
    let target = vec![1.0, -2.0, 0.5, 3.0];
    let env = Quadratic::new(target.clone());
    for cfg in variants() {
        let init = vec![0.0; target.len()];
        let mut strategy = cfg.build(&init, None).unwrap();
        let mut evaluator = SequentialEvaluator::new(&env, &PolicySpec::default());
        let tc = TrainConfig {
            episodes: 3000,
            record_every: 100,
            window: 50,
        };
        let h = train(
            strategy.as_mut(),
            &mut evaluator,
            &tc,
            0,
            1,
            &mut rng_from_seed(1),
            &mut (),
        )
        .unwrap();
        let start: f64 = -target.iter().map(|t| t * t).sum::<f64>();
        let end_center: f64 = -strategy
            .center()
            .iter()
            .zip(&target)
            .map(|(c, t)| (c - t) * (c - t))
            .sum::<f64>();
        assert!(
            end_center > 0.9 * start + 0.1 * 0.0 && end_center > -1.0,
            "{cfg:?}: centre return {end_center} vs start {start}"
        );
        assert!(
            h.values.last().unwrap() > h.values.first().unwrap(),
            "{cfg:?}"
        );
    }
}

#[test]
fn ask_tell_contract() {
    for cfg in variants() {
        let mut s = cfg.build(&[0.0; 3], None).unwrap();
        let mut pop = Population::new();
        let mut rng = rng_from_seed(2);
        assert!(s.tell(&[0.0]).is_err(), "tell before ask");
        s.ask(&mut rng, &mut pop);
        assert_eq!(pop.len(), s.popsize());
        assert_eq!(pop.dim(), s.dim());
        assert!(s.tell(&vec![0.0; pop.len() + 1]).is_err(), "wrong length");
        s.tell(&vec![0.0; pop.len()]).unwrap();
        assert!(s.tell(&vec![0.0; pop.len()]).is_err(), "tell twice");
    }
}
