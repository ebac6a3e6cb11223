//! # pgpe-dist: episodes played on other machines, through NATS JetStream
//!
//! A run's strategy and every random draw stay with the coordinator; workers only play
//! episodes. Because an episode's return depends only on its candidate and its seed
//! (the library's one episode loop, [`pgpe::eval::rollout`]), a distributed run gives
//! the bytes of a local one for any number of workers, any of them lost on the way.
//!
//! - [`Coordinator`] connects, declares the queues ([`wire`] names them) and is a
//!   [`pgpe::eval::MakeEvaluator`]: [`pgpe::output::run_in_folder_with`] and
//!   [`pgpe::experiment::run_one`] play through its [`NatsEvaluator`]s unchanged.
//! - [`run_worker`] pulls tasks, plays them, publishes the replies and acknowledges.
//! - Whole jobs (a bbob problem set, which must run where COCO logs it): the
//!   coordinator's [`Coordinator::run_jobs`] hands them to the workers given a
//!   [`JobRunner`] of their kind and receives the files they made.
//! - [`NatsOptions`] / [`connect()`]: the URL with its credentials, credentials files and
//!   TLS, a bounded first connection.
//!
//! What happens on each fault (a worker killed or stalled, the server away for a while,
//! a coordinator killed and resumed) is in the docs (`docs/distributed.md`).

pub mod connect;
mod coordinator;
pub mod wire;
mod worker;

pub use connect::{NatsOptions, connect};
pub use coordinator::{Coordinator, NatsEvaluator, Tuning};
pub use worker::{JobRunner, WorkerOptions, run_worker};
