//! # pgpe-bbob: pgpe's strategies on the COCO/BBOB black-box suite
//!
//! The 24 noiseless `bbob` functions (COCO, Hansen et al.) in dimensions 2 … 40, through
//! COCO's own code (crate `coco-rs`, feature `coco`): every evaluation goes through
//! COCO's observer, so the official post-processing (`python -m cocopp`) reads the
//! output, and through [`suite::TargetHits`] for our own summary.
//!
//! * [`suite`]: the selection of functions, dimensions and instances; the 51 targets;
//!   the five function groups.
//! * [`optimise`]: one problem — a strategy with restarts (IPOP optional) minimising f.
//! * [`arms`]: named strategies, built in or from a TOML file.
//! * [`summary`]: fraction of targets reached, aRT, budget table, ECDFs.
//! * [`plot`]: the ECDF pictures.
//! * [`run`]: jobs, their files, and [`run::finish`], which writes the summary.
//! * `coco` (feature `coco`): a job on COCO's suite and observer.
//!
//! Without the feature everything but the COCO runner builds and is tested (the summary,
//! the restarts, the pictures on hand-made data); `pgpe bbob` then says how to build it.

pub mod arms;
#[cfg(feature = "coco")]
pub mod coco;
pub mod optimise;
pub mod plot;
pub mod run;
pub mod suite;
pub mod summary;
