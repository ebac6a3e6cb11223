//! Aggregation of runs into learning curves on the episode grid, and the per-update axis.
//!
//! At grid point g an arm's curve is the mean and the sample standard deviation over its
//! runs of each run's value there (of the sampled or of the evaluated curve,
//! [`CurveKind`]). Per update: an arm that plays B episodes per strategy update (its
//! popsize) records point g at the end of its ⌈g / B⌉-th update, so
//! [`Curve::per_update`] puts that point at x = ⌈g / B⌉ (the point 0 of an evaluated
//! curve stays at 0).

use serde::{Deserialize, Serialize};

use crate::history::{CurveKind, RunHistory};

/// One arm's learning curve: at each grid point, the mean and the sample standard
/// deviation (n − 1) over runs of each run's windowed mean return.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// The arm's label.
    pub label: String,
    /// Episode grid.
    pub episodes: Vec<u64>,
    /// Mean over runs.
    pub mean: Vec<f64>,
    /// Sample standard deviation over runs (0 with a single run).
    pub std: Vec<f64>,
    /// Number of runs aggregated.
    pub runs: usize,
}

/// The scalar results of one arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmSummary {
    /// The arm's label.
    pub label: String,
    /// Mean over runs of the final curve value.
    pub final_mean: f64,
    /// Standard deviation over runs of the final curve value.
    pub final_std: f64,
    /// Area under the mean curve, as the average of the mean over the grid points.
    pub auc: f64,
    /// Runs aggregated.
    pub runs: usize,
}

/// Mean and sample standard deviation of `xs` (std 0 for fewer than two values).
pub fn mean_std(xs: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = xs.clone().count();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = xs.clone().sum::<f64>() / n as f64;
    let var = if n > 1 {
        xs.map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    (mean, var.sqrt())
}

impl Curve {
    /// Aggregates the sampled curves of runs that share one grid (an arm's runs). No
    /// runs → an empty curve.
    pub fn from_runs(label: &str, runs: &[&RunHistory]) -> Self {
        Curve::from_runs_of(label, runs, CurveKind::Sampled)
    }

    /// Aggregates curve `kind` of runs that share its grid (an arm's runs). No runs → an
    /// empty curve.
    pub fn from_runs_of(label: &str, runs: &[&RunHistory], kind: CurveKind) -> Self {
        let episodes = runs
            .first()
            .map(|r| r.curve(kind).0.to_vec())
            .unwrap_or_default();
        let (mean, std) = (0..episodes.len())
            .map(|g| mean_std(runs.iter().map(move |r| r.curve(kind).1[g])))
            .unzip();
        Curve {
            label: label.to_string(),
            episodes,
            mean,
            std,
            runs: runs.len(),
        }
    }

    /// Index of the first grid point at or after `episode`.
    pub fn index_at(&self, episode: u64) -> Option<usize> {
        self.episodes.iter().position(|&e| e >= episode)
    }

    /// The curve on the per-update axis of an arm that plays `batch` episodes per
    /// strategy update: each point's x becomes ⌈x / batch⌉, the update that recorded it;
    /// `batch` 0 is taken as 1.
    pub fn per_update(&self, batch: u64) -> Curve {
        let batch = batch.max(1);
        Curve {
            episodes: self.episodes.iter().map(|e| e.div_ceil(batch)).collect(),
            ..self.clone()
        }
    }

    /// The scalar summary (final mean and std, AUC).
    pub fn summary(&self) -> ArmSummary {
        let n = self.mean.len();
        ArmSummary {
            label: self.label.clone(),
            final_mean: self.mean.last().copied().unwrap_or(f64::NAN),
            final_std: self.std.last().copied().unwrap_or(f64::NAN),
            auc: if n == 0 {
                f64::NAN
            } else {
                self.mean.iter().sum::<f64>() / n as f64
            },
            runs: self.runs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hist(values: Vec<f64>) -> RunHistory {
        RunHistory {
            run: 0,
            seed: 0,
            grid: (1..=values.len() as u64).map(|k| 10 * k).collect(),
            values,
            best_return: 0.0,
            episodes: 0,
            final_center: vec![],
            eval_grid: vec![],
            eval_values: vec![],
        }
    }

    #[test]
    fn mean_and_sample_std_by_hand() {
        let a = hist(vec![1.0, 2.0]);
        let b = hist(vec![3.0, 6.0]);
        let c = Curve::from_runs("x", &[&a, &b]);
        assert_eq!(c.episodes, vec![10, 20]);
        assert_eq!(c.mean, vec![2.0, 4.0]);
        // sample std of {1, 3} = √2, of {2, 6} = √8
        assert_eq!(c.std, vec![2f64.sqrt(), 8f64.sqrt()]);
        let s = c.summary();
        assert_eq!((s.final_mean, s.auc, s.runs), (4.0, 3.0, 2));
        assert_eq!(c.index_at(15), Some(1));
    }

    #[test]
    fn the_evaluated_curve_aggregates_like_the_sampled_one() {
        let with_eval = |values: Vec<f64>, evaluated: Vec<f64>| RunHistory {
            eval_grid: vec![0, 10, 20],
            eval_values: evaluated,
            ..hist(values)
        };
        let a = with_eval(vec![1.0, 2.0], vec![0.0, 4.0, 5.0]);
        let b = with_eval(vec![3.0, 6.0], vec![2.0, 4.0, 9.0]);
        let c = Curve::from_runs_of("x", &[&a, &b], CurveKind::Evaluated);
        assert_eq!(c.episodes, vec![0, 10, 20]);
        assert_eq!(c.mean, vec![1.0, 4.0, 7.0]);
        // sample std of {0, 2} = √2, of {4, 4} = 0, of {5, 9} = √8
        assert_eq!(c.std, vec![2f64.sqrt(), 0.0, 8f64.sqrt()]);
        assert_eq!(c.summary().final_mean, 7.0);
        // the sampled curve is unchanged by the evaluated one
        assert_eq!(Curve::from_runs("x", &[&a, &b]).mean, vec![2.0, 4.0]);
    }

    #[test]
    fn per_update_divides_by_the_batch_rounding_up() {
        let c = Curve {
            label: "SyS".into(),
            episodes: vec![0, 10, 20, 25],
            mean: vec![1.0; 4],
            std: vec![0.0; 4],
            runs: 2,
        };
        // two episodes per update (a symmetric pair): point 25 is recorded after update 13
        assert_eq!(c.per_update(2).episodes, vec![0, 5, 10, 13]);
        assert_eq!(c.per_update(1).episodes, c.episodes);
        assert_eq!(c.per_update(0).episodes, c.episodes);
        assert_eq!(c.per_update(4).mean, c.mean);
        assert_eq!(c.per_update(30).episodes, vec![0, 1, 1, 1]);
    }
}
