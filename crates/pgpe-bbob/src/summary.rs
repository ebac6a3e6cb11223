//! # Our summary of a bbob run: targets reached, runtimes, ECDFs
//!
//! Per arm, function f and dimension n, over the instances i = 1 … I run:
//!
//! ```text
//! fraction reached  = (1/(51 I)) Σᵢ #{targets reached in instance i}
//! aRT(Δf)           = Σᵢ RTᵢ(Δf) / #{i: target Δf reached},
//!                     RTᵢ = the evaluation that reached Δf, or all evaluations of i if none
//! solved at B·n     = fraction of (f, i, target) triples reached within B·n evaluations
//! ECDF(t)           = fraction of (f, i, target) triples of a function group reached
//!                     within t·n evaluations
//! ```
//!
//! aRT is COCO's average runtime (Hansen et al. 2022, "Anytime performance assessment in
//! blackbox optimization benchmarking", IEEE TEVC 26(6)); it is undefined (`null`) when no
//! instance reached the target.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::optimise::Outcome;
use crate::suite::{Group, NUM_TARGETS, target};

/// One problem's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProblemResult {
    /// Function number, 1 … 24.
    pub function: usize,
    /// Dimension n.
    pub dim: usize,
    /// Instance number.
    pub instance: usize,
    /// f_opt of the instance, from COCO.
    pub f_opt: f64,
    /// Runtimes to the targets.
    pub outcome: Outcome,
}

/// One arm's problems, in suite order (function, dimension, instance).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmResults {
    /// The arm's name.
    pub name: String,
    /// Its problems.
    pub problems: Vec<ProblemResult>,
}

/// One (function, dimension) cell of an arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Function number.
    pub function: usize,
    /// Dimension.
    pub dim: usize,
    /// Instances run.
    pub instances: usize,
    /// Mean fraction of the 51 targets reached.
    pub fraction_reached: f64,
    /// Instances that reached 10⁻⁸.
    pub solved: usize,
    /// aRT per target (easiest first), in evaluations; none where no instance reached it.
    pub art: Vec<Option<f64>>,
}

/// The cells of `problems` (consecutive problems of the same function and dimension).
pub fn cells(problems: &[ProblemResult]) -> Vec<Cell> {
    let mut out: Vec<Cell> = Vec::new();
    for group in problems.chunk_by(|a, b| a.function == b.function && a.dim == b.dim) {
        let n = group.len();
        let reached: usize = group.iter().map(|p| p.outcome.hits.reached()).sum();
        let art = (0..NUM_TARGETS)
            .map(|k| {
                let (mut spent, mut successes) = (0u64, 0usize);
                for p in group {
                    match p.outcome.hits.hits[k] {
                        Some(e) => {
                            spent += e;
                            successes += 1;
                        }
                        None => spent += p.outcome.hits.evaluations,
                    }
                }
                (successes > 0).then(|| spent as f64 / successes as f64)
            })
            .collect();
        out.push(Cell {
            function: group[0].function,
            dim: group[0].dim,
            instances: n,
            fraction_reached: reached as f64 / (NUM_TARGETS * n) as f64,
            solved: group.iter().filter(|p| p.outcome.hits.solved()).count(),
            art,
        });
    }
    out
}

/// The problems of dimension `dim` whose functions pass `keep`; none if there are none.
fn chosen(
    problems: &[ProblemResult],
    dim: usize,
    keep: impl Fn(usize) -> bool,
) -> Option<Vec<&ProblemResult>> {
    let chosen: Vec<&ProblemResult> = problems
        .iter()
        .filter(|p| p.dim == dim && keep(p.function))
        .collect();
    (!chosen.is_empty()).then_some(chosen)
}

/// The fraction of (function, instance, target) triples of the problems in dimension
/// `dim` whose functions pass `keep`, reached within `evals` evaluations; none if there
/// are no such problems.
pub fn fraction_within(
    problems: &[ProblemResult],
    dim: usize,
    keep: impl Fn(usize) -> bool,
    evals: f64,
) -> Option<f64> {
    let chosen = chosen(problems, dim, keep)?;
    let reached: usize = chosen
        .iter()
        .map(|p| {
            p.outcome
                .hits
                .hits
                .iter()
                .filter(|h| h.is_some_and(|e| e as f64 <= evals))
                .count()
        })
        .sum();
    Some(reached as f64 / (NUM_TARGETS * chosen.len()) as f64)
}

/// The ECDF of runtimes of one dimension and function group as a step curve: points
/// (log₁₀(evaluations / n), fraction of triples reached by then), starting at (0, value
/// at n evaluations) and ending at log₁₀(`budget`) with the final fraction; none if no
/// problem of the group was run.
pub fn ecdf(
    problems: &[ProblemResult],
    dim: usize,
    group: Option<Group>,
    budget: u64,
) -> Option<Vec<(f64, f64)>> {
    let chosen = chosen(problems, dim, |f| group.is_none_or(|g| Group::of(f) == g))?;
    let total = (NUM_TARGETS * chosen.len()) as f64;
    let mut times: Vec<u64> = chosen
        .iter()
        .flat_map(|p| p.outcome.hits.hits.iter().flatten().copied())
        .collect();
    times.sort_unstable();
    let x = |e: u64| (e as f64 / dim as f64).log10().max(0.0);
    let x_end = (budget as f64 / dim as f64).log10().max(0.0);
    let mut points = vec![(0.0, 0.0)];
    let mut count = 0usize;
    for t in times.chunk_by(|a, b| a == b) {
        let before = count as f64 / total;
        count += t.len();
        let at = x(t[0]);
        points.push((at, before));
        points.push((at, count as f64 / total));
    }
    points.push((
        x_end.max(points.last().map_or(0.0, |p| p.0)),
        count as f64 / total,
    ));
    Some(points)
}

/// The budgets of the table, in evaluations per dimension.
pub const TABLE_BUDGETS: [u64; 3] = [100, 1000, 10_000];

/// The summary written to `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The budget in evaluations per dimension.
    pub budget_per_dim: u64,
    /// Targets Δf, easiest first.
    pub targets: Vec<f64>,
    /// Per arm: its name and cells.
    pub arms: Vec<ArmSummary>,
}

/// One arm of [`Summary`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmSummary {
    /// The arm's name.
    pub name: String,
    /// Per function and dimension.
    pub cells: Vec<Cell>,
    /// Per dimension: the fraction of (function, instance, target) triples reached within
    /// 10²·n, 10³·n, 10⁴·n evaluations (none past the run's budget).
    pub solved_within: Vec<SolvedWithin>,
}

/// One row of the budget table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolvedWithin {
    /// Dimension.
    pub dim: usize,
    /// Per budget of [`TABLE_BUDGETS`]: the fraction, none past the run's budget.
    pub fractions: Vec<Option<f64>>,
    /// The fraction within the run's whole budget.
    pub at_budget: f64,
}

impl Summary {
    /// The summary of `arms` run with `budget_per_dim` evaluations per dimension.
    pub fn new(arms: &[ArmResults], budget_per_dim: u64) -> Summary {
        let arms = arms
            .iter()
            .map(|a| {
                let mut dims: Vec<usize> = a.problems.iter().map(|p| p.dim).collect();
                dims.sort_unstable();
                dims.dedup();
                let solved_within = dims
                    .iter()
                    .map(|&d| SolvedWithin {
                        dim: d,
                        fractions: TABLE_BUDGETS
                            .iter()
                            .map(|&b| {
                                (b <= budget_per_dim)
                                    .then(|| {
                                        fraction_within(
                                            &a.problems,
                                            d,
                                            |_| true,
                                            (b * d as u64) as f64,
                                        )
                                    })
                                    .flatten()
                            })
                            .collect(),
                        at_budget: fraction_within(
                            &a.problems,
                            d,
                            |_| true,
                            (budget_per_dim * d as u64) as f64,
                        )
                        .unwrap_or(0.0),
                    })
                    .collect();
                ArmSummary {
                    name: a.name.clone(),
                    cells: cells(&a.problems),
                    solved_within,
                }
            })
            .collect();
        Summary {
            budget_per_dim,
            targets: (0..NUM_TARGETS).map(target).collect(),
            arms,
        }
    }

    /// `summary.md`: the budget table, then per dimension the fraction of targets reached
    /// per function and arm (and the instances that reached 10⁻⁸).
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# bbob summary\n\nBudget: {}·n evaluations per problem. Targets: 51 values of Δf = f − f_opt from 10² to 10⁻⁸.\n",
            self.budget_per_dim
        );
        let _ = writeln!(
            s,
            "## Fraction of (function, instance, target) triples reached within a budget\n"
        );
        let _ = writeln!(
            s,
            "| arm | n | 10²·n | 10³·n | 10⁴·n | whole budget |\n|---|---|---|---|---|---|"
        );
        for a in &self.arms {
            for row in &a.solved_within {
                let cells: Vec<String> = row
                    .fractions
                    .iter()
                    .map(|f| f.map_or("–".into(), |v| format!("{v:.3}")))
                    .collect();
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.3} |",
                    a.name,
                    row.dim,
                    cells.join(" | "),
                    row.at_budget
                );
            }
        }
        let mut dims: Vec<usize> = self
            .arms
            .iter()
            .flat_map(|a| a.cells.iter().map(|c| c.dim))
            .collect();
        dims.sort_unstable();
        dims.dedup();
        for d in dims {
            let _ = writeln!(
                s,
                "\n## n = {d}: fraction of the 51 targets reached (instances reaching 10⁻⁸)\n"
            );
            let names: Vec<&str> = self.arms.iter().map(|a| a.name.as_str()).collect();
            let _ = writeln!(s, "| f | {} |", names.join(" | "));
            let _ = writeln!(s, "|---|{}", "---|".repeat(names.len()));
            let mut functions: Vec<usize> = self
                .arms
                .iter()
                .flat_map(|a| a.cells.iter().filter(|c| c.dim == d).map(|c| c.function))
                .collect();
            functions.sort_unstable();
            functions.dedup();
            for f in functions {
                let row: Vec<String> = self
                    .arms
                    .iter()
                    .map(|a| {
                        a.cells
                            .iter()
                            .find(|c| c.dim == d && c.function == f)
                            .map_or("–".into(), |c| {
                                format!("{:.2} ({}/{})", c.fraction_reached, c.solved, c.instances)
                            })
                    })
                    .collect();
                let _ = writeln!(s, "| f{f} | {} |", row.join(" | "));
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::suite::TargetHits;

    /// A problem whose targets 0..reached were hit at evaluations 10, 20, …
    fn problem(
        function: usize,
        instance: usize,
        reached: usize,
        evaluations: u64,
    ) -> ProblemResult {
        let mut hits = TargetHits::default();
        for k in 0..reached {
            hits.hits[k] = Some(10 * (k as u64 + 1));
        }
        hits.evaluations = evaluations;
        ProblemResult {
            function,
            dim: 2,
            instance,
            f_opt: 0.0,
            outcome: Outcome {
                hits,
                starts: vec![0],
            },
        }
    }

    #[test]
    fn cells_and_art_by_hand() {
        // f1: instance 1 reaches 51 targets (last at 510), instance 2 reaches 1 target
        // (at 10) and spends 1000
        let p = [
            problem(1, 1, 51, 510),
            problem(1, 2, 1, 1000),
            problem(2, 1, 0, 40),
        ];
        let c = cells(&p);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].fraction_reached, 52.0 / 102.0);
        assert_eq!(c[0].solved, 1);
        // target 0: both hit at 10 → 20/2 = 10; target 1: (20 + 1000)/1 = 1020
        assert_eq!(c[0].art[0], Some(10.0));
        assert_eq!(c[0].art[1], Some(1020.0));
        assert_eq!(c[1].art[0], None);
        assert_eq!(c[1].fraction_reached, 0.0);
        // within 25 evaluations (n = 2): f1 i1 2 targets, f1 i2 1, f2 0 → 3/153
        assert_eq!(fraction_within(&p, 2, |_| true, 25.0), Some(3.0 / 153.0));
        assert_eq!(fraction_within(&p, 2, |f| f == 2, 1e9), Some(0.0));
        assert_eq!(fraction_within(&p, 3, |_| true, 1e9), None);
    }

    #[test]
    fn ecdf_by_hand() {
        // two triples of 102 reached, at 10 and 20 evaluations; n = 2, budget 200
        let p = [problem(1, 1, 2, 100), problem(1, 2, 0, 100)];
        let e = ecdf(&p, 2, Some(Group::Separable), 200).unwrap();
        let (x10, x20) = (5f64.log10(), 10f64.log10());
        assert_eq!(
            e,
            [
                (0.0, 0.0),
                (x10, 0.0),
                (x10, 1.0 / 102.0),
                (x20, 1.0 / 102.0),
                (x20, 2.0 / 102.0),
                (2.0, 2.0 / 102.0)
            ]
        );
        assert_eq!(ecdf(&p, 2, Some(Group::Moderate), 200), None);
    }

    #[test]
    fn summary_table_and_markdown() {
        let arms = [ArmResults {
            name: "a".into(),
            problems: vec![problem(1, 1, 51, 510), problem(1, 2, 1, 1000)],
        }];
        let s = Summary::new(&arms, 1000);
        // 10²·2 = 200: instance 1 has 20 targets (10 … 200), instance 2 has 1 → 21/102
        assert_eq!(
            s.arms[0].solved_within[0].fractions,
            [Some(21.0 / 102.0), Some(52.0 / 102.0), None]
        );
        let md = s.markdown();
        assert!(md.contains("| a | 2 | 0.206 | 0.510 | – | 0.510 |"), "{md}");
        assert!(md.contains("| f1 | 0.51 (1/2) |"), "{md}");
    }
}
