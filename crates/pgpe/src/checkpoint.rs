//! # Checkpoints: a run's complete state between two generations
//!
//! A [`Checkpoint`] holds everything a run needs to go on as if it had never stopped: the
//! strategy's complete state ([`SavedStrategy`]: settings, μ, σ, baseline, m, optimiser
//! moments, replay window), the generator of its draws (ChaCha8's seed, stream and word
//! position), the loop's [`Progress`] in the current stage (generation, episodes, the
//! return window, the curve so far, the best return) and the histories of the stages the
//! run finished before (a staged experiment). [`Learner::resume`](crate::train::Learner::resume) turns it back into a
//! learner that [`train`](crate::train::train) continues: the run then ends bit for bit
//! as an uninterrupted one, whatever the thread count.
//!
//! When to take one: [`CheckpointEvery`] (`checkpoint_every` in an experiment; default
//! every 60 s of a run's wall time, so that a killed long run loses about a minute). An
//! observer asks for checkpoints with [`Observer::checkpoint_every`](crate::observe::Observer::checkpoint_every)
//! and receives them in [`on_checkpoint`](crate::observe::Observer::on_checkpoint); the
//! output folder's run store keeps them in `runs/` ([`crate::output::RunStore`]). When
//! they are taken never changes a result.
//!
//! The file: `{"format": 1, "tool": "pgpe 0.1.0", "checksum": "…", "state": {…}}`, the
//! state as [`Checkpoint`] serialises it and the checksum the FNV-1a of its compact JSON.
//! [`read`] refuses another format, a checksum that does not match (an edited or damaged
//! file) and a state that does not parse, naming the file.

use std::path::Path;
use std::time::Duration;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::TOOL;
use crate::history::RunHistory;
use crate::output::hash::{FNV_START, fnv1a, hex};
use crate::output::write_atomic;
use crate::rng::Rng;
use crate::run::{EpisodeSeeds, Run};
use crate::strategy::SavedStrategy;
use crate::train::TrainConfig;
use crate::{Error, Result};

/// The version of the checkpoint file format.
pub const FORMAT: u32 = 1;

/// The loop's state within one stage of a run, after a generation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Progress {
    /// Generations played in the stage.
    pub generation: u64,
    /// Episodes played in the stage.
    pub episodes: u64,
    /// The best single return of the stage so far (−∞ before the first).
    #[serde(with = "crate::serde_float")]
    pub best_return: f64,
    /// The curve's values so far (one per grid point reached).
    #[serde(with = "crate::serde_float::vec")]
    pub values: Vec<f64>,
    /// The last `window` returns, episode e at index e mod window.
    #[serde(with = "crate::serde_float::vec")]
    pub window: Vec<f64>,
    /// Wall-clock seconds the stage has run so far (for logs; no result depends on it).
    pub seconds: f64,
    /// The evaluated curve's values so far (one per evaluation point reached; empty
    /// without `eval_every`, and then not written).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        with = "crate::serde_float::vec"
    )]
    pub eval_values: Vec<f64>,
}

impl Progress {
    /// The start of a stage recorded with `cfg`.
    pub fn start(cfg: &TrainConfig) -> Self {
        Progress {
            generation: 0,
            episodes: 0,
            best_return: f64::NEG_INFINITY,
            values: Vec::new(),
            window: vec![0.0; cfg.window],
            seconds: 0.0,
            eval_values: Vec::new(),
        }
    }

    /// Why this progress cannot belong to a stage trained with `cfg`, or `None`.
    pub fn mismatch(&self, cfg: &TrainConfig) -> Option<String> {
        let grid = cfg.grid();
        let reached = grid.iter().take_while(|&&g| g <= self.episodes).count();
        if self.window.len() != cfg.window {
            Some(format!(
                "holds a window of {} returns, the stage averages {} (window)",
                self.window.len(),
                cfg.window
            ))
        } else if self.values.len() != reached {
            Some(format!(
                "holds {} curve values after {} episodes, expected {reached}",
                self.values.len(),
                self.episodes
            ))
        } else if let Some(why) = self.eval_mismatch(cfg) {
            Some(why)
        } else if self.episodes > 0 && self.generation == 0 {
            Some("counts episodes but no generation".into())
        } else {
            None
        }
    }
}

impl Progress {
    /// Why the evaluated values cannot be those of a stage evaluated as `cfg` says after
    /// this progress's episodes (every evaluation point at or before them, the point 0
    /// included once a generation was played), or `None`.
    fn eval_mismatch(&self, cfg: &TrainConfig) -> Option<String> {
        let grid = cfg.eval_grid();
        let reached = grid.iter().take_while(|&&g| g <= self.episodes).count();
        let fits = self.eval_values.len() == reached
            || (self.generation == 0 && self.eval_values.is_empty());
        (!fits).then(|| {
            format!(
                "holds {} evaluated values after {} episodes, expected {reached} \
                 (eval_every, episodes)",
                self.eval_values.len(),
                self.episodes
            )
        })
    }
}

/// When a run takes a checkpoint: `"off"`, every N generations (an integer), or every
/// so many seconds of the run's wall time (`"90s"`, `"5m"`, `"1h"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CheckpointEvery {
    /// Never.
    Off,
    /// After every N-th generation (N ≥ 1).
    Generations(u64),
    /// After the first generation that ends at least this long after the run's last
    /// checkpoint (or its start).
    Seconds(f64),
}

impl Default for CheckpointEvery {
    /// Every 60 s.
    fn default() -> Self {
        CheckpointEvery::Seconds(60.0)
    }
}

impl CheckpointEvery {
    /// Reads `"off"`, `"N"` (generations), `"Ns"`, `"Nm"` or `"Nh"`; errors name
    /// `checkpoint_every`.
    pub fn parse(text: &str) -> Result<Self> {
        let t = text.trim();
        let bad = || {
            Error::invalid(
                "checkpoint_every",
                format!(
                    "must be \"off\", a number of generations ≥ 1, or a duration such as \
                     \"90s\", \"5m\", \"1h\"; got {text:?}"
                ),
            )
        };
        if t == "off" {
            return Ok(CheckpointEvery::Off);
        }
        if let Ok(n) = t.parse::<u64>() {
            return if n == 0 {
                Err(bad())
            } else {
                Ok(CheckpointEvery::Generations(n))
            };
        }
        let (number, unit) = t.split_at(t.len().saturating_sub(1));
        let scale = match unit {
            "s" => 1.0,
            "m" => 60.0,
            "h" => 3600.0,
            _ => return Err(bad()),
        };
        match number.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x > 0.0 && x * scale <= 1e9 => {
                Ok(CheckpointEvery::Seconds(x * scale))
            }
            _ => Err(bad()),
        }
    }

    /// Whether a checkpoint is due after `generation` generations, `since` after the
    /// last one.
    pub fn due(self, generation: u64, since: Duration) -> bool {
        match self {
            CheckpointEvery::Off => false,
            CheckpointEvery::Generations(n) => generation.is_multiple_of(n),
            CheckpointEvery::Seconds(s) => since.as_secs_f64() >= s,
        }
    }
}

impl std::fmt::Display for CheckpointEvery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckpointEvery::Off => f.write_str("off"),
            CheckpointEvery::Generations(n) => write!(f, "{n}"),
            CheckpointEvery::Seconds(s) => write!(f, "{s}s"),
        }
    }
}

impl Serialize for CheckpointEvery {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            CheckpointEvery::Generations(n) => s.serialize_u64(*n),
            other => s.serialize_str(&other.to_string()),
        }
    }
}

impl<'de> Deserialize<'de> for CheckpointEvery {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Wire {
            Number(u64),
            Text(String),
        }
        let text = match Wire::deserialize(d)? {
            Wire::Number(n) => n.to_string(),
            Wire::Text(t) => t,
        };
        CheckpointEvery::parse(&text).map_err(serde::de::Error::custom)
    }
}

/// A run's complete state between two generations (see the [module docs](self)).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    /// The run: arm, index and seed.
    pub run: Run,
    /// The stage being trained.
    pub stage: usize,
    /// How the stage's episodes are seeded.
    pub seeds: EpisodeSeeds,
    /// The histories of the stages finished before (staged experiments; empty otherwise).
    pub earlier: Vec<RunHistory>,
    /// Where the loop stands in the stage (`None`: at its start, the stages before it
    /// finished).
    pub progress: Option<Progress>,
    /// The strategy.
    pub strategy: SavedStrategy,
    /// The generator of its draws.
    pub rng: Rng,
}

/// The file around a checkpoint's state.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File<S> {
    format: u32,
    tool: String,
    checksum: String,
    state: S,
}

/// The checksum of a compact JSON text: 64-bit FNV-1a in hex.
fn checksum(text: &str) -> String {
    hex(fnv1a(FNV_START, text.as_bytes()))
}

/// The checkpoint as file text (pretty-printed around a compact state).
///
/// Errors: [`Error::InvalidConfig`] naming `checkpoint` when the state holds a value that
/// JSON cannot keep (a NaN or infinity where none may be; it would not read back).
pub fn to_text(checkpoint: &Checkpoint) -> Result<String> {
    let state = serde_json::to_string(checkpoint)
        .map_err(|e| Error::invalid("checkpoint", e.to_string()))?;
    // a value JSON cannot keep is written as null and would not read back: refuse now
    if let Err(e) = serde_json::from_str::<Checkpoint>(&state) {
        return Err(Error::invalid(
            "checkpoint",
            format!(
                "the state of run {} of arm {} does not read back ({e}): a non-finite value?",
                checkpoint.run.index, checkpoint.run.arm
            ),
        ));
    }
    let file = File {
        format: FORMAT,
        tool: TOOL.to_string(),
        checksum: checksum(&state),
        state: serde_json::value::RawValue::from_string(state)
            .map_err(|e| Error::invalid("checkpoint", e.to_string()))?,
    };
    serde_json::to_string(&file)
        .map(|t| t + "\n")
        .map_err(|e| Error::invalid("checkpoint", e.to_string()))
}

/// Reads a checkpoint from file text; `path` names it in errors.
///
/// Errors: [`Error::Parse`] naming `path` for another format, a checksum that does not
/// match the state (an edited or damaged file), or text that does not parse.
pub fn from_text(path: &Path, text: &str) -> Result<Checkpoint> {
    let bad = |message: String| Error::Parse {
        path: path.to_path_buf(),
        message,
    };
    let file: File<Box<serde_json::value::RawValue>> =
        serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    if file.format != FORMAT {
        return Err(bad(format!(
            "checkpoint format {} (written by {}), this tool reads format {FORMAT}",
            file.format, file.tool
        )));
    }
    let state = file.state.get();
    if checksum(state) != file.checksum {
        return Err(bad(format!(
            "its state does not match its checksum {} (the file was edited or damaged; \
             delete it to play the run again from its start)",
            file.checksum
        )));
    }
    serde_json::from_str(state).map_err(|e| bad(e.to_string()))
}

/// Writes `checkpoint` to `path` atomically ([`write_atomic`]).
///
/// Errors: as [`to_text`], or [`Error::Io`] naming the file.
pub fn write(path: &Path, checkpoint: &Checkpoint) -> Result<()> {
    write_atomic(path, to_text(checkpoint)?)
}

/// Reads the checkpoint in `path`.
///
/// Errors: [`Error::Io`] naming the file, or as [`from_text`].
pub fn read(path: &Path) -> Result<Checkpoint> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    from_text(path, &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoint_every_reads_its_forms_and_names_the_field() {
        let p = |t: &str| CheckpointEvery::parse(t);
        assert_eq!(p("off").unwrap(), CheckpointEvery::Off);
        assert_eq!(p("25").unwrap(), CheckpointEvery::Generations(25));
        assert_eq!(p("90s").unwrap(), CheckpointEvery::Seconds(90.0));
        assert_eq!(p("1.5m").unwrap(), CheckpointEvery::Seconds(90.0));
        assert_eq!(p("2h").unwrap(), CheckpointEvery::Seconds(7200.0));
        for bad in [
            "0", "-3", "", "s", "10d", "nans", "infs", "0s", "-1m", "1e12h",
        ] {
            let e = p(bad).unwrap_err().to_string();
            assert!(e.contains("checkpoint_every"), "{bad}: {e}");
        }
        // serde: a number is generations, a string any form; writes read back
        #[derive(Serialize, Deserialize)]
        struct T {
            c: CheckpointEvery,
        }
        for text in ["c = 7", "c = \"7\"", "c = \"30s\"", "c = \"off\""] {
            let t: T = toml::from_str(text).unwrap();
            let back: T = toml::from_str(&toml::to_string(&t).unwrap()).unwrap();
            assert_eq!(back.c, t.c, "{text}");
        }
        assert!(toml::from_str::<T>("c = 0").is_err());
    }

    #[test]
    fn due_by_generation_or_time() {
        let s = Duration::from_secs;
        assert!(!CheckpointEvery::Off.due(10, s(1000)));
        assert!(CheckpointEvery::Generations(5).due(10, s(0)));
        assert!(!CheckpointEvery::Generations(5).due(11, s(1000)));
        assert!(CheckpointEvery::Seconds(60.0).due(1, s(60)));
        assert!(!CheckpointEvery::Seconds(60.0).due(1, s(59)));
    }

    #[test]
    fn progress_that_does_not_fit_the_stage_is_named() {
        let cfg = TrainConfig {
            episodes: 100,
            record_every: 10,
            window: 5,
            eval: None,
        };
        let mut p = Progress::start(&cfg);
        assert_eq!(p.mismatch(&cfg), None);
        p.episodes = 24;
        p.generation = 12;
        p.values = vec![1.0, 2.0];
        assert_eq!(p.mismatch(&cfg), None);
        p.values.push(3.0);
        assert!(p.mismatch(&cfg).unwrap().contains("3 curve values"));
        p.values.pop();
        p.window.push(0.0);
        assert!(p.mismatch(&cfg).unwrap().contains("window"));
        p.window.pop();
        // evaluated at 0 and 20 after 24 episodes (eval_every = 20)
        let evaluated = TrainConfig {
            eval: Some(crate::run::EvalSchedule {
                every: 20,
                episodes: 3,
            }),
            ..cfg.clone()
        };
        assert!(
            p.mismatch(&evaluated)
                .unwrap()
                .contains("0 evaluated values")
        );
        p.eval_values = vec![-1.0, -0.5];
        assert_eq!(p.mismatch(&evaluated), None);
        assert!(p.mismatch(&cfg).unwrap().contains("expected 0"));
        assert_eq!(Progress::start(&evaluated).mismatch(&evaluated), None);
    }
}
