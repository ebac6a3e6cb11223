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
//! | fast PGPE (ClipUp, centred ranks, f32, counter-based noise, materialised or streamed) | [`fast`] |
//! | one run: the training loop and its learning curve | [`train`] |
//! | experiments: arms × runs, curves | [`experiment`] |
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
//! let spec = PolicySpec::default(); // a bias-free linear map of the constant observation 1
//! let mut evaluator = SequentialEvaluator::new(&env, &spec);
//! let mut strategy = StrategyConfig::default().build(&[0.0, 0.0], &TaskInfo::default())?;
//! let mut rng = pgpe::rng::rng_from_seed(7);
//! let cfg = TrainConfig { episodes: 1000, ..TrainConfig::default() };
//! let history = train(strategy.as_mut(), &mut evaluator, &cfg, 0, 7, &mut rng, &mut ())?;
//! assert!(history.final_value() > -0.05);
//! # Ok::<(), pgpe::Error>(())
//! ```

pub mod bench;
pub mod env;
pub mod error;
pub mod eval;
pub mod experiment;
pub mod fast;
pub mod output;
pub mod policy;
pub mod rng;
mod serde_float;
pub mod strategy;
pub mod testing;
pub mod train;

pub use error::{Error, Result};

/// The names a user needs most.
pub mod prelude {
    pub use crate::env::{BoxSpace, Env, MakeEnv, Transition};
    pub use crate::eval::{Evaluator, RayonEvaluator, SequentialEvaluator, rollout};
    pub use crate::experiment::{Arm, Curve, ExperimentConfig, run_experiment};
    pub use crate::policy::{Activation, ParamInit, Policy, PolicySpec};
    pub use crate::strategy::{
        EnacConfig, EsConfig, Normalization, PgpeConfig, Population, ReinforceConfig, SigmaUpdate,
        SpsaConfig, Strategy, StrategyConfig, TaskInfo,
    };
    pub use crate::train::{RunHistory, TrainConfig, train};
    pub use crate::{Error, Result};
}
