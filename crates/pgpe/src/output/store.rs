//! `DIR/runs/`: the finished runs of an experiment, one file each, written the moment a
//! run finishes, so that an interrupted experiment can be finished later
//! ([`crate::experiment::resume_experiment`], `pgpe run … --resume`).
//!
//! | file | contents |
//! |---|---|
//! | `experiment.json` | the resolved config the runs belong to (as `summary.json`'s `config`) |
//! | `a{arm}-r{run}.json` | one finished run: `{"label", "arm", "run", "history", "tool", "checksum"}`, `history` a [`RunHistory`], `tool` the version that wrote it ([`TOOL`]), `checksum` the FNV-1a of the history's compact JSON, checked when the run is read back (files without one, from older versions, are read unchecked) |
//! | `checkpoint-a{arm}-r{run}.json` | the latest [checkpoint](crate::checkpoint) of a run that has not finished (removed when its run file is written) |
//! | `complete.json` | written after the experiment's outputs: they are complete for these run files ([`COMPLETE_JSON`]) |
//! | `.lock` | `PID START` (the writer's process id, its start in Unix seconds); locked (advisory, released when the process ends), with the folder itself, while a [`RunStore`] writes: deleting `.lock` under a live writer does not admit a second one |
//!
//! `arm` is the arm's index in the config (`label` its label), `run` the run index, both
//! from 0. Only one process at a time can write a store: a second `create` or `open` of
//! a locked folder fails after [`LOCK_PATIENCE`], naming `.lock` ([`RunStore::peek`]
//! reads without the lock, to watch a running experiment; [`RunStore::writer`] holds a
//! shared lock for an instant, which the patience outlasts). Every file is written
//! atomically ([`super::write_atomic`]), so a kill mid-write leaves the old file or none,
//! never half of one; [`RunStore::open`] removes temporary files a killed writer left and
//! the completion marker. Histories read back bit
//! for bit (serde_json with `float_roundtrip`; non-finite values as `"NaN"`, `"inf"`,
//! `"-inf"`).

use std::fs::{File, TryLockError};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use serde::de::{Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::atomic::temp_target;
use super::hash::{FNV_START, fnv1a, hex};
use super::write_atomic;
use crate::checkpoint::{Checkpoint, CheckpointEvery};
use crate::experiment::{ExperimentConfig, RunResult};
use crate::history::RunHistory;
use crate::{Error, Result, TOOL};

/// The store's folder inside an output folder.
pub const RUNS_DIR: &str = "runs";
/// File name of the config the stored runs belong to.
pub const EXPERIMENT_JSON: &str = "experiment.json";
/// File name of the mark, written after an experiment's outputs, that they are complete
/// for the runs stored beside it (see [`super::Gap`]).
pub const COMPLETE_JSON: &str = "complete.json";
/// File name of the store's lock.
pub const LOCK_FILE: &str = ".lock";

/// One `a{arm}-r{run}.json`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RunFile {
    label: String,
    arm: usize,
    run: usize,
    history: RunHistory,
    /// The tool that wrote the file (`pgpe 0.1.0`); absent in files of older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    tool: Option<String>,
    /// FNV-1a of the history's compact JSON ([`history_checksum`]); absent in files of
    /// older versions, which are read unchecked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    checksum: Option<String>,
}

/// The checksum of a run's history: 64-bit FNV-1a of its compact JSON, in hex. A history
/// read back bit for bit serialises to the same text, so any edit of a value (or of the
/// curve's length) changes it.
fn history_checksum(history: &RunHistory) -> String {
    let text = serde_json::to_string(history).unwrap_or_default();
    hex(fnv1a(FNV_START, text.as_bytes()))
}

/// The finished runs of one experiment in `OUT/runs/`: [`RunStore::create`] starts it,
/// [`RunStore::save`] adds a run, [`RunStore::open`] reads it back to resume.
/// Holds the folder's lock (`.lock`) until the last clone is dropped.
#[derive(Clone, Debug)]
pub struct RunStore {
    dir: PathBuf,
    labels: Vec<String>,
    /// How often the runs hand their checkpoints to the store (none: never).
    every: Option<CheckpointEvery>,
    _lock: Arc<Held>,
}

/// The process writing a store, as [`RunStore::writer`] finds it (each field `None` when
/// `.lock` does not say).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Writer {
    /// Its process id.
    pub pid: Option<u32>,
    /// When it took the lock.
    pub since: Option<SystemTime>,
}

/// How long [`RunStore::create`] and [`RunStore::open`] try to take a held lock before
/// they give up: long enough for [`RunStore::writer`]'s probe, short for a person.
pub const LOCK_PATIENCE: Duration = Duration::from_millis(500);

/// A held folder lock: the folder itself (so that deleting `.lock` under a live writer
/// does not admit a second one; on systems that cannot lock a folder, none) and its
/// `.lock` file (which says who writes).
#[derive(Debug)]
struct Held {
    _dir: Option<File>,
    _file: File,
}

/// Tries `try_lock` up to [`LOCK_PATIENCE`] while the lock is held elsewhere.
fn try_lock_patiently(file: &File) -> std::result::Result<(), TryLockError> {
    let tries = 25;
    let mut taken = file.try_lock();
    for _ in 0..tries {
        if !matches!(taken, Err(TryLockError::WouldBlock)) {
            break;
        }
        std::thread::sleep(LOCK_PATIENCE / tries);
        taken = file.try_lock();
    }
    taken
}

/// Takes the lock of the store folder `dir` (the folder itself where the system allows,
/// and `dir/.lock`, created if needed), trying again for up to [`LOCK_PATIENCE`] while it
/// is held, and writes `PID START` into `.lock`.
///
/// Errors: [`Error::Io`] naming `.lock`, of kind `WouldBlock` when another process (or
/// another [`RunStore`] of this one) holds it.
fn lock(dir: &Path) -> Result<Arc<Held>> {
    let path = dir.join(LOCK_FILE);
    let busy = || {
        let why = "another pgpe process is writing this experiment (wait for it or stop it)";
        Error::io(
            &path,
            std::io::Error::new(std::io::ErrorKind::WouldBlock, why),
        )
    };
    // The folder's own lock outlives a deleted `.lock`; where a folder cannot be opened
    // or locked (not Unix), the file's lock alone remains.
    let folder = match File::open(dir) {
        Ok(f) => match try_lock_patiently(&f) {
            Ok(()) => Some(f),
            Err(TryLockError::WouldBlock) => return Err(busy()),
            Err(TryLockError::Error(_)) => None,
        },
        Err(_) => None,
    };
    let mut file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| Error::io(&path, e))?;
    match try_lock_patiently(&file) {
        Ok(()) => {
            let start = SystemTime::now()
                .duration_since(SystemTime::UNIX_EPOCH)
                .unwrap_or_default()
                .as_secs();
            file.set_len(0)
                .and_then(|()| writeln!(file, "{} {start}", std::process::id()))
                .map_err(|e| Error::io(&path, e))?;
            Ok(Arc::new(Held {
                _dir: folder,
                _file: file,
            }))
        }
        Err(TryLockError::WouldBlock) => Err(busy()),
        Err(TryLockError::Error(e)) => Err(Error::io(&path, e)),
    }
}

/// The lock of an output folder held by a writer that keeps no [`RunStore`] (the grasping
/// curriculum): `dir/.lock`, released when this is dropped (or the process ends).
#[derive(Debug)]
pub struct FolderLock {
    _held: Arc<Held>,
}

/// Creates `dir` if needed and takes its lock `dir/.lock` as [`RunStore::create`] takes
/// the store's: a second writer of the same folder fails after [`LOCK_PATIENCE`].
///
/// Errors: [`Error::Io`] naming the folder, or `.lock` (kind `WouldBlock`) when another
/// writer holds it.
pub fn lock_folder(dir: &Path) -> Result<FolderLock> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    Ok(FolderLock { _held: lock(dir)? })
}

impl RunStore {
    /// Starts the store of a new experiment `cfg` in `out/runs/`: creates the folder,
    /// removes the files an earlier experiment stored there (the store's own files
    /// only; anything else is left alone) and writes `experiment.json`.
    ///
    /// Errors: [`Error::Io`] naming the folder or file (`.lock` when another process
    /// writes the store).
    pub fn create<E: Serialize>(out: &Path, cfg: &ExperimentConfig<E>) -> Result<Self> {
        let dir = out.join(RUNS_DIR);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let lock = lock(&dir)?;
        remove_files(&dir, is_store_file)?;
        let path = dir.join(EXPERIMENT_JSON);
        let text = serde_json::to_string_pretty(cfg).map_err(|e| Error::io(&path, e.into()))?;
        write_atomic(&path, text + "\n")?;
        Ok(RunStore {
            dir,
            labels: cfg.labels(),
            every: None,
            _lock: lock,
        })
    }

    /// Opens the store in `out/runs/` of an interrupted experiment `cfg`, with the runs
    /// it holds in (arm, run) order. Its `experiment.json` must describe `cfg` exactly.
    ///
    /// Errors: [`Error::Io`] naming `out/runs` when it is missing, `.lock` when another
    /// process writes the store, or a file that cannot be read; otherwise as
    /// [`RunStore::peek`].
    pub fn open<E: Serialize>(
        out: &Path,
        cfg: &ExperimentConfig<E>,
    ) -> Result<(Self, Vec<RunResult>)> {
        let dir = out.join(RUNS_DIR);
        if !dir.is_dir() {
            let e = std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no such folder (no finished runs to resume)",
            );
            return Err(Error::io(&dir, e));
        }
        let lock = lock(&dir)?;
        let runs = Self::peek(out, cfg)?;
        // the outputs are written again: until then they are not complete; a checkpoint
        // of a finished run (a kill between writing the run and removing the checkpoint)
        // is superseded by the run's file
        let finished = |name: &str| {
            arm_run(name, CHECKPOINT_PREFIX)
                .is_some_and(|(arm, run)| runs.iter().any(|r| (r.arm, r.history.run) == (arm, run)))
        };
        remove_files(&dir, |name| is_leftover(name) || finished(name))?;
        let store = RunStore {
            dir,
            labels: cfg.labels(),
            every: None,
            _lock: lock,
        };
        Ok((store, runs))
    }

    /// The runs stored in `out/runs/` for the experiment `cfg`, in (arm, run) order,
    /// read without taking the lock: safe while another process adds runs (each file
    /// appears whole). Its `experiment.json` must describe `cfg` exactly.
    ///
    /// Errors: [`Error::Io`] naming `out/runs/experiment.json` when it is missing or a
    /// file that cannot be read; [`Error::ConfigMismatch`] naming the first field (in
    /// config order) in which `experiment.json` differs from `cfg`; [`Error::Parse`]
    /// naming a damaged file or a run file that does not hold the run its name says.
    pub fn peek<E: Serialize>(out: &Path, cfg: &ExperimentConfig<E>) -> Result<Vec<RunResult>> {
        let dir = out.join(RUNS_DIR);
        let path = dir.join(EXPERIMENT_JSON);
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let stored: Ordered = serde_json::from_str(&text).map_err(|e| Error::Parse {
            path: path.clone(),
            message: e.to_string(),
        })?;
        let requested = serde_json::to_string(cfg)
            .and_then(|t| serde_json::from_str::<Ordered>(&t))
            .map_err(|e| Error::Parse {
                path: path.clone(),
                message: format!("the requested config does not serialise: {e}"),
            })?;
        if let Some((field, a, b)) = first_difference(&stored.0, &requested.0) {
            return Err(Error::ConfigMismatch {
                path,
                field,
                stored: describe(a),
                requested: describe(b),
            });
        }
        let labels = cfg.labels();
        let mut runs = Vec::new();
        for (arm, label) in labels.iter().enumerate() {
            for run in 0..cfg.runs {
                let path = run_path(&dir, arm, run);
                let text = match std::fs::read_to_string(&path) {
                    Ok(text) => text,
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                    Err(e) => return Err(Error::io(&path, e)),
                };
                let bad = |message: String| Error::Parse {
                    path: path.clone(),
                    message,
                };
                let file: RunFile = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
                if let Some(sum) = &file.checksum
                    && *sum != history_checksum(&file.history)
                {
                    return Err(bad(format!(
                        "its history does not match its checksum {sum} (the file was edited or damaged; delete it to play the run again)"
                    )));
                }
                if (file.arm, file.run, file.history.run) != (arm, run, run) || &file.label != label
                {
                    return Err(bad(format!(
                        "holds run {} of arm {} ({:?}), expected run {run} of arm {arm} ({label:?})",
                        file.history.run, file.arm, file.label
                    )));
                }
                let r = RunResult {
                    arm,
                    history: file.history,
                };
                if let Some(why) = cfg.run_mismatch(&r) {
                    return Err(bad(why));
                }
                runs.push(r);
            }
        }
        Ok(runs)
    }

    /// The process that holds the lock of the store in `out/runs/` now (an experiment is
    /// being written there), if any; `None` also when there is no store. Probes the lock
    /// with a shared lock for an instant.
    pub fn writer(out: &Path) -> Option<Writer> {
        let mut file = File::open(out.join(RUNS_DIR).join(LOCK_FILE)).ok()?;
        if !matches!(file.try_lock_shared(), Err(TryLockError::WouldBlock)) {
            return None;
        }
        let mut text = String::new();
        // unreadable text: a writer without pid and start
        let _ = std::io::Read::read_to_string(&mut file, &mut text);
        let mut words = text.split_whitespace();
        let pid = words.next().and_then(|w| w.parse().ok());
        let since = words
            .next()
            .and_then(|w| w.parse().ok())
            .and_then(|secs| SystemTime::UNIX_EPOCH.checked_add(Duration::from_secs(secs)));
        Some(Writer { pid, since })
    }

    /// The store with runs checkpointed as `every` says (`checkpoint-a{arm}-r{run}.json`,
    /// removed when the run's file is written).
    pub fn with_checkpoints(self, every: CheckpointEvery) -> Self {
        RunStore {
            every: Some(every),
            ..self
        }
    }

    /// How often the store wants checkpoints (none: never).
    pub fn checkpoint_every(&self) -> Option<CheckpointEvery> {
        self.every
    }

    /// The checkpoints in the store, in (arm, run) order ([`read_checkpoints`]).
    pub fn checkpoints(&self) -> Result<Vec<Checkpoint>> {
        read_checkpoints(&self.dir)
    }

    /// Writes the checkpoint of a run (atomically, replacing the older one).
    ///
    /// Errors: [`Error::Io`] naming the file; as [`crate::checkpoint::to_text`].
    pub fn save_checkpoint(&self, c: &Checkpoint) -> Result<()> {
        let path = self.dir.join(checkpoint_file_name(c.run.arm, c.run.index));
        crate::checkpoint::write(&path, c)
    }

    /// The store's folder (`OUT/runs`).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file of run `run` of arm `arm`: `a{arm}-r{run}.json`.
    pub fn run_path(&self, arm: usize, run: usize) -> PathBuf {
        run_path(&self.dir, arm, run)
    }

    /// Writes one finished run to its file (atomically, replacing an older one).
    ///
    /// Errors: [`Error::Io`] naming the file; [`Error::InvalidConfig`] for an arm the
    /// experiment does not have.
    pub fn save(&self, r: &RunResult) -> Result<()> {
        let label = self.labels.get(r.arm).ok_or_else(|| {
            Error::invalid("arm", format!("{} out of range (no such arm)", r.arm))
        })?;
        let path = self.run_path(r.arm, r.history.run);
        let file = RunFile {
            label: label.clone(),
            arm: r.arm,
            run: r.history.run,
            checksum: Some(history_checksum(&r.history)),
            history: r.history.clone(),
            tool: Some(TOOL.to_string()),
        };
        let text = serde_json::to_string_pretty(&file).map_err(|e| Error::io(&path, e.into()))?;
        write_atomic(&path, text + "\n")?;
        // the run's file supersedes its checkpoint
        let checkpoint = self.dir.join(checkpoint_file_name(r.arm, r.history.run));
        match std::fs::remove_file(&checkpoint) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(&checkpoint, e)),
            _ => Ok(()),
        }
    }
}

/// The start of a checkpoint's file name: `checkpoint-a{arm}-r{run}.json`.
pub(crate) const CHECKPOINT_PREFIX: &str = "checkpoint-a";

/// The name of the checkpoint file of run `run` of arm `arm` in a store folder:
/// `checkpoint-a{arm}-r{run}.json`.
pub fn checkpoint_file_name(arm: usize, run: usize) -> String {
    format!("{CHECKPOINT_PREFIX}{arm}-r{run}.json")
}

/// The checkpoints `dir` holds (files `checkpoint-a{arm}-r{run}.json`), in (arm, run)
/// order; a missing folder holds none.
///
/// Errors: [`Error::Io`] naming the folder or a file that cannot be read;
/// [`Error::Parse`] naming a checkpoint that is damaged, edited
/// ([`crate::checkpoint::read`]) or does not hold the run its name says.
pub fn read_checkpoints(dir: &Path) -> Result<Vec<Checkpoint>> {
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        let named = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| arm_run(n, CHECKPOINT_PREFIX));
        if let Some(pair) = named.filter(|_| path.is_file()) {
            found.push((pair, path));
        }
    }
    found.sort();
    let mut checkpoints = Vec::with_capacity(found.len());
    for ((arm, run), path) in found {
        let c = crate::checkpoint::read(&path)?;
        if (c.run.arm, c.run.index) != (arm, run) {
            return Err(Error::Parse {
                path,
                message: format!(
                    "holds run {} of arm {}, expected run {run} of arm {arm}",
                    c.run.index, c.run.arm
                ),
            });
        }
        checkpoints.push(c);
    }
    Ok(checkpoints)
}

/// The name of the file of run `run` of arm `arm` in a store folder: `a{arm}-r{run}.json`.
pub fn run_file_name(arm: usize, run: usize) -> String {
    format!("a{arm}-r{run}.json")
}

/// How many run files (`a{arm}-r{run}.json`) `out/runs/` holds (0 when it does not exist).
///
/// Errors: [`Error::Io`] naming the folder when it cannot be read.
pub fn saved_runs(out: &Path) -> Result<usize> {
    count_files(&out.join(RUNS_DIR), "a")
}

/// How many checkpoint files (`checkpoint-a{arm}-r{run}.json`) `out/runs/` holds (0 when
/// it does not exist).
///
/// Errors: [`Error::Io`] naming the folder when it cannot be read.
pub fn saved_checkpoints(out: &Path) -> Result<usize> {
    count_files(&out.join(RUNS_DIR), CHECKPOINT_PREFIX)
}

/// How many files `dir/{prefix}{arm}-r{run}.json` there are (0 when `dir` does not exist).
pub(crate) fn count_files(dir: &Path, prefix: &str) -> Result<usize> {
    if !dir.is_dir() {
        return Ok(0);
    }
    let mut n = 0;
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let file = entry.file_type().is_ok_and(|t| t.is_file());
        if file && arm_run(&entry.file_name().to_string_lossy(), prefix).is_some() {
            n += 1;
        }
    }
    Ok(n)
}

/// `dir/a{arm}-r{run}.json`.
fn run_path(dir: &Path, arm: usize, run: usize) -> PathBuf {
    dir.join(run_file_name(arm, run))
}

/// Whether `name` is a file the store writes: `experiment.json`, `a{arm}-r{run}.json`,
/// [`COMPLETE_JSON`], or the temporary file of one of them ([`super::temp_path`]; also the
/// older `.NAME.tmp`).
fn is_store_file(name: &str) -> bool {
    let target = temp_target(name);
    let name = target.as_deref().unwrap_or(name);
    name == EXPERIMENT_JSON
        || name == COMPLETE_JSON
        || arm_run(name, "a").is_some()
        || arm_run(name, CHECKPOINT_PREFIX).is_some()
}

/// Whether `name` is a checkpoint file (`checkpoint-a{arm}-r{run}.json`) or the
/// temporary file of one.
pub(crate) fn is_checkpoint_file(name: &str) -> bool {
    let target = temp_target(name);
    arm_run(target.as_deref().unwrap_or(name), CHECKPOINT_PREFIX).is_some()
}

/// (arm, run) of a file named `{prefix}{arm}-r{run}.json`.
fn arm_run(name: &str, prefix: &str) -> Option<(usize, usize)> {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let (arm, run) = name
        .strip_prefix(prefix)?
        .strip_suffix(".json")?
        .split_once("-r")?;
    if !(digits(arm) && digits(run)) {
        return None;
    }
    Some((arm.parse().ok()?, run.parse().ok()?))
}

/// Whether `name` is a temporary file of the store or its completion marker: what a
/// writer that keeps the stored runs removes before it starts.
fn is_leftover(name: &str) -> bool {
    name == COMPLETE_JSON || (temp_target(name).is_some() && is_store_file(name))
}

/// Removes the files of the store folder `dir` whose names satisfy `remove`.
pub(crate) fn remove_files(dir: &Path, remove: impl Fn(&str) -> bool) -> Result<()> {
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        let hit = path
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(&remove);
        if hit && path.is_file() {
            std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
        }
    }
    Ok(())
}

/// A JSON object's entries in file order (serde_json's `Value` sorts them).
struct Ordered(Vec<(String, Value)>);

impl<'de> Deserialize<'de> for Ordered {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Ordered;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object (an experiment config)")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<Ordered, A::Error> {
                let mut entries = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    entries.push(entry);
                }
                Ok(Ordered(entries))
            }
        }
        d.deserialize_map(V)
    }
}

/// The first field, in `requested`'s order, whose value differs between `stored` and
/// `requested` (a field only in `stored` counts too), as a path into it
/// (`arms[1].strategy.samples`) with the two values there.
fn first_difference<'a>(
    stored: &'a [(String, Value)],
    requested: &'a [(String, Value)],
) -> Option<(String, Option<&'a Value>, Option<&'a Value>)> {
    let get = |entries: &'a [(String, Value)], key: &str| {
        entries.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    };
    requested
        .iter()
        .map(|(k, v)| (k, get(stored, k), Some(v)))
        .chain(
            stored
                .iter()
                .filter(|(k, _)| get(requested, k).is_none())
                .map(|(k, v)| (k, Some(v), None)),
        )
        .find_map(|(k, a, b)| difference_in(k.clone(), a, b))
}

/// Where `a` and `b` first differ below `path` (`None`: they are equal).
fn difference_in<'a>(
    path: String,
    a: Option<&'a Value>,
    b: Option<&'a Value>,
) -> Option<(String, Option<&'a Value>, Option<&'a Value>)> {
    if a == b {
        return None;
    }
    match (a, b) {
        (Some(Value::Object(x)), Some(Value::Object(y))) => y
            .keys()
            .chain(x.keys().filter(|k| !y.contains_key(*k)))
            .find_map(|k| difference_in(format!("{path}.{k}"), x.get(k), y.get(k))),
        (Some(Value::Array(x)), Some(Value::Array(y))) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (u, v))| difference_in(format!("{path}[{i}]"), Some(u), Some(v))),
        _ => Some((path, a, b)),
    }
}

/// A value for a one-line message: compact JSON, cut after 60 characters; `absent`.
fn describe(v: Option<&Value>) -> String {
    const MAX: usize = 60;
    let Some(v) = v else {
        return "absent".to_string();
    };
    let text = v.to_string();
    if text.chars().count() <= MAX {
        text
    } else {
        text.chars().take(MAX - 1).chain(['…']).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::tests::{names, sample};

    /// (field, stored, requested) of a [`Error::ConfigMismatch`]; panics on another error.
    fn mismatch(e: Error) -> (String, String, String) {
        match e {
            Error::ConfigMismatch {
                field,
                stored,
                requested,
                ..
            } => (field, stored, requested),
            e => panic!("{e}"),
        }
    }

    fn with_nonfinite(mut r: RunResult) -> RunResult {
        r.history.final_center = vec![f64::NAN, f64::INFINITY, -0.0, 0.1 + 0.2];
        r
    }

    #[test]
    fn runs_read_back_bit_for_bit_in_arm_run_order() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        assert_eq!(store.dir(), tmp.path().join("runs"));
        let runs: Vec<RunResult> = result.runs.iter().cloned().map(with_nonfinite).collect();
        for r in runs.iter().rev() {
            store.save(r).unwrap();
        }
        let back = RunStore::peek(tmp.path(), &cfg).unwrap();
        assert_eq!(back.len(), runs.len());
        for (a, b) in back.iter().zip(&runs) {
            assert_eq!((a.arm, a.history.run), (b.arm, b.history.run));
            let bits = |h: &RunHistory| -> Vec<u64> {
                h.values
                    .iter()
                    .chain(&h.final_center)
                    .chain([&h.best_return])
                    .map(|x| x.to_bits())
                    .collect()
            };
            assert_eq!(bits(&a.history), bits(&b.history));
            assert_eq!(a.history.grid, b.history.grid);
        }
        let text = std::fs::read_to_string(store.run_path(1, 0)).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["label"], "b, \"quoted\"");
        assert_eq!((v["arm"].as_u64(), v["run"].as_u64()), (Some(1), Some(0)));
        assert_eq!(v["history"]["final_center"][0], "NaN");
        // no temporary files are left behind
        let names = names(store.dir());
        assert!(names.iter().all(|n| temp_target(n).is_none()), "{names:?}");
    }

    #[test]
    fn create_clears_old_runs_but_nothing_else() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        store.save(&result.runs[0]).unwrap();
        std::fs::write(store.dir().join(".a9-r9.json.tmp"), "{").unwrap();
        std::fs::write(store.dir().join("notes.txt"), "keep").unwrap();
        drop(store);
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        assert_eq!(
            names(store.dir()),
            [".lock", "experiment.json", "notes.txt"]
        );
        assert!(RunStore::peek(tmp.path(), &cfg).unwrap().is_empty());
    }

    #[test]
    fn open_removes_leftovers_the_mark_and_superseded_checkpoints_but_keeps_the_runs() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        store.save(&result.runs[0]).unwrap();
        // a0-r0 finished; its checkpoint outlived it (killed before it was removed),
        // while a1-r0's checkpoint belongs to a run still to finish
        for name in [
            ".a0-r1.tmp.json",
            ".a1-r0.json.tmp",
            COMPLETE_JSON,
            "notes.txt",
            "checkpoint-a0-r0.json",
            "checkpoint-a1-r0.json",
        ] {
            std::fs::write(store.dir().join(name), "{").unwrap();
        }
        drop(store);
        let (store, runs) = RunStore::open(tmp.path(), &cfg).unwrap();
        assert_eq!(runs.len(), 1);
        assert_eq!(
            names(store.dir()),
            [
                ".lock",
                "a0-r0.json",
                "checkpoint-a1-r0.json",
                "experiment.json",
                "notes.txt"
            ]
        );
    }

    #[test]
    fn deleting_the_lock_file_does_not_admit_a_second_writer() {
        // the folder itself is locked: a new `.lock` in place of the deleted one is not
        // enough for a second writer
        let (cfg, _) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        std::fs::remove_file(store.dir().join(LOCK_FILE)).unwrap();
        let e = RunStore::open(tmp.path(), &cfg).unwrap_err();
        assert!(e.to_string().contains("another pgpe process"), "{e}");
        drop(store);
        RunStore::open(tmp.path(), &cfg).unwrap();
    }

    #[test]
    fn one_writer_at_a_time() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        store.save(&result.runs[0]).unwrap();
        let locked = |e: Error| match e {
            Error::Io { path, source } => {
                path.ends_with("runs/.lock") && source.kind() == std::io::ErrorKind::WouldBlock
            }
            _ => false,
        };
        assert!(locked(RunStore::create(tmp.path(), &cfg).unwrap_err()));
        let copy = store.clone();
        drop(store);
        let e = RunStore::open(tmp.path(), &cfg).unwrap_err();
        assert!(e.to_string().contains("another pgpe process"), "{e}");
        assert!(locked(e));
        // reading without the lock works while the store is held
        assert_eq!(RunStore::peek(tmp.path(), &cfg).unwrap().len(), 1);
        let writer = RunStore::writer(tmp.path()).unwrap();
        assert_eq!(writer.pid, Some(std::process::id()));
        let age = SystemTime::now().duration_since(writer.since.unwrap());
        assert!(age.unwrap() < Duration::from_secs(120), "{writer:?}");
        drop(copy);
        assert_eq!(RunStore::writer(tmp.path()), None);
        let (_store, runs) = RunStore::open(tmp.path(), &cfg).unwrap();
        assert_eq!(runs.len(), 1);
        assert!(RunStore::writer(tmp.path()).is_some());
        assert_eq!(RunStore::writer(&tmp.path().join("elsewhere")), None);
    }

    #[test]
    fn a_writer_probe_does_not_turn_a_writer_away() {
        let (cfg, _) = sample();
        let tmp = tempfile::tempdir().unwrap();
        drop(RunStore::create(tmp.path(), &cfg).unwrap());
        // another process probes the lock (as `RunStore::writer` does) and lets go soon
        let lock = tmp.path().join(RUNS_DIR).join(LOCK_FILE);
        let probe = File::open(&lock).unwrap();
        probe.try_lock_shared().unwrap();
        let holder = std::thread::spawn(move || {
            std::thread::sleep(LOCK_PATIENCE / 10);
            drop(probe);
        });
        let (_store, runs) = RunStore::open(tmp.path(), &cfg).unwrap();
        assert!(runs.is_empty());
        holder.join().unwrap();
    }

    #[test]
    fn store_file_names() {
        for name in [
            "experiment.json",
            "a0-r0.json",
            "a12-r305.json",
            ".a1-r2.tmp.json",
            ".a1-r2.json.tmp",
            "complete.json",
            ".complete.tmp.json",
            ".experiment.tmp.json",
        ] {
            assert!(is_store_file(name), "{name}");
        }
        for name in [
            "notes.txt",
            "a-r1.json",
            "a1-r.json",
            "ax-r1.json",
            "a1-r2.json.bak",
            ".tmp",
            ".notes.tmp.txt",
            "curves.csv",
        ] {
            assert!(!is_store_file(name), "{name}");
        }
        assert!(is_leftover(".a1-r2.tmp.json") && is_leftover("complete.json"));
        assert!(!is_leftover("a1-r2.json") && !is_leftover("experiment.json"));
    }

    #[test]
    fn open_names_the_first_differing_field() {
        let (cfg, _) = sample();
        let tmp = tempfile::tempdir().unwrap();
        RunStore::create(tmp.path(), &cfg).unwrap();
        let mut other = cfg.clone();
        other.episodes = 40;
        other.window = 9;
        let e = RunStore::open(tmp.path(), &other).unwrap_err();
        let text = e.to_string();
        assert!(
            text.ends_with(
                "experiment.json was written for a different experiment (episodes: was 30, now 40)"
            ),
            "{text}"
        );
        let mut other = cfg.clone();
        other.arms[1].strategy =
            crate::strategy::StrategyConfig::Pgpe(crate::strategy::PgpeConfig {
                samples: 4,
                ..Default::default()
            });
        assert_eq!(
            mismatch(RunStore::open(tmp.path(), &other).unwrap_err()),
            ("arms[1].strategy.samples".into(), "2".into(), "4".into())
        );
        let mut other = cfg.clone();
        other.arms.pop();
        assert_eq!(
            mismatch(RunStore::open(tmp.path(), &other).unwrap_err()).0,
            "arms"
        );
        // a field only in the file
        let path = tmp.path().join("runs").join(EXPERIMENT_JSON);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, text.replacen('{', "{\"extra\": [1, 2],", 1)).unwrap();
        assert_eq!(
            mismatch(RunStore::open(tmp.path(), &cfg).unwrap_err()),
            ("extra".into(), "[1,2]".into(), "absent".into())
        );
    }

    #[test]
    fn long_values_are_cut() {
        let long = Value::String("x".repeat(100));
        let d = describe(Some(&long));
        assert_eq!(d.chars().count(), 60);
        assert!(d.ends_with('…'));
        assert_eq!(describe(Some(&Value::from(2.5))), "2.5");
    }

    #[test]
    fn missing_folder_damaged_and_foreign_files_are_named() {
        let (cfg, result) = sample();
        let tmp = tempfile::tempdir().unwrap();
        let e = RunStore::open(tmp.path(), &cfg).unwrap_err();
        assert!(
            matches!(&e, Error::Io { path, .. } if path == &tmp.path().join("runs")),
            "{e}"
        );

        let store = RunStore::create(tmp.path(), &cfg).unwrap();
        store.save(&result.runs[1]).unwrap();
        let path = store.run_path(0, 1);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, &text[..text.len() / 2]).unwrap();
        let e = RunStore::peek(tmp.path(), &cfg).unwrap_err();
        assert!(
            matches!(&e, Error::Parse { path: p, .. } if p == &path),
            "{e}"
        );

        // a valid run under another run's name
        std::fs::write(store.run_path(0, 0), &text).unwrap();
        std::fs::remove_file(&path).unwrap();
        let e = RunStore::peek(tmp.path(), &cfg).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("a0-r0.json") && msg.contains("holds run 1 of arm 0"),
            "{msg}"
        );

        // the right name but another seed
        let mut r = result.runs[0].clone();
        r.history.seed ^= 1;
        store.save(&r).unwrap();
        let msg = RunStore::peek(tmp.path(), &cfg).unwrap_err().to_string();
        assert!(msg.contains("a0-r0.json") && msg.contains("seed"), "{msg}");

        std::fs::remove_file(store.dir().join(EXPERIMENT_JSON)).unwrap();
        let msg = RunStore::peek(tmp.path(), &cfg).unwrap_err().to_string();
        assert!(msg.contains("experiment.json"), "{msg}");
    }
}
