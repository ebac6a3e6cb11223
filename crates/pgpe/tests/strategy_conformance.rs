//! Every strategy's default configuration honours the ask/tell contract and improves the
//! quadratic task from its defaults.

use pgpe::prelude::*;
use pgpe::rng::rng_from_seed;
use pgpe::strategy::{SearchSpace, Selection};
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
    // The Section 4.1 and 4.2 variants (the SPSA and ES defaults are SPSA Original and
    // ES Original with comma selection).
    v.push(StrategyConfig::Spsa(SpsaConfig::like_grad()));
    v.push(StrategyConfig::Spsa(SpsaConfig::loc_exp()));
    v.push(StrategyConfig::Es(EsConfig {
        selection: Selection::Plus,
        ..EsConfig::default()
    }));
    v.push(StrategyConfig::Es(EsConfig::derandomized()));
    // ES Gradient keeps σ fixed: with σ = 1 the learning curve's ceiling on this 4-d task
    // is −E‖σz‖² = −4, reached within the first recorded window (measured: −5.8 at 100
    // episodes), so the curve cannot rise afterwards although the centre converges
    // (−14.25 → −0.18). σ = 0.5 leaves the curve room to show the learning.
    v.push(StrategyConfig::Es(EsConfig {
        sigma_init: 0.5,
        ..EsConfig::likelihood_gradient()
    }));
    // The action-space methods with the paper's reduced perturbation probability (§4.3).
    v.push(StrategyConfig::Reinforce(ReinforceConfig {
        perturb_prob: 0.25,
        ..ReinforceConfig::default()
    }));
    v.push(StrategyConfig::Enac(EnacConfig {
        perturb_prob: 0.5,
        ..EnacConfig::default()
    }));
    v
}

#[test]
fn every_strategy_improves_the_quadratic() {
    let target = vec![1.0, -2.0, 0.5, 3.0];
    let env = Quadratic::new(target.clone());
    for cfg in variants() {
        let init = vec![0.0; target.len()];
        let strategy = cfg.build(&init, &TaskInfo::of(&env)).unwrap();
        let mut evaluator = SequentialEvaluator::new(&env, &PolicySpec::default()).unwrap();
        let tc = TrainConfig {
            episodes: 3000,
            record_every: 100,
            window: 50,
        };
        let mut learner = Learner::new(strategy, Run::new(0, 1));
        learner.rng = rng_from_seed(1);
        let h = train(&mut learner, &mut evaluator, &tc, &()).unwrap();
        let strategy = &learner.strategy;
        let start: f64 = -target.iter().map(|t| t * t).sum::<f64>();
        let end_center: f64 = -strategy
            .center()
            .iter()
            .zip(&target)
            .map(|(c, t)| (c - t) * (c - t))
            .sum::<f64>();
        assert!(
            end_center > -1.0,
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
        let mut s = cfg.build(&[0.0; 3], &TaskInfo::default()).unwrap();
        let mut pop = Population::new();
        let mut rng = rng_from_seed(2);
        assert!(s.tell(&[0.0]).is_err(), "tell before ask");
        s.ask(&mut rng, &mut pop);
        assert_eq!(pop.len(), s.popsize());
        assert_eq!(pop.dim(), s.dim());
        assert!(s.tell(&vec![0.0; pop.len() + 1]).is_err(), "wrong length");
        // the search space says whether a plain ask/tell loop works: action-space
        // strategies put action noise into the population and need one score row per
        // candidate (empty otherwise)
        let actions = s.search_space() == SearchSpace::Actions;
        assert_eq!(pop.action_noise().is_some(), actions, "{cfg:?}");
        assert_eq!(pop.score_dim() > 0, actions, "{cfg:?}");
        let scores = vec![0.0; pop.len() * pop.score_dim()];
        if pop.score_dim() > 0 {
            assert!(s.tell(&vec![0.0; pop.len()]).is_err(), "scores missing");
            let short = &scores[1..];
            assert!(
                s.tell_scored(&vec![0.0; pop.len()], short).is_err(),
                "short"
            );
        }
        s.tell_scored(&vec![0.0; pop.len()], &scores).unwrap();
        assert!(s.tell(&vec![0.0; pop.len()]).is_err(), "tell twice");
    }
}
