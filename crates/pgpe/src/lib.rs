//! # pgpe: Parameter-exploring Policy Gradients
//!
//! A faithful and fast implementation of PGPE (Sehnke, Osendorfer, Rückstieß, Graves,
//! Peters, Schmidhuber, *Neural Networks* 23(4), 2010) for people who train controllers
//! by searching parameter space.
//!
//! The pieces, and where each lives:
//!
//! | concept | module |
//! |---|---|
//! | ask/tell [`Strategy`](strategy::Strategy), the [`Population`](strategy::Population) matrix | [`strategy`] |
//! | PGPE, Algorithm 1 and Eqs. 11–15 | [`strategy::pgpe`], kernels in [`strategy::kernels`] |
//! | SPSA (Eq. 16) and its Section 4.1 variants | [`strategy::spsa`] |
//! | evolution strategies and the Section 4.2 variants (Eq. 17) | [`strategy::es`] |
//! | REINFORCE and eNAC, action noise with perturbation probability | [`strategy::reinforce`], [`strategy::enac`], [`strategy::explore`] |
//! | controllers: linear, Jordan network | [`policy`] |
//! | the environment interface (Gymnasium-shaped) | [`env`](mod@env) |
//! | episodes and evaluators (sequential, rayon) | [`eval`] |
//! | the f32 PGPE engine (counter-based noise, materialised or streamed; plain, ClipUp or Adam steps; additive or multiplicative σ) and centred ranks | [`fast`] |
//! | candidates as plain data: the [`Population`](population::Population), action noise | [`population`] |
//! | one run: the training loop, its seeds and its learning curve | [`train`] |
//! | experiments: arms × runs, stages (curricula), curves | [`experiment`] |
//! | observers: progress, per-generation logs, hooks after runs and stages | [`observe`] |
//! | CSV / JSON / SVG+PNG output, saved controllers, each arm's best run | [`output`] |
//! | timing the optimiser, environment steps per second | [`bench`](mod@bench) |
//! | seeded randomness | [`rng`] |
//! | toy tasks for tests and examples | [`testing`] |
//!
//! ```
//! use pgpe::prelude::*;
//! use pgpe::testing::Quadratic;
//!
//! // PGPE on a one-step task whose return is −‖θ − target‖².
//! let env = Quadratic::new(vec![0.5, -1.0]);
//! let policy = PolicySpec::default(); // a bias-free linear map of the constant observation 1
//! let mut evaluator = SequentialEvaluator::new(&env, &policy)?;
//! // run 0 with seed 7: μ_init, the strategy's draws and the episodes derive from it
//! let mut learner =
//!     Learner::start(&StrategyConfig::default(), ParamInit::Normal, &policy, &env, Run::new(0, 7))?;
//! let cfg = TrainConfig { episodes: 1000, ..TrainConfig::default() };
//! let history = train(&mut learner, &mut evaluator, &cfg, &())?;
//! assert!(history.final_value() > -0.05);
//! # Ok::<(), pgpe::Error>(())
//! ```

pub mod bench;
pub mod checkpoint;
pub mod env;
pub mod error;
pub mod eval;
pub mod experiment;
pub mod fast;
pub mod history;
pub mod observe;
pub mod output;
pub mod policy;
pub mod population;
pub mod rng;
pub mod run;
mod serde_float;
pub mod strategy;
pub mod testing;
pub mod train;

pub use error::{Error, Result};

/// The tool version recorded in the files it writes (run files, checkpoints).
pub const TOOL: &str = concat!("pgpe ", env!("CARGO_PKG_VERSION"));

/// The README's Rust snippets, compiled and run as doctests (`cargo test -p pgpe --doc`).
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;

/// The names a user needs most.
pub mod prelude {
    pub use crate::env::{BoxSpace, Env, MakeEnv, Transition};
    pub use crate::eval::{Evaluator, RayonEvaluator, SequentialEvaluator, rollout};
    pub use crate::experiment::{Arm, Curve, ExperimentConfig, Stage, run_experiment, run_stages};
    pub use crate::observe::Observer;
    pub use crate::policy::{Activation, ParamInit, Policy, PolicySpec};
    pub use crate::strategy::{
        Baseline, EnacConfig, EsConfig, Noise, Numbers, Optimizer, PgpeConfig, PgpeSampling,
        Population, Preset, Reduction, ReinforceConfig, SearchSpace, Shaping, SigmaUpdate,
        SpsaConfig, Strategy, StrategyConfig, TaskInfo,
    };
    pub use crate::train::{EpisodeSeeds, Learner, Run, RunHistory, TrainConfig, train};
    pub use crate::{Error, Result};
}
