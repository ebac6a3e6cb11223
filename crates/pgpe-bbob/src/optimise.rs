//! # One problem: a strategy with restarts on an objective f, minimised
//!
//! Strategies maximise, so each candidate x is told the return −f(x). A problem gets
//! `budget` evaluations in all; within it:
//!
//! ```text
//! for restart r = 0, 1, …, restarts:
//!     x₀ ~ U[−4, 4]ⁿ                      from derive_seed(seed, Init, r)
//!     the strategy at x₀, population × 2ʳ with IPOP       draws from derive_seed(seed, Strategy, r)
//!     ask → f per candidate (in ask order) → tell, until
//!         the budget is spent (mid-generation: the rest of it is not evaluated),
//!         the target f_opt + 10⁻⁸ is reached (the problem is done),
//!         f(x) is not finite (the run diverged), or
//!         the run's best f has not improved for 10 + ⌈30 n / λ⌉ generations (stagnation;
//!         not in the last run, which spends the rest of the budget)
//! ```
//!
//! Every evaluation's Δf = f − f_opt goes to [`TargetHits`], in order, across restarts:
//! the runtime to a target counts the evaluations of the earlier restarts too (COCO's
//! convention for restarted algorithms). The stagnation rule is the history-based
//! "TolHistFun" of Hansen's CMA-ES (its window 10 + ⌈30 n/λ⌉; tolerance 0 here).
//!
//! IPOP: Auger & Hansen, "A restart CMA evolution strategy with increasing population
//! size", CEC 2005.

use pgpe::rng::{Stream, derive_seed, rng_from_seed};
use pgpe::strategy::{Population, SearchSpace, StrategyConfig, TaskInfo};
use pgpe::{Error, Result};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::suite::TargetHits;

/// Half-width of the box the start points are drawn from (bbob's optima lie in [−4, 4]ⁿ).
pub const INIT_RANGE: f64 = 4.0;

/// The restart settings of a problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Restarts {
    /// The most restarts after the first run (0: one run).
    pub max: usize,
    /// Double the population at each restart (IPOP).
    pub ipop: bool,
}

/// What happened on one problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Runtimes to the targets and the best Δf.
    pub hits: TargetHits,
    /// The evaluations spent before each run started (one entry per run: 1 + restarts
    /// used).
    pub starts: Vec<u64>,
}

/// `cfg` with its population multiplied by `factor` (PGPE's `samples`, ES's `lambda` and
/// `mu`, SNES's `popsize` at its default for `dim` if unset); SPSA has no population and
/// is returned unchanged.
pub fn scale_population(cfg: &StrategyConfig, dim: usize, factor: usize) -> StrategyConfig {
    let mut cfg = cfg.clone();
    match &mut cfg {
        StrategyConfig::Pgpe(c) => c.samples *= factor,
        StrategyConfig::Es(c) => {
            c.lambda *= factor;
            c.mu *= factor;
        }
        StrategyConfig::Snes(c) => c.popsize = Some(c.popsize_for(dim) * factor),
        StrategyConfig::Cmaes(c) => {
            c.popsize = Some(
                c.popsize
                    .unwrap_or_else(|| pgpe::strategy::snes::default_popsize(dim))
                    * factor,
            )
        }
        StrategyConfig::Reinforce(c) => c.batch_size *= factor,
        StrategyConfig::Enac(c) => c.batch_size *= factor,
        StrategyConfig::Spsa(_) => {}
    }
    cfg
}

/// Checks that `cfg` can run on a black-box objective: a parameter-space strategy whose
/// settings are valid. Errors name `strategy`.
pub fn check_strategy(cfg: &StrategyConfig) -> Result<()> {
    let probe = cfg.build(&[0.0; 2], &TaskInfo::default())?;
    if probe.search_space() == SearchSpace::Actions {
        return Err(Error::invalid(
            "strategy",
            format!(
                "{} explores in action space and needs episodes, not a black-box function",
                cfg.kind()
            ),
        ));
    }
    Ok(())
}

/// Minimises `f` over ℝ^`dim` with `cfg` as described in the module docs; `f_opt` is the
/// optimal value (Δf = f − f_opt). Every draw comes from `seed`.
pub fn optimise(
    cfg: &StrategyConfig,
    dim: usize,
    budget: u64,
    restarts: Restarts,
    seed: u64,
    f_opt: f64,
    mut f: impl FnMut(&[f64]) -> f64,
) -> Result<Outcome> {
    let mut hits = TargetHits::default();
    let mut starts = Vec::new();
    let (mut pop, mut buf, mut returns) = (Population::new(), Vec::new(), Vec::new());
    'restarts: for r in 0..=restarts.max {
        if hits.evaluations >= budget || hits.solved() {
            break;
        }
        starts.push(hits.evaluations);
        let mut init_rng = rng_from_seed(derive_seed(seed, Stream::Init, r as u64));
        let x0: Vec<f64> = (0..dim)
            .map(|_| INIT_RANGE * (2.0 * init_rng.random::<f64>() - 1.0))
            .collect();
        let factor = if restarts.ipop {
            1usize << r.min(20)
        } else {
            1
        };
        let run_cfg = scale_population(cfg, dim, factor);
        let mut strategy = run_cfg.build(&x0, &TaskInfo::default())?;
        let mut rng = rng_from_seed(derive_seed(seed, Stream::Strategy, r as u64));
        let patience = 10 + (30 * dim).div_ceil(strategy.popsize().max(1));
        let (mut run_best, mut stale) = (f64::INFINITY, 0);
        loop {
            strategy.ask(&mut rng, &mut pop);
            returns.clear();
            let mut improved = false;
            for i in 0..pop.len() {
                if hits.evaluations >= budget {
                    break 'restarts;
                }
                let y = f(pop.candidate(i, &mut buf));
                hits.record(y - f_opt);
                if hits.solved() {
                    break 'restarts;
                }
                if !y.is_finite() {
                    continue 'restarts;
                }
                if y < run_best {
                    run_best = y;
                    improved = true;
                }
                returns.push(-y);
            }
            strategy.tell(&returns)?;
            stale = if improved { 0 } else { stale + 1 };
            if stale > patience && r < restarts.max {
                continue 'restarts;
            }
        }
    }
    Ok(Outcome { hits, starts })
}

#[cfg(test)]
mod tests {
    use super::*;
    use pgpe::strategy::{EsConfig, PgpeConfig, Preset, SnesConfig};

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum::<f64>() + 3.0
    }

    #[test]
    fn snes_solves_the_sphere_and_counts_every_evaluation() {
        let cfg = StrategyConfig::Snes(SnesConfig::default());
        let mut calls = 0;
        let out = optimise(
            &cfg,
            5,
            50_000,
            Restarts {
                max: 0,
                ipop: false,
            },
            1,
            3.0,
            |x| {
                calls += 1;
                sphere(x)
            },
        )
        .unwrap();
        assert!(out.hits.solved(), "{:?}", out.hits.best);
        // it stops at the evaluation that reached 10⁻⁸
        assert_eq!(out.hits.hits[50], Some(calls));
        assert_eq!(out.hits.evaluations, calls);
        assert!(calls < 50_000);
        assert_eq!(out.starts, [0]);
    }

    #[test]
    fn the_budget_is_a_hard_limit_and_the_seed_decides() {
        let cfg = StrategyConfig::Pgpe(Preset::ClipUp.config());
        let run = |seed| {
            let mut calls = 0u64;
            let out = optimise(
                &cfg,
                3,
                777,
                Restarts { max: 3, ipop: true },
                seed,
                0.0,
                |x| {
                    calls += 1;
                    sphere(x)
                },
            )
            .unwrap();
            assert_eq!(calls, 777);
            out
        };
        assert_eq!(run(4), run(4));
        assert_ne!(run(4).hits.best, run(5).hits.best);
    }

    #[test]
    fn stagnation_restarts_and_ipop_grows_the_population() {
        // a flat function never improves after the first generation: every run but the
        // last stops after patience + 2 generations, and IPOP doubles λ each time; the
        // last run spends the rest of the budget
        let cfg = StrategyConfig::Es(EsConfig::default()); // λ = 15
        let mut calls = 0u64;
        let out = optimise(
            &cfg,
            2,
            100_000,
            Restarts { max: 2, ipop: true },
            3,
            0.0,
            |_| {
                calls += 1;
                1.0
            },
        )
        .unwrap();
        // patience 10 + ⌈60/λ⌉: λ = 15 → 14, 30 → 12; generations = patience + 2
        assert_eq!(out.starts, [0, 15 * 16, 15 * 16 + 30 * 14]);
        assert_eq!(calls, 100_000);
        assert_eq!(
            scale_population(&cfg, 2, 4),
            StrategyConfig::Es(EsConfig {
                lambda: 60,
                mu: 12,
                ..EsConfig::default()
            })
        );
        let snes = scale_population(&StrategyConfig::Snes(SnesConfig::default()), 10, 2);
        assert_eq!(
            snes,
            StrategyConfig::Snes(SnesConfig {
                popsize: Some(20),
                ..SnesConfig::default()
            })
        );
        let pgpe = scale_population(&StrategyConfig::Pgpe(PgpeConfig::default()), 10, 8);
        assert_eq!(
            pgpe,
            StrategyConfig::Pgpe(PgpeConfig {
                samples: 16,
                ..PgpeConfig::default()
            })
        );
    }

    #[test]
    fn action_space_strategies_are_refused() {
        let r = check_strategy(&StrategyConfig::Reinforce(Default::default()));
        assert!(matches!(r, Err(Error::InvalidConfig { ref field, .. }) if field == "strategy"));
        assert!(check_strategy(&StrategyConfig::default()).is_ok());
    }
}
