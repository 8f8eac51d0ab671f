//! The run's clock: what sampling and PPO updates cost, measured or modelled from step counts.
//!
//! On the `measured` cost regime every time is the wall clock's. With a modelled table
//! (`run.cost_regime = "thesis"` or a cost table), a sampled step of a task costs its
//! fidelity's seconds per step and an update costs a fixed time per trained sample, so logs,
//! budgets and the teacher's costs are a function of step counts alone: a run is reproducible
//! bit for bit, and a run whose decisions ignore costs can be re-costed under another table
//! (`recost`). Modelled sampling time is summed per fidelity (`c_f · steps_f`), so a run on one
//! fidelity costs `c · steps` however its steps split between tasks.

use anyhow::{anyhow, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::TaskId;

use crate::config::{ExperimentConfig, FixedCost};

/// Measured or modelled times (see the module docs).
pub struct Clock {
    /// The modelled table, if any.
    fixed: Option<Fixed>,
}

struct Fixed {
    /// Seconds per sampled step, by fidelity index.
    per_fidelity: Vec<f64>,
    /// Fidelity index of each task id.
    fidelity_of: Vec<usize>,
    update_s_per_step: f64,
}

impl Clock {
    /// The wall clock.
    pub fn measured() -> Clock {
        Clock { fixed: None }
    }

    /// The run's clock: modelled when its cost regime has a table, else measured.
    pub fn new(config: &ExperimentConfig, curriculum: &Curriculum) -> Result<Clock> {
        match config.run.cost_table() {
            Some(table) => Clock::modelled(&table, curriculum),
            None => Ok(Clock::measured()),
        }
    }

    /// The clock of a modelled cost table for `curriculum`.
    pub fn modelled(table: &FixedCost, curriculum: &Curriculum) -> Result<Clock> {
        let per_fidelity = curriculum
            .fidelities()
            .iter()
            .map(|name| {
                table.sample_s_per_step.get(name).copied().ok_or_else(|| {
                    anyhow!("the cost table has no entry for fidelity {name:?} (sample_s_per_step)")
                })
            })
            .collect::<Result<Vec<f64>>>()?;
        Ok(Clock {
            fixed: Some(Fixed {
                per_fidelity,
                fidelity_of: curriculum.tasks().map(|t| t.fidelity).collect(),
                update_s_per_step: table.update_s_per_step,
            }),
        })
    }

    /// Whether times are modelled from step counts.
    pub fn is_fixed(&self) -> bool {
        self.fixed.is_some()
    }

    /// The modelled seconds per step of `task`, or `None` on the wall clock.
    pub fn fixed_step_s(&self, task: TaskId) -> Option<f64> {
        self.fixed
            .as_ref()
            .map(|f| f.per_fidelity[f.fidelity_of[task.0]])
    }

    /// Seconds of `steps` sampled steps of `task` that took `measured` wall seconds.
    pub fn sample_s(&self, measured: f64, task: TaskId, steps: u64) -> f64 {
        match self.fixed_step_s(task) {
            Some(c) => c * steps as f64,
            None => measured,
        }
    }

    /// Seconds of sampling `task_steps[a]` steps of every task `a` that took `measured` wall
    /// seconds in all: modelled, `Σ_f c_f · steps_f` over fidelities in index order.
    pub fn mixed_sample_s(&self, measured: f64, task_steps: &[u64]) -> f64 {
        let Some(f) = &self.fixed else {
            return measured;
        };
        let mut steps = vec![0u64; f.per_fidelity.len()];
        for (a, &n) in task_steps.iter().enumerate() {
            steps[f.fidelity_of[a]] += n;
        }
        steps
            .iter()
            .zip(&f.per_fidelity)
            .map(|(&n, &c)| c * n as f64)
            .sum()
    }

    /// Seconds of a PPO update on `steps` samples that took `measured` wall seconds.
    pub fn update_s(&self, measured: f64, steps: u64) -> f64 {
        match &self.fixed {
            Some(f) => f.update_s_per_step * steps as f64,
            None => measured,
        }
    }
}
