//! TSCL Naive teacher (Matiisen et al.): train one task for a batch of `k` iterations, then score
//! the batch by the slope of its returns.
//!
//! The progress signal pins the task: when no batch is open, `sample` draws a task from the
//! policy and the batch opens for it; `sample` then returns that task until the batch holds `k`
//! outcomes; the batch's least-squares slope (with its standard error for the noise-aware option)
//! is the progress, which the generic teacher (`q_value.rs`) makes `r = β|c|` (÷ `s(a)` when
//! cost-aware) and `Q(a) ← αr + (1−α)Q(a)`, and the batch closes. An outcome of another task than
//! the open batch's (e.g. when replaying a log) abandons the batch and opens one for that task.
//! [`Teacher::probabilities`](super::Teacher::probabilities) is the distribution of the next
//! `sample`: one-hot on the batch's task while a batch is open, the policy over Q otherwise.

use super::policy::Policy;
use super::q_value::{ProgressSignal, QValueTeacher};
use super::reward::{least_squares_fit, MetaReward, Progress};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// The naive teacher: the generic Q-value teacher over [`NaiveBatch`].
pub type NaiveTeacher = QValueTeacher<NaiveBatch>;

/// Progress = the slope over a batch of `k` consecutive outcomes of one task.
#[derive(Clone, Debug)]
pub struct NaiveBatch {
    batch_len: usize,
    /// The open batch: its task and the (iteration, return) pairs seen so far.
    batch: Option<(TaskId, Vec<(u64, f64)>)>,
}

impl NaiveBatch {
    /// `batch_len` ≥ 2.
    pub fn new(batch_len: usize) -> Self {
        Self {
            batch_len,
            batch: None,
        }
    }
}

impl ProgressSignal for NaiveBatch {
    const NAME: &'static str = "naive";

    fn observe(&mut self, task: TaskId, iteration: u64, mean_return: f64) -> Option<Progress> {
        let batch = match &mut self.batch {
            Some((open, points)) if *open == task => points,
            _ => {
                self.batch = Some((task, Vec::new()));
                &mut self.batch.as_mut().expect("just set").1
            }
        };
        batch.push((iteration, mean_return));
        if batch.len() < self.batch_len {
            return None;
        }
        let fit = least_squares_fit(batch.iter().map(|&(i, e)| (i as f64, e)));
        self.batch = None;
        Some(fit)
    }

    fn pinned(&self) -> Option<TaskId> {
        self.batch.as_ref().map(|(task, _)| *task)
    }

    fn drawn(&mut self, task: TaskId) {
        self.batch = Some((task, Vec::new()));
    }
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
        Self::from_signal(
            NaiveBatch::new(batch_len),
            n_tasks,
            alpha,
            meta,
            policy,
            costs,
        )
    }

    /// The task of the open batch, if any.
    pub fn batch_task(&self) -> Option<TaskId> {
        self.signal().pinned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::teacher::{Outcome, Teacher};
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
