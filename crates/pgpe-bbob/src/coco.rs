//! # The real suite: COCO's `bbob` functions and observer (feature `coco`)
//!
//! Each job builds its own COCO suite restricted to its function, dimension and
//! instances, attaches a bbob observer writing to the job's folder
//! ([`crate::run::job_exdata`]) and runs [`crate::optimise::optimise`] on every problem
//! in turn; COCO counts and logs every evaluation, as `cocopp` expects.
//!
//! COCO writes its results under `exdata/` of the working directory; the observer's
//! `result_folder` is therefore a path relative to `exdata/` that climbs to the root and
//! descends to the job's folder. COCO makes only the last folder of that path, so
//! `exdata/` and the job folder's parents are made first; the caller removes an `exdata/`
//! it did not find there before (worker processes share it while they run).

use std::path::{Component, Path};

use coco_rs::{LogLevel, Observer, Suite};

use pgpe::{Error, Result};

use crate::optimise::optimise;
use crate::run::{BbobConfig, Job, job_exdata};
use crate::summary::ProblemResult;

/// The instance of a bbob problem id (`bbob_f001_i02_d05` → 2).
fn instance_of(id: &str) -> Option<usize> {
    id.split('_')
        .find_map(|part| part.strip_prefix('i'))
        .and_then(|n| n.parse().ok())
}

/// `result_folder` for COCO: from `exdata/` under `cwd` up to the root, then down to
/// the absolute `target`.
fn result_folder(cwd: &Path, target: &Path) -> String {
    let ups = 1 + cwd
        .components()
        .filter(|c| matches!(c, Component::Normal(_)))
        .count();
    let down: Vec<String> = target
        .components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect();
    format!("{}{}", "../".repeat(ups), down.join("/"))
}

/// Runs one job on COCO's suite; `out` must be an absolute path.
pub fn run_job(cfg: &BbobConfig, job: &Job, out: &Path) -> Result<Vec<ProblemResult>> {
    LogLevel::Warning.set();
    let arm = &cfg.arms[job.arm];
    let folder = job_exdata(out, cfg, job);
    if folder.exists() {
        return Err(Error::invalid(
            "--out",
            format!(
                "{} exists already (COCO would write beside it)",
                folder.display()
            ),
        ));
    }
    let cwd = std::env::current_dir().map_err(|e| Error::io(".", e))?;
    // COCO makes only the last folder of its path, and its path starts at `exdata/`
    let exdata = cwd.join("exdata");
    std::fs::create_dir_all(&exdata).map_err(|e| Error::io(&exdata, e))?;
    if let Some(parent) = folder.parent() {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    let instances: Vec<String> = cfg
        .selection
        .instances
        .iter()
        .map(|i| i.to_string())
        .collect();
    let mut suite = Suite::new(
        coco_rs::suite::Name::Bbob,
        &format!("instances: {}", instances.join(",")),
        &format!("dimensions: {} function_indices: {}", job.dim, job.function),
    )
    .ok_or_else(|| Error::invalid("--functions", "COCO could not build the suite"))?;
    let mut observer = Observer::new(
        coco_rs::observer::Name::Bbob,
        &format!(
            "result_folder: {} algorithm_name: {} algorithm_info: \"pgpe bbob arm {}\"",
            result_folder(&cwd, &folder),
            arm.name,
            arm.name
        ),
    )
    .ok_or_else(|| Error::invalid("--out", "COCO could not create its observer"))?;
    let budget = cfg.budget(job.dim);
    let mut results = Vec::new();
    while let Some(mut problem) = suite.next_problem(Some(&mut observer)) {
        let instance = instance_of(problem.id()).ok_or_else(|| {
            Error::invalid(
                "--instances",
                format!("unexpected problem id {}", problem.id()),
            )
        })?;
        let f_opt = problem.best_value();
        let seed = cfg.problem_seed(job.function, job.dim, instance);
        let mut y = [0.0];
        let outcome = optimise(
            &arm.strategy,
            job.dim,
            budget,
            cfg.restarts,
            seed,
            f_opt,
            |x| {
                problem.evaluate_function(x, &mut y);
                y[0]
            },
        )?;
        results.push(ProblemResult {
            function: job.function,
            dim: job.dim,
            instance,
            f_opt,
            outcome,
        });
    }
    drop(observer);
    drop(suite);
    Ok(results)
}

/// f(x) of problem (f, n, i) at the points `xs`, and f_opt, on a suite without observer
/// (for tests and checks).
pub fn evaluate(
    function: usize,
    dim: usize,
    instance: usize,
    xs: &[Vec<f64>],
) -> Result<(Vec<f64>, f64)> {
    LogLevel::Warning.set();
    let mut suite = Suite::new(
        coco_rs::suite::Name::Bbob,
        &format!("instances: {instance}"),
        &format!("dimensions: {dim} function_indices: {function}"),
    )
    .ok_or_else(|| Error::invalid("--functions", "COCO could not build the suite"))?;
    let mut problem = suite
        .next_problem(None)
        .ok_or_else(|| Error::invalid("--functions", "no such problem"))?;
    let mut y = [0.0];
    let values = xs
        .iter()
        .map(|x| {
            problem.evaluate_function(x, &mut y);
            y[0]
        })
        .collect();
    Ok((values, problem.best_value()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_and_folders() {
        assert_eq!(instance_of("bbob_f001_i02_d05"), Some(2));
        assert_eq!(instance_of("bbob_f001_i102_d05"), Some(102));
        assert_eq!(
            result_folder(Path::new("/a/b"), Path::new("/x/y/z")),
            "../../../x/y/z"
        );
    }
}
