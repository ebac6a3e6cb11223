//! # A run's outcome: its learning curves and where it ended
//!
//! Two curves: the sampled one (at each point the mean return of the last `window`
//! episodes the run explored with) and, when the run evaluates its centre
//! (`eval_every`, [`crate::run::EvalSchedule`]), the evaluated one (at each point the
//! mean return of the centre, without exploration, on the run's held-out starts).
//! [`CurveKind`] chooses one of them wherever both can be read.

use serde::{Deserialize, Serialize};

/// The outcome of one run. It serialises losslessly: with serde_json a history reads back
/// bit for bit, non-finite values included (written as `"NaN"`, `"inf"`, `"-inf"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunHistory {
    /// Run index.
    pub run: usize,
    /// The seed this history's episodes derive from: the run's, or in a staged
    /// experiment its stage's (`derive_seed(run seed, Episode, k)`).
    pub seed: u64,
    /// Episode grid of the curve.
    pub grid: Vec<u64>,
    /// Mean return of the last `window` episodes at each grid point.
    #[serde(with = "crate::serde_float::vec")]
    pub values: Vec<f64>,
    /// The best single return of the run.
    #[serde(with = "crate::serde_float")]
    pub best_return: f64,
    /// Episodes actually played (≥ the budget when the last generation overshoots it).
    pub episodes: u64,
    /// The strategy's centre at the end.
    #[serde(with = "crate::serde_float::vec")]
    pub final_center: Vec<f64>,
    /// Episode grid of the evaluated curve (empty without evaluation; not written then).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub eval_grid: Vec<u64>,
    /// Mean return of the centre on the held-out starts at each point of `eval_grid`.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        with = "crate::serde_float::vec"
    )]
    pub eval_values: Vec<f64>,
}

/// Which of a run's curves: sampled (the returns it explored with) or evaluated (its
/// centre on held-out starts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum CurveKind {
    /// Mean of the last `window` explored returns (the paper's curves).
    #[default]
    Sampled,
    /// The centre without exploration on the held-out starts (`eval_every`).
    Evaluated,
}

impl CurveKind {
    /// `"sampled"` or `"evaluated"`, as in the CSV files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CurveKind::Sampled => "sampled",
            CurveKind::Evaluated => "evaluated",
        }
    }

    /// The kind named `name` ([`CurveKind::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        [CurveKind::Sampled, CurveKind::Evaluated]
            .into_iter()
            .find(|k| k.name() == name)
    }
}

impl RunHistory {
    /// The last curve value (the run's final mean).
    pub fn final_value(&self) -> f64 {
        self.values.last().copied().unwrap_or(f64::NAN)
    }

    /// The grid and values of curve `kind` (both empty for an evaluated curve of a run
    /// that did not evaluate).
    pub fn curve(&self, kind: CurveKind) -> (&[u64], &[f64]) {
        match kind {
            CurveKind::Sampled => (&self.grid, &self.values),
            CurveKind::Evaluated => (&self.eval_grid, &self.eval_values),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_history_without_evaluation_keeps_its_old_form() {
        let h = RunHistory {
            run: 1,
            seed: 2,
            grid: vec![10],
            values: vec![-1.5],
            best_return: 0.5,
            episodes: 10,
            final_center: vec![0.25],
            eval_grid: Vec::new(),
            eval_values: Vec::new(),
        };
        let text = serde_json::to_string(&h).unwrap();
        assert_eq!(
            text,
            r#"{"run":1,"seed":2,"grid":[10],"values":[-1.5],"best_return":0.5,"episodes":10,"final_center":[0.25]}"#
        );
        assert_eq!(serde_json::from_str::<RunHistory>(&text).unwrap(), h);
        let evaluated = RunHistory {
            eval_grid: vec![0, 10],
            eval_values: vec![f64::NAN, -2.0],
            ..h
        };
        let text = serde_json::to_string(&evaluated).unwrap();
        assert!(
            text.ends_with(r#""eval_grid":[0,10],"eval_values":["NaN",-2.0]}"#),
            "{text}"
        );
        let back: RunHistory = serde_json::from_str(&text).unwrap();
        assert_eq!(back.curve(CurveKind::Evaluated).0, [0, 10]);
        assert!(back.eval_values[0].is_nan() && back.eval_values[1] == -2.0);
        assert_eq!(
            CurveKind::from_name("evaluated"),
            Some(CurveKind::Evaluated)
        );
        assert_eq!(CurveKind::from_name("other"), None);
    }
}
