//! The results of an experiment: finished runs and the curves aggregated from them.

use serde::{Deserialize, Serialize};

use super::Curve;
use crate::history::RunHistory;

/// One finished (arm, run).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Arm index.
    pub arm: usize,
    /// The run's history.
    pub history: RunHistory,
}

/// Everything an experiment produced.
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentResult {
    /// Arm labels, in config order.
    pub labels: Vec<String>,
    /// Finished runs, ordered by (arm, run).
    pub runs: Vec<RunResult>,
    /// One curve per arm (over the finished runs).
    pub curves: Vec<Curve>,
}

impl ExperimentResult {
    /// Aggregates finished runs (ordered by (arm, run)) into one curve per arm of
    /// `labels`, as [`run_experiment`](super::run_experiment) does; an arm without runs gets an empty curve.
    pub fn from_runs(labels: Vec<String>, runs: Vec<RunResult>) -> Self {
        let curves = labels
            .iter()
            .enumerate()
            .map(|(i, label)| {
                let histories: Vec<&RunHistory> = runs
                    .iter()
                    .filter(|r| r.arm == i)
                    .map(|r| &r.history)
                    .collect();
                Curve::from_runs(label, &histories)
            })
            .collect();
        ExperimentResult {
            labels,
            runs,
            curves,
        }
    }
}
