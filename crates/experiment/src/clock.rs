//! The run's clock: what sampling and PPO updates cost, measured or modelled from step counts.
//!
//! Without `run.fixed_cost` every time is the wall clock's. With it, a sampled step of a task
//! costs its fidelity's `sample_s_per_step` and an update costs `update_s_per_step` per trained
//! sample, so logs, budgets and the teacher's costs are a function of step counts alone and a
//! run is reproducible bit for bit.

use anyhow::{anyhow, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::TaskId;

use crate::config::ExperimentConfig;

/// Measured or modelled times (see the module docs).
pub struct Clock {
    /// Seconds per sampled step by task id, when modelled.
    fixed_sample: Option<Vec<f64>>,
    fixed_update: f64,
}

impl Clock {
    /// The wall clock.
    pub fn measured() -> Clock {
        Clock {
            fixed_sample: None,
            fixed_update: 0.0,
        }
    }

    /// The run's clock: modelled when `run.fixed_cost` is set, else measured.
    pub fn new(config: &ExperimentConfig, curriculum: &Curriculum) -> Result<Clock> {
        let Some(fc) = &config.run.fixed_cost else {
            return Ok(Clock::measured());
        };
        let per_task = curriculum
            .tasks()
            .map(|t| {
                let name = &curriculum.fidelities()[t.fidelity];
                fc.sample_s_per_step.get(name).copied().ok_or_else(|| {
                    anyhow!("run.fixed_cost.sample_s_per_step has no entry for fidelity {name:?}")
                })
            })
            .collect::<Result<Vec<f64>>>()?;
        Ok(Clock {
            fixed_sample: Some(per_task),
            fixed_update: fc.update_s_per_step,
        })
    }

    /// Whether times are modelled from step counts.
    pub fn is_fixed(&self) -> bool {
        self.fixed_sample.is_some()
    }

    /// The modelled seconds per step of `task`, or `None` on the wall clock.
    pub fn fixed_step_s(&self, task: TaskId) -> Option<f64> {
        self.fixed_sample.as_ref().map(|c| c[task.0])
    }

    /// Seconds of `steps` sampled steps of `task` that took `measured` wall seconds.
    pub fn sample_s(&self, measured: f64, task: TaskId, steps: u64) -> f64 {
        match self.fixed_step_s(task) {
            Some(c) => c * steps as f64,
            None => measured,
        }
    }

    /// Seconds of a PPO update on `steps` samples that took `measured` wall seconds.
    pub fn update_s(&self, measured: f64, steps: u64) -> f64 {
        match &self.fixed_sample {
            Some(_) => self.fixed_update * steps as f64,
            None => measured,
        }
    }
}
