//! The runner on COCO's own suite (feature `coco`): function values at known points, a
//! smoke job through COCO's observer, the paper's PGPE and SNES solving the sphere, and
//! `cocopp` reading the observer's files when Python has it.
#![cfg(feature = "coco")]

use std::path::Path;
use std::sync::Mutex;

use pgpe_bbob::arms::built_in;
use pgpe_bbob::coco::{evaluate, run_job};
use pgpe_bbob::optimise::Restarts;
use pgpe_bbob::run::{BbobConfig, Job, finish, job_exdata, write_job};
use pgpe_bbob::suite::{DEFAULT_INSTANCES, Selection};

/// COCO's bbob observer admits one observed problem per process: the tests take turns.
static COCO: Mutex<()> = Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    COCO.lock().unwrap_or_else(|e| e.into_inner())
}

#[test]
fn the_sphere_and_the_slope_reach_f_opt_at_their_optimum() {
    let _g = lock();
    for instance in [1, 2, 3, 101] {
        // f1(x) = ‖x − x*‖² + f_opt: f(0), f(e₁), f(e₂) give x*; f(x*) = f_opt
        let pts = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.0, 1.0]];
        let (v, f_opt) = evaluate(1, 2, instance, &pts).unwrap();
        let x_opt: Vec<f64> = (1..3).map(|i| (1.0 - (v[i] - v[0])) / 2.0).collect();
        assert!(x_opt.iter().all(|x| x.abs() <= 5.0), "{x_opt:?}");
        let (at, _) = evaluate(1, 2, instance, std::slice::from_ref(&x_opt)).unwrap();
        assert!(
            (at[0] - f_opt).abs() < 1e-9,
            "f1 i{instance}: {} vs {f_opt}",
            at[0]
        );
        // and ‖x*‖² is what f(0) says
        let r2: f64 = x_opt.iter().map(|x| x * x).sum();
        assert!((v[0] - f_opt - r2).abs() < 1e-9);
        // f5, the linear slope: its optimum is a corner of [−5, 5]², where f = f_opt
        let corners: Vec<Vec<f64>> = [(-5.0, -5.0), (-5.0, 5.0), (5.0, -5.0), (5.0, 5.0)]
            .iter()
            .map(|&(a, b)| vec![a, b])
            .collect();
        let (v5, f5_opt) = evaluate(5, 2, instance, &corners).unwrap();
        let best = v5.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            (best - f5_opt).abs() < 1e-9,
            "f5 i{instance}: {best} vs {f5_opt}"
        );
        assert!(v5.iter().all(|&y| y >= f5_opt - 1e-12));
    }
}

fn config(functions: &str, dims: &str, instances: &str, budget: u64, arms: &[&str]) -> BbobConfig {
    BbobConfig {
        selection: Selection::parse(functions, dims, instances).unwrap(),
        budget_per_dim: budget,
        arms: arms.iter().map(|a| built_in(a).unwrap()).collect(),
        restarts: Restarts { max: 2, ipop: true },
        seed: 7,
    }
}

/// Every job of `cfg` into `out`; an `exdata/` COCO needed here goes again (as
/// `pgpe bbob` removes it).
fn run_all(cfg: &BbobConfig, out: &Path) {
    let exdata = Path::new("exdata");
    let had = exdata.exists();
    for job in cfg.jobs() {
        let results = run_job(cfg, &job, out).unwrap();
        assert_eq!(results.len(), cfg.selection.instances.len());
        write_job(out, cfg, &job, &results).unwrap();
    }
    if !had {
        let _ = std::fs::remove_dir(exdata);
    }
}

#[test]
fn smoke_two_functions_in_2d_through_the_observer() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().canonicalize().unwrap();
    let cfg = config("1,8", "2", "1-3", 50, &["snes", "clipup"]);
    run_all(&cfg, &out);
    let summary = finish(&out, &cfg).unwrap();
    assert_eq!(summary.arms.len(), 2);
    for arm in &summary.arms {
        assert_eq!(arm.cells.len(), 2);
        // within 100 evaluations something is reached on the sphere (10² is easy)
        assert!(arm.cells[0].fraction_reached > 0.0, "{arm:?}");
    }
    // COCO's files: an .info per function and the data folder
    let job = Job {
        arm: 0,
        function: 1,
        dim: 2,
    };
    let folder = job_exdata(&out, &cfg, &job);
    let info = std::fs::read_dir(&folder)
        .unwrap()
        .filter_map(|e| e.ok())
        .find(|e| e.file_name().to_string_lossy().ends_with(".info"))
        .expect("an .info file");
    let text = std::fs::read_to_string(info.path()).unwrap();
    assert!(
        text.contains("funcId = 1") && text.contains("algId = 'snes'"),
        "{text}"
    );
    assert!(folder.join("data_f1").is_dir());
    // the same run again gives the same bytes
    let again = tempfile::tempdir().unwrap();
    let out2 = again.path().canonicalize().unwrap();
    run_all(&cfg, &out2);
    finish(&out2, &cfg).unwrap();
    for f in [
        "summary.json",
        "jobs/snes/f08_d02.json",
        "jobs/clipup/f01_d02.json",
    ] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(out2.join(f)).unwrap(),
            "{f}"
        );
    }
    cocopp_reads(&out.join("exdata").join("snes"));
}

/// Runs `python -m cocopp` on `folder` when Python has cocopp (`PGPE_PYTHON`, default
/// `python3`); says so and returns otherwise.
fn cocopp_reads(folder: &Path) {
    let python = std::env::var("PGPE_PYTHON").unwrap_or_else(|_| "python3".into());
    let has = std::process::Command::new(&python)
        .args(["-c", "import cocopp"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has {
        eprintln!(
            "skipped: {python} has no cocopp (pip install cocopp six; PGPE_PYTHON names the interpreter)"
        );
        return;
    }
    let pp = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(&python)
        .args(["-m", "cocopp", "-o"])
        .arg(pp.path())
        .arg(folder)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{log}");
    assert!(
        log.contains("loading data") && !log.contains("Traceback"),
        "{log}"
    );
    assert!(pp.path().join("index.html").exists(), "{log}");
}

#[test]
fn pgpe_clipup_sigma_and_snes_solve_the_5d_sphere_on_every_default_instance() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().canonicalize().unwrap();
    let cfg = BbobConfig {
        restarts: Restarts {
            max: 0,
            ipop: false,
        },
        ..config(
            "1",
            "5",
            DEFAULT_INSTANCES,
            10_000,
            &["pgpe", "clipup-sigma", "snes"],
        )
    };
    run_all(&cfg, &out);
    for job in cfg.jobs() {
        let results = pgpe_bbob::run::read_job(&out, &cfg, &job).unwrap();
        assert_eq!(results.len(), 15);
        for r in results {
            assert!(
                r.outcome.hits.solved(),
                "{} i{}: Δf {:?} after {}",
                cfg.arms[job.arm].name,
                r.instance,
                r.outcome.hits.best,
                r.outcome.hits.evaluations
            );
        }
    }
}
