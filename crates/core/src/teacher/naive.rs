//! TSCL Naive teacher (Matiisen et al.): train one task for a batch of `k` iterations, then score
//! the batch by the slope of its returns.
//!
//! `sample` draws a task from the policy when no batch is open and then returns that task until
//! the batch holds `k` outcomes; the batch's least-squares slope gives `r = β|c|` (÷ `s(a)` when
//! cost-aware), `Q(a) ← αr + (1−α)Q(a)`, and the batch closes. An outcome of another task than
//! the open batch's (e.g. when replaying a log) abandons the batch and opens one for that task.
//! [`Teacher::probabilities`] is the distribution of the next `sample`: one-hot on the batch's
//! task while a batch is open, the policy over Q otherwise.

use rand::RngCore;

use super::policy::Policy;
use super::reward::{least_squares_slope, MetaReward, QCore};
use super::{Outcome, Teacher};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// See the module docs.
#[derive(Clone, Debug)]
pub struct NaiveTeacher {
    core: QCore,
    batch_len: usize,
    /// The open batch: its task and the (iteration, return) pairs seen so far.
    batch: Option<(TaskId, Vec<(u64, f64)>)>,
}

impl NaiveTeacher {
    /// `batch_len` ≥ 2.
    pub fn new(
        n_tasks: usize,
        batch_len: usize,
        alpha: f64,
        meta: MetaReward,
        policy: Policy,
        costs: CostTracker,
    ) -> Self {
        Self {
            core: QCore::new(n_tasks, alpha, meta, policy, costs),
            batch_len,
            batch: None,
        }
    }

    /// The task of the open batch, if any.
    pub fn batch_task(&self) -> Option<TaskId> {
        self.batch.as_ref().map(|(t, _)| *t)
    }
}

impl Teacher for NaiveTeacher {
    fn name(&self) -> &'static str {
        "naive"
    }

    fn n_tasks(&self) -> usize {
        self.core.q.len()
    }

    fn sample(&mut self, rng: &mut dyn RngCore) -> TaskId {
        match &self.batch {
            Some((task, _)) => *task,
            None => {
                let task = self.core.sample(rng);
                self.batch = Some((task, Vec::with_capacity(self.batch_len)));
                task
            }
        }
    }

    fn observe(&mut self, outcome: &Outcome) {
        if outcome.validate(self.n_tasks()).is_err() {
            return;
        }
        let a = outcome.task;
        self.core.costs.observe(a, outcome.cost);
        let batch = match &mut self.batch {
            Some((task, points)) if *task == a => points,
            _ => {
                self.batch = Some((a, Vec::with_capacity(self.batch_len)));
                &mut self.batch.as_mut().expect("just set").1
            }
        };
        batch.push((outcome.iteration, outcome.mean_return));
        if batch.len() >= self.batch_len {
            let c = least_squares_slope(batch.iter().map(|&(i, e)| (i as f64, e)));
            self.batch = None;
            self.core.update(a, c);
        }
    }

    fn probabilities(&self) -> Vec<f64> {
        match &self.batch {
            Some((task, _)) => {
                let mut p = vec![0.0; self.n_tasks()];
                p[task.0] = 1.0;
                p
            }
            None => self.core.probabilities(),
        }
    }

    fn q_values(&self) -> Vec<f64> {
        self.core.q.clone()
    }

    fn costs(&self) -> Vec<f64> {
        self.core.costs.costs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn batches_then_updates() {
        let mut t = NaiveTeacher::new(
            3,
            3,
            0.5,
            MetaReward {
                beta: 1.0,
                cost_aware: false,
                signed: false,
            },
            Policy::Boltzmann { temperature: 1.0 },
            CostTracker::measured(3, 0.1),
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let a = t.sample(&mut rng);
        for i in 0..2u64 {
            assert_eq!(t.sample(&mut rng), a, "kept for the batch");
            t.observe(&Outcome {
                task: a,
                iteration: i,
                mean_return: 0.1 * i as f64,
                cost: 1.0,
            });
            assert_eq!(t.probabilities()[a.0], 1.0);
        }
        // Third point closes the batch: (0,0),(1,0.1),(2,0.5) → slope 0.25, Q = 0.125.
        t.observe(&Outcome {
            task: a,
            iteration: 2,
            mean_return: 0.5,
            cost: 1.0,
        });
        assert_eq!(t.batch_task(), None);
        assert!((t.q_values()[a.0] - 0.125).abs() < 1e-15);
        let p = t.probabilities();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-15 && p[a.0] < 1.0);
    }
}
