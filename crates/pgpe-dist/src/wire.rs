//! # The messages between a coordinator and its workers
//!
//! Three JetStream streams and one object store carry everything:
//!
//! ```text
//! PGPE_TASKS    subjects pgpe.tasks.<job>            work queue, one durable pull
//!               consumer `pgpe-workers` shared by every worker
//! PGPE_JOBS     subjects pgpe.jobs.<kind>.<job>      work queue of whole jobs (a bbob
//!               problem set), one durable pull consumer `pgpe-jobs-<kind>` per kind,
//!               pulled by the workers that can play that kind
//! PGPE_REPLIES  subjects pgpe.replies.<session>.<n>  one ordered consumer per evaluator
//!               (or per set of jobs)
//! pgpe-objects  object store: setups (environment + controller, keyed by content),
//!               populations too large for a task, or streamed (μ, σ, noise key), and
//!               the files a job made
//! ```
//!
//! A message is a frame: the length of a JSON header (u32, little-endian), the header,
//! then little-endian f64 values (a task's parameter rows; a reply's returns and score
//! rows). Floats travel as their bits, so a worker plays exactly the candidate the
//! coordinator asked and the coordinator tells exactly the return the worker got.
//!
//! A task names its candidates one of two ways: rows in the message (a matrix
//! population whose rows fit), or a stored population and the range of its candidates
//! (a streamed population: the worker regenerates candidate i from μ, σ and the
//! counter-based noise, as the coordinator's own evaluator would; or rows too large for
//! one message).

use pgpe::population::{ActionNoise, Population};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The work-queue stream of tasks.
pub const TASK_STREAM: &str = "PGPE_TASKS";
/// The stream of replies.
pub const REPLY_STREAM: &str = "PGPE_REPLIES";
/// The durable pull consumer every worker pulls tasks from.
pub const WORKERS: &str = "pgpe-workers";
/// The object store of setups, stored populations and the files of jobs.
pub const OBJECTS: &str = "pgpe-objects";
/// The work-queue stream of whole jobs.
pub const JOB_STREAM: &str = "PGPE_JOBS";

/// The durable pull consumer of the jobs of one kind.
pub fn job_consumer(kind: &str) -> String {
    format!("pgpe-jobs-{kind}")
}

/// The subject of the jobs of one kind of one coordinator's `job`.
pub fn job_subject(kind: &str, job: &str) -> String {
    format!("pgpe.jobs.{kind}.{job}")
}

/// The subject of a job's tasks (`job`: a name for one experiment, the same when it is
/// resumed).
pub fn task_subject(job: &str) -> String {
    format!("pgpe.tasks.{job}")
}

/// The subject an evaluator of a coordinator's session reads its replies on.
pub fn reply_subject(session: &str, evaluator: u64) -> String {
    format!("pgpe.replies.{session}.{evaluator}")
}

/// Which task a message belongs to: the coordinator's session, its evaluator (one per
/// run and stage), the evaluator's call (one per generation) and the chunk of the
/// population.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskId {
    /// A name the coordinator picked when it started.
    pub session: String,
    /// The evaluator within the session.
    pub evaluator: u64,
    /// The evaluator's call, from 1.
    pub call: u64,
    /// The chunk within the call, from 0.
    pub chunk: u32,
}

/// Where a task's candidates are.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Candidates {
    /// The rows follow the header (`seeds.len() × dim` values).
    Rows {
        /// Parameters per candidate.
        dim: usize,
    },
    /// Candidates `start..start + seeds.len()` of the population stored under `key`.
    Stored {
        /// The object's name.
        key: String,
        /// The first candidate.
        start: usize,
    },
}

/// A task's header: what to play and where to answer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Which task this is.
    pub id: TaskId,
    /// The object holding the environment and the controller.
    pub setup: String,
    /// The subject of the reply.
    pub reply_to: String,
    /// One episode seed per candidate.
    pub seeds: Vec<u64>,
    /// The action noise of REINFORCE and eNAC populations (episodes then write scores).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<ActionNoise>,
    /// The candidates.
    pub candidates: Candidates,
}

/// A reply's header; the returns (one per candidate) and the score rows follow.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reply {
    /// The task answered.
    pub id: TaskId,
    /// The worker that played it.
    pub worker: String,
    /// Candidates played.
    pub count: usize,
    /// Values per score row (0 without action noise).
    pub score_dim: usize,
}

/// A whole job's header (no values follow): what to play, as the job's kind reads it,
/// and where to answer. `id.chunk` is the job's index in its set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobTask {
    /// Which job this is.
    pub id: TaskId,
    /// The subject of the reply.
    pub reply_to: String,
    /// The job, in the form its kind's runner reads.
    pub spec: serde_json::Value,
}

/// The answer to a [`JobTask`]: the object that holds the files it made
/// ([`encode_files`]), or why it could not be played.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobReply {
    /// The job answered.
    pub id: TaskId,
    /// The worker that played it.
    pub worker: String,
    /// The files made: the object's name, or the reason there are none.
    pub outcome: std::result::Result<String, String>,
}

/// Files by their path relative to the job's output folder, with their bytes.
pub type Files = Vec<(String, Vec<u8>)>;

/// The name of the object holding the files of job `id`.
pub fn files_key(id: &TaskId) -> String {
    format!("files-{}-{}-{}", id.session, id.evaluator, id.chunk)
}

/// Files as one object: the header's JSON length (u32 LE), the header (names and
/// lengths), then the bytes of each file in turn.
pub fn encode_files(files: &Files) -> Vec<u8> {
    let header: Vec<(&str, usize)> = files.iter().map(|(n, b)| (n.as_str(), b.len())).collect();
    let total: usize = files.iter().map(|(_, b)| b.len()).sum();
    let mut out = with_header(&header, total);
    for (_, bytes) in files {
        out.extend_from_slice(bytes);
    }
    out
}

/// Reads files back; errors say what does not fit.
pub fn decode_files(object: &[u8]) -> Result<Files, String> {
    let (header, mut rest): (Vec<(String, usize)>, _) = split_header(object)?;
    let mut files = Vec::with_capacity(header.len());
    for (name, n) in header {
        if n > rest.len() {
            return Err(format!("{name}: {n} bytes, {} left", rest.len()));
        }
        let (bytes, after) = rest.split_at(n);
        files.push((name, bytes.to_vec()));
        rest = after;
    }
    match rest.is_empty() {
        true => Ok(files),
        false => Err(format!("{} bytes after the last file", rest.len())),
    }
}

/// What a setup object holds: the environment's settings and the controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setup<E> {
    /// The environment, as its settings serialise.
    pub env: E,
    /// The controller.
    pub policy: pgpe::policy::PolicySpec,
}

/// The name of a setup object: `setup-` and a 64-bit FNV-1a hash of its JSON, so equal
/// setups share one object.
pub fn setup_key(json: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in json {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("setup-{h:016x}")
}

/// A buffer holding the header's JSON length (u32 LE) and the JSON, with room for
/// `body` more bytes.
fn with_header<H: Serialize>(header: &H, body: usize) -> Vec<u8> {
    let json = serde_json::to_vec(header).expect("a header always serialises");
    let mut out = Vec::with_capacity(4 + json.len() + body);
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&json);
    out
}

/// The header read from the front of `bytes` ([`with_header`]) and the bytes after it.
fn split_header<H: DeserializeOwned>(bytes: &[u8]) -> Result<(H, &[u8]), String> {
    let len: [u8; 4] = bytes
        .get(..4)
        .and_then(|b| b.try_into().ok())
        .ok_or("a frame shorter than its length field")?;
    let len = u32::from_le_bytes(len) as usize;
    let json = bytes
        .get(4..4 + len)
        .ok_or_else(|| format!("a header of {len} bytes in a frame of {}", bytes.len()))?;
    let header = serde_json::from_slice(json).map_err(|e| format!("header: {e}"))?;
    Ok((header, &bytes[4 + len..]))
}

/// A frame: the header's JSON length (u32 LE), the header, the values (f64 LE).
pub fn encode<H: Serialize>(header: &H, values: &[f64]) -> Vec<u8> {
    let mut out = with_header(header, 8 * values.len());
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Reads a frame back: its header and values. Errors say what does not fit.
pub fn decode<H: DeserializeOwned>(frame: &[u8]) -> Result<(H, Vec<f64>), String> {
    let (header, rest) = split_header(frame)?;
    if !rest.len().is_multiple_of(8) {
        return Err(format!(
            "{} value bytes, not a whole number of f64",
            rest.len()
        ));
    }
    let values = rest
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().expect("chunks of 8")))
        .collect();
    Ok((header, values))
}

/// A stored population's header: a matrix (its rows follow as values), or a streamed
/// population whole (μ, σ and the noise key: a few numbers per parameter, whatever the
/// population size).
#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Stored<P> {
    Matrix { len: usize, dim: usize },
    Streamed { population: P },
}

/// The object a population is stored as: a frame whose header says matrix (len, dim; the
/// rows follow as f64) or streamed (μ, σ and the noise key in the header).
pub fn encode_population(pop: &Population) -> Vec<u8> {
    match pop.streamed() {
        Some(_) => encode(&Stored::Streamed { population: pop }, &[]),
        None => encode(
            &Stored::<&Population>::Matrix {
                len: pop.len(),
                dim: pop.dim(),
            },
            pop.as_slice(),
        ),
    }
}

/// Reads a stored population back.
pub fn decode_population(bytes: &[u8]) -> Result<Population, String> {
    let (header, values): (Stored<Population>, Vec<f64>) = decode(bytes)?;
    match header {
        Stored::Streamed { population } => Ok(population),
        Stored::Matrix { len, dim } => {
            if values.len() != len * dim || dim == 0 {
                return Err(format!("{} values for {len} rows of {dim}", values.len()));
            }
            let mut pop = Population::new();
            pop.resize(len, dim);
            pop.as_mut_slice().copy_from_slice(&values);
            Ok(pop)
        }
    }
}

/// Checks that a reply's values fit it: `count` returns and `count × score_dim` scores.
pub fn check_reply(reply: &Reply, values: &[f64]) -> Result<(), String> {
    let want = reply.count * (1 + reply.score_dim);
    match values.len() == want {
        true => Ok(()),
        false => Err(format!(
            "{} values for {} returns and {} score rows of {}",
            values.len(),
            reply.count,
            reply.count,
            reply.score_dim
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pgpe::population::Unperturbed;

    fn id() -> TaskId {
        TaskId {
            session: "s".into(),
            evaluator: 3,
            call: 7,
            chunk: 2,
        }
    }

    #[test]
    fn frames_carry_every_bit() {
        let task = Task {
            id: id(),
            setup: "setup-00".into(),
            reply_to: reply_subject("s", 3),
            seeds: vec![u64::MAX, 0],
            noise: Some(ActionNoise {
                std: vec![0.5],
                prob: 0.25,
                unperturbed: Unperturbed::Hold,
            }),
            candidates: Candidates::Rows { dim: 2 },
        };
        let values = [f64::NAN, -0.0, f64::INFINITY, 1.0 / 3.0];
        let frame = encode(&task, &values);
        let (back, got): (Task, Vec<f64>) = decode(&frame).unwrap();
        assert_eq!(back, task);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&got), bits(&values));
    }

    #[test]
    fn broken_frames_are_errors_not_panics() {
        let frame = encode(&id(), &[1.0]);
        assert!(decode::<TaskId>(&frame[..3]).is_err());
        assert!(decode::<TaskId>(&frame[..10]).is_err());
        assert!(decode::<TaskId>(&frame[..frame.len() - 1]).is_err());
        let mut bad = frame.clone();
        bad[0] = 0xff;
        assert!(decode::<TaskId>(&bad).is_err());
        assert!(decode::<Reply>(&frame).is_err(), "another header type");
    }

    #[test]
    fn a_reply_must_hold_its_returns_and_scores() {
        let reply = Reply {
            id: id(),
            worker: "w".into(),
            count: 2,
            score_dim: 3,
        };
        assert!(check_reply(&reply, &[0.0; 8]).is_ok());
        assert!(check_reply(&reply, &[0.0; 7]).is_err());
    }

    #[test]
    fn a_stored_matrix_reads_back_bit_for_bit() {
        let mut pop = Population::new();
        pop.resize(3, 2);
        pop.as_mut_slice()
            .copy_from_slice(&[0.1, -0.0, f64::MAX, 1e-300, 2.5, -7.0]);
        let bytes = encode_population(&pop);
        // eight bytes a value and a short header
        assert!(bytes.len() < 6 * 8 + 64, "{}", bytes.len());
        assert_eq!(decode_population(&bytes).unwrap(), pop);
        assert!(decode_population(&bytes[..bytes.len() - 8]).is_err());
    }

    #[test]
    fn files_read_back_whole_and_torn_objects_are_errors() {
        let files: Files = vec![
            ("exdata/a/f01_d02/x.info".into(), b"line\n".to_vec()),
            ("empty".into(), Vec::new()),
            ("jobs/a/f01_d02.json".into(), vec![0, 255, 10]),
        ];
        let object = encode_files(&files);
        assert_eq!(decode_files(&object).unwrap(), files);
        assert_eq!(
            decode_files(&encode_files(&Vec::new())).unwrap(),
            Files::new()
        );
        assert!(decode_files(&object[..object.len() - 1]).is_err());
        let mut longer = object.clone();
        longer.push(0);
        assert!(
            decode_files(&longer)
                .unwrap_err()
                .contains("after the last file")
        );
        assert!(decode_files(&object[..3]).is_err());
    }

    #[test]
    fn a_job_and_its_reply_travel_as_frames() {
        let task = JobTask {
            id: id(),
            reply_to: reply_subject("s", 3),
            spec: serde_json::json!({ "job": 4 }),
        };
        let (back, values): (JobTask, Vec<f64>) = decode(&encode(&task, &[])).unwrap();
        assert_eq!(back, task);
        assert!(values.is_empty());
        let reply = JobReply {
            id: id(),
            worker: "w".into(),
            outcome: Err("COCO failed".into()),
        };
        let (back, _): (JobReply, Vec<f64>) = decode(&encode(&reply, &[])).unwrap();
        assert_eq!(back, reply);
        assert_eq!(files_key(&id()), "files-s-3-2");
        assert_eq!(job_subject("bbob", "run-1"), "pgpe.jobs.bbob.run-1");
    }

    #[test]
    fn equal_setups_share_a_key() {
        assert_eq!(setup_key(b"{}"), setup_key(b"{}"));
        assert_ne!(setup_key(b"{}"), setup_key(b"{ }"));
        // FNV-1a of the empty input is its offset basis
        assert_eq!(setup_key(b""), "setup-cbf29ce484222325");
    }
}
