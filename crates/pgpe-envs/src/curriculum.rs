//! # The grasping curriculum (paper §3.5)
//!
//! The paper learns grasping in four phases of object placement ([`crate::rigid::arm`],
//! `env.phase` = 1…4), each phase continuing from the previous phase's strategy state.
//! An experiment file with a `[curriculum]` table runs it (`pgpe run FILE`):
//!
//! ```toml
//! [curriculum]
//! phases = [1, 2, 3, 4]     # env.phase of each stage, in order (default [1, 2, 3, 4])
//! test_episodes = 100       # fresh episodes per success rate (default 100)
//! ```
//!
//! Every arm × run trains **one** strategy object through the phases, `episodes` episodes
//! each: each phase is one more [`train`] call that continues from the previous phase's
//! state (centre, σ, baseline, generator). Phase p of run r resets its episodes with the
//! seeds of `derive_seed(run_seed(r), Episode, 1000 + p)`, so each phase sees fresh
//! episodes. After each phase, each run's end-of-phase controller
//! (`history.final_center`) is tested with [`grasp_rates`] on `test_episodes` fresh
//! episodes of that phase, reset with seeds [`TEST_SEED`], [`TEST_SEED`] + 1, … (never
//! used in training); for phase 4 these are fresh uniform object positions.
//!
//! [`Curriculum`] runs the phases one at a time (so a caller can write each phase's
//! output as soon as it is done); [`run_curriculum`] runs them all. Jobs run in parallel
//! on the current rayon pool, and the results are bitwise identical for any thread count.
//! [`write_curriculum`] writes `success.md`, `success.json` and the curves of all phases
//! end to end (`curves.csv`, `curves.svg`, `curves.png`).

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use pgpe::env::MakeEnv;
use pgpe::eval::SequentialEvaluator;
use pgpe::experiment::{Curve, ExperimentConfig, ExperimentResult, RunResult, start_run};
use pgpe::output::{CURVES_CSV, CURVES_PNG, CURVES_SVG, plot_curves, write_curves_csv};
use pgpe::rng::{Rng, Stream, derive_seed};
use pgpe::strategy::Strategy;
use pgpe::train::{GenerationRecord, Observer, RunHistory, train};
use pgpe::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::EnvConfig;
use crate::rigid::arm::{GraspConfig, GraspRates, grasp_rates};

/// Seed of the first success-rate episode (far from the training episodes' derived seeds).
pub const TEST_SEED: u64 = 9_000_000;
/// Phase p's episode seeds come from `derive_seed(run_seed, Episode, PHASE_SEED_BASE + p)`.
pub const PHASE_SEED_BASE: u64 = 1000;
/// File name of the success-rate table.
pub const SUCCESS_MD: &str = "success.md";
/// File name of the machine-readable success rates.
pub const SUCCESS_JSON: &str = "success.json";

/// The `[curriculum]` table of an experiment file.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurriculumConfig {
    /// `env.phase` of each stage, in training order (default: `[1, 2, 3, 4]`, the
    /// paper's). Each phase is 1–4 and appears once.
    pub phases: Vec<u8>,
    /// Fresh episodes per success rate (default: 100).
    pub test_episodes: u64,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        CurriculumConfig {
            phases: vec![1, 2, 3, 4],
            test_episodes: 100,
        }
    }
}

impl CurriculumConfig {
    /// Checks the table; errors name `curriculum.phases` or `curriculum.test_episodes`.
    pub fn validate(&self) -> Result<()> {
        if self.phases.is_empty() {
            return Err(Error::invalid(
                "curriculum.phases",
                "at least one phase is needed",
            ));
        }
        for (i, &p) in self.phases.iter().enumerate() {
            if !(1..=4).contains(&p) {
                return Err(Error::invalid(
                    "curriculum.phases",
                    format!("each phase must be 1, 2, 3 or 4, got {p}"),
                ));
            }
            if self.phases[..i].contains(&p) {
                return Err(Error::invalid(
                    "curriculum.phases",
                    format!("phase {p} appears twice"),
                ));
            }
        }
        if self.test_episodes == 0 {
            return Err(Error::invalid(
                "curriculum.test_episodes",
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// One finished phase of a curriculum.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseResult {
    /// The phase (`env.phase`).
    pub phase: u8,
    /// The experiment as trained in this phase: the file's, with `env.phase` set and
    /// `name` = `"NAME phase P"`.
    pub config: ExperimentConfig<EnvConfig>,
    /// The phase's runs (histories of this phase only, ordered by (arm, run)) and curves.
    pub result: ExperimentResult,
    /// Per arm, the success rate in [0, 1] of each of its finished runs' end-of-phase
    /// controller, in run order (the order of the arm's entries in `result.runs`).
    pub success: Vec<Vec<f64>>,
    /// Per arm, like `success`, the fraction of test episodes that end with both fingers
    /// on the object, lifted or not.
    pub held: Vec<Vec<f64>>,
    /// Wall time of the phase (training and success rates), in seconds.
    pub wall_s: f64,
}

impl PhaseResult {
    /// The run whose end-of-phase controller grasps best: the highest success rate, then
    /// the highest held rate, then the highest final mean return (the last of equals);
    /// `None` when no run has a finite final mean. Ranking by return alone would pick a
    /// controller that pushes the object about over one that lifts it.
    pub fn best_run(&self) -> Option<&RunResult> {
        // `result.runs` is in (arm, run) order, and so are the rates flattened.
        let rates = self
            .success
            .iter()
            .flatten()
            .zip(self.held.iter().flatten());
        self.result
            .runs
            .iter()
            .zip(rates)
            .map(|(r, (&success, &held))| ([success, held, r.history.final_value()], r))
            .filter(|(key, _)| key[2].is_finite())
            .max_by(|(a, _), (b, _)| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal))
            .map(|(_, r)| r)
    }

    /// Mean success rate of arm `arm` over its runs (NaN without runs).
    pub fn success_mean(&self, arm: usize) -> f64 {
        mean_of(self.success.get(arm))
    }

    /// Mean held-at-the-end rate of arm `arm` over its runs (NaN without runs).
    pub fn held_mean(&self, arm: usize) -> f64 {
        mean_of(self.held.get(arm))
    }
}

fn mean_of(rates: Option<&Vec<f64>>) -> f64 {
    let rates = rates.map_or(&[][..], Vec::as_slice);
    rates.iter().sum::<f64>() / rates.len() as f64
}

/// A phase stopped by an error; `partial` holds the runs that finished it.
#[derive(Debug)]
pub struct PhaseFailure {
    /// The first error, in (arm, run) order.
    pub error: Error,
    /// The runs that finished the phase, aggregated, with their success rates.
    pub partial: PhaseResult,
}

/// The finished phases of a curriculum.
#[derive(Clone, Debug, PartialEq)]
pub struct CurriculumResult {
    /// The experiment's name.
    pub name: String,
    /// Arm labels, in config order.
    pub labels: Vec<String>,
    /// Runs per arm.
    pub runs: usize,
    /// Episode budget per run and phase.
    pub episodes: u64,
    /// The curriculum that was (or is being) run.
    pub curriculum: CurriculumConfig,
    /// The finished phases, in training order.
    pub phases: Vec<PhaseResult>,
}

/// `x`, or `None` (JSON `null`) when it is NaN or infinite.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl CurriculumResult {
    /// An empty result (no phase finished yet) of `cfg` under `curriculum`.
    pub fn new(cfg: &ExperimentConfig<EnvConfig>, curriculum: &CurriculumConfig) -> Self {
        CurriculumResult {
            name: cfg.name.clone(),
            labels: cfg.labels(),
            runs: cfg.runs,
            episodes: cfg.episodes,
            curriculum: curriculum.clone(),
            phases: Vec::new(),
        }
    }

    /// Whether every phase of the curriculum finished.
    pub fn complete(&self) -> bool {
        self.phases.len() == self.curriculum.phases.len()
    }

    /// Wall time of the finished phases, in seconds.
    pub fn wall_s(&self) -> f64 {
        self.phases.iter().map(|p| p.wall_s).sum()
    }

    /// Episodes run `run` of arm `arm` played in the first `stages` finished phases.
    pub fn episodes_played(&self, arm: usize, run: usize, stages: usize) -> u64 {
        self.phases
            .iter()
            .take(stages)
            .flat_map(|p| &p.result.runs)
            .filter(|r| r.arm == arm && r.history.run == run)
            .map(|r| r.history.episodes)
            .sum()
    }

    /// One curve per arm through all finished phases end to end: phase k's grid points
    /// are shifted by the budgets of the phases before it (k · `episodes`), so the x
    /// axis counts training episodes over the whole curriculum. `runs` is the smallest
    /// run count of the parts.
    pub fn combined_curves(&self) -> Vec<Curve> {
        self.labels
            .iter()
            .enumerate()
            .map(|(arm, label)| {
                let mut c = Curve {
                    label: label.clone(),
                    episodes: Vec::new(),
                    mean: Vec::new(),
                    std: Vec::new(),
                    runs: usize::MAX,
                };
                let mut offset = 0;
                for phase in &self.phases {
                    let Some(part) = phase.result.curves.get(arm) else {
                        continue;
                    };
                    c.episodes.extend(part.episodes.iter().map(|e| e + offset));
                    c.mean.extend(&part.mean);
                    c.std.extend(&part.std);
                    c.runs = c.runs.min(part.runs);
                    offset += phase.config.episodes;
                }
                if c.runs == usize::MAX {
                    c.runs = 0;
                }
                c
            })
            .collect()
    }

    /// The success-rate table (Markdown): per arm and phase the final mean return, the
    /// mean success rate and every run's rate, with the wall time.
    pub fn success_markdown(&self) -> String {
        let phases: Vec<String> = self.curriculum.phases.iter().map(u8::to_string).collect();
        let mut t = format!(
            "# {}: success rates\n\n{} arms × {} runs × {} phases ({}) × {} episodes in {:.0} s\n",
            self.name,
            self.labels.len(),
            self.runs,
            phases.len(),
            phases.join(" → "),
            self.episodes,
            self.wall_s()
        );
        if !self.complete() {
            t += &format!(
                "\n**Incomplete**: {} of {} phases finished.\n",
                self.phases.len(),
                phases.len()
            );
        }
        t += "\n| arm | phase | final mean return | held at the end | success (own phase) | runs' success rates |\n\
              |---|---|---:|---:|---:|---|\n";
        for (arm, label) in self.labels.iter().enumerate() {
            for phase in &self.phases {
                let final_mean = phase
                    .result
                    .curves
                    .get(arm)
                    .map_or(f64::NAN, |c| c.summary().final_mean);
                let rates: Vec<String> = phase
                    .success
                    .get(arm)
                    .map_or(&[][..], Vec::as_slice)
                    .iter()
                    .map(|v| format!("{v:.2}"))
                    .collect();
                t += &format!(
                    "| {label} | {} | {final_mean:.3} | {:.3} | {:.3} | {} |\n",
                    phase.phase,
                    phase.held_mean(arm),
                    phase.success_mean(arm),
                    rates.join(", ")
                );
            }
        }
        let last = self.curriculum.phases.last().copied().unwrap_or(4);
        t += &format!(
            "\nSuccess: each run's controller at the end of a phase on {} fresh episodes of \
             that phase (seeds {TEST_SEED}, {TEST_SEED} + 1, …, never used in training); for \
             the last phase ({last}) these are fresh object positions. Held: the episode ends \
             with both fingers on the object; success: held and lifted at least 0.5.\n",
            self.curriculum.test_episodes
        );
        t
    }

    /// The contents of `success.json`.
    pub fn success_summary(&self) -> SuccessSummary {
        let arms = self
            .labels
            .iter()
            .enumerate()
            .map(|(arm, label)| SuccessArm {
                label: label.clone(),
                phases: self
                    .phases
                    .iter()
                    .map(|phase| {
                        let curve = phase.result.curves.get(arm);
                        let summary = curve.map(Curve::summary);
                        SuccessPhase {
                            phase: phase.phase,
                            final_mean: summary.as_ref().and_then(|s| finite(s.final_mean)),
                            final_std: summary.as_ref().and_then(|s| finite(s.final_std)),
                            success_mean: finite(phase.success_mean(arm)),
                            success_rates: phase.success.get(arm).cloned().unwrap_or_default(),
                            held_mean: finite(phase.held_mean(arm)),
                            held_rates: phase.held.get(arm).cloned().unwrap_or_default(),
                            runs: phase
                                .result
                                .runs
                                .iter()
                                .filter(|r| r.arm == arm)
                                .map(|r| r.history.run)
                                .collect(),
                        }
                    })
                    .collect(),
            })
            .collect();
        SuccessSummary {
            name: self.name.clone(),
            phases: self.curriculum.phases.clone(),
            complete: self.complete(),
            runs: self.runs,
            episodes: self.episodes,
            test_episodes: self.curriculum.test_episodes,
            test_seed: TEST_SEED,
            wall_s: self.wall_s(),
            arms,
        }
    }
}

/// The contents of `success.json`; non-finite numbers are `None` (`null`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuccessSummary {
    /// The experiment's name.
    pub name: String,
    /// The curriculum's phases, in training order (also those not finished).
    pub phases: Vec<u8>,
    /// Whether every phase finished.
    pub complete: bool,
    /// Runs per arm.
    pub runs: usize,
    /// Episode budget per run and phase.
    pub episodes: u64,
    /// Episodes per success rate.
    pub test_episodes: u64,
    /// Seed of the first success-rate episode.
    pub test_seed: u64,
    /// Wall time of the finished phases, in seconds.
    pub wall_s: f64,
    /// One entry per arm, in config order.
    pub arms: Vec<SuccessArm>,
}

/// One arm of `success.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuccessArm {
    /// The arm's label.
    pub label: String,
    /// One entry per finished phase, in training order.
    pub phases: Vec<SuccessPhase>,
}

/// One arm × phase of `success.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuccessPhase {
    /// The phase (`env.phase`).
    pub phase: u8,
    /// Mean over runs of the final curve value of the phase.
    pub final_mean: Option<f64>,
    /// Standard deviation over runs of the final curve value of the phase.
    pub final_std: Option<f64>,
    /// Mean over runs of the success rate.
    pub success_mean: Option<f64>,
    /// Each run's success rate, in the order of `runs`.
    pub success_rates: Vec<f64>,
    /// Mean over runs of the rate of episodes ending with both fingers on the object.
    pub held_mean: Option<f64>,
    /// Each run's held-at-the-end rate, in the order of `runs`.
    pub held_rates: Vec<f64>,
    /// The run indices.
    pub runs: Vec<usize>,
}

/// Writes `success.md`, `success.json` and the curves of all finished phases end to end
/// ([`CurriculumResult::combined_curves`]: `curves.csv`, `curves.svg`, `curves.png`) into
/// `dir`, creating it if needed. Errors: [`Error::Io`] or [`Error::Plot`] naming the file.
pub fn write_curriculum(dir: &Path, result: &CurriculumResult) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let md = dir.join(SUCCESS_MD);
    std::fs::write(&md, result.success_markdown()).map_err(|e| Error::io(&md, e))?;
    let json = dir.join(SUCCESS_JSON);
    let text = serde_json::to_string_pretty(&result.success_summary())
        .map_err(|e| Error::io(&json, std::io::Error::other(e)))?;
    std::fs::write(&json, text + "\n").map_err(|e| Error::io(&json, e))?;
    let curves = result.combined_curves();
    write_curves_csv(&dir.join(CURVES_CSV), &curves)?;
    let phases: Vec<String> = result.phases.iter().map(|p| p.phase.to_string()).collect();
    plot_curves(
        &curves,
        &format!("{}: phases {}", result.name, phases.join(" → ")),
        &dir.join(CURVES_SVG),
        &dir.join(CURVES_PNG),
    )
}

/// One arm × run: the strategy and generator it carries through the phases.
struct Job {
    arm: usize,
    run: usize,
    strategy: Box<dyn Strategy>,
    rng: Rng,
}

/// Counts episodes over all jobs and phases and reports the total.
struct Count<'a> {
    done: &'a AtomicU64,
    on_progress: &'a (dyn Fn(u64) + Sync),
}

impl Observer for Count<'_> {
    fn on_generation(&mut self, record: &GenerationRecord<'_>) {
        let n = record.returns.len() as u64;
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        (self.on_progress)(done);
    }
}

/// A curriculum in progress: every arm × run at the end of its last finished phase.
pub struct Curriculum {
    cfg: ExperimentConfig<EnvConfig>,
    base: GraspConfig,
    curriculum: CurriculumConfig,
    jobs: Vec<Job>,
    next: usize,
    done: AtomicU64,
}

impl Curriculum {
    /// Validates `cfg` (which needs `env.kind = "grasp"`; its `env.phase` is replaced by
    /// each stage's) and `curriculum`, and starts every arm × run at its μ_init.
    /// Errors name the field: `curriculum` for another environment,
    /// `curriculum.phases`, `curriculum.test_episodes`, or the experiment's own.
    pub fn new(cfg: &ExperimentConfig<EnvConfig>, curriculum: &CurriculumConfig) -> Result<Self> {
        curriculum.validate()?;
        let EnvConfig::Grasp(base) = &cfg.env else {
            return Err(Error::invalid(
                "curriculum",
                format!(
                    "needs env.kind = \"grasp\", got the {} environment",
                    cfg.env.label()
                ),
            ));
        };
        let mut runner = Curriculum {
            cfg: cfg.clone(),
            base: base.clone(),
            curriculum: curriculum.clone(),
            jobs: Vec::new(),
            next: 0,
            done: AtomicU64::new(0),
        };
        for &p in &curriculum.phases {
            runner.phase_config(p).validate()?;
        }
        for arm in 0..cfg.arms.len() {
            for run in 0..cfg.runs {
                let (strategy, rng) = start_run(cfg, arm, run)?;
                runner.jobs.push(Job {
                    arm,
                    run,
                    strategy,
                    rng,
                });
            }
        }
        Ok(runner)
    }

    /// The experiment as trained in phase `phase`: `env.phase` set (all other grasp
    /// fields as in the file) and `name` = `"NAME phase P"`.
    pub fn phase_config(&self, phase: u8) -> ExperimentConfig<EnvConfig> {
        let mut c = self.cfg.clone();
        c.env = EnvConfig::Grasp(self.grasp_config(phase));
        c.name = format!("{} phase {phase}", self.cfg.name);
        c
    }

    /// The environment of phase `phase`: the file's, with `phase` set.
    fn grasp_config(&self, phase: u8) -> GraspConfig {
        GraspConfig {
            phase,
            ..self.base.clone()
        }
    }

    /// The episode budget over all arms, runs and phases (the last generation of a phase
    /// may overshoot it by less than one population).
    pub fn total_episodes(&self) -> u64 {
        self.jobs.len() as u64 * self.curriculum.phases.len() as u64 * self.cfg.episodes
    }

    /// An empty [`CurriculumResult`] of this curriculum, to collect the phases into.
    pub fn empty_result(&self) -> CurriculumResult {
        CurriculumResult::new(&self.cfg, &self.curriculum)
    }

    /// Trains every arm × run through the next phase on the current rayon pool and
    /// measures the success rates; `None` when all phases are done or a phase failed.
    /// `on_progress` gets the episodes played so far over all phases, after every
    /// generation of any run. A failed run stops the curriculum after the phase: the
    /// failure holds the first error in (arm, run) order and the runs that finished.
    pub fn next_phase(
        &mut self,
        on_progress: &(dyn Fn(u64) + Sync),
    ) -> Option<std::result::Result<PhaseResult, Box<PhaseFailure>>> {
        let &phase = self.curriculum.phases.get(self.next)?;
        self.next += 1;
        let start = Instant::now();
        let c = self.phase_config(phase);
        let grasp = &self.grasp_config(phase);
        let make: Arc<dyn MakeEnv> = Arc::new(c.env.clone());
        let train_cfg = c.train_config();
        let test_episodes = self.curriculum.test_episodes;
        let done = &self.done;
        let outcomes: Vec<Result<(RunHistory, GraspRates)>> = self
            .jobs
            .par_iter_mut()
            .with_max_len(1)
            .map(|job| {
                let run_seed = c.run_seed(job.run);
                let seed = derive_seed(
                    run_seed,
                    Stream::Episode,
                    PHASE_SEED_BASE + u64::from(phase),
                );
                let mut evaluator = SequentialEvaluator::from_arc(&make, &c.policy);
                let mut count = Count { done, on_progress };
                let history = train(
                    job.strategy.as_mut(),
                    &mut evaluator,
                    &train_cfg,
                    job.run,
                    seed,
                    &mut job.rng,
                    &mut count,
                )?;
                let rates = grasp_rates(
                    grasp,
                    &c.policy,
                    &history.final_center,
                    TEST_SEED,
                    test_episodes,
                )?;
                Ok((history, rates))
            })
            .collect();
        let mut runs = Vec::with_capacity(outcomes.len());
        let mut success = vec![Vec::new(); c.arms.len()];
        let mut held = vec![Vec::new(); c.arms.len()];
        let mut first_error = None;
        for (job, outcome) in self.jobs.iter().zip(outcomes) {
            match outcome {
                Ok((history, rates)) => {
                    runs.push(RunResult {
                        arm: job.arm,
                        history,
                    });
                    success[job.arm].push(rates.success);
                    held[job.arm].push(rates.held);
                }
                Err(e) => {
                    if first_error.is_none() {
                        first_error = Some(Error::Arm {
                            label: c.arms[job.arm].label.clone(),
                            source: Box::new(e),
                        });
                    }
                }
            }
        }
        let result = PhaseResult {
            phase,
            result: ExperimentResult::from_runs(c.labels(), runs),
            config: c,
            success,
            held,
            wall_s: start.elapsed().as_secs_f64(),
        };
        Some(match first_error {
            None => Ok(result),
            Some(error) => {
                self.next = self.curriculum.phases.len();
                Err(Box::new(PhaseFailure {
                    error,
                    partial: result,
                }))
            }
        })
    }
}

/// Runs every phase of `curriculum` on `cfg` (see [`Curriculum`]) on the current rayon
/// pool; `on_progress` gets the episodes played so far. The first error stops it (use
/// [`Curriculum::next_phase`] to keep the phases finished before it).
pub fn run_curriculum(
    cfg: &ExperimentConfig<EnvConfig>,
    curriculum: &CurriculumConfig,
    on_progress: &(dyn Fn(u64) + Sync),
) -> Result<CurriculumResult> {
    let mut runner = Curriculum::new(cfg, curriculum)?;
    let mut result = runner.empty_result();
    while let Some(phase) = runner.next_phase(on_progress) {
        result.phases.push(phase.map_err(|f| f.error)?);
    }
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1 arm × 2 runs × 8 episodes of 20 steps.
    fn tiny(env: &str) -> ExperimentConfig<EnvConfig> {
        toml::from_str(&format!(
            "name = \"tiny\"\nruns = 2\nseed = 5\nepisodes = 8\nrecord_every = 4\nwindow = 4\n\
             env = {env}\npolicy = {{ kind = \"jordan\", hidden = 2, output = \"tanh\" }}\n\
             [[arms]]\nlabel = \"PGPE\"\nstrategy = {{ kind = \"pgpe\" }}\n"
        ))
        .unwrap()
    }

    fn grasp() -> ExperimentConfig<EnvConfig> {
        tiny("{ kind = \"grasp\", max_steps = 20 }")
    }

    fn two_phases() -> CurriculumConfig {
        CurriculumConfig {
            phases: vec![1, 2],
            test_episodes: 3,
        }
    }

    fn field(e: Error) -> String {
        match e {
            Error::InvalidConfig { field, .. } => field,
            other => panic!("expected InvalidConfig, got {other:?}"),
        }
    }

    #[test]
    fn defaults_are_the_paper_s_and_bad_tables_name_the_field() {
        let d: CurriculumConfig = toml::from_str("").unwrap();
        assert_eq!(d, CurriculumConfig::default());
        assert_eq!((d.phases, d.test_episodes), (vec![1, 2, 3, 4], 100));
        assert!(toml::from_str::<CurriculumConfig>("phase = [1]").is_err());
        let bad = |phases: Vec<u8>, test_episodes| CurriculumConfig {
            phases,
            test_episodes,
        };
        for (c, name) in [
            (bad(vec![], 100), "curriculum.phases"),
            (bad(vec![0], 100), "curriculum.phases"),
            (bad(vec![5], 100), "curriculum.phases"),
            (bad(vec![2, 2], 100), "curriculum.phases"),
            (bad(vec![1], 0), "curriculum.test_episodes"),
        ] {
            assert_eq!(field(c.validate().unwrap_err()), name, "{c:?}");
            let err = Curriculum::new(&grasp(), &c).err().unwrap();
            assert_eq!(field(err), name);
        }
        bad(vec![4, 1], 1).validate().unwrap();
        let cartpole = tiny("{ kind = \"cartpole\" }");
        let err = Curriculum::new(&cartpole, &two_phases()).err().unwrap();
        assert_eq!(field(err), "curriculum");
        let mut zero_runs = grasp();
        zero_runs.runs = 0;
        let err = Curriculum::new(&zero_runs, &two_phases()).err().unwrap();
        assert_eq!(field(err), "runs");
    }

    /// The phases without the runner: one strategy per run, one `train` per phase.
    fn by_hand(cfg: &ExperimentConfig<EnvConfig>, c: &CurriculumConfig) -> Vec<Vec<RunHistory>> {
        (0..cfg.runs)
            .map(|run| {
                let (mut strategy, mut rng) = start_run(cfg, 0, run).unwrap();
                c.phases
                    .iter()
                    .map(|&p| {
                        let mut pc = cfg.clone();
                        let EnvConfig::Grasp(g) = &cfg.env else {
                            panic!("grasp")
                        };
                        pc.env = EnvConfig::Grasp(GraspConfig {
                            phase: p,
                            ..g.clone()
                        });
                        let make: Arc<dyn MakeEnv> = Arc::new(pc.env.clone());
                        let mut evaluator = SequentialEvaluator::from_arc(&make, &pc.policy);
                        let seed =
                            derive_seed(cfg.run_seed(run), Stream::Episode, 1000 + u64::from(p));
                        train(
                            strategy.as_mut(),
                            &mut evaluator,
                            &pc.train_config(),
                            run,
                            seed,
                            &mut rng,
                            &mut (),
                        )
                        .unwrap()
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn phases_continue_one_strategy_and_ignore_the_thread_count() {
        let cfg = grasp();
        let c = two_phases();
        let on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let seen = AtomicU64::new(0);
            let r = pool
                .install(|| {
                    run_curriculum(&cfg, &c, &|e| {
                        seen.fetch_max(e, Ordering::Relaxed);
                    })
                })
                .unwrap();
            (r, seen.into_inner())
        };
        let (one, seen) = on(1);
        let (two, _) = on(2);
        assert!(one.complete());
        assert_eq!(seen, 2 * 2 * 8, "progress counts every episode");
        for (a, b) in one.phases.iter().zip(&two.phases) {
            assert_eq!((&a.result, &a.success), (&b.result, &b.success));
        }
        let hand = by_hand(&cfg, &c);
        for (k, phase) in one.phases.iter().enumerate() {
            assert_eq!(phase.phase, c.phases[k]);
            assert_eq!(phase.config.name, format!("tiny phase {}", c.phases[k]));
            for (run, r) in phase.result.runs.iter().enumerate() {
                assert_eq!(r.history, hand[run][k]);
            }
            let EnvConfig::Grasp(g) = &phase.config.env else {
                panic!("grasp")
            };
            assert_eq!(g.phase, c.phases[k]);
            let rates: Vec<GraspRates> = hand
                .iter()
                .map(|h| grasp_rates(g, &cfg.policy, &h[k].final_center, TEST_SEED, 3).unwrap())
                .collect();
            let success: Vec<f64> = rates.iter().map(|r| r.success).collect();
            let held: Vec<f64> = rates.iter().map(|r| r.held).collect();
            assert_eq!((&phase.success, &phase.held), (&vec![success], &vec![held]));
        }
        // phase 2 of run 1 starts where phase 1 ended: not from μ_init
        assert_ne!(hand[1][0].final_center, hand[1][1].final_center);
        assert_eq!(one.episodes_played(0, 1, 2), 16);
    }

    #[test]
    fn combined_curves_table_and_files() {
        let cfg = grasp();
        let result = run_curriculum(&cfg, &two_phases(), &|_| {}).unwrap();
        let [c] = &result.combined_curves()[..] else {
            panic!("one arm")
        };
        assert_eq!(c.episodes, vec![4, 8, 12, 16]);
        assert_eq!(c.mean[..2], result.phases[0].result.curves[0].mean[..]);
        assert_eq!(c.mean[2..], result.phases[1].result.curves[0].mean[..]);
        assert_eq!(c.runs, 2);
        let md = result.success_markdown();
        assert!(
            md.contains("| PGPE | 1 |") && md.contains("| PGPE | 2 |"),
            "{md}"
        );
        assert!(!md.contains("Incomplete"));
        let s = result.success_summary();
        assert_eq!(
            (s.phases.clone(), s.complete, s.arms.len()),
            (vec![1, 2], true, 1)
        );
        for p in &s.arms[0].phases {
            assert_eq!((p.success_rates.len(), p.runs.clone()), (2, vec![0, 1]));
            assert!(p.success_rates.iter().all(|r| (0.0..=1.0).contains(r)));
            assert_eq!(p.held_rates.len(), 2);
            // A success is held at the end, so no run succeeds more often than it holds.
            for (s, h) in p.success_rates.iter().zip(&p.held_rates) {
                assert!((0.0..=1.0).contains(h) && s <= h);
            }
            assert!(p.final_mean.is_some());
        }
        let dir = tempfile::tempdir().unwrap();
        write_curriculum(dir.path(), &result).unwrap();
        for f in [SUCCESS_MD, SUCCESS_JSON, CURVES_CSV, CURVES_SVG, CURVES_PNG] {
            assert!(dir.path().join(f).is_file(), "{f}");
        }
        let back: SuccessSummary =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(SUCCESS_JSON)).unwrap())
                .unwrap();
        assert_eq!(back.arms, s.arms);
        // best_run ranks success, then held, then return
        let mut phase = result.phases[0].clone();
        let by_return = |p: &PhaseResult| {
            let f = |i: usize| p.result.runs[i].history.final_value();
            usize::from(f(1) >= f(0))
        };
        let run_of = |p: &PhaseResult| p.best_run().map(|r| r.history.run);
        phase.success = vec![vec![0.0, 0.0]];
        phase.held = vec![vec![0.0, 0.0]];
        assert_eq!(run_of(&phase), Some(by_return(&phase)));
        let other = 1 - by_return(&phase);
        phase.held[0][other] = 0.5;
        assert_eq!(run_of(&phase), Some(other));
        phase.held[0][1 - other] = 1.0;
        phase.success[0][other] = 0.25;
        assert_eq!(run_of(&phase), Some(other));
        // a partial result says so
        let mut partial = result.clone();
        partial.phases.pop();
        assert!(partial.success_markdown().contains("1 of 2 phases"));
    }
}
