//! # A run's outcome: its learning curve and where it ended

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
}

impl RunHistory {
    /// The last curve value (the run's final mean).
    pub fn final_value(&self) -> f64 {
        self.values.last().copied().unwrap_or(f64::NAN)
    }
}
