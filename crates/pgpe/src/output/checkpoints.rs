//! `DIR/checkpoints/`: the checkpoints of a staged experiment that has no run store (the
//! grasping curriculum), so that `--resume` goes on inside a stage.
//!
//! | file | contents |
//! |---|---|
//! | `experiment.json` | what the checkpoints belong to (the caller's JSON of its settings); a resume must give the same text |
//! | `checkpoint-a{arm}-r{run}.json` | the latest [checkpoint](crate::checkpoint) of each run |
//!
//! The caller holds the output folder's lock ([`super::lock_folder`]). Every file is
//! written atomically.

use std::path::{Path, PathBuf};

use super::store::{
    CHECKPOINT_PREFIX, checkpoint_file_name, count_files, is_checkpoint_file, read_checkpoints,
    remove_files,
};
use super::write_atomic;
use crate::checkpoint::{Checkpoint, CheckpointEvery};
use crate::observe::Observer;
use crate::{Error, Result};

/// The folder's name inside an output folder.
pub const CHECKPOINTS_DIR: &str = "checkpoints";

/// File name of what the checkpoints belong to.
const IDENTITY: &str = "experiment.json";

/// The checkpoints of one staged experiment in `OUT/checkpoints/`; an observer that keeps
/// them as `every` says.
#[derive(Clone, Debug)]
pub struct CheckpointDir {
    dir: PathBuf,
    every: CheckpointEvery,
}

impl CheckpointDir {
    /// Starts `out/checkpoints/` for a new experiment described by `identity` (removing
    /// the checkpoints an earlier one left).
    ///
    /// Errors: [`Error::Io`] naming the folder or a file.
    pub fn create(out: &Path, every: CheckpointEvery, identity: &str) -> Result<Self> {
        let dir = out.join(CHECKPOINTS_DIR);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        remove_files(&dir, is_checkpoint_file)?;
        write_atomic(&dir.join(IDENTITY), identity)?;
        Ok(CheckpointDir { dir, every })
    }

    /// [`CheckpointDir::create`] for a folder that must hold no checkpoints (so that a
    /// forgotten `--resume` never deletes them).
    ///
    /// Errors: [`Error::Io`] naming the folder when it holds checkpoints (finish them with
    /// `--resume` or replace them with `--force`), or a file.
    pub fn create_new(out: &Path, every: CheckpointEvery, identity: &str) -> Result<Self> {
        let dir = out.join(CHECKPOINTS_DIR);
        let held = count_files(&dir, CHECKPOINT_PREFIX)?;
        if held > 0 {
            let why = format!(
                "holds {held} checkpoints: finish them with --resume or replace them with --force"
            );
            let e = std::io::Error::new(std::io::ErrorKind::AlreadyExists, why);
            return Err(Error::io(&dir, e));
        }
        Self::create(out, every, identity)
    }

    /// Opens `out/checkpoints/` of an interrupted experiment described by `identity`,
    /// with the checkpoints it holds in (arm, run) order.
    ///
    /// Errors: [`Error::Io`] naming `experiment.json` when there is none (nothing to
    /// resume); [`Error::ConfigMismatch`] naming it when the folder's checkpoints belong
    /// to another experiment; as [`read_checkpoints`].
    pub fn open(
        out: &Path,
        every: CheckpointEvery,
        identity: &str,
    ) -> Result<(Self, Vec<Checkpoint>)> {
        let dir = out.join(CHECKPOINTS_DIR);
        let path = dir.join(IDENTITY);
        match std::fs::read_to_string(&path) {
            Ok(stored) if stored != identity => {
                return Err(Error::ConfigMismatch {
                    path,
                    field: "(the settings)".into(),
                    stored: "another experiment".into(),
                    requested: "this one".into(),
                });
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let e = std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no checkpoints to resume from",
                );
                return Err(Error::io(&path, e));
            }
            Err(e) => return Err(Error::io(&path, e)),
        }
        let checkpoints = read_checkpoints(&dir)?;
        Ok((CheckpointDir { dir, every }, checkpoints))
    }

    /// The experiment finished: its checkpoints and the folder go.
    ///
    /// Errors: [`Error::Io`] naming a file that cannot be removed.
    pub fn finish(self) -> Result<()> {
        remove_files(&self.dir, is_checkpoint_file)?;
        let identity = self.dir.join(IDENTITY);
        std::fs::remove_file(&identity).map_err(|e| Error::io(&identity, e))?;
        // other files of the user's stay, and the folder with them
        let _ = std::fs::remove_dir(&self.dir);
        Ok(())
    }
}

impl Observer for CheckpointDir {
    fn checkpoint_every(&self) -> Option<CheckpointEvery> {
        Some(self.every)
    }
    fn on_checkpoint(&self, c: &Checkpoint) -> Result<()> {
        let path = self.dir.join(checkpoint_file_name(c.run.arm, c.run.index));
        crate::checkpoint::write(&path, c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn another_experiment_is_refused_and_finish_removes_only_ours() {
        let out = tempfile::tempdir().unwrap();
        let every = CheckpointEvery::Generations(1);
        CheckpointDir::create(out.path(), every, "{\"a\":1}").unwrap();
        let dir = out.path().join(CHECKPOINTS_DIR);
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        let err = CheckpointDir::open(out.path(), every, "{\"a\":2}").unwrap_err();
        assert!(err.to_string().contains("experiment.json"), "{err}");
        let (store, found) = CheckpointDir::open(out.path(), every, "{\"a\":1}").unwrap();
        assert!(found.is_empty());
        store.finish().unwrap();
        assert!(dir.join("notes.txt").is_file());
        assert!(!dir.join(IDENTITY).exists());
        // no folder: nothing to resume
        let other = tempfile::tempdir().unwrap();
        let err = CheckpointDir::open(other.path(), every, "x").unwrap_err();
        assert!(err.to_string().contains("no checkpoints"), "{err}");
        // a fresh start refuses a folder with checkpoints (none here: it starts)
        CheckpointDir::create_new(other.path(), every, "x").unwrap();
    }
}
