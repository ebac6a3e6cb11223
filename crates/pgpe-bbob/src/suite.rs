//! # What is run: functions, dimensions, instances, targets, function groups
//!
//! The `bbob` suite has 24 noiseless functions f1 … f24 in dimensions 2, 3, 5, 10, 20, 40,
//! each in instances that shift and rotate the optimum. A run picks a subset
//! ([`Selection`], from `--functions 1-24 --dims 2,3,5 --instances 1-15`).
//!
//! Targets: the 51 precisions Δf = 10^(2 − k/5), k = 0 … 50, from 10² to 10⁻⁸; a target
//! is reached at the first evaluation whose f − f_opt ≤ Δf (COCO's convention).
//!
//! Function groups (Hansen et al. 2009, the bbob function definitions):
//!
//! | group | functions |
//! |---|---|
//! | separable | f1–f5 |
//! | low or moderate conditioning | f6–f9 |
//! | high conditioning, unimodal | f10–f14 |
//! | multimodal, adequate global structure | f15–f19 |
//! | multimodal, weak global structure | f20–f24 |
//!
//! ## References
//! 1. N. Hansen, S. Finck, R. Ros, A. Auger, "Real-parameter black-box optimization
//!    benchmarking 2009: noiseless functions definitions", INRIA RR-6829.
//! 2. N. Hansen, A. Auger, D. Brockhoff, T. Tušar, "Anytime performance assessment in
//!    blackbox optimization benchmarking", IEEE TEVC 26(6), 2022 (runtimes to targets,
//!    ECDFs).

use serde::{Deserialize, Serialize};

use pgpe::{Error, Result};

/// The dimensions of the bbob suite.
pub const DIMENSIONS: [usize; 6] = [2, 3, 5, 10, 20, 40];
/// The number of bbob functions.
pub const FUNCTIONS: usize = 24;
/// COCO's default instances of the current suite: 1–5 and 101–110.
pub const DEFAULT_INSTANCES: &str = "1-5,101-110";
/// The number of targets.
pub const NUM_TARGETS: usize = 51;

/// Target k ∈ 0..51: Δf = 10^(2 − k/5) (10², 10^1.8, …, 10⁻⁸).
pub fn target(k: usize) -> f64 {
    10f64.powf(2.0 - k as f64 / 5.0)
}

/// All 51 targets, easiest first.
pub fn targets() -> Vec<f64> {
    (0..NUM_TARGETS).map(target).collect()
}

/// One of the five function groups.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// f1–f5.
    Separable,
    /// f6–f9.
    Moderate,
    /// f10–f14.
    IllConditioned,
    /// f15–f19.
    MultimodalStructured,
    /// f20–f24.
    MultimodalWeak,
}

impl Group {
    /// The five groups in function order.
    pub const ALL: [Group; 5] = [
        Group::Separable,
        Group::Moderate,
        Group::IllConditioned,
        Group::MultimodalStructured,
        Group::MultimodalWeak,
    ];

    /// The group of function `f` (1 … 24).
    ///
    /// # Panics
    /// If `f` is not in 1 … 24.
    pub fn of(f: usize) -> Group {
        match f {
            1..=5 => Group::Separable,
            6..=9 => Group::Moderate,
            10..=14 => Group::IllConditioned,
            15..=19 => Group::MultimodalStructured,
            20..=24 => Group::MultimodalWeak,
            _ => panic!("bbob has functions 1 … 24, not {f}"),
        }
    }

    /// A short name for files (`separable`).
    pub fn slug(self) -> &'static str {
        match self {
            Group::Separable => "separable",
            Group::Moderate => "moderate",
            Group::IllConditioned => "ill_conditioned",
            Group::MultimodalStructured => "multimodal",
            Group::MultimodalWeak => "weak_structure",
        }
    }

    /// A title for pictures and tables.
    pub fn title(self) -> &'static str {
        match self {
            Group::Separable => "separable (f1-f5)",
            Group::Moderate => "low/moderate conditioning (f6-f9)",
            Group::IllConditioned => "high conditioning (f10-f14)",
            Group::MultimodalStructured => "multimodal, global structure (f15-f19)",
            Group::MultimodalWeak => "multimodal, weak structure (f20-f24)",
        }
    }
}

/// Parses a list of positive integers with ranges, `"1-5,101-110"` or `"2,3,5"`, in the
/// order given, without repeats. `flag` names the flag in errors.
pub fn parse_list(flag: &str, text: &str) -> Result<Vec<usize>> {
    let bad = |why: String| Error::invalid(flag, why);
    let number = |s: &str| {
        s.trim()
            .parse::<usize>()
            .map_err(|_| bad(format!("{s:?} is not a whole number")))
    };
    let mut out = Vec::new();
    for part in text.split(',') {
        let (lo, hi) = match part.split_once('-') {
            Some((a, b)) => (number(a)?, number(b)?),
            None => {
                let n = number(part)?;
                (n, n)
            }
        };
        if lo > hi {
            return Err(bad(format!("range {lo}-{hi} is empty")));
        }
        if hi - lo > 100_000 {
            return Err(bad(format!("range {lo}-{hi} is too long")));
        }
        for n in lo..=hi {
            if out.contains(&n) {
                return Err(bad(format!("{n} is listed twice")));
            }
            out.push(n);
        }
    }
    Ok(out)
}

/// Which problems to run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Selection {
    /// Function numbers, 1 … 24.
    pub functions: Vec<usize>,
    /// Dimensions, each one of [`DIMENSIONS`].
    pub dims: Vec<usize>,
    /// Instance numbers, ≥ 1.
    pub instances: Vec<usize>,
}

impl Selection {
    /// Parses the three flags' texts; errors name the flag (`--functions`).
    pub fn parse(functions: &str, dims: &str, instances: &str) -> Result<Self> {
        let functions = parse_list("--functions", functions)?;
        if let Some(f) = functions.iter().find(|f| !(1..=FUNCTIONS).contains(f)) {
            return Err(Error::invalid(
                "--functions",
                format!("bbob has functions 1-24, not {f}"),
            ));
        }
        let dims = parse_list("--dims", dims)?;
        if let Some(d) = dims.iter().find(|d| !DIMENSIONS.contains(d)) {
            return Err(Error::invalid(
                "--dims",
                format!("bbob has dimensions 2, 3, 5, 10, 20, 40, not {d}"),
            ));
        }
        let instances = parse_list("--instances", instances)?;
        if instances.contains(&0) {
            return Err(Error::invalid("--instances", "instances count from 1"));
        }
        Ok(Selection {
            functions,
            dims,
            instances,
        })
    }

    /// The problems' count.
    pub fn len(&self) -> usize {
        self.functions.len() * self.dims.len() * self.instances.len()
    }

    /// Whether nothing is selected.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A key of one problem that does not depend on what else is selected, for seeding:
/// (f, d, i) ↦ (f · 64 + d) · 2²⁰ + i.
pub fn problem_key(function: usize, dim: usize, instance: usize) -> u64 {
    ((function as u64 * 64 + dim as u64) << 20) + instance as u64
}

/// The first evaluation (1-based) at which each of the 51 targets was reached, from a
/// stream of evaluations: call [`record`](TargetHits::record) with each Δf = f − f_opt in
/// evaluation order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetHits {
    /// Per target (easiest first): the evaluation that reached it, if any.
    pub hits: Vec<Option<u64>>,
    /// Evaluations recorded.
    pub evaluations: u64,
    /// The smallest Δf seen (none before the first evaluation).
    pub best: Option<f64>,
}

impl Default for TargetHits {
    fn default() -> Self {
        TargetHits {
            hits: vec![None; NUM_TARGETS],
            evaluations: 0,
            best: None,
        }
    }
}

impl TargetHits {
    /// Records one evaluation with Δf = `delta`.
    pub fn record(&mut self, delta: f64) {
        self.evaluations += 1;
        if self.best.is_none_or(|b| delta < b) {
            self.best = Some(delta);
            for (k, hit) in self.hits.iter_mut().enumerate() {
                if hit.is_none() && delta <= target(k) {
                    *hit = Some(self.evaluations);
                }
            }
        }
    }

    /// The number of targets reached.
    pub fn reached(&self) -> usize {
        self.hits.iter().filter(|h| h.is_some()).count()
    }

    /// Whether the hardest target 10⁻⁸ was reached.
    pub fn solved(&self) -> bool {
        self.hits[NUM_TARGETS - 1].is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_by_hand() {
        let t = targets();
        assert_eq!(t.len(), 51);
        assert_eq!(t[0], 100.0);
        assert_eq!(t[10], 1.0);
        assert!((t[1] - 63.095_734).abs() < 1e-5); // 10^1.8
        assert!((t[50] - 1e-8).abs() < 1e-22);
        assert!(t.windows(2).all(|w| w[0] > w[1]));
    }

    #[test]
    fn groups() {
        let g: Vec<Group> = [1, 5, 6, 9, 10, 14, 15, 19, 20, 24]
            .into_iter()
            .map(Group::of)
            .collect();
        assert_eq!(
            g,
            [
                Group::Separable,
                Group::Separable,
                Group::Moderate,
                Group::Moderate,
                Group::IllConditioned,
                Group::IllConditioned,
                Group::MultimodalStructured,
                Group::MultimodalStructured,
                Group::MultimodalWeak,
                Group::MultimodalWeak
            ]
        );
    }

    #[test]
    fn lists_and_their_errors() {
        assert_eq!(parse_list("--x", "1-3,7").unwrap(), [1, 2, 3, 7]);
        assert_eq!(parse_list("--x", " 5 ").unwrap(), [5]);
        let field = |r: Result<Vec<usize>>| match r {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(parse_list("--x", "3-1")), "--x");
        assert_eq!(field(parse_list("--x", "a")), "--x");
        assert_eq!(field(parse_list("--x", "1,1")), "--x");
        assert_eq!(field(parse_list("--x", "")), "--x");
        let s = Selection::parse("1-24", "2,3,5,10,20,40", DEFAULT_INSTANCES).unwrap();
        assert_eq!(s.len(), 24 * 6 * 15);
        assert_eq!(s.instances[5], 101);
        let sel_field = |r: Result<Selection>| match r {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(sel_field(Selection::parse("0-3", "2", "1")), "--functions");
        assert_eq!(sel_field(Selection::parse("25", "2", "1")), "--functions");
        assert_eq!(sel_field(Selection::parse("1", "4", "1")), "--dims");
        assert_eq!(sel_field(Selection::parse("1", "2", "0")), "--instances");
    }

    #[test]
    fn hits_by_hand() {
        let mut h = TargetHits::default();
        // Δf: 500 (none), 50 (10², 10^1.8 = 63.1 reached; 10^1.6 = 39.8 not), 200 (no
        // better), 0.9 (down to 10⁰), 0 (all)
        for d in [500.0, 50.0, 200.0, 0.9, 0.0] {
            h.record(d);
        }
        assert_eq!(h.evaluations, 5);
        assert_eq!(h.hits[0], Some(2));
        assert_eq!(h.hits[1], Some(2));
        assert_eq!(h.hits[2], Some(4));
        assert_eq!(h.hits[10], Some(4)); // 10⁰ = 1 ≥ 0.9
        assert_eq!(h.hits[11], Some(5)); // 10^-0.2 = 0.63 < 0.9
        assert!(h.solved());
        assert_eq!(h.reached(), 51);
        assert_eq!(h.best, Some(0.0));
        assert_eq!(problem_key(1, 2, 3), (66 << 20) + 3);
    }
}
