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
//! restart_sigma = 0.2       # optional: each phase after the first starts a fresh
//!                           # strategy with σ_init = 0.2 at the last phase's centre
//! ```
//!
//! A curriculum is a configuration and a report on top of the library's staged runner
//! ([`pgpe::experiment::run_stages`]): [`CurriculumConfig::stages`] turns the table into
//! one [`Stage`] per phase (the file's grasp environment with `phase` set, `episodes`
//! episodes each, phase p's episodes seeded with `derive_seed(run_seed(r), Episode,
//! 1000 + p)` so each phase sees fresh episodes), and the runner carries every arm × run's
//! one learner through them. After each phase, the [`Report`] observer tests each run's
//! end-of-phase controller (`history.final_center`) with [`grasp_rates`] on
//! `test_episodes` fresh episodes of that phase, reset with seeds [`TEST_SEED`],
//! [`TEST_SEED`] + 1, … (never used in training; for phase 4 fresh uniform object
//! positions), and, given an output folder, writes the phase at once ([`write_phase`],
//! [`write_curriculum`]): a later error loses nothing written.
//!
//! | file | contents |
//! |---|---|
//! | `phaseP/` | the phase as a plain run writes it: curves.csv, runs.csv, summary.json, plots, `best_<arm>.json` |
//! | `best_phaseP.json` | the end-of-phase-P controller with the highest success rate, then held rate, then return, over all arms (for `pgpe render`) |
//! | `success.md`, `success.json` | per arm and phase: final mean return, success rates |
//! | `curves.csv`, `curves.svg`, `curves.png` | all phases end to end |
//!
//! Results are bitwise identical for any thread count.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use pgpe::env::MakeEnv;
use pgpe::eval::evaluate_fresh;
use pgpe::experiment::{
    Curve, ExperimentConfig, ExperimentFailure, ExperimentResult, Resume, RunResult, Stage,
    run_stages,
};
use pgpe::observe::{JsonLog, Observer, StageDone};
use pgpe::output::{
    CURVES_CSV, CURVES_PNG, CURVES_SVG, CheckpointDir, SavedController, Start, log_path,
    plot_curves, save_best_runs, write_atomic, write_curves_csv, write_experiment,
};
use pgpe::policy::PolicySpec;
use pgpe::train::EpisodeSeeds;
use pgpe::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::EnvConfig;
use crate::rigid::arm::{GraspConfig, HELD, SUCCESS};

/// Seed of the first success-rate episode (far from the training episodes' derived seeds).
pub const TEST_SEED: u64 = 9_000_000;
/// Phase p's episode seeds come from `derive_seed(run_seed, Episode, PHASE_SEED_BASE + p)`.
pub const PHASE_SEED_BASE: u64 = 1000;
/// File name of the success-rate table.
pub const SUCCESS_MD: &str = "success.md";
/// File name of the machine-readable success rates.
pub const SUCCESS_JSON: &str = "success.json";

/// The `[curriculum]` table of an experiment file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurriculumConfig {
    /// `env.phase` of each stage, in training order (default: `[1, 2, 3, 4]`, the
    /// paper's). Each phase is 1–4 and appears once.
    pub phases: Vec<u8>,
    /// Fresh episodes per success rate (default: 100).
    pub test_episodes: u64,
    /// If set, each phase after the first starts each run with a fresh strategy of its
    /// arm's settings and σ_init = this, centred on the last phase's final centre, as the
    /// authors' grasping scripts resumed from saved weights with σ_init = 0.2
    /// ([`Stage::restart_sigma`]); absent (default), a phase continues the last phase's
    /// whole strategy state.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restart_sigma: Option<f64>,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        CurriculumConfig {
            phases: vec![1, 2, 3, 4],
            test_episodes: 100,
            restart_sigma: None,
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
        if let Some(sigma) = self.restart_sigma {
            pgpe::error::check_positive("curriculum.restart_sigma", sigma)?;
        }
        Ok(())
    }

    /// The experiment as trained in phase `phase`: `env.phase` set (all other grasp
    /// fields as in the file) and `name` = `"NAME phase P"`. Errors name `curriculum`
    /// when `cfg`'s environment is not the grasping arm.
    pub fn phase_config(
        &self,
        cfg: &ExperimentConfig<EnvConfig>,
        phase: u8,
    ) -> Result<ExperimentConfig<EnvConfig>> {
        let EnvConfig::Grasp(base) = &cfg.env else {
            return Err(Error::invalid(
                "curriculum",
                format!(
                    "needs env.kind = \"grasp\", got the {} environment",
                    cfg.env.label()
                ),
            ));
        };
        let mut c = cfg.clone();
        c.env = EnvConfig::Grasp(GraspConfig {
            phase,
            ..base.clone()
        });
        c.name = format!("{} phase {phase}", cfg.name);
        c.log = None;
        Ok(c)
    }

    /// Validates the table and `cfg` (which needs `env.kind = "grasp"`) and gives one
    /// stage per phase, in training order. Errors name the field: `curriculum` for
    /// another environment, `curriculum.phases`, `curriculum.test_episodes`, or the
    /// experiment's own.
    pub fn stages(&self, cfg: &ExperimentConfig<EnvConfig>) -> Result<Vec<Stage<EnvConfig>>> {
        self.validate()?;
        self.phase_config(cfg, 1)?;
        cfg.validate()?;
        if let Some(sigma) = self.restart_sigma {
            for arm in &cfg.arms {
                arm.strategy
                    .with_sigma_init(sigma, "curriculum.restart_sigma")?;
            }
        }
        self.phases
            .iter()
            .enumerate()
            .map(|(k, &p)| {
                let c = self.phase_config(cfg, p)?;
                c.validate()?;
                Ok(Stage {
                    name: c.name.clone(),
                    train: c.train_config(),
                    env: c.env,
                    seeds: EpisodeSeeds::Stage(PHASE_SEED_BASE + u64::from(p)),
                    restart_sigma: self.restart_sigma.filter(|_| k > 0),
                })
            })
            .collect()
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
/// `dir`, creating it if needed, each file atomically ([`write_atomic`]). Errors:
/// [`Error::Io`] or [`Error::Plot`] naming the file.
pub fn write_curriculum(dir: &Path, result: &CurriculumResult) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_atomic(&dir.join(SUCCESS_MD), result.success_markdown())?;
    let json = dir.join(SUCCESS_JSON);
    let text = serde_json::to_string_pretty(&result.success_summary())
        .map_err(|e| Error::io(&json, std::io::Error::other(e)))?;
    write_atomic(&json, text + "\n")?;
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

/// Outcome rates of a controller over test episodes ([`grasp_rates`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GraspRates {
    /// Fraction of episodes that end in a [success](crate::rigid::arm::Grasp::success): held and lifted.
    pub success: f64,
    /// Fraction of episodes that end with both fingers on the object
    /// ([`Grasp::holding`](crate::rigid::arm::Grasp::holding)), lifted or not: how often the controller grips at all.
    pub held: f64,
}

/// The outcome rates of `episodes` episodes, reset with seeds `seed`, `seed + 1`, …, of
/// `policy` with parameters `params` (episodes = 0 gives zero rates): the means of the
/// grasping arm's `success` and `held` episode metrics over
/// [`evaluate_fresh`], which plays the episodes.
pub fn grasp_rates(
    config: &GraspConfig,
    policy: &PolicySpec,
    params: &[f64],
    seed: u64,
    episodes: u64,
) -> pgpe::Result<GraspRates> {
    config.validate()?;
    if episodes == 0 {
        return Ok(GraspRates::default());
    }
    let env = EnvConfig::Grasp(config.clone());
    let eval = evaluate_fresh(&env, policy, params, seed, episodes, &|_| ())?;
    // Every grasping episode carries both flags, so the rates are always there.
    Ok(GraspRates {
        success: eval.metric_mean(SUCCESS).unwrap_or(0.0),
        held: eval.metric_mean(HELD).unwrap_or(0.0),
    })
}

/// Writes `out/phaseP/` (the phase as a plain run writes it, with `best_<arm>.json`) and
/// `out/best_phaseP.json` of a phase that finished; `before` holds the phases finished
/// before it (a saved controller counts the episodes of every phase it trained in).
pub fn write_phase(out: &Path, phase: &PhaseResult, before: &CurriculumResult) -> Result<()> {
    let dir = out.join(format!("phase{}", phase.phase));
    write_experiment(&dir, &phase.config, &phase.result, None)?;
    let stages = before.phases.len();
    let episodes =
        |r: &RunResult| before.episodes_played(r.arm, r.history.run, stages) + r.history.episodes;
    save_best_runs(&dir, &phase.config, &phase.result, &episodes)?;
    if let Some(r) = phase.best_run() {
        let path = out.join(format!("best_phase{}.json", phase.phase));
        SavedController::of_run(&phase.config, r, episodes(r)).save(&path)?;
    }
    Ok(())
}

/// The curriculum's observer: after each phase it measures every run's success rates
/// ([`grasp_rates`]) into a [`CurriculumResult`] and, with an output folder, writes the
/// phase and the curriculum so far at once.
pub struct Report {
    curriculum: CurriculumConfig,
    configs: Vec<ExperimentConfig<EnvConfig>>,
    out: Option<PathBuf>,
    state: Mutex<(CurriculumResult, Instant)>,
}

impl Report {
    /// An empty report of `cfg` under `curriculum`, writing into `out` if given.
    pub fn new(
        cfg: &ExperimentConfig<EnvConfig>,
        curriculum: &CurriculumConfig,
        out: Option<&Path>,
    ) -> Result<Self> {
        let configs = curriculum
            .phases
            .iter()
            .map(|&p| curriculum.phase_config(cfg, p))
            .collect::<Result<_>>()?;
        Ok(Report {
            curriculum: curriculum.clone(),
            configs,
            out: out.map(Path::to_path_buf),
            state: Mutex::new((CurriculumResult::new(cfg, curriculum), Instant::now())),
        })
    }

    /// The phases measured so far.
    pub fn into_result(self) -> CurriculumResult {
        self.state.into_inner().unwrap_or_else(|e| e.into_inner()).0
    }

    /// Every run's success and held rates of phase `config`, per arm in run order.
    fn rates(
        &self,
        config: &ExperimentConfig<EnvConfig>,
        result: &ExperimentResult,
    ) -> Result<[Vec<Vec<f64>>; 2]> {
        let EnvConfig::Grasp(grasp) = &config.env else {
            return Err(Error::invalid("curriculum", "needs env.kind = \"grasp\""));
        };
        let test = self.curriculum.test_episodes;
        let rates: Vec<GraspRates> = result
            .runs
            .par_iter()
            .map(|r| {
                grasp_rates(
                    grasp,
                    &config.policy,
                    &r.history.final_center,
                    TEST_SEED,
                    test,
                )
            })
            .collect::<Result<_>>()?;
        let mut success = vec![Vec::new(); config.arms.len()];
        let mut held = vec![Vec::new(); config.arms.len()];
        for (r, rate) in result.runs.iter().zip(rates) {
            success[r.arm].push(rate.success);
            held[r.arm].push(rate.held);
        }
        Ok([success, held])
    }
}

impl Observer for Report {
    fn on_stage(&self, done: &StageDone<'_>) -> Result<()> {
        let config = &self.configs[done.stage];
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let (result, start) = &mut *state;
        if let Some(error) = done.error {
            // the failed phase as far as it got, and the phases before it
            if let Some(out) = &self.out {
                let dir = out.join(format!("phase{}", self.curriculum.phases[done.stage]));
                write_experiment(&dir, config, done.result, Some(error))?;
                write_curriculum(out, result)?;
            }
            return Ok(());
        }
        let [success, held] = self.rates(config, done.result)?;
        let phase = PhaseResult {
            phase: self.curriculum.phases[done.stage],
            config: config.clone(),
            result: done.result.clone(),
            success,
            held,
            wall_s: start.elapsed().as_secs_f64(),
        };
        if let Some(out) = &self.out {
            write_phase(out, &phase, result)?;
        }
        result.phases.push(phase);
        if let Some(out) = &self.out {
            write_curriculum(out, result)?;
        }
        // the next phase's time: its training and its rates, not this phase's files
        *start = Instant::now();
        Ok(())
    }
}

/// A curriculum stopped by an error: the phases that finished, measured, and the error.
#[derive(Debug)]
pub struct CurriculumFailure {
    /// What stopped it (the first error of the phase in (arm, run) order).
    pub error: Error,
    /// The phase that failed, as an index into the curriculum's phases; `None` when the
    /// curriculum stopped before its first phase began (a bad phase, a locked folder).
    pub stage: Option<usize>,
    /// The phases that finished before it.
    pub result: CurriculumResult,
}

impl CurriculumFailure {
    /// The `env.phase` that failed (1–4), if a phase had begun.
    pub fn phase(&self) -> Option<u8> {
        self.stage.map(|k| self.result.curriculum.phases[k])
    }
}

/// Runs every phase of `curriculum` on `cfg` on the current rayon pool (see the
/// [module docs](self)), writing each phase into `out` as it finishes if given (and the
/// experiment's per-generation `log`, inside `out` when relative), holding `out/.lock`
/// meanwhile (a second writer of the folder fails, naming `.lock`); `observer` sees every
/// generation, run and phase as well. A failed run stops the curriculum after its phase,
/// with the phases finished before it.
///
/// With `out`, every run keeps checkpoints in `out/checkpoints/` (as `cfg.checkpoint_every`
/// says, and at the start of each phase), removed when the curriculum finishes;
/// [`Start::Resume`] goes on from them, inside the phase each run had reached, to the results of an
/// uninterrupted curriculum (the phases finished before are measured and written again,
/// to the same files but their wall times); [`Start::Fresh`] refuses a folder that holds
/// checkpoints, [`Start::Replace`] removes them.
pub fn run_curriculum(
    cfg: &ExperimentConfig<EnvConfig>,
    curriculum: &CurriculumConfig,
    out: Option<&Path>,
    start: Start,
    observer: &dyn Observer,
) -> std::result::Result<CurriculumResult, Box<CurriculumFailure>> {
    let fail = |error, result| {
        Box::new(CurriculumFailure {
            error,
            stage: None,
            result,
        })
    };
    let stages = curriculum
        .stages(cfg)
        .map_err(|e| fail(e, CurriculumResult::new(cfg, curriculum)))?;
    // one writer per folder: held until the curriculum returns
    let _lock = out
        .map(pgpe::output::lock_folder)
        .transpose()
        .map_err(|e| fail(e, CurriculumResult::new(cfg, curriculum)))?;
    let report = Report::new(cfg, curriculum, out)
        .map_err(|e| fail(e, CurriculumResult::new(cfg, curriculum)))?;
    // the first phase's time starts here, after the checks
    let log_file = match out {
        Some(out) => log_path(out, cfg),
        None => cfg.log.clone(),
    };
    let log = log_file
        .map(|path| JsonLog::create(&path, cfg.labels()))
        .transpose()
        .map_err(|e| fail(e, CurriculumResult::new(cfg, curriculum)))?;
    let (checkpoints, saved) = match out {
        Some(out) => {
            let every = cfg.checkpoint_every.unwrap_or_default();
            let identity = identity(cfg, curriculum);
            let opened = match start {
                Start::Resume => CheckpointDir::open(out, every, &identity),
                Start::Fresh => {
                    CheckpointDir::create_new(out, every, &identity).map(|d| (d, Vec::new()))
                }
                Start::Replace => {
                    CheckpointDir::create(out, every, &identity).map(|d| (d, Vec::new()))
                }
            };
            let (dir, saved) =
                opened.map_err(|e| fail(e, CurriculumResult::new(cfg, curriculum)))?;
            (Some(dir), saved)
        }
        None => (None, Vec::new()),
    };
    let resume = Resume {
        finished: Vec::new(),
        checkpoints: saved,
    };
    let watch = (&report, (&checkpoints, observer));
    let outcome = match &log {
        Some(log) => run_stages(cfg, &stages, resume, &(log, &watch)),
        None => run_stages(cfg, &stages, resume, &watch),
    };
    let result = report.into_result();
    let logged = log.map(JsonLog::finish).transpose();
    match outcome {
        Ok(_) => match logged.and_then(|_| checkpoints.map(CheckpointDir::finish).transpose()) {
            Ok(_) => Ok(result),
            Err(e) => Err(fail(e, result)),
        },
        Err(f) => {
            let ExperimentFailure { error, stage, .. } = *f;
            Err(Box::new(CurriculumFailure {
                error,
                stage: Some(stage),
                result,
            }))
        }
    }
}

/// What a curriculum's checkpoints belong to: the experiment (without `log` and
/// `checkpoint_every`, which a resume may change) and the curriculum, as JSON.
fn identity(cfg: &ExperimentConfig<EnvConfig>, curriculum: &CurriculumConfig) -> String {
    let cfg = ExperimentConfig {
        log: None,
        checkpoint_every: None,
        ..cfg.clone()
    };
    serde_json::to_string_pretty(&(cfg, curriculum)).unwrap_or_default() + "\n"
}

/// The episode budget of `cfg` under `curriculum` over all arms, runs and phases (the
/// last generation of a phase may overshoot it by less than one population).
pub fn total_episodes(cfg: &ExperimentConfig<EnvConfig>, curriculum: &CurriculumConfig) -> u64 {
    (cfg.arms.len() * cfg.runs) as u64 * curriculum.phases.len() as u64 * cfg.episodes
}

/// Why an experiment's TOML text could not be read: the parser's error, and the table it
/// arose in when that was `[curriculum]` (its span points into the whole text).
#[derive(Debug)]
pub struct TomlError {
    /// The parser's error.
    pub error: toml::de::Error,
    /// `Some("curriculum")` when the error is inside the `[curriculum]` table.
    pub table: Option<&'static str>,
}

/// The experiment in the TOML `text` (not yet validated) and its `[curriculum]` table, if
/// any, taken out first because the experiment itself rejects unknown keys. The one reader
/// of experiment files: `pgpe run` and Python's `run_experiment` both call it.
pub fn parse_experiment_toml(
    text: &str,
) -> std::result::Result<(ExperimentConfig<EnvConfig>, Option<CurriculumConfig>), TomlError> {
    use toml::de::{DeTable, Deserializer, ValueDeserializer};
    let whole = |error| TomlError { error, table: None };
    let mut root = DeTable::parse(text).map_err(whole)?;
    let curriculum = root
        .get_mut()
        .remove("curriculum")
        .map(|value| CurriculumConfig::deserialize(ValueDeserializer::from(value)))
        .transpose()
        .map_err(|error| TomlError {
            error,
            table: Some("curriculum"),
        })?;
    let cfg = ExperimentConfig::deserialize(Deserializer::from(root)).map_err(whole)?;
    Ok((cfg, curriculum))
}

#[cfg(test)]
mod tests {
    use super::*;
    use pgpe::eval::SequentialEvaluator;
    use pgpe::observe::Progress;
    use pgpe::train::{RunHistory, train};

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
            restart_sigma: None,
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
            restart_sigma: None,
        };
        for (c, name) in [
            (bad(vec![], 100), "curriculum.phases"),
            (bad(vec![0], 100), "curriculum.phases"),
            (bad(vec![5], 100), "curriculum.phases"),
            (bad(vec![2, 2], 100), "curriculum.phases"),
            (bad(vec![1], 0), "curriculum.test_episodes"),
        ] {
            assert_eq!(field(c.validate().unwrap_err()), name, "{c:?}");
            assert_eq!(field(c.stages(&grasp()).unwrap_err()), name);
        }
        bad(vec![4, 1], 1).validate().unwrap();
        let restart = |s| CurriculumConfig {
            restart_sigma: Some(s),
            ..two_phases()
        };
        assert_eq!(
            field(restart(0.0).validate().unwrap_err()),
            "curriculum.restart_sigma"
        );
        let mut spsa = grasp();
        spsa.arms[0].strategy = toml::from_str("kind = \"spsa\"").unwrap();
        assert_eq!(
            field(restart(0.2).stages(&spsa).unwrap_err()),
            "curriculum.restart_sigma"
        );
        let cartpole = tiny("{ kind = \"cartpole\" }");
        assert_eq!(
            field(two_phases().stages(&cartpole).unwrap_err()),
            "curriculum"
        );
        let mut zero_runs = grasp();
        zero_runs.runs = 0;
        assert_eq!(field(two_phases().stages(&zero_runs).unwrap_err()), "runs");
        let failure =
            run_curriculum(&cartpole, &two_phases(), None, Start::Fresh, &()).unwrap_err();
        assert_eq!(field(failure.error), "curriculum");
    }

    /// The phases without the runner: one learner per run, one `train` per phase.
    fn by_hand(cfg: &ExperimentConfig<EnvConfig>, c: &CurriculumConfig) -> Vec<Vec<RunHistory>> {
        (0..cfg.runs)
            .map(|run| {
                let mut learner = cfg.learner(0, run).unwrap();
                c.phases
                    .iter()
                    .enumerate()
                    .map(|(k, &p)| {
                        let pc = c.phase_config(cfg, p).unwrap();
                        if let Some(sigma) = c.restart_sigma.filter(|_| k > 0) {
                            let fresh = cfg.arms[0].strategy.with_sigma_init(sigma, "s").unwrap();
                            let env = pc.env.make().unwrap();
                            let info = pgpe::strategy::TaskInfo::of(env.as_ref());
                            let center = learner.strategy.center().to_vec();
                            learner.strategy = fresh.build(&center, &info).unwrap();
                        }
                        let mut evaluator = SequentialEvaluator::new(&pc.env, &pc.policy).unwrap();
                        learner.stage = k;
                        learner.seeds = EpisodeSeeds::Stage(1000 + u64::from(p));
                        train(&mut learner, &mut evaluator, &pc.train_config(), &()).unwrap()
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
            let progress = Progress::new(|_| ());
            let r = pool
                .install(|| run_curriculum(&cfg, &c, None, Start::Fresh, &progress))
                .unwrap();
            (r, progress.episodes())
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
    fn a_restarted_phase_plays_a_fresh_strategy_from_the_last_centre() {
        let cfg = grasp();
        let c = CurriculumConfig {
            restart_sigma: Some(0.2),
            ..two_phases()
        };
        let stages = c.stages(&cfg).unwrap();
        assert_eq!(
            stages.iter().map(|s| s.restart_sigma).collect::<Vec<_>>(),
            [None, Some(0.2)]
        );
        let r = run_curriculum(&cfg, &c, None, Start::Fresh, &()).unwrap();
        let hand = by_hand(&cfg, &c);
        for (k, phase) in r.phases.iter().enumerate() {
            for (run, h) in phase.result.runs.iter().enumerate() {
                assert_eq!(h.history, hand[run][k]);
            }
        }
        let plain = run_curriculum(&cfg, &two_phases(), None, Start::Fresh, &()).unwrap();
        assert_eq!(plain.phases[0].result, r.phases[0].result);
        assert_ne!(plain.phases[1].result, r.phases[1].result);
    }

    #[test]
    fn combined_curves_table_and_files() {
        let cfg = grasp();
        let result = run_curriculum(&cfg, &two_phases(), None, Start::Fresh, &()).unwrap();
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
        let written =
            run_curriculum(&cfg, &two_phases(), Some(dir.path()), Start::Fresh, &()).unwrap();
        assert_eq!(written.phases.len(), 2);
        for f in [SUCCESS_MD, SUCCESS_JSON, CURVES_CSV, CURVES_SVG, CURVES_PNG] {
            assert!(dir.path().join(f).is_file(), "{f}");
        }
        for f in [
            "best_phase1.json",
            "best_phase2.json",
            "phase1/runs.csv",
            "phase2/best_pgpe.json",
        ] {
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

    use std::sync::atomic::Ordering;

    /// Stops run 1 at its n-th checkpoint, as a kill would.
    struct KillAt(usize, std::sync::atomic::AtomicUsize);

    impl Observer for KillAt {
        fn on_checkpoint(&self, c: &pgpe::checkpoint::Checkpoint) -> Result<()> {
            let seen = self
                .1
                .fetch_add(usize::from(c.run.index == 1), Ordering::Relaxed);
            if c.run.index == 1 && seen + 1 == self.0 {
                return Err(Error::invalid("kill", "stopped here"));
            }
            Ok(())
        }
    }

    #[test]
    fn a_killed_curriculum_resumes_inside_its_phase_to_the_same_results() {
        use pgpe::checkpoint::CheckpointEvery;
        let cfg = ExperimentConfig {
            checkpoint_every: Some(CheckpointEvery::Generations(1)),
            ..grasp()
        };
        let c = two_phases();
        let whole = tempfile::tempdir().unwrap();
        let reference = run_curriculum(&cfg, &c, Some(whole.path()), Start::Fresh, &()).unwrap();
        // finished: no checkpoints are left
        assert!(!whole.path().join(pgpe::output::CHECKPOINTS_DIR).exists());
        // run 1 killed in phase 1 (its 2nd checkpoint) and in phase 2 (its 6th: the 4th
        // was phase 1's end, the start of phase 2)
        // (kill point, episodes the resume plays: 2 per generation of 4 per phase):
        // at 2, run 1 plays 2 generations of phase 1, both runs all of phase 2; at 6, run 0
        // plays the generation after its last checkpoint in phase 2, run 1 two
        for (n, episodes) in [(2, 2 * (2 + 4 + 4)), (6, 2 * (1 + 2))] {
            let dir = tempfile::tempdir().unwrap();
            let kill = KillAt(n, 0.into());
            let failed = run_curriculum(&cfg, &c, Some(dir.path()), Start::Fresh, &kill);
            let failed = failed.unwrap_err();
            assert_eq!(failed.stage, Some(usize::from(n > 4)), "kill at {n}");
            // forgetting --resume keeps the checkpoints
            let fresh = run_curriculum(&cfg, &c, Some(dir.path()), Start::Fresh, &());
            assert!(fresh.unwrap_err().error.to_string().contains("checkpoints"));
            let played = Progress::new(|_| {});
            let resumed =
                run_curriculum(&cfg, &c, Some(dir.path()), Start::Resume, &played).unwrap();
            assert_eq!(played.episodes(), episodes, "kill at {n}");
            for (a, b) in resumed.phases.iter().zip(&reference.phases) {
                assert_eq!(
                    (&a.result, &a.success, &a.held),
                    (&b.result, &b.success, &b.held)
                );
            }
            for f in ["phase1/curves.csv", "phase2/runs.csv", "curves.csv"] {
                let read = |d: &Path| std::fs::read(d.join(f)).unwrap();
                assert!(read(dir.path()) == read(whole.path()), "{f} after kill {n}");
            }
        }
    }
}
