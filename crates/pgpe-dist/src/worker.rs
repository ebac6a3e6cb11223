//! # The worker: pull a task, play it, publish the reply, acknowledge
//!
//! `threads` slots each pull one task at a time from the workers' consumer, play its
//! candidates with a [`SequentialEvaluator`] (the library's one episode loop: the same
//! returns the coordinator would have got locally), publish the reply and wait for
//! JetStream to hold it, and only then acknowledge the task. A worker killed before
//! the acknowledgement loses nothing: the task goes to another worker after `ack_wait`
//! and a second reply, if the first got out, is ignored by the coordinator. While an
//! episode batch plays, the slot tells JetStream the task is in progress, so long
//! episodes are not handed out twice.
//!
//! Whole jobs ([`JobRunner`]: a bbob problem set) are pulled by their own slots, one
//! set of `threads` per kind the worker can play, from their kind's consumer; a job's
//! files go to the object store and the reply names them.
//!
//! Setups (environment + controller) and stored populations are read from the object
//! store once and kept (the last few). A worker that starts before any coordinator
//! waits for the task queue to appear; when the server goes away it keeps trying, and
//! goes on when it is back.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use async_nats::jetstream::consumer::{PullConsumer, pull};
use async_nats::jetstream::object_store::{GetErrorKind, ObjectStore};
use async_nats::jetstream::{self, AckKind};
use futures_util::StreamExt;
use pgpe::env::MakeEnv;
use pgpe::eval::{Evaluator, SequentialEvaluator};
use pgpe::population::Population;
use pgpe::{Error, Result};
use serde::de::DeserializeOwned;
use tokio::io::AsyncReadExt;

use crate::connect::{NatsOptions, connect};
use crate::wire::{self, Candidates, JobReply, JobTask, Reply, Setup, Task};

/// A worker's settings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WorkerOptions {
    /// The name in replies and the server's client list (default: host-pid).
    pub name: String,
    /// Tasks played at once (default: 1).
    pub threads: usize,
}

impl WorkerOptions {
    /// One slot, named after the host and the process.
    pub fn new() -> Self {
        let host = std::fs::read_to_string("/etc/hostname")
            .map(|h| h.trim().to_string())
            .ok()
            .filter(|h| !h.is_empty())
            .unwrap_or_else(|| "worker".into());
        WorkerOptions {
            name: format!("{host}-{}", std::process::id()),
            threads: 1,
        }
    }
}

impl Default for WorkerOptions {
    fn default() -> Self {
        WorkerOptions::new()
    }
}

/// Whole jobs of one kind that a worker can play besides episodes (a bbob problem set
/// on COCO's code): `run` gets a job's spec and returns the files it made, or why it
/// cannot. It may take minutes; the slot tells JetStream meanwhile that the job is in
/// progress.
#[derive(Clone, Copy, Debug)]
pub struct JobRunner {
    /// The kind, as coordinators name it.
    pub kind: &'static str,
    /// Plays one job.
    pub run: fn(&serde_json::Value) -> std::result::Result<wire::Files, String>,
}

/// How many setups and stored populations a worker keeps.
const KEEP: usize = 4;

/// Objects read from the store, the last [`KEEP`] of each kind, shared by the slots.
struct Cache<T> {
    items: Mutex<VecDeque<(String, Arc<T>)>>,
}

impl<T> Cache<T> {
    fn new() -> Self {
        Cache {
            items: Mutex::new(VecDeque::new()),
        }
    }

    fn get(&self, key: &str) -> Option<Arc<T>> {
        let items = self.items.lock().ok()?;
        items.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
    }

    fn put(&self, key: &str, value: Arc<T>) {
        if let Ok(mut items) = self.items.lock() {
            if items.len() == KEEP {
                items.pop_front();
            }
            items.push_back((key.to_string(), value));
        }
    }
}

/// Plays tasks, and the whole jobs of the kinds in `jobs`, until the process is
/// stopped. Returns only on an error before the first connection (a bad URL, refused
/// credentials, an unreachable server); everything after is retried. `log` gets one
/// line per event worth a person's notice.
pub fn run_worker<E>(
    nats: &NatsOptions,
    opts: &WorkerOptions,
    jobs: &[JobRunner],
    log: &(dyn Fn(&str) + Sync),
) -> Result<()>
where
    E: MakeEnv + DeserializeOwned + Send + Sync + 'static,
{
    if opts.threads == 0 {
        return Err(Error::invalid("--threads", "must be at least 1"));
    }
    let runtime = crate::connect::runtime()?;
    runtime.block_on(async {
        let named = NatsOptions {
            name: format!("pgpe worker {}", opts.name),
            ..nats.clone()
        };
        let client = connect(&named).await?;
        let kinds: String = jobs.iter().map(|j| format!(", {} jobs", j.kind)).collect();
        log(&format!(
            "worker {} connected to {} with {} slot(s): episodes{kinds}",
            opts.name,
            nats.url_shown(),
            opts.threads
        ));
        let js = jetstream::new(client);
        let shared = Arc::new(Shared::<E> {
            js,
            name: opts.name.clone(),
            notes: Mutex::new(Vec::new()),
            waiting: AtomicBool::new(false),
            setups: Cache::new(),
            populations: Cache::new(),
        });
        let mut slots = Vec::new();
        for _ in 0..opts.threads {
            let episodes = shared.clone();
            slots.push(tokio::spawn(async move { slot(episodes).await }));
            for &runner in jobs {
                let jobs = shared.clone();
                slots.push(tokio::spawn(async move { job_slot(jobs, runner).await }));
            }
        }
        let mut waited = false;
        loop {
            tokio::time::sleep(Duration::from_secs(1)).await;
            let (lines, waiting) = shared.take_notes();
            for line in lines {
                log(&line);
            }
            if waiting && !waited {
                waited = true;
                log("waiting for a coordinator to create the task queue");
            }
            if slots.iter().all(|s| s.is_finished()) {
                return Err(Error::Distributed {
                    message: "every slot stopped".into(),
                });
            }
        }
    })
}

/// What the slots tell the main loop.
enum Note {
    Waiting,
    Say(String),
}

struct Shared<E> {
    js: jetstream::Context,
    name: String,
    notes: Mutex<Vec<String>>,
    waiting: AtomicBool,
    setups: Cache<Setup<E>>,
    populations: Cache<Population>,
}

impl<E> Shared<E> {
    fn note(&self, note: Note) {
        match note {
            Note::Waiting => self.waiting.store(true, Ordering::Relaxed),
            Note::Say(line) => {
                if let Ok(mut n) = self.notes.lock() {
                    n.push(line);
                }
            }
        }
    }

    /// The notes since the last call: lines, and whether a slot waited for the queue.
    fn take_notes(&self) -> (Vec<String>, bool) {
        let lines = self
            .notes
            .lock()
            .map(|mut n| std::mem::take(&mut *n))
            .unwrap_or_default();
        (lines, self.waiting.swap(false, Ordering::Relaxed))
    }
}

/// A stream's durable consumer, once a coordinator has made it.
async fn consumer(js: &jetstream::Context, stream: &str, name: &str) -> Option<PullConsumer> {
    let stream = js.get_stream(stream).await.ok()?;
    stream.get_consumer::<pull::Config>(name).await.ok()
}

/// How long a consumer lets a task wait for its acknowledgement.
fn ack_wait(consumer: &PullConsumer) -> Duration {
    match consumer.cached_info().config.ack_wait {
        d if d.is_zero() => Duration::from_secs(30),
        d => d,
    }
}

/// What one pull gave.
enum Pulled {
    Task(Box<jetstream::Message>),
    /// The pull expired with the queue empty.
    Nothing,
    /// The consumer or the server went away: look it up again.
    Lost,
}

/// Pulls one message, waiting a few seconds.
async fn pull_one(consumer: &PullConsumer) -> Pulled {
    let batch = consumer
        .batch()
        .max_messages(1)
        .expires(Duration::from_secs(5))
        .messages()
        .await;
    let Ok(mut batch) = batch else {
        return Pulled::Lost;
    };
    // the server answers an expired pull itself; a server that went away does not, and
    // the slot asks again
    match tokio::time::timeout(Duration::from_secs(7), batch.next()).await {
        Ok(Some(Ok(m))) => Pulled::Task(Box::new(m)),
        Ok(None) => Pulled::Nothing,
        Ok(Some(Err(_))) | Err(_) => Pulled::Lost,
    }
}

/// Waits for blocking work, telling JetStream every third of `ack_wait` that `message`
/// is in progress.
async fn in_progress<T: Send + 'static>(
    work: tokio::task::JoinHandle<T>,
    message: &jetstream::Message,
    ack_wait: Duration,
) -> std::result::Result<T, String> {
    tokio::pin!(work);
    let mut tick = tokio::time::interval(ack_wait / 3);
    tick.tick().await;
    loop {
        tokio::select! {
            done = &mut work => return done.map_err(|e| format!("the work panicked: {e}")),
            _ = tick.tick() => { let _ = message.ack_with(AckKind::Progress).await; }
        }
    }
}

/// One slot: pull, play, reply, acknowledge, for ever.
async fn slot<E>(shared: Arc<Shared<E>>)
where
    E: MakeEnv + DeserializeOwned + Send + Sync + 'static,
{
    let mut evaluator: Option<(String, SequentialEvaluator)> = None;
    loop {
        let Some(consumer) = consumer(&shared.js, wire::TASK_STREAM, wire::WORKERS).await else {
            shared.note(Note::Waiting);
            tokio::time::sleep(Duration::from_secs(1)).await;
            continue;
        };
        let ack_wait = ack_wait(&consumer);
        loop {
            let message = match pull_one(&consumer).await {
                Pulled::Task(m) => m,
                Pulled::Nothing => continue,
                Pulled::Lost => break,
            };
            let played = play(
                &shared,
                &message.payload,
                &mut evaluator,
                &message,
                ack_wait,
            )
            .await;
            answer(&shared, &message, played, "a task").await;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

/// After playing `message`: publishes its reply (the reply's subject and frame) and then
/// acknowledges it, or, for `what` no worker can play, says so and drops it.
async fn answer<E>(
    shared: &Shared<E>,
    message: &jetstream::Message,
    played: std::result::Result<(String, Vec<u8>), String>,
    what: &str,
) {
    match played {
        Ok((subject, frame)) => {
            publish(&shared.js, subject, frame).await;
            let _ = message.ack().await;
        }
        Err(why) => {
            shared.note(Note::Say(format!("dropped {what}: {why}")));
            let _ = message.ack_with(AckKind::Term).await;
        }
    }
}

/// Publishes a reply and waits for JetStream to hold it, retrying while the server is
/// away (a worker holds its task until the reply is safe).
async fn publish(js: &jetstream::Context, subject: String, frame: Vec<u8>) {
    loop {
        let sent = js.publish(subject.clone(), frame.clone().into()).await;
        let held = match sent {
            Ok(ack) => ack.await.is_ok(),
            Err(_) => false,
        };
        if held {
            return;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

/// Reads an object whole; the error says why, and whether the object is not there.
pub(crate) async fn read_object(
    objects: &ObjectStore,
    key: &str,
) -> std::result::Result<Vec<u8>, (String, bool)> {
    let mut object = objects.get(key).await.map_err(|e| {
        let missing = e.kind() == GetErrorKind::NotFound;
        (format!("{key}: {e}"), missing)
    })?;
    let mut bytes = Vec::new();
    object
        .read_to_end(&mut bytes)
        .await
        .map_err(|e| (format!("{key}: {e}"), false))?;
    Ok(bytes)
}

/// One job slot: pull a job of `runner`'s kind, play it, store its files, reply,
/// acknowledge, for ever.
async fn job_slot<E>(shared: Arc<Shared<E>>, runner: JobRunner) {
    let name = wire::job_consumer(runner.kind);
    loop {
        let Some(consumer) = consumer(&shared.js, wire::JOB_STREAM, &name).await else {
            tokio::time::sleep(Duration::from_secs(1)).await;
            continue;
        };
        let ack_wait = ack_wait(&consumer);
        loop {
            let message = match pull_one(&consumer).await {
                Pulled::Task(m) => m,
                Pulled::Nothing => continue,
                Pulled::Lost => break,
            };
            let delivered = message.info().map_or(1, |i| i.delivered);
            if delivered > 1 {
                shared.note(Note::Say(format!(
                    "took over a {} job another worker held (delivery {delivered})",
                    runner.kind
                )));
            }
            let played = play_job(&shared, runner, &message, ack_wait).await;
            let what = format!("a {} job", runner.kind);
            answer(&shared, &message, played, &what).await;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

/// Plays one job and returns its reply's subject and frame (the job's files stored, or
/// why it could not be played); the error says why the message is not a job at all.
async fn play_job<E>(
    shared: &Shared<E>,
    runner: JobRunner,
    message: &jetstream::Message,
    ack_wait: Duration,
) -> std::result::Result<(String, Vec<u8>), String> {
    let (JobTask { id, reply_to, spec }, _): (JobTask, Vec<f64>) = wire::decode(&message.payload)?;
    let playing = tokio::task::spawn_blocking(move || (runner.run)(&spec));
    // a job that panicked is answered too: the coordinator stops with the reason
    let played = in_progress(playing, message, ack_wait)
        .await
        .and_then(|r| r);
    let outcome = match played {
        Ok(files) => {
            let key = wire::files_key(&id);
            let object = wire::encode_files(&files);
            store(&shared.js, &key, &object).await;
            Ok(key)
        }
        Err(why) => Err(why),
    };
    let reply = JobReply {
        id,
        worker: shared.name.clone(),
        outcome,
    };
    Ok((reply_to, wire::encode(&reply, &[])))
}

/// Stores an object, retrying while the server is away (as [`publish`]).
async fn store(js: &jetstream::Context, key: &str, bytes: &[u8]) {
    loop {
        if let Ok(objects) = js.get_object_store(wire::OBJECTS).await
            && objects.put(key, &mut &bytes[..]).await.is_ok()
        {
            return;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

/// Plays one task and returns its reply's subject and frame; the error says why it cannot be played.
async fn play<E>(
    shared: &Shared<E>,
    payload: &[u8],
    evaluator: &mut Option<(String, SequentialEvaluator)>,
    message: &jetstream::Message,
    ack_wait: Duration,
) -> std::result::Result<(String, Vec<u8>), String>
where
    E: MakeEnv + DeserializeOwned + Send + Sync + 'static,
{
    let (task, rows): (Task, Vec<f64>) = wire::decode(payload)?;
    let objects = shared
        .js
        .get_object_store(wire::OBJECTS)
        .await
        .map_err(|e| format!("the object store: {e}"))?;
    let setup = match shared.setups.get(&task.setup) {
        Some(s) => s,
        None => {
            let bytes = read_object(&objects, &task.setup).await.map_err(|e| e.0)?;
            let setup: Setup<E> =
                serde_json::from_slice(&bytes).map_err(|e| format!("setup {}: {e}", task.setup))?;
            let setup = Arc::new(setup);
            shared.setups.put(&task.setup, setup.clone());
            setup
        }
    };
    let n = task.seeds.len();
    let mut pop = Population::new();
    match &task.candidates {
        Candidates::Rows { dim } => {
            if rows.len() != n * dim || *dim == 0 {
                return Err(format!("{} values for {n} rows of {dim}", rows.len()));
            }
            pop.resize(n, *dim);
            pop.as_mut_slice().copy_from_slice(&rows);
        }
        Candidates::Stored { key, start } => {
            let whole = match shared.populations.get(key) {
                Some(p) => p,
                None => {
                    let bytes = read_object(&objects, key).await.map_err(|e| e.0)?;
                    let p = wire::decode_population(&bytes).map_err(|e| format!("{key}: {e}"))?;
                    let p = Arc::new(p);
                    shared.populations.put(key, p.clone());
                    p
                }
            };
            if start + n > whole.len() {
                return Err(format!(
                    "candidates {start}..{} of {}",
                    start + n,
                    whole.len()
                ));
            }
            pop.resize(n, whole.dim());
            let mut buf = Vec::new();
            for i in 0..n {
                let c = whole.candidate(start + i, &mut buf).to_vec();
                pop.row_mut(i).copy_from_slice(&c);
            }
        }
    }
    if let Some(noise) = &task.noise {
        pop.set_action_noise(&noise.std, noise.prob, noise.unperturbed);
    }
    let mut slot = match evaluator.take() {
        Some((key, e)) if key == task.setup => (key, e),
        _ => {
            let e =
                SequentialEvaluator::new(&setup.env, &setup.policy).map_err(|e| e.to_string())?;
            (task.setup.clone(), e)
        }
    };
    let seeds = task.seeds.clone();
    let width = match task.noise {
        Some(_) => pop.score_dim(),
        None => 0,
    };
    let playing = tokio::task::spawn_blocking(move || {
        let mut returns = vec![0.0; n];
        let mut scores = vec![0.0; n * width];
        let played = slot
            .1
            .evaluate_scored(&pop, &seeds, &mut returns, &mut scores);
        (slot, played.map(|_| (returns, scores)))
    });
    let (slot, played) = in_progress(playing, message, ack_wait).await?;
    *evaluator = Some(slot);
    let (mut values, scores) = played.map_err(|e| e.to_string())?;
    values.extend_from_slice(&scores);
    let reply = Reply {
        id: task.id,
        worker: shared.name.clone(),
        count: n,
        score_dim: width,
    };
    Ok((task.reply_to, wire::encode(&reply, &values)))
}
