//! TSCL Online teacher (Matiisen et al.): progress is the change of the task's return since the
//! last time it was trained, `x_t(a) − x_{t'}(a)`.
//!
//! `r = β|Δ|` (÷ `s(a)` when cost-aware, signed on request), `Q(a) ← αr + (1−α)Q(a)`. The first
//! outcome of a task only records its baseline return: Q is unchanged (Matiisen's code compares
//! against 0, which rewards an arbitrary return scale).

use rand::RngCore;

use super::policy::Policy;
use super::reward::{MetaReward, QCore};
use super::{Outcome, Teacher};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// See the module docs.
#[derive(Clone, Debug)]
pub struct OnlineTeacher {
    core: QCore,
    last: Vec<Option<f64>>,
}

impl OnlineTeacher {
    pub fn new(
        n_tasks: usize,
        alpha: f64,
        meta: MetaReward,
        policy: Policy,
        costs: CostTracker,
    ) -> Self {
        Self {
            core: QCore::new(n_tasks, alpha, meta, policy, costs),
            last: vec![None; n_tasks],
        }
    }
}

impl Teacher for OnlineTeacher {
    fn name(&self) -> &'static str {
        "online"
    }

    fn n_tasks(&self) -> usize {
        self.core.q.len()
    }

    fn sample(&mut self, rng: &mut dyn RngCore) -> TaskId {
        self.core.sample(rng)
    }

    fn observe(&mut self, outcome: &Outcome) {
        if outcome.validate(self.n_tasks()).is_err() {
            return;
        }
        let a = outcome.task;
        self.core.costs.observe(a, outcome.cost);
        if let Some(prev) = self.last[a.0].replace(outcome.mean_return) {
            self.core.update(a, outcome.mean_return - prev);
        }
    }

    fn probabilities(&self) -> Vec<f64> {
        self.core.probabilities()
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

    #[test]
    fn hand_computed_updates() {
        let mut t = OnlineTeacher::new(
            2,
            0.5,
            MetaReward {
                beta: 1.0,
                cost_aware: true,
                signed: false,
            },
            Policy::EpsilonGreedy { epsilon: 0.2 },
            CostTracker::fixed(vec![1.0, 2.0]),
        );
        let o = |task, iteration, mean_return| Outcome {
            task: TaskId(task),
            iteration,
            mean_return,
            cost: 1.0,
        };
        t.observe(&o(1, 0, 0.5)); // baseline only
        assert_eq!(t.q_values(), vec![0.0, 0.0]);
        t.observe(&o(1, 1, 0.1)); // Δ = −0.4, r = 0.4/2 = 0.2, Q1 = 0.1
        assert!((t.q_values()[1] - 0.1).abs() < 1e-15);
        t.observe(&o(0, 2, 0.0));
        t.observe(&o(0, 3, 0.3)); // r = 0.3, Q0 = 0.15
        assert!((t.q_values()[0] - 0.15).abs() < 1e-15);
        // ε-greedy: task 0 is best.
        let p = t.probabilities();
        assert!((p[0] - 0.9).abs() < 1e-15 && (p[1] - 0.1).abs() < 1e-15);
    }
}
