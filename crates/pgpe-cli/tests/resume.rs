//! `pgpe run … --resume`: an experiment interrupted (run files deleted, as a kill leaves
//! them) and finished later writes the very bytes of one uninterrupted run; bad resumes
//! fail in one line naming the field, folder or file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod common;

use common::*;
use pgpe::output::LOCK_FILE;

/// Every file under `dir` but the store's lock (relative path → bytes).
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(root, &path, out);
            } else if path.file_name() == Some(LOCK_FILE.as_ref()) {
                // the writer's process id and start time: not an output
                continue;
            } else {
                let rel = path.strip_prefix(root).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Asserts that `a` and `b` hold the same files with the same bytes.
fn assert_same_tree(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "different files"
    );
    for (name, bytes) in &ta {
        assert!(&tb[name] == bytes, "{} differs", name.display());
    }
}

/// A complete smoke run in `dir`, then "killed": the run files of `lost` removed, the
/// outputs of the end removed, a half-written temporary file left behind.
fn interrupted(dir: &Path, lost: &[&str]) {
    ok(&run_smoke(dir, &[]));
    for name in lost {
        std::fs::remove_file(dir.join("runs").join(name)).unwrap();
    }
    for name in std::fs::read_dir(dir).unwrap() {
        let path = name.unwrap().path();
        if path.is_file() {
            std::fs::remove_file(path).unwrap();
        }
    }
    std::fs::write(dir.join("runs/.a1-r0.json.tmp"), "{\"label\": \"PGPE").unwrap();
}

#[test]
fn a_resumed_run_writes_the_bytes_of_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    ok(&run_smoke(&a, &[]));
    let mut names: Vec<String> = tree(&a).keys().map(|p| p.display().to_string()).collect();
    names.sort();
    for f in EXPERIMENT_FILES.into_iter().chain([
        "runs/experiment.json",
        "runs/a0-r0.json",
        "runs/a1-r2.json",
    ]) {
        assert!(names.iter().any(|n| n == f), "{f} missing in {names:?}");
    }
    assert!(names.iter().any(|n| n.starts_with("best_")), "{names:?}");
    // the stored config is summary.json's
    assert_eq!(
        json(&a.join("runs/experiment.json")),
        json(&a.join("summary.json"))["config"]
    );

    let b = tmp.path().join("b");
    interrupted(&b, &["a0-r1.json", "a1-r0.json", "a1-r2.json"]);
    let smoke = smoke();
    let o = pgpe(&["run", &smoke, "--out", b.to_str().unwrap(), "--resume"]);
    let stdout = ok(&o);
    assert!(stdout.contains("3 of 6 runs were done before"), "{stdout}");
    assert_same_tree(&a, &b);

    // everything finished: --resume only rewrites the outputs
    std::fs::remove_file(b.join("curves.csv")).unwrap();
    ok(&run_smoke(&b, &["--resume"]));
    assert_same_tree(&a, &b);
}

#[test]
fn finished_runs_are_read_back_not_played_again() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    let before = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    // change a stored curve value (in a file without a checksum, as older versions wrote
    // them): a resume must take it as it is
    let path = dir.join("runs/a0-r0.json");
    let mut v = json(&path);
    v["history"]["values"][0] = serde_json::json!(-1234.5);
    v.as_object_mut().unwrap().remove("checksum");
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    ok(&run_smoke(&dir, &["--resume"]));
    let after = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    assert_ne!(before, after);
    assert!(
        after.contains("PGPE (SyS),0,") && after.contains(",20,-1234.5\n"),
        "{after}"
    );
}

#[test]
fn thread_count_does_not_change_a_resumed_run() {
    let tmp = tempfile::tempdir().unwrap();
    let lost = ["a0-r0.json", "a0-r2.json", "a1-r1.json"];
    let one = tmp.path().join("one");
    let two = tmp.path().join("two");
    interrupted(&one, &lost);
    interrupted(&two, &lost);
    ok(&run_smoke(&one, &["--resume", "--threads", "1"]));
    ok(&run_smoke(&two, &["--resume", "--threads", "2"]));
    assert_same_tree(&one, &two);
}

#[test]
fn a_different_experiment_is_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    let saved = tree(&dir.join("runs"));
    let o = run_smoke(&dir, &["--resume", "--episodes", "100"]);
    assert_bad(&o, "(episodes: was 200, now 100)");
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    assert!(stderr(&o).contains("experiment.json"), "{}", stderr(&o));
    assert_bad(&run_smoke(&dir, &["--resume", "--seed", "8"]), "seed");
    // nothing was touched
    assert_eq!(tree(&dir.join("runs")), saved);
}

#[test]
fn resuming_without_saved_runs_names_the_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("nothing-here");
    let runs = dir.join("runs").display().to_string();
    assert_bad(&run_smoke(&dir, &["--resume"]), &runs);
    assert!(!dir.exists(), "a failed --resume created {}", dir.display());
    std::fs::create_dir_all(&dir).unwrap();
    assert_bad(&run_smoke(&dir, &["--resume"]), &runs);
}

#[test]
fn a_damaged_run_file_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    let path = dir.join("runs/a1-r1.json");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() / 3]).unwrap();
    assert_bad(&run_smoke(&dir, &["--resume"]), &path.display().to_string());
    std::fs::write(dir.join("runs/experiment.json"), "{ \"name\": ").unwrap();
    assert_bad(&run_smoke(&dir, &["--resume"]), "experiment.json");
}

#[test]
fn a_new_run_clears_the_runs_of_an_old_one() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &["--runs", "4", "--episodes", "40"]));
    assert!(dir.join("runs/a1-r3.json").is_file());
    // forgetting --resume deletes nothing
    assert_bad(&run_smoke(&dir, &[]), "--force");
    assert!(dir.join("runs/a1-r3.json").is_file());
    ok(&run_smoke(&dir, &["--force"]));
    assert!(
        !dir.join("runs/a1-r3.json").exists(),
        "a stale run file is left"
    );
    let reference = tmp.path().join("r");
    ok(&run_smoke(&reference, &[]));
    assert_same_tree(&reference, &dir);
}

#[test]
fn a_curriculum_without_checkpoints_has_nothing_to_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("g");
    let file = repo_root()
        .join("experiments/grasp_curriculum_quick.toml")
        .display()
        .to_string();
    let o = pgpe(&[
        "run",
        &file,
        "--out",
        dir.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]);
    assert_bad(&o, "no checkpoints to resume from");
}

#[test]
fn a_hand_edited_run_file_is_refused_by_its_checksum() {
    // A valid-JSON edit of a curve value, a "NaN" or a centre of another length: each is
    // refused naming the file; an older file without a checksum is read as before.
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&run_smoke(&dir, &[]));
    let path = dir.join("runs/a1-r1.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let file: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        file["tool"].as_str(),
        Some(concat!("pgpe ", env!("CARGO_PKG_VERSION")))
    );
    let edits: [fn(&mut serde_json::Value); 3] = [
        |f| f["history"]["values"][0] = serde_json::json!(12.5),
        |f| f["history"]["values"][1] = serde_json::json!("NaN"),
        |f| {
            f["history"]["final_center"]
                .as_array_mut()
                .unwrap()
                .push(serde_json::json!(0.0))
        },
    ];
    for edit in edits {
        let mut edited = file.clone();
        edit(&mut edited);
        std::fs::write(&path, serde_json::to_string_pretty(&edited).unwrap()).unwrap();
        let o = run_smoke(&dir, &["--resume"]);
        assert_bad(&o, "checksum");
        assert!(stderr(&o).contains(&path.display().to_string()));
    }
    let mut old = file.clone();
    old.as_object_mut().unwrap().remove("checksum");
    old.as_object_mut().unwrap().remove("tool");
    std::fs::write(&path, serde_json::to_string_pretty(&old).unwrap()).unwrap();
    ok(&run_smoke(&dir, &["--resume"]));
}
