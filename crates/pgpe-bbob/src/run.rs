//! # A bbob run: its settings, its jobs, the files it writes
//!
//! The unit of work is a job: one arm on one function in one dimension, all selected
//! instances in order, with one COCO observer writing to
//! `OUT/exdata/ARM/fFF_dDD/` (COCO's observer admits one observed problem per process at
//! a time, so a job is never split and the files of a job are the same whichever
//! process or thread ran it). A job's results go to `OUT/jobs/ARM/fFF_dDD.json`;
//! [`finish`] reads them all and writes:
//!
//! ```text
//! OUT/summary.json, OUT/summary.md               (crate::summary)
//! OUT/ecdf_dDD_GROUP.svg/.png, ecdf_dDD_all.*    (one per dimension and group, arms overlaid)
//! OUT/exdata/ARM/…                               COCO's own data: python -m cocopp OUT/exdata/ARM
//! ```
//!
//! Seeds: a problem's seed is derive_seed(seed, Run, problem_key(f, n, i)), the same for
//! every arm (arms are paired: the same start points); a restart r draws its start point
//! from derive_seed(problem seed, Init, r) and its strategy from derive_seed(problem
//! seed, Strategy, r) (see [`crate::optimise`]).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use pgpe::output::write_atomic;
use pgpe::rng::{Stream, derive_seed};
use pgpe::{Error, Result};

use crate::arms::BbobArm;
use crate::optimise::Restarts;
use crate::plot::{Line, plot_ecdf};
use crate::suite::{Group, Selection, problem_key};
use crate::summary::{ArmResults, ProblemResult, Summary, ecdf};

/// The settings of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BbobConfig {
    /// The problems.
    pub selection: Selection,
    /// Evaluations per dimension per problem (all restarts together).
    pub budget_per_dim: u64,
    /// The arms.
    pub arms: Vec<BbobArm>,
    /// Restarts.
    pub restarts: Restarts,
    /// The run's seed.
    pub seed: u64,
}

/// One job: an arm on one function in one dimension, every selected instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Job {
    /// Index into [`BbobConfig::arms`].
    pub arm: usize,
    /// Function number.
    pub function: usize,
    /// Dimension.
    pub dim: usize,
}

impl BbobConfig {
    /// Checks the budget (`--budget`: ≥ 1, and budget · 40 fits) and the arms.
    pub fn validate(&self) -> Result<()> {
        if self.budget_per_dim == 0 || self.budget_per_dim > 1 << 40 {
            return Err(Error::invalid(
                "--budget",
                format!("must lie in [1, 2^40], got {}", self.budget_per_dim),
            ));
        }
        crate::arms::check_arms(&self.arms, "--strategy")
    }

    /// The jobs, arm-major, then dimension, then function (the largest dimensions last).
    pub fn jobs(&self) -> Vec<Job> {
        let mut out = Vec::new();
        for arm in 0..self.arms.len() {
            for &dim in &self.selection.dims {
                for &function in &self.selection.functions {
                    out.push(Job { arm, function, dim });
                }
            }
        }
        out
    }

    /// The seed of problem (f, n, i), the same for every arm.
    pub fn problem_seed(&self, function: usize, dim: usize, instance: usize) -> u64 {
        derive_seed(self.seed, Stream::Run, problem_key(function, dim, instance))
    }

    /// The problem budget in evaluations for dimension `dim`.
    pub fn budget(&self, dim: usize) -> u64 {
        self.budget_per_dim * dim as u64
    }
}

/// A job as another process gets it (a `pgpe bbob --nats` worker): the run's settings
/// and the job's index in [`BbobConfig::jobs`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobSpec {
    /// The run's settings.
    pub config: BbobConfig,
    /// The job's index.
    pub job: usize,
}

impl JobSpec {
    /// The job, once the settings are checked and the index is one of theirs.
    pub fn job(&self) -> Result<Job> {
        self.config.validate()?;
        let jobs = self.config.jobs();
        jobs.get(self.job).copied().ok_or_else(|| {
            Error::invalid(
                "job",
                format!("{} is not below the run's {} jobs", self.job, jobs.len()),
            )
        })
    }
}

/// The files `job` wrote under `out` (its results and its COCO folder), with their paths
/// relative to `out` (`/` between the parts), in name order.
pub fn job_files(out: &Path, cfg: &BbobConfig, job: &Job) -> Result<Vec<(String, Vec<u8>)>> {
    let read = |path: &Path| std::fs::read(path).map_err(|e| Error::io(path, e));
    let relative = |path: &Path| -> String {
        let rel = path.strip_prefix(out).unwrap_or(path);
        let parts: Vec<String> = rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        parts.join("/")
    };
    let results = job_file(out, cfg, job);
    let mut files = vec![(relative(&results), read(&results)?)];
    let mut folders = vec![job_exdata(out, cfg, job)];
    while let Some(dir) = folders.pop() {
        for entry in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
            let path = entry.map_err(|e| Error::io(&dir, e))?.path();
            match path.is_dir() {
                true => folders.push(path),
                false => files.push((relative(&path), read(&path)?)),
            }
        }
    }
    files.sort();
    Ok(files)
}

/// Whether `name` (relative, `/` between the parts) is a file `job` may write: its
/// results file or a file under its COCO folder, without `..` or an absolute start.
pub fn is_job_file(cfg: &BbobConfig, job: &Job, name: &str) -> bool {
    let arm = &cfg.arms[job.arm].name;
    let stem = job_stem(job);
    let parts: Vec<&str> = name.split('/').collect();
    if parts
        .iter()
        .any(|p| p.is_empty() || *p == "." || *p == ".." || p.contains('\\'))
    {
        return false;
    }
    let results = format!("{stem}.json");
    match parts.as_slice() {
        ["jobs", a, file] => a == arm && *file == results,
        ["exdata", a, s, _, ..] => a == arm && *s == stem,
        _ => false,
    }
}

/// `fFF_dDD`, a job's folder and file stem.
pub fn job_stem(job: &Job) -> String {
    format!("f{:02}_d{:02}", job.function, job.dim)
}

/// Where a job's results go.
pub fn job_file(out: &Path, cfg: &BbobConfig, job: &Job) -> PathBuf {
    out.join("jobs")
        .join(&cfg.arms[job.arm].name)
        .join(format!("{}.json", job_stem(job)))
}

/// Where a job's COCO observer writes.
pub fn job_exdata(out: &Path, cfg: &BbobConfig, job: &Job) -> PathBuf {
    out.join("exdata")
        .join(&cfg.arms[job.arm].name)
        .join(job_stem(job))
}

/// Writes a job's results.
pub fn write_job(out: &Path, cfg: &BbobConfig, job: &Job, results: &[ProblemResult]) -> Result<()> {
    let path = job_file(out, cfg, job);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let text =
        serde_json::to_string(results).map_err(|e| Error::invalid("results", e.to_string()))?;
    write_atomic(&path, text)
}

/// Reads a job's results.
pub fn read_job(out: &Path, cfg: &BbobConfig, job: &Job) -> Result<Vec<ProblemResult>> {
    let path = job_file(out, cfg, job);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| Error::invalid(path.display().to_string(), e.to_string()))
}

/// Reads every job's results and writes the summary files and the ECDF pictures; returns
/// the summary.
pub fn finish(out: &Path, cfg: &BbobConfig) -> Result<Summary> {
    let mut arms: Vec<ArmResults> = cfg
        .arms
        .iter()
        .map(|a| ArmResults {
            name: a.name.clone(),
            problems: Vec::new(),
        })
        .collect();
    for job in cfg.jobs() {
        arms[job.arm].problems.extend(read_job(out, cfg, &job)?);
    }
    for a in &mut arms {
        a.problems.sort_by_key(|p| {
            (
                p.function,
                p.dim,
                cfg.selection
                    .instances
                    .iter()
                    .position(|&i| i == p.instance),
            )
        });
    }
    let summary = Summary::new(&arms, cfg.budget_per_dim);
    let json = serde_json::to_string_pretty(&summary)
        .map_err(|e| Error::invalid("summary", e.to_string()))?;
    write_atomic(&out.join("summary.json"), json + "\n")?;
    write_atomic(&out.join("summary.md"), summary.markdown())?;
    let x_max = (cfg.budget_per_dim as f64).log10();
    for &dim in &cfg.selection.dims {
        let groups = Group::ALL.iter().map(|&g| Some(g)).chain([None]);
        for group in groups {
            let curves: Vec<(String, Vec<(f64, f64)>)> = arms
                .iter()
                .filter_map(|a| {
                    ecdf(&a.problems, dim, group, cfg.budget(dim)).map(|c| (a.name.clone(), c))
                })
                .collect();
            if curves.is_empty() {
                continue;
            }
            let lines: Vec<Line<'_>> = curves
                .iter()
                .map(|(label, points)| Line { label, points })
                .collect();
            let (slug, title) = group.map_or(("all", "all functions"), |g| (g.slug(), g.title()));
            let stem = out.join(format!("ecdf_d{dim:02}_{slug}"));
            plot_ecdf(
                &lines,
                &format!("{title}, n = {dim}"),
                x_max,
                &stem.with_extension("svg"),
                &stem.with_extension("png"),
            )?;
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arms::built_in;
    use crate::optimise::Outcome;
    use crate::suite::TargetHits;

    fn config() -> BbobConfig {
        BbobConfig {
            selection: Selection::parse("1,6", "2", "1-2").unwrap(),
            budget_per_dim: 100,
            arms: vec![built_in("snes").unwrap(), built_in("pgpe").unwrap()],
            restarts: Restarts {
                max: 0,
                ipop: false,
            },
            seed: 1,
        }
    }

    #[test]
    fn jobs_seeds_and_files() {
        let cfg = config();
        let jobs = cfg.jobs();
        assert_eq!(jobs.len(), 4);
        assert_eq!(
            jobs[1],
            Job {
                arm: 0,
                function: 6,
                dim: 2
            }
        );
        assert_eq!(cfg.problem_seed(1, 2, 1), cfg.problem_seed(1, 2, 1));
        assert_ne!(cfg.problem_seed(1, 2, 1), cfg.problem_seed(1, 2, 2));
        assert_eq!(cfg.budget(2), 200);
        let out = Path::new("o");
        assert_eq!(
            job_file(out, &cfg, &jobs[3]),
            Path::new("o/jobs/pgpe/f06_d02.json")
        );
        assert_eq!(
            job_exdata(out, &cfg, &jobs[0]),
            Path::new("o/exdata/snes/f01_d02")
        );
        let bad = BbobConfig {
            budget_per_dim: 0,
            ..config()
        };
        assert!(
            matches!(bad.validate(), Err(Error::InvalidConfig { ref field, .. }) if field == "--budget")
        );
    }

    #[test]
    fn a_job_travels_as_its_index_and_names_only_its_own_files() {
        let cfg = config();
        let spec = JobSpec {
            config: cfg.clone(),
            job: 3,
        };
        let back: JobSpec = serde_json::from_value(serde_json::to_value(&spec).unwrap()).unwrap();
        assert_eq!(back.job().unwrap(), cfg.jobs()[3]);
        let beyond = JobSpec { job: 4, ..spec };
        assert!(
            matches!(beyond.job(), Err(Error::InvalidConfig { ref field, .. }) if field == "job")
        );
        let job = cfg.jobs()[3]; // pgpe, f06, n = 2
        for good in [
            "jobs/pgpe/f06_d02.json",
            "exdata/pgpe/f06_d02/bbobexp_f6_i1.info",
            "exdata/pgpe/f06_d02/data_f6/bbobexp_f6_DIM2_i1.dat",
        ] {
            assert!(is_job_file(&cfg, &job, good), "{good}");
        }
        for bad in [
            "jobs/snes/f06_d02.json",
            "jobs/pgpe/f01_d02.json",
            "exdata/pgpe/f01_d02/x.info",
            "exdata/pgpe/f06_d02",
            "exdata/pgpe/f06_d02/../../snes/x",
            "/etc/passwd",
            "exdata/pgpe/f06_d02//x",
            "summary.json",
        ] {
            assert!(!is_job_file(&cfg, &job, bad), "{bad}");
        }
    }

    #[test]
    fn a_jobs_files_are_its_results_and_its_coco_folder() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = config();
        let job = cfg.jobs()[0];
        write_job(dir.path(), &cfg, &job, &[]).unwrap();
        let coco = job_exdata(dir.path(), &cfg, &job).join("data_f1");
        std::fs::create_dir_all(&coco).unwrap();
        std::fs::write(coco.join("a.dat"), b"1 2\n").unwrap();
        // another job's folder is not this job's
        let other = job_exdata(dir.path(), &cfg, &cfg.jobs()[1]);
        std::fs::create_dir_all(&other).unwrap();
        std::fs::write(other.join("b.info"), b"x").unwrap();
        let files = job_files(dir.path(), &cfg, &job).unwrap();
        let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "exdata/snes/f01_d02/data_f1/a.dat",
                "jobs/snes/f01_d02.json"
            ]
        );
        assert_eq!(files[0].1, b"1 2\n");
        assert!(names.iter().all(|n| is_job_file(&cfg, &job, n)));
    }

    #[test]
    fn finish_writes_the_summary_and_pictures() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = config();
        for job in cfg.jobs() {
            let results: Vec<ProblemResult> = cfg
                .selection
                .instances
                .iter()
                .map(|&instance| {
                    let mut hits = TargetHits::default();
                    for d in [50.0, 1.0, 1e-9] {
                        hits.record(d);
                    }
                    ProblemResult {
                        function: job.function,
                        dim: job.dim,
                        instance,
                        f_opt: 0.0,
                        outcome: Outcome {
                            hits,
                            starts: vec![0],
                        },
                    }
                })
                .collect();
            write_job(dir.path(), &cfg, &job, &results).unwrap();
        }
        let s = finish(dir.path(), &cfg).unwrap();
        assert_eq!(s.arms.len(), 2);
        assert_eq!(s.arms[0].cells.len(), 2);
        assert_eq!(s.arms[0].cells[0].solved, 2);
        for f in [
            "summary.json",
            "summary.md",
            "ecdf_d02_separable.svg",
            "ecdf_d02_moderate.png",
            "ecdf_d02_all.png",
        ] {
            assert!(dir.path().join(f).exists(), "{f}");
        }
        assert!(!dir.path().join("ecdf_d02_ill_conditioned.svg").exists());
    }
}
