//! A trained controller in a file: the environment, the controller's structure, its
//! parameters (a run's final centre μ) and where they came from. `pgpe train --save`
//! and each arm's `best_<arm>.json` write it; `pgpe render` and `pgpe eval` read it.
//!
//! The file is pretty-printed JSON with a trailing newline, fields in declaration
//! order; floats are written in their shortest round-trip form, so [`SavedController::load`]
//! gives back the parameters bit for bit.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::env::MakeEnv;
use crate::eval::{Evaluation, evaluate_fresh};
use crate::experiment::{ExperimentConfig, RunResult};
use crate::policy::PolicySpec;
use crate::{Error, Result};

/// A trained controller and the configuration that produced it; `E` is the environment
/// config type, as in [`ExperimentConfig<E>`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedController<E> {
    /// The environment.
    pub env: E,
    /// The controller.
    pub policy: PolicySpec,
    /// The experiment seed of the training run (also the default replay seed).
    pub seed: u64,
    /// The run index within its experiment (0 for a single training run).
    #[serde(default)]
    pub run: usize,
    /// The strategy's final centre μ: the controller's parameters.
    pub center: Vec<f64>,
    /// The run's final mean return (mean of its last episodes), if finite.
    pub final_mean: Option<f64>,
    /// Episodes the run played.
    pub episodes: u64,
}

impl<E: Clone> SavedController<E> {
    /// The controller run `r` of an experiment of `cfg` ended with: its final centre, its
    /// final mean return (`None` when not finite), with `episodes` the episodes it played
    /// to get there (more than `r.history.episodes` when earlier stages trained it too).
    pub fn of_run(cfg: &ExperimentConfig<E>, r: &RunResult, episodes: u64) -> Self {
        let final_mean = r.history.final_value();
        SavedController {
            env: cfg.env.clone(),
            policy: cfg.policy.clone(),
            seed: cfg.seed,
            run: r.history.run,
            center: r.history.final_center.clone(),
            final_mean: final_mean.is_finite().then_some(final_mean),
            episodes,
        }
    }
}

impl<E: MakeEnv> SavedController<E> {
    /// Checks that the environment and controller validate and that `center` has the
    /// controller's parameter count and only finite values; errors name `env.*`,
    /// `policy.*` or `center`.
    pub fn validate(&self) -> Result<()> {
        self.env.validate()?;
        self.policy.validate()?;
        let env = self.env.make()?;
        self.policy.check_center(env.as_ref(), &self.center)
    }

    /// Plays the controller without exploration on `episodes` fresh episodes from seeds
    /// `seed`, `seed + 1`, … ([`evaluate_fresh`], which checks the centre); `progress`
    /// gets the episodes played so far. Errors as [`validate`](Self::validate).
    pub fn evaluate(
        &self,
        seed: u64,
        episodes: u64,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Evaluation> {
        self.env.validate()?;
        self.policy.validate()?;
        evaluate_fresh(
            &self.env,
            &self.policy,
            &self.center,
            seed,
            episodes,
            progress,
        )
    }
}

impl<E: Serialize> SavedController<E> {
    /// The file's text: pretty JSON and a newline.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string_pretty(self)? + "\n")
    }

    /// Writes the controller to `path` (pretty JSON; floats read back bit for bit),
    /// atomically ([`super::write_atomic`]).
    ///
    /// Errors: [`Error::Io`] naming the file.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = self.to_json().map_err(|e| Error::io(path, e.into()))?;
        super::write_atomic(path, text)
    }
}

impl<E: for<'de> Deserialize<'de>> SavedController<E> {
    /// Reads a controller written by [`save`](Self::save). It is not
    /// [validated](Self::validate).
    ///
    /// Errors: [`Error::Io`] naming the file when it cannot be read, [`Error::Parse`]
    /// naming it (with line and column) when it is not a saved controller.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| Error::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::history::RunHistory;
    use crate::testing::Quadratic;

    fn saved() -> SavedController<String> {
        SavedController {
            env: "toy".into(),
            policy: PolicySpec::default(),
            seed: 7,
            run: 3,
            center: vec![0.1, -1.0 / 3.0, 1e-300, 123456789.0],
            final_mean: Some(-0.25),
            episodes: 40,
        }
    }

    #[test]
    fn file_text_is_pretty_json_in_field_order() {
        let text = saved().to_json().unwrap();
        let policy = serde_json::to_string_pretty(&PolicySpec::default())
            .unwrap()
            .replace('\n', "\n  ");
        let expected = format!(
            "{{\n  \"env\": \"toy\",\n  \"policy\": {policy},\n  \"seed\": 7,\n  \"run\": 3,\n  \
             \"center\": [\n    0.1,\n    -0.3333333333333333,\n    1e-300,\n    123456789.0\n  ],\n  \
             \"final_mean\": -0.25,\n  \"episodes\": 40\n}}\n"
        );
        assert_eq!(text, expected);
    }

    #[test]
    fn save_then_load_is_bit_for_bit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.json");
        let s = saved();
        s.save(&path).unwrap();
        let back = SavedController::<String>::load(&path).unwrap();
        assert_eq!(back, s);
        for (a, b) in back.center.iter().zip(&s.center) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn missing_run_defaults_to_zero_and_unknown_fields_fail() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.json");
        let mut v: serde_json::Value = serde_json::from_str(&saved().to_json().unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("run");
        std::fs::write(&path, v.to_string()).unwrap();
        assert_eq!(SavedController::<String>::load(&path).unwrap().run, 0);
        v["extra"] = 1.into();
        std::fs::write(&path, v.to_string()).unwrap();
        let err = SavedController::<String>::load(&path).unwrap_err();
        assert!(matches!(&err, Error::Parse { path: p, .. } if p == &path));
        let message = err.to_string();
        assert!(
            message.contains("c.json") && message.contains("extra"),
            "{message}"
        );
        assert!(!message.contains('\n'), "{message}");
    }

    #[test]
    fn load_and_save_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("missing.json");
        let err = SavedController::<String>::load(&missing).unwrap_err();
        assert!(matches!(&err, Error::Io { path, .. } if path == &missing));
        let into_dir = dir.path().join("no/such/dir/c.json");
        let err = saved().save(&into_dir).unwrap_err();
        assert!(matches!(&err, Error::Io { path, .. } if path == &into_dir));
        assert!(err.to_string().contains("c.json"));
    }

    #[test]
    fn of_run_takes_the_final_centre_and_a_finite_final_mean() {
        let cfg = ExperimentConfig {
            name: "x".into(),
            runs: 2,
            seed: 11,
            episodes: 20,
            record_every: 10,
            window: 5,
            init: Default::default(),
            env: "toy".to_string(),
            policy: PolicySpec::default(),
            arms: vec![],
            log: None,
            checkpoint_every: None,
            eval_every: None,
            eval_episodes: None,
        };
        let mut r = RunResult {
            arm: 0,
            history: RunHistory {
                run: 1,
                seed: 5,
                grid: vec![10, 20],
                values: vec![-2.0, -1.5],
                best_return: -1.0,
                episodes: 20,
                final_center: vec![0.5, 0.25],
                eval_grid: vec![],
                eval_values: vec![],
            },
        };
        let s = SavedController::of_run(&cfg, &r, 60);
        assert_eq!(
            (s.seed, s.run, s.episodes, s.final_mean),
            (11, 1, 60, Some(-1.5))
        );
        assert_eq!(s.center, [0.5, 0.25]);
        r.history.values[1] = f64::NAN;
        assert_eq!(SavedController::of_run(&cfg, &r, 20).final_mean, None);
    }

    #[test]
    fn validate_checks_the_parameter_count_and_finiteness() {
        let mut s = SavedController {
            env: Quadratic::new(vec![0.0, 0.0]),
            policy: PolicySpec::default(),
            seed: 0,
            run: 0,
            center: vec![0.0, 1.0],
            final_mean: None,
            episodes: 0,
        };
        s.validate().unwrap();
        s.center.push(2.0);
        let err = s.validate().unwrap_err();
        assert!(matches!(&err, Error::InvalidConfig { field, .. } if field == "center"));
        s.center = vec![0.0, f64::INFINITY];
        assert!(s.validate().is_err());
    }
}
