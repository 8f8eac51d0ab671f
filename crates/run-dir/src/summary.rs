//! `summary.json`: a run's convergence points (docs/method.md §5) and totals, computed from its CSV rows.
//!
//! The convergence points are the evaluation with the **maximum mean return** and the one with
//! the **minimum mean fraction of Tmax**; ties go to the earliest (the cheaper to reach). Each
//! carries its *cost to reach*: iteration, environment steps, cumulative training seconds and
//! cumulative sampling seconds at that evaluation. The evaluation before training (iteration 0)
//! is a candidate like any other: a run that never beats its initial policy converged at cost 0,
//! and the report shows exactly that. The same functions serve the runner (which writes the file)
//! and `ficl report` (which recomputes from `eval.csv`, so the two always agree).

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::machine::Machine;
use crate::metrics::{EvalRow, IterationRow};

/// One convergence point and its cost to reach.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergencePoint {
    /// The metric's value there (mean return, or mean fraction of Tmax).
    pub value: f64,
    pub iteration: u64,
    pub env_steps: u64,
    pub train_s: f64,
    pub sample_s: f64,
    /// The other metric at the same evaluation (mean fraction of Tmax at the best return,
    /// mean return at the best fraction).
    pub other: f64,
}

/// Totals of a run, from its last iteration row.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    pub iterations: u64,
    pub env_steps: u64,
    pub episodes: u64,
    pub train_s: f64,
    pub sample_s: f64,
    pub update_s: f64,
    /// Seconds spent evaluating (not part of the training cost).
    pub eval_s: f64,
}

/// The last evaluation of a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FinalEval {
    pub iteration: u64,
    pub mean_return: f64,
    pub mean_frac_tmax: f64,
    pub success_rate: f64,
}

/// The content of `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub method: String,
    pub config: String,
    pub seed: u64,
    pub machine: Machine,
    /// Why the run ended (`budget: iterations`, `interrupted`, …); `unknown` when rebuilt.
    pub stop_reason: String,
    pub totals: Totals,
    pub evaluations: usize,
    pub best_return: Option<ConvergencePoint>,
    pub best_frac_tmax: Option<ConvergencePoint>,
    pub final_eval: Option<FinalEval>,
}

fn point(e: &EvalRow, value: f64, other: f64) -> ConvergencePoint {
    ConvergencePoint {
        value,
        iteration: e.iteration,
        env_steps: e.cum_steps,
        train_s: e.cum_train_s,
        sample_s: e.cum_sample_s,
        other,
    }
}

/// The evaluation with the maximum mean return (earliest on ties; NaN rows skipped).
pub fn best_return(evals: &[EvalRow]) -> Option<ConvergencePoint> {
    let mut best: Option<&EvalRow> = None;
    for e in evals.iter().filter(|e| e.mean_return.is_finite()) {
        if best.is_none_or(|b| e.mean_return > b.mean_return) {
            best = Some(e);
        }
    }
    best.map(|e| point(e, e.mean_return, e.mean_frac_tmax))
}

/// The evaluation with the minimum mean fraction of Tmax (earliest on ties).
pub fn best_frac_tmax(evals: &[EvalRow]) -> Option<ConvergencePoint> {
    let mut best: Option<&EvalRow> = None;
    for e in evals.iter().filter(|e| e.mean_frac_tmax.is_finite()) {
        if best.is_none_or(|b| e.mean_frac_tmax < b.mean_frac_tmax) {
            best = Some(e);
        }
    }
    best.map(|e| point(e, e.mean_frac_tmax, e.mean_return))
}

impl Summary {
    /// Computes the summary of a run from its rows.
    pub fn from_rows(
        method: &str,
        config: &str,
        seed: u64,
        machine: Machine,
        stop_reason: &str,
        iterations: &[IterationRow],
        evals: &[EvalRow],
    ) -> Summary {
        let totals = iterations
            .last()
            .map(|l| Totals {
                iterations: l.iteration,
                env_steps: l.cum_steps,
                episodes: iterations.iter().map(|r| r.episodes).sum(),
                train_s: l.cum_train_s,
                sample_s: l.cum_sample_s,
                update_s: l.cum_update_s,
                eval_s: evals.iter().map(|e| e.eval_s).sum(),
            })
            .unwrap_or_default();
        Summary {
            method: method.to_string(),
            config: config.to_string(),
            seed,
            machine,
            stop_reason: stop_reason.to_string(),
            totals,
            evaluations: evals.len(),
            best_return: best_return(evals),
            best_frac_tmax: best_frac_tmax(evals),
            final_eval: evals.last().map(|e| FinalEval {
                iteration: e.iteration,
                mean_return: e.mean_return,
                mean_frac_tmax: e.mean_frac_tmax,
                success_rate: e.success_rate,
            }),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    pub fn read(path: &std::path::Path) -> Result<Summary> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("while reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("while parsing {}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::eval_row as eval;

    #[test]
    fn convergence_points_by_hand() {
        let evals = vec![
            eval(0, 0.1, 1.0),
            eval(5, 0.4, 0.6),
            eval(10, 0.7, 0.5),
            eval(15, 0.7, 0.3),
            eval(20, f64::NAN, 0.3),
        ];
        let r = best_return(&evals).unwrap();
        assert_eq!((r.value, r.iteration, r.env_steps), (0.7, 10, 1000));
        assert_eq!((r.train_s, r.sample_s, r.other), (20.0, 15.0, 0.5));
        let f = best_frac_tmax(&evals).unwrap();
        assert_eq!(
            (f.value, f.iteration, f.train_s, f.other),
            (0.3, 15, 30.0, 0.7)
        );
        assert!(best_return(&[]).is_none());
    }

    #[test]
    fn summary_round_trips_through_json() {
        let evals = vec![eval(0, 0.1, 1.0), eval(5, 0.2, 0.9)];
        let its = vec![
            crate::testing::iter_row(1, 0, 2),
            crate::testing::iter_row(2, 1, 2),
        ];
        let m = Machine {
            hostname: "h".into(),
            cores: 2,
            cpu_model: "c".into(),
        };
        let s = Summary::from_rows("ficl", "smoke", 1, m, "budget: iterations", &its, &evals);
        assert_eq!(s.totals.iterations, 2);
        assert_eq!(s.totals.env_steps, 200);
        assert_eq!(s.totals.episodes, 4);
        assert_eq!(s.totals.eval_s, 1.0);
        assert_eq!(s.final_eval.unwrap().iteration, 5);
        let back: Summary = serde_json::from_str(&s.to_json()).unwrap();
        assert_eq!(back, s);
    }
}
