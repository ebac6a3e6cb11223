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
//! | `flexcube` | [FlexCube walking](flexcube) | §3.2, Fig. 2, 3 | 20 (+ 12 context) | 12 | 2000 steps (40 s) | Jordan 32-10-12, tanh | 462 |
//! | `ship` | [ship steering](ship) | §3.4, Fig. 8, Table 1 | 3 | 2 | 500 steps (2000 s) | linear 3 → 2, bias, tanh | 8 |
//! | `rastrigin` | [the Rastrigin function](rastrigin), θ is the point | SupSyS-PGPE (Sehnke 2013) | 1 (constant) | n (`dim`, 10) | 1 step | linear 1 → n, no bias | n |
//! | `biped` | [biped robust standing](rigid::biped) (feature `rigid`) | §3.3, Fig. 5, 6 | 41 | 11 | 1000 steps (10 s) | Jordan 41-20-11, tanh | 1291 |
//! | `grasp` | [grasping](rigid::arm) (feature `rigid`), `phase` 1–4 | §3.5, Fig. 9, 10 | 35 | 8 | 300 steps (3 s) | Jordan 35-10-8, tanh | 528 |
//!
//! [`EnvConfig::default_policy`] gives each task's controller. The two robots run on
//! rapier3d ([`rigid`], the default feature `rigid`); without it the crate builds
//! without the engine.
//!
//! [`curriculum`] (feature `rigid`) is the paper's grasping curriculum as stages of the
//! library's staged runner, with its success-rate report.
//!
//! [`render`] draws a learned controller's episode (GIF and PNG strip); [`live`] draws
//! the current state of a running environment with the same pictures, as RGB frames.
//!
//! [`testing`] holds the conformance checks every environment passes.
//!
//! ```
//! use pgpe::env::MakeEnv;
//! use pgpe_envs::EnvConfig;
//!
//! let mut env = EnvConfig::default().make()?;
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
//! # Ok::<(), pgpe::Error>(())
//! ```

#![warn(missing_docs)]

pub mod cartpole;
pub mod config;
#[cfg(feature = "rigid")]
pub mod curriculum;
pub mod flexcube;
pub mod live;
mod picture;
pub mod rastrigin;
pub mod render;
#[cfg(feature = "rigid")]
mod render_rigid;
#[cfg(feature = "rigid")]
pub mod rigid;
pub mod ship;
pub mod testing;

pub use cartpole::{CartPole, CartPoleConfig, Dynamics, Observation};
pub use config::{EnvConfig, all_defaults};
pub use flexcube::{FlexCube, FlexCubeConfig, Variant};
pub use rastrigin::{Rastrigin, RastriginConfig};
pub use ship::{Ship, ShipConfig, ShipState};
