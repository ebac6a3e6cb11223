//! Every strategy's default configuration honours the ask/tell contract and improves the
//! quadratic task from its defaults.

use pgpe::prelude::*;
use pgpe::rng::rng_from_seed;
use pgpe::strategy::{
    Baseline, Noise, Numbers, Optimizer, PgpeSampling, PopulationMode, Preset, Reduction, Shaping,
};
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
    // The presets and the modern devices of the one PGPE.
    for preset in [Preset::PyBrain, Preset::ClipUp] {
        v.push(StrategyConfig::Pgpe(preset.config()));
    }
    let clipup = Preset::ClipUp.config();
    v.push(StrategyConfig::Pgpe(PgpeConfig {
        numbers: Numbers::F32,
        noise: Noise::Counter,
        ..clipup.clone()
    }));
    v.push(StrategyConfig::Pgpe(PgpeConfig {
        numbers: Numbers::F32,
        noise: Noise::Table,
        table_size: Some(1 << 16),
        ..clipup.clone()
    }));
    v.push(StrategyConfig::Pgpe(PgpeConfig {
        optimizer: Optimizer::Adam,
        learning_rate: 0.1,
        ..clipup.clone()
    }));
    for shaping in [Shaping::ZScore, Shaping::NesUtilities] {
        v.push(StrategyConfig::Pgpe(PgpeConfig {
            shaping,
            ..clipup.clone()
        }));
    }
    v.push(StrategyConfig::Pgpe(PgpeConfig {
        baseline: Baseline::Optimal,
        sigma_update: SigmaUpdate::Multiplicative,
        noise: Noise::Counter,
        samples: 10,
        ..PgpeConfig::default()
    }));
    v.push(StrategyConfig::Pgpe(PgpeConfig {
        sampling: PgpeSampling::SuperSymmetric,
        samples: 4,
        ..PgpeConfig::default()
    }));
    // IW-PGPE reuses plain samples; with ranks (Eq. 15 without symmetric sampling is left
    // out above for the reason given there).
    v.push(StrategyConfig::Pgpe(PgpeConfig {
        sampling: PgpeSampling::Plain,
        samples: 10,
        reuse_window: 4,
        reuse_max_weight: Some(5.0),
        reduction: Reduction::Mean,
        shaping: Shaping::CentredRanks,
        baseline: Baseline::BatchMean,
        learning_rate: 2.0,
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
            eval: None,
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

/// Every combination of the PGPE strategy's enum fields: either the settings are refused
/// with an error naming a field, or the strategy keeps the ask/tell contract for 30
/// generations (finite μ and σ, σ within its bounds) and the same seed gives the same bits.
#[test]
fn every_pgpe_field_combination_keeps_the_contract() {
    use pgpe::strategy::{Pgpe, SigmaUpdate as Su};
    let target = [1.0, -2.0, 0.5];
    // bounded, so that a diverging centre shows as a non-finite μ, not as a refused return
    let fitness = |x: &[f64]| {
        1.0 / (1.0
            + x.iter()
                .zip(&target)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>())
    };
    let (mut built, mut refused) = (0, 0);
    for sampling in [
        PgpeSampling::Symmetric,
        PgpeSampling::Plain,
        PgpeSampling::SuperSymmetric,
    ] {
        for shaping in [
            Shaping::Adaptive,
            Shaping::None,
            Shaping::CentredRanks,
            Shaping::ZScore,
            Shaping::NesUtilities,
        ] {
            for baseline in [
                Baseline::MovingAverage,
                Baseline::BatchMean,
                Baseline::Optimal,
            ] {
                for optimizer in [Optimizer::Plain, Optimizer::ClipUp, Optimizer::Adam] {
                    for sigma_update in [Su::PositiveOnly, Su::Always, Su::Multiplicative] {
                        for (numbers, noise) in [
                            (Numbers::F64, Noise::Stream),
                            (Numbers::F64, Noise::Counter),
                            (Numbers::F32, Noise::Counter),
                            (Numbers::F32, Noise::Stream),
                            (Numbers::F32, Noise::Table),
                            (Numbers::F64, Noise::Table),
                        ] {
                            for population in
                                [PopulationMode::Materialised, PopulationMode::Streamed]
                            {
                                for reuse_window in [1, 3] {
                                    let cfg = PgpeConfig {
                                        sampling,
                                        samples: 8,
                                        shaping,
                                        baseline,
                                        optimizer,
                                        sigma_update,
                                        numbers,
                                        noise,
                                        table_size: (noise == Noise::Table).then_some(1 << 13),
                                        population,
                                        reuse_window,
                                        reduction: Reduction::Mean,
                                        sigma_max: Some(5.0),
                                        sigma_min: 1e-3,
                                        ..PgpeConfig::default()
                                    };
                                    if let Err(e) = cfg.validate() {
                                        assert!(
                                            matches!(e, pgpe::Error::InvalidConfig { .. }),
                                            "{cfg:?}: {e}"
                                        );
                                        refused += 1;
                                        continue;
                                    }
                                    built += 1;
                                    let run = || {
                                        let mut s =
                                            Pgpe::new(cfg.clone(), vec![0.0; 3], None).unwrap();
                                        let (mut rng, mut pop) =
                                            (rng_from_seed(3), Population::new());
                                        for _ in 0..30 {
                                            s.ask(&mut rng, &mut pop);
                                            assert_eq!(pop.len(), 8);
                                            let mut buf = Vec::new();
                                            let r: Vec<f64> = (0..pop.len())
                                                .map(|i| fitness(pop.candidate(i, &mut buf)))
                                                .collect();
                                            s.tell(&r).unwrap_or_else(|e| {
                                                panic!("{cfg:?} {r:?} {pop:?}: {e}")
                                            });
                                            assert!(
                                                s.center().iter().all(|m| m.is_finite()),
                                                "{cfg:?}"
                                            );
                                            assert!(
                                                s.sigma().iter().all(|x| (1e-3 * (1.0 - 1e-6)
                                                    ..=5.0 * (1.0 + 1e-6))
                                                    .contains(x)),
                                                "{cfg:?}: {:?}",
                                                s.sigma()
                                            );
                                        }
                                        (s.center().to_vec(), s.sigma().to_vec())
                                    };
                                    assert_eq!(run(), run(), "{cfg:?}");
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(
        built > 300 && refused > 100,
        "built {built}, refused {refused}"
    );
}

/// Keeps every checkpoint a run hands out.
struct Collect(std::sync::Mutex<Vec<pgpe::checkpoint::Checkpoint>>);

impl pgpe::observe::Observer for Collect {
    fn checkpoint_every(&self) -> Option<pgpe::checkpoint::CheckpointEvery> {
        Some(pgpe::checkpoint::CheckpointEvery::Generations(1))
    }
    fn on_checkpoint(&self, c: &pgpe::checkpoint::Checkpoint) -> pgpe::Result<()> {
        self.0.lock().unwrap().push(c.clone());
        Ok(())
    }
}

/// Every strategy, read back from a checkpoint file taken after any generation, ends its
/// run with the very bits of the uninterrupted run: the same curve, and the same complete
/// state (settings, distribution, baselines, moments, replay window, generator).
#[test]
fn every_strategy_resumes_bitwise_from_any_checkpoint() {
    use pgpe::checkpoint::{from_text, to_text};
    let env = Quadratic::new(vec![1.0, -2.0, 0.5, 3.0]);
    let plain = TrainConfig {
        episodes: 200,
        record_every: 20,
        window: 30,
        eval: None,
    };
    // with the centre evaluated too: the evaluated values so far are in the checkpoint
    let evaluated = TrainConfig {
        eval: Some(pgpe::run::EvalSchedule {
            every: 30,
            episodes: 3,
        }),
        ..plain.clone()
    };
    let text = |h: &RunHistory| serde_json::to_string(h).unwrap();
    for (cfg, tc) in variants()
        .into_iter()
        .flat_map(|c| [(c.clone(), &plain), (c, &evaluated)])
    {
        let start = || {
            let s = cfg.build(&[0.0; 4], &TaskInfo::of(&env)).unwrap();
            Learner::new(s, Run::new(0, 5))
        };
        let mut evaluator = SequentialEvaluator::new(&env, &PolicySpec::default()).unwrap();
        let collect = Collect(Default::default());
        let mut whole = start();
        let reference = train(&mut whole, &mut evaluator, tc, &collect).unwrap();
        let end = to_text(&whole.checkpoint(None)).unwrap();
        assert_eq!(reference.eval_values.len(), tc.eval_grid().len());
        let saved = collect.0.into_inner().unwrap();
        assert!(saved.len() >= 3, "{cfg:?}: {} checkpoints", saved.len());
        for c in [&saved[0], &saved[saved.len() / 2], &saved[saved.len() - 1]] {
            let file = to_text(c).unwrap();
            let back = from_text(std::path::Path::new("c.json"), &file).unwrap();
            let mut resumed = Learner::resume(back);
            let h = train(&mut resumed, &mut evaluator, tc, &()).unwrap();
            assert_eq!(text(&h), text(&reference), "{cfg:?}");
            assert!(
                to_text(&resumed.checkpoint(None)).unwrap() == end,
                "{cfg:?}"
            );
        }
    }
}
