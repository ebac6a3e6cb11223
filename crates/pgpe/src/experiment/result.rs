//! The results of an experiment: finished runs and the curves aggregated from them.

use serde::{Deserialize, Serialize};

use super::Curve;
use crate::history::{CurveKind, RunHistory};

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
    /// One evaluated curve per arm (the centre on held-out starts, `eval_every`), over the
    /// finished runs; empty when no run evaluated.
    pub evaluated: Vec<Curve>,
}

impl ExperimentResult {
    /// Aggregates finished runs (ordered by (arm, run)) into one curve per arm of
    /// `labels`, as [`run_experiment`](super::run_experiment) does; an arm without runs gets an empty curve.
    /// The evaluated curves likewise, when some run has one.
    pub fn from_runs(labels: Vec<String>, runs: Vec<RunResult>) -> Self {
        let curves_of = |kind| {
            labels
                .iter()
                .enumerate()
                .map(|(i, label)| {
                    let histories: Vec<&RunHistory> = runs
                        .iter()
                        .filter(|r| r.arm == i)
                        .map(|r| &r.history)
                        .collect();
                    Curve::from_runs_of(label, &histories, kind)
                })
                .collect::<Vec<Curve>>()
        };
        let curves = curves_of(CurveKind::Sampled);
        let evaluated = match runs.iter().any(|r| !r.history.eval_grid.is_empty()) {
            true => curves_of(CurveKind::Evaluated),
            false => Vec::new(),
        };
        ExperimentResult {
            labels,
            runs,
            curves,
            evaluated,
        }
    }

    /// The arms' curves of `kind` (for [`CurveKind::Evaluated`] empty when no run
    /// evaluated).
    pub fn curves_of(&self, kind: CurveKind) -> &[Curve] {
        match kind {
            CurveKind::Sampled => &self.curves,
            CurveKind::Evaluated => &self.evaluated,
        }
    }
}
