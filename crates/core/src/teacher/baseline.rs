//! The two baselines without a learning-progress signal: `uniform` (every task equally likely)
//! and `fixed` (always one task: the non-CL baseline, by default the target).
//!
//! Both still track costs so that every method logs them on the same axis (docs/method.md §5); their
//! Q-values are all 0.

use rand::{Rng, RngCore};

use super::{Outcome, Teacher};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// Samples every task with probability `1/n`.
#[derive(Clone, Debug)]
pub struct UniformTeacher {
    n_tasks: usize,
    costs: CostTracker,
}

impl UniformTeacher {
    pub fn new(n_tasks: usize, costs: CostTracker) -> Self {
        Self { n_tasks, costs }
    }
}

impl Teacher for UniformTeacher {
    fn name(&self) -> &'static str {
        "uniform"
    }

    fn n_tasks(&self) -> usize {
        self.n_tasks
    }

    fn sample(&mut self, rng: &mut dyn RngCore) -> TaskId {
        TaskId(rng.random_range(0..self.n_tasks))
    }

    fn observe(&mut self, outcome: &Outcome) {
        if outcome.validate(self.n_tasks).is_ok() {
            self.costs.observe(outcome.task, outcome.cost);
        }
    }

    fn probabilities(&self) -> Vec<f64> {
        vec![1.0 / self.n_tasks as f64; self.n_tasks]
    }

    fn q_values(&self) -> Vec<f64> {
        vec![0.0; self.n_tasks]
    }

    fn costs(&self) -> Vec<f64> {
        self.costs.costs()
    }
}

/// Always samples `task`.
#[derive(Clone, Debug)]
pub struct FixedTeacher {
    n_tasks: usize,
    task: TaskId,
    costs: CostTracker,
}

impl FixedTeacher {
    /// `task` must be < `n_tasks` (checked by `TeacherConfig::validate`).
    pub fn new(n_tasks: usize, task: TaskId, costs: CostTracker) -> Self {
        assert!(
            task.0 < n_tasks,
            "fixed task {task} out of range 0..{n_tasks}"
        );
        Self {
            n_tasks,
            task,
            costs,
        }
    }
}

impl Teacher for FixedTeacher {
    fn name(&self) -> &'static str {
        "fixed"
    }

    fn n_tasks(&self) -> usize {
        self.n_tasks
    }

    fn sample(&mut self, _rng: &mut dyn RngCore) -> TaskId {
        self.task
    }

    fn observe(&mut self, outcome: &Outcome) {
        if outcome.validate(self.n_tasks).is_ok() {
            self.costs.observe(outcome.task, outcome.cost);
        }
    }

    fn probabilities(&self) -> Vec<f64> {
        let mut p = vec![0.0; self.n_tasks];
        p[self.task.0] = 1.0;
        p
    }

    fn q_values(&self) -> Vec<f64> {
        vec![0.0; self.n_tasks]
    }

    fn costs(&self) -> Vec<f64> {
        self.costs.costs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn uniform_frequencies_and_fixed() {
        let mut u = UniformTeacher::new(4, CostTracker::measured(4, 0.5));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 40_000;
        let mut counts = [0usize; 4];
        for _ in 0..n {
            counts[u.sample(&mut rng).0] += 1;
        }
        // Chi-square, 3 dof, 99.9% quantile 16.27.
        let e = n as f64 / 4.0;
        let chi2: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
        assert!(chi2 < 16.27, "{counts:?}");
        u.observe(&Outcome {
            task: TaskId(2),
            iteration: 0,
            mean_return: 0.0,
            cost: 0.25,
        });
        assert_eq!(u.costs(), vec![0.25; 4]);

        let mut f = FixedTeacher::new(3, TaskId(1), CostTracker::measured(3, 0.5));
        assert_eq!(f.sample(&mut rng), TaskId(1));
        assert_eq!(f.probabilities(), vec![0.0, 1.0, 0.0]);
    }
}
