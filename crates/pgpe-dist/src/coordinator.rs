//! # The coordinator: one evaluator per run, its episodes played by workers
//!
//! The coordinator owns the strategy and every random draw, as a local run does; only
//! the episodes move. [`Coordinator`] implements [`MakeEvaluator`], so an experiment,
//! a resumed one or `pgpe train` plays through it unchanged. Each generation a
//! [`NatsEvaluator`]:
//!
//! 1. cuts the population into tasks of `batch` candidates (their rows in the message,
//!    or, for a streamed population or rows too large for a message, the population
//!    stored once in the object store and a range of it);
//! 2. publishes them on `pgpe.tasks.<job>` and waits for JetStream's acknowledgement
//!    (retrying while the server is away, up to `patience`);
//! 3. reads replies on its own subject until every task has one: a reply to another
//!    generation or a second reply to a task (a redelivery after a slow
//!    acknowledgement) is ignored, a reply that does not fit its task is an error;
//! 4. writes the returns (and score rows) in candidate order and returns, so the
//!    strategy's tell sees exactly what a local evaluator would have given it.
//!
//! A worker killed with tasks in hand never acknowledges them; after `ack_wait`
//! JetStream hands them to another worker. A coordinator started for the same `job`
//! removes the tasks a killed predecessor left in the queue.
//!
//! Whole jobs ([`Coordinator::run_jobs`]: a bbob problem set, which must run where COCO
//! logs it) travel the same way on a stream of their own, one consumer per kind; a
//! worker answers with the name of an object holding the files the job made.

use std::collections::HashSet;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use async_nats::jetstream::consumer::{self, pull};
use async_nats::jetstream::object_store::ObjectStore;
use async_nats::jetstream::{self, stream};
use futures_util::StreamExt;
use pgpe::env::MakeEnv;
use pgpe::eval::{Evaluator, MakeEvaluator};
use pgpe::policy::PolicySpec;
use pgpe::population::Population;
use pgpe::run::Run;
use pgpe::{Error, Result};
use serde::Serialize;

use crate::connect::{NatsOptions, connect};
use crate::wire::{self, Candidates, JobReply, JobTask, Reply, Setup, Task, TaskId};

/// The coordinator's knobs. `Default` is what `pgpe run --nats` uses.
#[derive(Clone, Debug, PartialEq)]
pub struct Tuning {
    /// Candidates per task (default: 8). Larger tasks cost fewer messages; smaller ones
    /// spread a generation over more workers.
    pub batch: usize,
    /// How long a worker may hold a task without a word before JetStream hands it to
    /// another (default: 30 s). Workers report progress on long tasks, so this bounds
    /// the time a killed worker's tasks wait, not the length of an episode.
    pub ack_wait: Duration,
    /// Deliveries of one task before JetStream gives up on it (default: unlimited, −1).
    pub max_deliver: i64,
    /// How long publishing may keep failing (the server away) before the run stops
    /// with an error (default: 5 min).
    pub patience: Duration,
    /// After this long without a reply, say on stderr how many tasks are waiting
    /// (default: 30 s; again at every multiple).
    pub remind: Duration,
}

impl Default for Tuning {
    fn default() -> Self {
        Tuning {
            batch: 8,
            ack_wait: Duration::from_secs(30),
            max_deliver: -1,
            patience: Duration::from_secs(300),
            remind: Duration::from_secs(30),
        }
    }
}

impl Tuning {
    /// Checks the knobs; errors name the flag.
    pub fn validate(&self) -> Result<()> {
        if self.batch == 0 {
            return Err(Error::invalid("--nats-batch", "must be at least 1"));
        }
        if self.ack_wait < Duration::from_millis(100) {
            return Err(Error::invalid("--ack-wait", "must be at least 100ms"));
        }
        if self.max_deliver == 0 || self.max_deliver < -1 {
            return Err(Error::invalid(
                "--max-deliver",
                "must be −1 (unlimited) or at least 1",
            ));
        }
        Ok(())
    }
}

/// The streams, the consumer and the object store, created or brought to `tuning`.
pub(crate) async fn declare(
    js: &jetstream::Context,
    tuning: &Tuning,
) -> std::result::Result<(stream::Stream, ObjectStore), String> {
    let tasks = js
        .get_or_create_stream(stream::Config {
            name: wire::TASK_STREAM.into(),
            subjects: vec!["pgpe.tasks.>".into()],
            retention: stream::RetentionPolicy::WorkQueue,
            storage: stream::StorageType::File,
            ..Default::default()
        })
        .await
        .map_err(|e| format!("the task stream: {e}"))?;
    js.get_or_create_stream(stream::Config {
        name: wire::REPLY_STREAM.into(),
        subjects: vec!["pgpe.replies.>".into()],
        storage: stream::StorageType::File,
        max_age: Duration::from_secs(3600),
        ..Default::default()
    })
    .await
    .map_err(|e| format!("the reply stream: {e}"))?;
    ensure_consumer(&tasks, wire::WORKERS, None, tuning).await?;
    let objects = match js.get_object_store(wire::OBJECTS).await {
        Ok(o) => o,
        Err(_) => js
            .create_object_store(jetstream::object_store::Config {
                bucket: wire::OBJECTS.into(),
                max_age: Duration::from_secs(24 * 3600),
                storage: stream::StorageType::File,
                ..Default::default()
            })
            .await
            .map_err(|e| format!("the object store: {e}"))?,
    };
    Ok((tasks, objects))
}

/// The durable pull consumer `name` of `stream` (only `filter`'s subjects, if given),
/// made, or made again when `tuning`'s `ack_wait` or `max_deliver` changed.
async fn ensure_consumer(
    stream: &stream::Stream,
    name: &str,
    filter: Option<String>,
    tuning: &Tuning,
) -> std::result::Result<(), String> {
    let config = pull::Config {
        durable_name: Some(name.into()),
        filter_subject: filter.unwrap_or_default(),
        ack_policy: consumer::AckPolicy::Explicit,
        ack_wait: tuning.ack_wait,
        max_deliver: tuning.max_deliver,
        max_ack_pending: -1,
        ..Default::default()
    };
    let failed = |e: &dyn std::fmt::Display| format!("the consumer {name}: {e}");
    if let Ok(mut c) = stream.get_consumer::<pull::Config>(name).await {
        let info = c.info().await.map_err(|e| failed(&e))?;
        let now = &info.config;
        if now.ack_wait == tuning.ack_wait && now.max_deliver == tuning.max_deliver {
            return Ok(());
        }
        // a knob changed: JetStream keeps the unacknowledged tasks in the stream, and
        // the new consumer hands them out again
        stream.delete_consumer(name).await.map_err(|e| failed(&e))?;
    }
    stream
        .create_consumer(config)
        .await
        .map(|_| ())
        .map_err(|e| failed(&e))
}

/// The stream of whole jobs and the consumer of `kind`'s jobs.
async fn declare_jobs(
    js: &jetstream::Context,
    kind: &str,
    tuning: &Tuning,
) -> std::result::Result<stream::Stream, String> {
    let jobs = js
        .get_or_create_stream(stream::Config {
            name: wire::JOB_STREAM.into(),
            subjects: vec!["pgpe.jobs.>".into()],
            retention: stream::RetentionPolicy::WorkQueue,
            storage: stream::StorageType::File,
            ..Default::default()
        })
        .await
        .map_err(|e| format!("the job stream: {e}"))?;
    let filter = format!("pgpe.jobs.{kind}.>");
    ensure_consumer(&jobs, &wire::job_consumer(kind), Some(filter), tuning).await?;
    Ok(jobs)
}

struct Inner {
    runtime: tokio::runtime::Runtime,
    js: jetstream::Context,
    replies: stream::Stream,
    objects: ObjectStore,
    job: String,
    session: String,
    tuning: Tuning,
    max_payload: usize,
    evaluators: AtomicU64,
    setups: Mutex<HashSet<String>>,
}

/// A connection to the server that hands out one [`NatsEvaluator`] per run.
#[derive(Clone)]
pub struct Coordinator {
    inner: Arc<Inner>,
}

impl Coordinator {
    /// Connects, declares the streams, the workers' consumer (with `tuning`'s `ack_wait`
    /// and `max_deliver`) and the object store, and removes the tasks of `job` left in the
    /// queue by a coordinator that was killed. `job` names the experiment (letters,
    /// digits, `-` and `_`): the same name when it is resumed.
    pub fn connect(nats: &NatsOptions, job: &str, tuning: Tuning) -> Result<Coordinator> {
        tuning.validate()?;
        if job.is_empty()
            || !job
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(Error::invalid(
                "job",
                format!("{job:?}: letters, digits, - and _ only"),
            ));
        }
        let runtime = crate::connect::runtime()?;
        let opts = NatsOptions {
            name: format!("pgpe coordinator {job}"),
            ..nats.clone()
        };
        let (js, replies, objects, max_payload) = runtime.block_on(async {
            let client = connect(&opts).await?;
            let max_payload = client.server_info().max_payload;
            let js = jetstream::new(client);
            let setup = |why: String| Error::Distributed {
                message: format!(
                    "{}: {why} (is JetStream on? start the server with -js)",
                    opts.url_shown()
                ),
            };
            let (tasks, objects) = declare(&js, &tuning).await.map_err(setup)?;
            tasks
                .purge()
                .filter(wire::task_subject(job))
                .await
                .map_err(|e| setup(format!("removing old tasks: {e}")))?;
            let replies = js
                .get_stream(wire::REPLY_STREAM)
                .await
                .map_err(|e| setup(format!("the reply stream: {e}")))?;
            Ok::<_, Error>((js, replies, objects, max_payload))
        })?;
        let session = format!(
            "{}-{}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0)
        );
        Ok(Coordinator {
            inner: Arc::new(Inner {
                runtime,
                js,
                replies,
                objects,
                job: job.into(),
                session,
                tuning,
                max_payload,
                evaluators: AtomicU64::new(0),
                setups: Mutex::new(HashSet::new()),
            }),
        })
    }

    /// An evaluator of `env` with `policy`: stores the setup (once per content) for the
    /// workers.
    pub fn evaluator<E: Serialize>(&self, env: &E, policy: &PolicySpec) -> Result<NatsEvaluator> {
        let inner = &self.inner;
        let setup = Setup {
            env,
            policy: policy.clone(),
        };
        let json = serde_json::to_vec(&setup).map_err(|e| Error::invalid("env", e.to_string()))?;
        let key = wire::setup_key(&json);
        let known = inner
            .setups
            .lock()
            .map(|s| s.contains(&key))
            .unwrap_or(false);
        if !known {
            inner.runtime.block_on(put_object(inner, &key, &json))?;
            if let Ok(mut s) = inner.setups.lock() {
                s.insert(key.clone());
            }
        }
        let id = inner.evaluators.fetch_add(1, Ordering::Relaxed);
        Ok(NatsEvaluator {
            inner: self.inner.clone(),
            id,
            setup: key,
            calls: 0,
            replies: Replies::new(wire::reply_subject(&inner.session, id)),
        })
    }

    /// Plays whole jobs of `kind` (a bbob problem set) on the workers that can: publishes
    /// `specs` on `pgpe.jobs.<kind>.<job>` and hands each job's files to `done`, with the
    /// job's index, as they arrive — each job once, however often it was delivered —
    /// and returns when every job is in. A job a worker could not play stops the set
    /// with the worker's reason.
    pub fn run_jobs(
        &self,
        kind: &str,
        specs: &[serde_json::Value],
        mut done: impl FnMut(usize, wire::Files) -> Result<()>,
    ) -> Result<()> {
        let inner = self.inner.clone();
        inner.runtime.block_on(async {
            let setup = |why: String| Error::Distributed {
                message: format!("{}: {why}", inner.job),
            };
            let jobs = declare_jobs(&inner.js, kind, &inner.tuning)
                .await
                .map_err(setup)?;
            let subject = wire::job_subject(kind, &inner.job);
            // the jobs a killed predecessor left in the queue
            jobs.purge()
                .filter(subject.clone())
                .await
                .map_err(|e| setup(format!("removing old jobs: {e}")))?;
            let id = inner.evaluators.fetch_add(1, Ordering::Relaxed);
            let mut replies = Replies::new(wire::reply_subject(&inner.session, id));
            replies.listen(&inner).await?;
            let frames = (0..specs.len())
                .map(|k| {
                    let task = JobTask {
                        id: TaskId {
                            session: inner.session.clone(),
                            evaluator: id,
                            call: 1,
                            chunk: k as u32,
                        },
                        reply_to: replies.subject.clone(),
                        spec: specs[k].clone(),
                    };
                    wire::encode(&task, &[])
                })
                .collect();
            publish_all(&inner, &subject, frames).await?;
            let mut got = vec![false; specs.len()];
            let mut missing = specs.len();
            while missing > 0 {
                let waiting = || format!("{missing} of {} {kind} jobs", specs.len());
                let Some(message) = replies.next(&inner, waiting).await? else {
                    continue;
                };
                let (reply, _): (JobReply, Vec<f64>) =
                    wire::decode(&message.payload).map_err(|e| Error::Distributed {
                        message: format!("a reply that does not read: {e}"),
                    })?;
                if reply.id.session != inner.session || reply.id.evaluator != id {
                    continue;
                }
                let k = reply.id.chunk as usize;
                match got.get(k) {
                    Some(false) => {}
                    // a second answer (the job delivered again after a slow worker)
                    Some(true) => continue,
                    None => {
                        return Err(Error::Distributed {
                            message: format!(
                                "worker {:?} answered {kind} job {k}, which was never sent",
                                reply.worker
                            ),
                        });
                    }
                }
                let key = reply.outcome.map_err(|why| Error::Distributed {
                    message: format!(
                        "worker {:?} could not play {kind} job {k}: {why}",
                        reply.worker
                    ),
                })?;
                let object = get_object(&inner, &key).await?;
                let files = wire::decode_files(&object).map_err(|e| Error::Distributed {
                    message: format!("the files of {kind} job {k}: {e}"),
                })?;
                done(k, files)?;
                got[k] = true;
                missing -= 1;
                // best effort: the bucket's age limit removes what a failure leaves
                let _ = inner.objects.delete(&key).await;
            }
            Ok(())
        })
    }
}

impl NatsOptions {
    /// The URL without its credentials.
    pub(crate) fn url_shown(&self) -> String {
        crate::connect::parse_url(&self.url)
            .map(|a| a.shown)
            .unwrap_or_else(|_| "--nats".into())
    }
}

/// Puts an object, retrying while the server is away (up to the patience).
async fn put_object(inner: &Inner, key: &str, bytes: &[u8]) -> Result<()> {
    let start = Instant::now();
    loop {
        match inner.objects.put(key, &mut &bytes[..]).await {
            Ok(_) => return Ok(()),
            Err(e) => give_up_after(inner, start, format!("storing {key}: {e}")).await?,
        }
    }
}

/// Reads an object, retrying while the server is away (up to the patience); an object
/// that is not there is an error at once.
async fn get_object(inner: &Inner, key: &str) -> Result<Vec<u8>> {
    let start = Instant::now();
    loop {
        match crate::worker::read_object(&inner.objects, key).await {
            Ok(bytes) => return Ok(bytes),
            Err((why, true)) => return Err(Error::Distributed { message: why }),
            Err((why, false)) => give_up_after(inner, start, why).await?,
        }
    }
}

/// Waits a second, or fails if the patience is spent.
async fn give_up_after(inner: &Inner, start: Instant, why: String) -> Result<()> {
    if start.elapsed() > inner.tuning.patience {
        return Err(Error::Distributed {
            message: format!("{why} (for {:?}, the patience)", inner.tuning.patience),
        });
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
    Ok(())
}

impl<E: MakeEnv + Serialize> MakeEvaluator<E> for Coordinator {
    fn make_evaluator(
        &self,
        env: &E,
        policy: &PolicySpec,
        _run: Run,
    ) -> Result<Box<dyn Evaluator>> {
        Ok(Box::new(self.evaluator(env, policy)?))
    }
}

/// An [`Evaluator`] whose episodes are played by workers (see the module's doc).
pub struct NatsEvaluator {
    inner: Arc<Inner>,
    id: u64,
    setup: String,
    calls: u64,
    replies: Replies,
}

impl Evaluator for NatsEvaluator {
    fn evaluate(&mut self, pop: &Population, seeds: &[u64], returns: &mut [f64]) -> Result<()> {
        self.evaluate_scored(pop, seeds, returns, &mut [])
    }

    fn evaluate_scored(
        &mut self,
        pop: &Population,
        seeds: &[u64],
        returns: &mut [f64],
        scores: &mut [f64],
    ) -> Result<()> {
        if seeds.len() != pop.len() || returns.len() != pop.len() {
            return Err(Error::BatchMismatch {
                expected: pop.len(),
                got: seeds.len().min(returns.len()),
            });
        }
        pgpe::eval::check_scores(pop, scores.len())?;
        self.calls += 1;
        let inner = self.inner.clone();
        inner
            .runtime
            .block_on(self.play(pop, seeds, returns, scores))
    }
}

/// After this long without a reply, the evaluator reads its reply subject again from
/// after the last reply it saw (a consumer lost while the server was away does not say
/// so at once).
const REREAD: Duration = Duration::from_secs(5);

/// What a generation's replies have filled so far.
#[derive(Debug)]
pub(crate) struct Collector {
    call: u64,
    chunks: Vec<(usize, usize)>,
    got: Vec<bool>,
    missing: usize,
    /// Replies ignored as second copies.
    pub duplicates: usize,
}

/// What became of one reply.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Taken {
    /// Its values were written.
    Filled,
    /// A second reply to a filled task.
    Duplicate,
    /// A reply to another generation (a task of an earlier call, redelivered late).
    Stale,
}

impl Collector {
    /// A collector for call `call` of an evaluator, the population cut into `chunks`
    /// (first candidate, count).
    pub(crate) fn new(call: u64, chunks: Vec<(usize, usize)>) -> Self {
        let n = chunks.len();
        Collector {
            call,
            chunks,
            got: vec![false; n],
            missing: n,
            duplicates: 0,
        }
    }

    /// Tasks without a reply yet.
    pub(crate) fn missing(&self) -> usize {
        self.missing
    }

    /// Takes a reply of this evaluator: writes its returns and scores at its candidates'
    /// places, or says why not; a reply that does not fit its task is an error.
    pub(crate) fn take(
        &mut self,
        reply: &Reply,
        values: &[f64],
        returns: &mut [f64],
        scores: &mut [f64],
        width: usize,
    ) -> std::result::Result<Taken, String> {
        if reply.id.call != self.call {
            return Ok(Taken::Stale);
        }
        let k = reply.id.chunk as usize;
        let Some(&(first, count)) = self.chunks.get(k) else {
            return Err(format!(
                "worker {:?} answered task {k}, which was never sent",
                reply.worker
            ));
        };
        if self.got[k] {
            self.duplicates += 1;
            return Ok(Taken::Duplicate);
        }
        wire::check_reply(reply, values)?;
        let noisy = !scores.is_empty();
        if reply.count != count || reply.score_dim != if noisy { width } else { 0 } {
            return Err(format!(
                "worker {:?} answered task {k} with {} returns and score rows of {}, \
                 the task had {count} candidates and rows of {}",
                reply.worker,
                reply.count,
                reply.score_dim,
                if noisy { width } else { 0 }
            ));
        }
        returns[first..first + count].copy_from_slice(&values[..count]);
        if noisy {
            scores[first * width..(first + count) * width].copy_from_slice(&values[count..]);
        }
        self.got[k] = true;
        self.missing -= 1;
        Ok(Taken::Filled)
    }
}

/// Cuts `n` candidates into chunks of at most `batch`: (first, count).
pub(crate) fn chunks(n: usize, batch: usize) -> Vec<(usize, usize)> {
    (0..n)
        .step_by(batch.max(1))
        .map(|s| (s, batch.min(n - s)))
        .collect()
}

/// How an evaluator (or a set of jobs) reads its replies: an ordered consumer of its
/// subject, made before its tasks go out (so it sees every reply), and made again
/// after a silence, from after the last reply it saw.
struct Replies {
    subject: String,
    stream: Option<pull::Ordered>,
    /// The reply stream's sequence of the last reply read (0: none yet).
    seen: u64,
    quiet_since: Instant,
    reminded: Duration,
}

impl Replies {
    fn new(subject: String) -> Self {
        Replies {
            subject,
            stream: None,
            seen: 0,
            quiet_since: Instant::now(),
            reminded: Duration::ZERO,
        }
    }

    /// Makes the consumer if there is none, and starts the clock of the reminders: call
    /// before the tasks whose replies are awaited go out.
    async fn listen(&mut self, inner: &Inner) -> Result<()> {
        self.quiet_since = Instant::now();
        self.reminded = Duration::ZERO;
        self.open(inner).await
    }

    /// Makes the consumer if there is none.
    async fn open(&mut self, inner: &Inner) -> Result<()> {
        if self.stream.is_some() {
            return Ok(());
        }
        let deliver_policy = match self.seen {
            0 => consumer::DeliverPolicy::All,
            s => consumer::DeliverPolicy::ByStartSequence {
                start_sequence: s + 1,
            },
        };
        let config = pull::OrderedConfig {
            filter_subject: self.subject.clone(),
            deliver_policy,
            ..Default::default()
        };
        let start = Instant::now();
        loop {
            let made = match inner.replies.create_consumer(config.clone()).await {
                Ok(c) => c.messages().await.map_err(|e| e.to_string()),
                Err(e) => Err(e.to_string()),
            };
            match made {
                Ok(s) => {
                    self.stream = Some(s);
                    return Ok(());
                }
                Err(e) => give_up_after(inner, start, format!("reading replies: {e}")).await?,
            }
        }
    }

    /// The next reply on the subject, or `None` after [`REREAD`] of silence (the
    /// consumer is then made again: perhaps the server was away and the consumer with
    /// it). After every `remind` of silence, says on stderr what is `waiting`.
    async fn next(
        &mut self,
        inner: &Inner,
        waiting: impl Fn() -> String,
    ) -> Result<Option<jetstream::Message>> {
        self.open(inner).await?;
        let stream = self.stream.as_mut().expect("made above");
        let next = tokio::time::timeout(REREAD, stream.next()).await;
        let message = match next {
            Err(_) => {
                self.stream = None;
                let quiet = self.quiet_since.elapsed();
                if quiet >= self.reminded + inner.tuning.remind {
                    self.reminded = quiet;
                    eprintln!(
                        "waiting for workers: {} unanswered for {:.0?}",
                        waiting(),
                        Duration::from_secs(quiet.as_secs())
                    );
                }
                return Ok(None);
            }
            Ok(None) => {
                return Err(Error::Distributed {
                    message: "the reply stream ended".into(),
                });
            }
            // a missed heartbeat or a recreated consumer while the server is away: the
            // ordered consumer goes on from where it was
            Ok(Some(Err(_))) => return Ok(None),
            Ok(Some(Ok(m))) => m,
        };
        self.quiet_since = Instant::now();
        self.reminded = Duration::ZERO;
        if let Ok(info) = message.info() {
            self.seen = self.seen.max(info.stream_sequence);
        }
        Ok(Some(message))
    }
}

impl NatsEvaluator {
    async fn play(
        &mut self,
        pop: &Population,
        seeds: &[u64],
        returns: &mut [f64],
        scores: &mut [f64],
    ) -> Result<()> {
        let inner = self.inner.clone();
        let dim = pop.dim();
        let cut = chunks(pop.len(), inner.tuning.batch);
        let largest = cut.iter().map(|c| c.1).max().unwrap_or(0);
        // a streamed population travels as (μ, σ, noise key); rows that would not fit a
        // message travel as one stored matrix
        let stored = pop.streamed().is_some() || 8 * largest * dim + 4096 > inner.max_payload;
        let key = format!("pop-{}-{}-{}", inner.session, self.id, self.calls);
        if stored {
            put_object(&inner, &key, &wire::encode_population(pop)).await?;
        }
        self.replies.listen(&inner).await?;
        let subject = wire::task_subject(&inner.job);
        let mut row = Vec::new();
        let mut frames = Vec::with_capacity(cut.len());
        for (k, &(first, count)) in cut.iter().enumerate() {
            let task = Task {
                id: TaskId {
                    session: inner.session.clone(),
                    evaluator: self.id,
                    call: self.calls,
                    chunk: k as u32,
                },
                setup: self.setup.clone(),
                reply_to: self.replies.subject.clone(),
                seeds: seeds[first..first + count].to_vec(),
                noise: pop.action_noise().cloned(),
                candidates: match stored {
                    true => Candidates::Stored {
                        key: key.clone(),
                        start: first,
                    },
                    false => Candidates::Rows { dim },
                },
            };
            let mut values = Vec::new();
            if !stored {
                values.reserve(count * dim);
                for i in first..first + count {
                    values.extend_from_slice(pop.candidate(i, &mut row));
                }
            }
            frames.push(wire::encode(&task, &values));
        }
        publish_all(&inner, &subject, frames).await?;
        let mut collector = Collector::new(self.calls, cut);
        let width = pop.score_dim();
        while collector.missing() > 0 {
            let waiting = || {
                format!(
                    "{} of {} tasks of a generation",
                    collector.missing(),
                    collector.chunks.len()
                )
            };
            let Some(message) = self.replies.next(&inner, waiting).await? else {
                continue;
            };
            let (reply, values): (Reply, Vec<f64>) = match wire::decode(&message.payload) {
                Ok(r) => r,
                Err(e) => {
                    return Err(Error::Distributed {
                        message: format!("a reply that does not read: {e}"),
                    });
                }
            };
            if reply.id.session != inner.session || reply.id.evaluator != self.id {
                continue;
            }
            collector
                .take(&reply, &values, returns, scores, width)
                .map_err(|message| Error::Distributed { message })?;
        }
        if stored {
            // best effort: the bucket's age limit removes what a failure leaves
            let _ = inner.objects.delete(&key).await;
        }
        Ok(())
    }
}

/// Publishes every frame and waits for JetStream to hold each, retrying the ones that
/// fail while the server is away.
async fn publish_all(inner: &Inner, subject: &str, frames: Vec<Vec<u8>>) -> Result<()> {
    let start = Instant::now();
    let mut pending: Vec<Vec<u8>> = frames;
    while !pending.is_empty() {
        let mut acks = Vec::with_capacity(pending.len());
        for frame in &pending {
            acks.push(
                inner
                    .js
                    .publish(subject.to_string(), frame.clone().into())
                    .await,
            );
        }
        let mut failed = Vec::new();
        let mut last = String::new();
        for (frame, ack) in pending.into_iter().zip(acks) {
            let held = match ack {
                Ok(future) => future.await.map(|_| ()).map_err(|e| e.to_string()),
                Err(e) => Err(e.to_string()),
            };
            if let Err(e) = held {
                last = e;
                failed.push(frame);
            }
        }
        if !failed.is_empty() {
            give_up_after(inner, start, format!("publishing tasks: {last}")).await?;
        }
        pending = failed;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reply(call: u64, chunk: u32, count: usize, score_dim: usize) -> Reply {
        Reply {
            id: TaskId {
                session: "s".into(),
                evaluator: 0,
                call,
                chunk,
            },
            worker: "w".into(),
            count,
            score_dim,
        }
    }

    #[test]
    fn a_population_is_cut_into_whole_chunks() {
        assert_eq!(chunks(10, 4), [(0, 4), (4, 4), (8, 2)]);
        assert_eq!(chunks(8, 8), [(0, 8)]);
        assert_eq!(chunks(3, 8), [(0, 3)]);
        assert!(chunks(0, 8).is_empty());
    }

    #[test]
    fn replies_land_in_candidate_order_whatever_order_they_come_in() {
        let mut c = Collector::new(5, chunks(5, 2));
        let mut returns = [0.0; 5];
        let taken = c.take(&reply(5, 2, 1, 0), &[40.0], &mut returns, &mut [], 0);
        assert_eq!(taken, Ok(Taken::Filled));
        c.take(&reply(5, 0, 2, 0), &[0.0, 10.0], &mut returns, &mut [], 0)
            .unwrap();
        assert_eq!(c.missing(), 1);
        c.take(&reply(5, 1, 2, 0), &[20.0, 30.0], &mut returns, &mut [], 0)
            .unwrap();
        assert_eq!(c.missing(), 0);
        assert_eq!(returns, [0.0, 10.0, 20.0, 30.0, 40.0]);
    }

    #[test]
    fn a_second_reply_and_a_late_one_change_nothing() {
        let mut c = Collector::new(2, chunks(2, 2));
        let mut returns = [0.0; 2];
        c.take(&reply(2, 0, 2, 0), &[1.0, 2.0], &mut returns, &mut [], 0)
            .unwrap();
        let again = c.take(&reply(2, 0, 2, 0), &[9.0, 9.0], &mut returns, &mut [], 0);
        assert_eq!(again, Ok(Taken::Duplicate));
        let late = c.take(&reply(1, 0, 2, 0), &[7.0, 7.0], &mut returns, &mut [], 0);
        assert_eq!(late, Ok(Taken::Stale));
        assert_eq!(returns, [1.0, 2.0]);
        assert_eq!(c.duplicates, 1);
    }

    #[test]
    fn scores_go_to_their_rows() {
        let mut c = Collector::new(1, chunks(3, 2));
        let (mut returns, mut scores) = ([0.0; 3], [0.0; 6]);
        let values = [5.0, 0.1, 0.2];
        c.take(&reply(1, 1, 1, 2), &values, &mut returns, &mut scores, 2)
            .unwrap();
        assert_eq!(returns, [0.0, 0.0, 5.0]);
        assert_eq!(scores, [0.0, 0.0, 0.0, 0.0, 0.1, 0.2]);
    }

    #[test]
    fn a_reply_that_does_not_fit_is_an_error() {
        let mut c = Collector::new(1, chunks(4, 2));
        let mut returns = [0.0; 4];
        let short = c.take(&reply(1, 0, 1, 0), &[1.0], &mut returns, &mut [], 0);
        assert!(short.unwrap_err().contains("2 candidates"));
        let unknown = c.take(&reply(1, 9, 2, 0), &[1.0, 2.0], &mut returns, &mut [], 0);
        assert!(unknown.unwrap_err().contains("never sent"));
        let torn = c.take(&reply(1, 0, 2, 0), &[1.0], &mut returns, &mut [], 0);
        assert!(torn.is_err());
        assert_eq!(c.missing(), 2);
    }

    #[test]
    fn knobs_out_of_range_name_their_flag() {
        let bad = |t: Tuning| t.validate().unwrap_err().to_string();
        assert!(
            bad(Tuning {
                batch: 0,
                ..Tuning::default()
            })
            .contains("--nats-batch")
        );
        let ack_wait = Duration::from_millis(1);
        assert!(
            bad(Tuning {
                ack_wait,
                ..Tuning::default()
            })
            .contains("--ack-wait")
        );
        assert!(
            bad(Tuning {
                max_deliver: 0,
                ..Tuning::default()
            })
            .contains("--max-deliver")
        );
    }
}
