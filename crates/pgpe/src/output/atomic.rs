//! The one way the library writes a file: all of it or nothing.
//!
//! [`write_atomic`] (bytes) and [`write_atomic_with`] (a writer that wants a path, such
//! as plotters' PNG backend) write to a hidden temporary file beside the target
//! ([`temp_path`]: `DIR/.STEM.tmp.EXT`, the extension kept so that writers choosing the
//! format by it still do), flush it to disk, rename it over the target and flush the
//! folder, so that a kill or a full disk leaves the old file or the new one, never a
//! part of either. A failed write removes its temporary file. The temporary name is fixed
//! per target: a temporary left by a killed process is replaced by the next write of the
//! same file. One process at a time is expected to write a folder (the run store's lock).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// The temporary file the atomic writers write before renaming it to `path`:
/// `DIR/.STEM.tmp.EXT` (`curves.png` → `.curves.tmp.png`), `DIR/.NAME.tmp` for a name
/// without an extension.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temp = match name.rsplit_once('.') {
        Some((stem, ext)) if !stem.is_empty() => format!(".{stem}.tmp.{ext}"),
        _ => format!(".{name}.tmp"),
    };
    path.with_file_name(temp)
}

/// The target name of a temporary file name written by the atomic writers
/// (`.curves.tmp.png` → `curves.png`), also of the older form `.NAME.tmp`; `None` for
/// another name.
pub(crate) fn temp_target(name: &str) -> Option<String> {
    let rest = name.strip_prefix('.')?;
    if let Some((stem, ext)) = rest.rsplit_once(".tmp.")
        && !stem.is_empty()
        && !ext.is_empty()
        && !ext.contains('.')
    {
        return Some(format!("{stem}.{ext}"));
    }
    rest.strip_suffix(".tmp")
        .filter(|n| !n.is_empty())
        .map(str::to_string)
}

/// Writes `bytes` to `path` atomically (see the module docs).
///
/// Errors: [`Error::Io`] naming `path` (a missing folder, a full disk, a target that is
/// a folder); no temporary file is left behind.
pub fn write_atomic(path: &Path, bytes: impl AsRef<[u8]>) -> Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp).map_err(|e| Error::io(path, e))?;
        f.write_all(bytes.as_ref()).map_err(|e| Error::io(path, e))
    })
}

/// Lets `write` write the file at the path it is given (the [`temp_path`] of `path`),
/// then flushes it to disk, renames it to `path` and flushes the folder.
///
/// Errors: `write`'s own error as it is; [`Error::Io`] naming `path` when the
/// temporary file cannot be flushed or renamed. No temporary file is left behind.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_path(path);
    let done = write(&tmp).and_then(|()| {
        let finish = || -> std::io::Result<()> {
            std::fs::File::options()
                .write(true)
                .open(&tmp)?
                .sync_all()?;
            std::fs::rename(&tmp, path)?;
            sync_folder(path)
        };
        finish().map_err(|e| Error::io(path, e))
    });
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
}

/// Flushes the folder holding `path` to disk, so that a rename into it survives a crash.
#[cfg(unix)]
fn sync_folder(path: &Path) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::File::open(dir)?.sync_all()
}

/// Folders cannot be opened as files here; the rename is all there is.
#[cfg(not(unix))]
fn sync_folder(_path: &Path) -> std::io::Result<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::tests::names;

    #[test]
    fn temporary_names_keep_the_extension_and_map_back() {
        let t = |p: &str| temp_path(Path::new(p)).display().to_string();
        assert_eq!(t("out/curves.png"), "out/.curves.tmp.png");
        assert_eq!(t("a0-r1.json"), ".a0-r1.tmp.json");
        assert_eq!(t("out/LOG"), "out/.LOG.tmp");
        assert_eq!(t("out/.hidden"), "out/..hidden.tmp");
        for name in ["curves.png", "a0-r1.json", "LOG", "x.tar.gz"] {
            let tmp = temp_path(Path::new(name));
            let back = temp_target(&tmp.file_name().unwrap().to_string_lossy());
            assert_eq!(back.as_deref(), Some(name));
        }
        assert_eq!(
            temp_target(".a1-r0.json.tmp").as_deref(),
            Some("a1-r0.json")
        );
        for other in ["curves.png", ".tmp", ".lock", "a.tmp.json"] {
            assert_eq!(temp_target(other), None, "{other}");
        }
    }

    #[test]
    fn replaces_the_target_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.csv");
        std::fs::write(&path, "old and longer").unwrap();
        // a temporary a killed writer left behind is replaced, not kept
        std::fs::write(temp_path(&path), "half").unwrap();
        write_atomic(&path, "new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(names(dir.path()), ["runs.csv"]);
    }

    #[test]
    fn the_writer_writes_the_temporary_not_the_target() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("curves.png");
        std::fs::write(&path, "old").unwrap();
        let seen = std::cell::RefCell::new(None);
        write_atomic_with(&path, |tmp| {
            // while the new file is written, the target still holds the old one
            assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
            *seen.borrow_mut() = Some(tmp.to_path_buf());
            std::fs::write(tmp, "new").map_err(|e| Error::io(tmp, e))
        })
        .unwrap();
        assert_eq!(seen.into_inner(), Some(dir.path().join(".curves.tmp.png")));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(names(dir.path()), ["curves.png"]);
    }

    #[test]
    fn a_failed_writer_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        std::fs::write(&path, "old").unwrap();
        let e = write_atomic_with(&path, |tmp| {
            std::fs::write(tmp, "par").unwrap();
            Err(Error::invalid("disk", "full"))
        })
        .unwrap_err();
        assert!(matches!(e, Error::InvalidConfig { .. }), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(names(dir.path()), ["summary.json"]);
    }

    #[test]
    fn a_missing_folder_or_a_folder_target_is_named_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("curves.csv");
        match write_atomic(&path, "x").unwrap_err() {
            Error::Io { path: p, .. } => assert_eq!(p, path),
            other => panic!("expected Error::Io, got {other:?}"),
        }
        assert!(names(dir.path()).is_empty());
        // the rename fails: the target is a non-empty folder
        let path = dir.path().join("runs.csv");
        std::fs::create_dir(&path).unwrap();
        std::fs::write(path.join("inside"), "x").unwrap();
        match write_atomic(&path, "x").unwrap_err() {
            Error::Io { path: p, .. } => assert_eq!(p, path),
            other => panic!("expected Error::Io, got {other:?}"),
        }
        assert_eq!(names(dir.path()), ["runs.csv"]);
    }
}
