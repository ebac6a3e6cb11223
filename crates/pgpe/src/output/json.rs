//! `summary.json`: the experiment's name, resolved config, seeds, per-arm results, the
//! first arm against each other run by run (Wilcoxon signed-rank) and the error that
//! stopped it, if any. Non-finite numbers are written as `null`. With evaluated curves
//! (`eval_every`) each arm has an `evaluated` entry and `paired_evaluated` pairs the
//! evaluated values; without them neither key is written.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::write_atomic;
use crate::experiment::{Curve, CurveKind, ExperimentConfig, ExperimentResult, Paired};
use crate::rng::{Stream, derive_seed};
use crate::{Error, Result};

/// `x`, or `None` (JSON `null`) when it is NaN or infinite.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// One arm's entry of `summary.json`; non-finite numbers are `None` (`null`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryArm {
    /// The arm's label.
    pub label: String,
    /// Mean over runs of the final curve value.
    pub final_mean: Option<f64>,
    /// Standard deviation over runs of the final curve value.
    pub final_std: Option<f64>,
    /// Average of the mean curve over the grid points.
    pub auc: Option<f64>,
    /// Runs aggregated.
    pub runs: usize,
    /// The best single return over the arm's finished runs (`None` without any).
    pub best_return: Option<f64>,
    /// The arm's evaluated curve (`eval_every`): final mean and std, AUC; absent without.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluated: Option<SummaryCurve>,
}

/// The scalars of one evaluated curve in `summary.json`; non-finite numbers are `None`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryCurve {
    /// Mean over runs of the final value.
    pub final_mean: Option<f64>,
    /// Standard deviation over runs of the final value.
    pub final_std: Option<f64>,
    /// Average of the mean curve over its points.
    pub auc: Option<f64>,
}

impl SummaryCurve {
    /// The scalars of `curve`.
    fn of(curve: &Curve) -> Self {
        let s = curve.summary();
        SummaryCurve {
            final_mean: finite(s.final_mean),
            final_std: finite(s.final_std),
            auc: finite(s.auc),
        }
    }
}

/// The contents of `summary.json`, serialised in this field order.
#[derive(Clone, Debug, Serialize)]
pub struct Summary<'a, E> {
    /// The experiment's name.
    pub name: &'a str,
    /// The resolved config (defaults filled in).
    pub config: &'a ExperimentConfig<E>,
    /// The experiment seed.
    pub seed: u64,
    /// The seed of each run r = 0..runs, `derive_seed(seed, Run, r)`.
    pub run_seeds: Vec<u64>,
    /// One entry per arm, in config order.
    pub arms: Vec<SummaryArm>,
    /// The first arm against each other arm, run by run ([`ExperimentResult::paired`]).
    pub paired: Vec<Paired>,
    /// The same on the evaluated curves' last values (absent without evaluated curves).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub paired_evaluated: Vec<Paired>,
    /// The message of the error that stopped the experiment, if any.
    pub error: Option<String>,
}

impl<'a, E> Summary<'a, E> {
    /// The summary of `result`, an experiment of `cfg` stopped by `failure` if any.
    pub fn new(
        cfg: &'a ExperimentConfig<E>,
        result: &ExperimentResult,
        failure: Option<&Error>,
    ) -> Self {
        let arms = result
            .curves
            .iter()
            .enumerate()
            .map(|(i, curve)| {
                let s = curve.summary();
                let best = result
                    .runs
                    .iter()
                    .filter(|r| r.arm == i)
                    .map(|r| r.history.best_return)
                    .filter(|x| !x.is_nan())
                    .reduce(f64::max);
                SummaryArm {
                    label: s.label,
                    final_mean: finite(s.final_mean),
                    final_std: finite(s.final_std),
                    auc: finite(s.auc),
                    runs: s.runs,
                    best_return: best.and_then(finite),
                    evaluated: result.evaluated.get(i).map(SummaryCurve::of),
                }
            })
            .collect();
        Summary {
            name: &cfg.name,
            config: cfg,
            seed: cfg.seed,
            run_seeds: (0..cfg.runs)
                .map(|r| derive_seed(cfg.seed, Stream::Run, r as u64))
                .collect(),
            arms,
            paired: result.paired(),
            paired_evaluated: match result.evaluated.is_empty() {
                true => Vec::new(),
                false => result.paired_on(CurveKind::Evaluated, 0, None),
            },
            error: failure.map(|e| e.to_string()),
        }
    }
}

/// Writes the [`Summary`] of `result` to `path` as pretty-printed JSON; non-finite
/// numbers (in the results or the config) become `null`. Errors are [`Error::Io`]
/// naming the file (a config that cannot be serialised counts as a failed write).
pub fn write_summary_json<E: Serialize>(
    path: &Path,
    cfg: &ExperimentConfig<E>,
    result: &ExperimentResult,
    failure: Option<&Error>,
) -> Result<()> {
    let summary = Summary::new(cfg, result, failure);
    let mut text = serde_json::to_string_pretty(&summary).map_err(|e| Error::io(path, e.into()))?;
    text.push('\n');
    write_atomic(path, text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::tests::sample;
    use serde_json::{Value, json};

    /// The keys of `summary.json`, in order.
    const KEYS: [&str; 7] = [
        "name",
        "config",
        "seed",
        "run_seeds",
        "arms",
        "paired",
        "error",
    ];

    fn read(path: &Path) -> Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    }

    #[test]
    fn contents() {
        let (cfg, result) = sample();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        write_summary_json(&path, &cfg, &result, None).unwrap();
        let v = read(&path);
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        for k in KEYS {
            assert!(keys.contains(&k), "missing {k} in {keys:?}");
        }
        assert_eq!(v["name"], "sample");
        assert_eq!(v["seed"], 7);
        assert_eq!(v["error"], Value::Null);
        assert_eq!(v["config"], serde_json::to_value(&cfg).unwrap());
        assert_eq!(v["config"]["env"], "toy");
        assert_eq!(v["config"]["runs"], 2);
        let seeds: Vec<u64> = (0..2).map(|r| derive_seed(7, Stream::Run, r)).collect();
        assert_eq!(v["run_seeds"], json!(seeds));
        let arms = v["arms"].as_array().unwrap();
        assert_eq!(arms.len(), 2);
        for (i, (arm, curve)) in arms.iter().zip(&result.curves).enumerate() {
            let s = curve.summary();
            assert_eq!(arm["label"], s.label.as_str());
            assert_eq!(arm["final_mean"].as_f64().unwrap(), s.final_mean);
            assert_eq!(arm["final_std"].as_f64().unwrap(), s.final_std);
            assert_eq!(arm["auc"].as_f64().unwrap(), s.auc);
            assert_eq!(arm["runs"], 2);
            // best_return of run k of arm i is −0.5 + 2i + k; the best run is k = 1.
            assert_eq!(arm["best_return"].as_f64().unwrap(), 0.5 + 2.0 * i as f64);
        }
        // both runs of "a" end 2 below those of "b" (final value −1/3 + 2·arm + run)
        let paired = v["paired"].as_array().unwrap();
        assert_eq!(paired.len(), 1);
        assert_eq!(paired[0]["label"], "a");
        assert_eq!(paired[0]["against"], result.labels[1].as_str());
        assert_eq!(
            (paired[0]["pairs"].as_u64(), paired[0]["behind"].as_u64()),
            (Some(2), Some(2))
        );
        assert!((paired[0]["mean_difference"].as_f64().unwrap() + 2.0).abs() < 1e-12);
        // two tied negative differences: P(W⁺ ≤ 0) = 1/4, two-sided 1/2
        assert_eq!(paired[0]["p_value"].as_f64(), Some(0.5));
    }

    #[test]
    fn non_finite_becomes_null_and_error_is_recorded() {
        let (cfg, mut result) = sample();
        result.curves[0].mean = vec![f64::NAN; 3];
        result.curves[0].std = vec![f64::INFINITY; 3];
        for r in result.runs.iter_mut().filter(|r| r.arm == 1) {
            r.history.best_return = f64::NAN;
        }
        result
            .curves
            .push(crate::experiment::Curve::from_runs("empty", &[]));
        let failure = Error::Arm {
            label: "b".into(),
            source: Box::new(Error::NonFinite {
                run: 1,
                episode: 12,
                value: f64::NAN,
            }),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        write_summary_json(&path, &cfg, &result, Some(&failure)).unwrap();
        let v = read(&path);
        let arms = v["arms"].as_array().unwrap();
        assert_eq!(arms[0]["final_mean"], Value::Null);
        assert_eq!(arms[0]["final_std"], Value::Null);
        assert_eq!(arms[0]["auc"], Value::Null);
        assert!(arms[0]["best_return"].is_f64());
        assert_eq!(arms[1]["best_return"], Value::Null);
        assert_eq!(arms[2]["label"], "empty");
        assert_eq!(arms[2]["runs"], 0);
        assert_eq!(arms[2]["final_mean"], Value::Null);
        assert_eq!(arms[2]["best_return"], Value::Null);
        assert_eq!(v["error"], failure.to_string());
        assert!(v["error"].as_str().unwrap().contains("episode 12"));
    }

    #[test]
    fn keys_in_order_and_nan_in_config() {
        let (cfg, result) = sample();
        let cfg = ExperimentConfig {
            name: cfg.name,
            runs: cfg.runs,
            seed: cfg.seed,
            episodes: cfg.episodes,
            record_every: cfg.record_every,
            window: cfg.window,
            init: cfg.init,
            env: [f64::NAN, 1.5, f64::NEG_INFINITY],
            policy: cfg.policy,
            arms: cfg.arms,
            log: None,
            checkpoint_every: None,
            eval_every: None,
            eval_episodes: None,
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        write_summary_json(&path, &cfg, &result, None).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let at = |key: &str| text.find(&format!("\n  \"{key}\": ")).unwrap();
        let order = KEYS.map(at);
        assert!(order.is_sorted(), "keys out of order: {order:?}");
        assert_eq!(read(&path)["config"]["env"], json!([null, 1.5, null]));
    }

    #[test]
    fn unwritable_file_names_the_path() {
        let (cfg, result) = sample();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no-such-dir").join("summary.json");
        match write_summary_json(&path, &cfg, &result, None).unwrap_err() {
            Error::Io { path: p, .. } => assert_eq!(p, path),
            other => panic!("expected Error::Io, got {other:?}"),
        }
    }

    #[test]
    fn evaluated_curves_add_their_entries_only_when_present() {
        let (cfg, result) = sample();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        write_summary_json(&path, &cfg, &result, None).unwrap();
        let plain = std::fs::read_to_string(&path).unwrap();
        assert!(!plain.contains("evaluated"), "{plain}");
        // each run evaluated at 0 and 30: arm a's runs end at 1 and 2, arm b's at 0 and 0
        let mut runs = result.runs.clone();
        for (r, last) in runs.iter_mut().zip([1.0, 2.0, 0.0, 0.0]) {
            r.history.eval_grid = vec![0, 30];
            r.history.eval_values = vec![f64::NAN, last];
        }
        let result = ExperimentResult::from_runs(result.labels.clone(), runs);
        write_summary_json(&path, &cfg, &result, None).unwrap();
        let v = read(&path);
        let arm = &v["arms"][0]["evaluated"];
        assert_eq!(arm["final_mean"].as_f64(), Some(1.5));
        assert_eq!(arm["final_std"].as_f64(), Some(0.5f64.sqrt()));
        assert_eq!(arm["auc"], Value::Null, "the NaN first point");
        let paired = &v["paired_evaluated"][0];
        assert_eq!(
            (paired["pairs"].as_u64(), paired["ahead"].as_u64()),
            (Some(2), Some(2))
        );
        assert_eq!(paired["mean_difference"].as_f64(), Some(1.5));
    }
}
