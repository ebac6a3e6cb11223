//! # Benchmark environments of the PGPE paper
//!
//! The tasks of Sehnke et al. (2010), "Parameter-exploring policy gradients", *Neural
//! Networks* 23(4), behind the [`pgpe::env::Env`] interface. An [`EnvConfig`] selects one
//! (TOML: `env = { kind = "cartpole" }`) and makes environments through
//! [`pgpe::env::MakeEnv`]; [`all_defaults`] lists one default configuration per kind.
//!
//! | kind | task | paper | obs | actions | episode | controller | parameters |
//! |---|---|---|---|---|---|---|---|
//! | `cartpole` | [extended pole balancing](cartpole) | §3.1, Fig. 1, 14 | 4 | 1 | 200 steps (4 s) | linear 4 → 1, no bias | 4 |
//!
//! FlexCube walking, ship steering, biped standing and grasping (§3.2–3.5) are to come.
//!
//! [`testing`] holds the conformance checks every environment passes.
//!
//! ```
//! use pgpe::env::MakeEnv;
//! use pgpe_envs::EnvConfig;
//!
//! let mut env = EnvConfig::default().make();
//! let mut obs = [0.0; 4];
//! env.reset(Some(1), &mut obs);
//! let mut ret = 0.0;
//! loop {
//!     // A linear controller a = w·obs (the paper's policy class), here stabilising.
//!     let w = [4.0, 1.0, 0.5, 0.6];
//!     let a: f64 = w.iter().zip(&obs).map(|(w, o)| w * o).sum();
//!     let t = env.step(&[a], &mut obs);
//!     ret += t.reward;
//!     if t.done() {
//!         assert!(t.truncated);
//!         break;
//!     }
//! }
//! assert!(ret > -150.0);
//! ```

#![warn(missing_docs)]

pub mod cartpole;
pub mod config;
pub mod testing;

pub use cartpole::{CartPole, CartPoleConfig, Dynamics};
pub use config::{EnvConfig, all_defaults};
