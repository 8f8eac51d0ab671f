//! Per-task sampling cost `s_i(a)`: seconds per environment step spent generating samples.
//!
//! Two modes, chosen by the `cost` table inside `[teacher]`:
//! - **measured** (default, `cost = { smoothing = 0.1 }` or no table): an exponential moving
//!   average of the seconds per step the runner measures in each iteration. The first
//!   measurement of a task sets its cost outright; later ones blend in with weight `smoothing`.
//! - **fixed** (`cost = { fixed = [1.0, 1.0, 1.0, 2.0, …] }`, one entry per task id): measurements
//!   are ignored, which makes runs and tests deterministic.
//!
//! **Cost of a task never measured:** the mean of the measured tasks' costs, or 1.0 while no task
//! has been measured. This only shows in logs: every teacher updates the tracker with an
//! outcome's cost *before* computing that outcome's meta-reward, so a meta-reward always divides
//! by a measured (or fixed) cost. The tracker does no IO and never fails: a measurement that is
//! not finite and > 0 is ignored (callers validate outcomes, see `Outcome::validate`).

use serde::{Deserialize, Serialize};

use crate::curriculum::ConfigError;
use crate::task::TaskId;

/// Default weight of a new measurement in the moving average.
pub const DEFAULT_SMOOTHING: f64 = 0.1;

/// The `teacher.cost` table. Set at most one of the two fields.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostConfig {
    /// Fixed cost per task id (seconds per step, each finite and > 0; one entry per task).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed: Option<Vec<f64>>,
    /// Weight of a new measurement in the moving average, in (0, 1] (default 0.1; 1 = keep only
    /// the latest measurement). Only for measured costs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smoothing: Option<f64>,
}

impl CostConfig {
    /// Checks ranges for a curriculum of `n_tasks` tasks; `table` is the table path, e.g.
    /// `teacher.cost`.
    pub fn validate(&self, table: &str, n_tasks: usize) -> Result<(), ConfigError> {
        if let Some(s) = self.smoothing {
            if !(s > 0.0 && s <= 1.0) {
                return Err(ConfigError::new(
                    format!("{table}.smoothing"),
                    format!("must be in (0, 1] (got {s})"),
                ));
            }
        }
        if let Some(fixed) = &self.fixed {
            if self.smoothing.is_some() {
                return Err(ConfigError::new(
                    format!("{table}.smoothing"),
                    format!("has no effect with {table}.fixed; set only one of them"),
                ));
            }
            if fixed.len() != n_tasks {
                return Err(ConfigError::new(
                    format!("{table}.fixed"),
                    format!(
                        "must have {n_tasks} entries, one per task id (got {})",
                        fixed.len()
                    ),
                ));
            }
            for (i, c) in fixed.iter().enumerate() {
                if !(c.is_finite() && *c > 0.0) {
                    return Err(ConfigError::new(
                        format!("{table}.fixed[{i}]"),
                        format!("must be finite and > 0 (got {c})"),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Mode {
    Measured { smoothing: f64 },
    Fixed,
}

/// The per-task cost estimates a cost-aware teacher divides by.
#[derive(Clone, Debug, PartialEq)]
pub struct CostTracker {
    mode: Mode,
    /// `None` = never measured (measured mode only).
    costs: Vec<Option<f64>>,
}

impl CostTracker {
    /// Measured costs for `n_tasks` tasks; `smoothing` in (0, 1].
    pub fn measured(n_tasks: usize, smoothing: f64) -> Self {
        Self {
            mode: Mode::Measured { smoothing },
            costs: vec![None; n_tasks],
        }
    }

    /// Fixed costs, one per task id.
    pub fn fixed(costs: Vec<f64>) -> Self {
        Self {
            mode: Mode::Fixed,
            costs: costs.into_iter().map(Some).collect(),
        }
    }

    /// Builds the tracker a validated config describes.
    pub fn from_config(
        config: &CostConfig,
        table: &str,
        n_tasks: usize,
    ) -> Result<Self, ConfigError> {
        config.validate(table, n_tasks)?;
        Ok(match &config.fixed {
            Some(f) => Self::fixed(f.clone()),
            None => Self::measured(n_tasks, config.smoothing.unwrap_or(DEFAULT_SMOOTHING)),
        })
    }

    /// Folds in a measured cost (seconds per step) of `task`. Ignored in fixed mode, for an
    /// out-of-range task, and for a value that is not finite and > 0.
    pub fn observe(&mut self, task: TaskId, seconds_per_step: f64) {
        let Mode::Measured { smoothing } = self.mode else {
            return;
        };
        if !(seconds_per_step.is_finite() && seconds_per_step > 0.0) {
            return;
        }
        if let Some(slot) = self.costs.get_mut(task.0) {
            *slot = Some(match *slot {
                None => seconds_per_step,
                // c + λ(m − c) = λm + (1 − λ)c, written so that a constant cost stays exact.
                Some(c) => c + smoothing * (seconds_per_step - c),
            });
        }
    }

    /// Whether `task` has a fixed or measured cost (false: the fallback below applies).
    pub fn is_known(&self, task: TaskId) -> bool {
        matches!(self.costs.get(task.0), Some(Some(_)))
    }

    /// The current cost of `task`: its fixed or measured cost; if never measured, the mean of
    /// the measured tasks' costs, or 1.0 while none is measured.
    pub fn cost(&self, task: TaskId) -> f64 {
        match self.costs.get(task.0) {
            Some(Some(c)) => *c,
            _ => {
                let known: Vec<f64> = self.costs.iter().flatten().copied().collect();
                if known.is_empty() {
                    1.0
                } else {
                    known.iter().sum::<f64>() / known.len() as f64
                }
            }
        }
    }

    /// All current costs by task id (for logging).
    pub fn costs(&self) -> Vec<f64> {
        (0..self.costs.len())
            .map(|i| self.cost(TaskId(i)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measured_moving_average_and_fallback() {
        let mut t = CostTracker::measured(3, 0.5);
        assert_eq!(t.costs(), vec![1.0, 1.0, 1.0]);
        t.observe(TaskId(0), 2.0);
        // First measurement sets; the others fall back to the mean of measured tasks.
        assert_eq!(t.costs(), vec![2.0, 2.0, 2.0]);
        t.observe(TaskId(0), 4.0); // 0.5*4 + 0.5*2
        t.observe(TaskId(1), 1.0);
        assert_eq!(t.cost(TaskId(0)), 3.0);
        assert_eq!(t.cost(TaskId(1)), 1.0);
        assert_eq!(t.cost(TaskId(2)), 2.0);
        assert!(!t.is_known(TaskId(2)));
        // A constant measurement stays bit-exact (0.1·0.035 + 0.9·0.035 would not).
        let mut c = CostTracker::measured(1, 0.1);
        for _ in 0..50 {
            c.observe(TaskId(0), 0.035);
        }
        assert_eq!(c.cost(TaskId(0)), 0.035);
        // Invalid measurements are ignored.
        t.observe(TaskId(1), f64::NAN);
        t.observe(TaskId(1), -1.0);
        t.observe(TaskId(7), 1.0);
        assert_eq!(t.cost(TaskId(1)), 1.0);
    }

    #[test]
    fn fixed_ignores_measurements() {
        let mut t = CostTracker::fixed(vec![1.0, 2.0]);
        t.observe(TaskId(0), 100.0);
        assert_eq!(t.costs(), vec![1.0, 2.0]);
    }

    #[test]
    fn validation_names_fields() {
        let c = CostConfig {
            fixed: Some(vec![1.0, 2.0]),
            smoothing: None,
        };
        let e = c.validate("teacher.cost", 3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config field teacher.cost.fixed must have 3 entries, one per task id (got 2)"
        );
        let c = CostConfig {
            fixed: Some(vec![1.0, 0.0, 1.0]),
            smoothing: None,
        };
        let e = c.validate("teacher.cost", 3).unwrap_err();
        assert_eq!(e.field, "teacher.cost.fixed[1]");
        let c = CostConfig {
            fixed: None,
            smoothing: Some(1.5),
        };
        let e = c.validate("teacher.cost", 3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config field teacher.cost.smoothing must be in (0, 1] (got 1.5)"
        );
    }
}
