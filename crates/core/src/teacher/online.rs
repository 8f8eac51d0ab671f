//! TSCL Online teacher (Matiisen et al.): progress is the change of the task's return since the
//! last time it was trained, `x_t(a) − x_{t'}(a)`.
//!
//! The generic teacher (`q_value.rs`) makes it `r = β|Δ|` (÷ `s(a)` when cost-aware, signed on
//! request) and `Q(a) ← αr + (1−α)Q(a)`. The first outcome of a task only records its baseline
//! return: Q is unchanged (Matiisen's code compares against 0, which rewards an arbitrary return
//! scale). A single difference has no standard error, so the noise-aware option does not apply.

use super::policy::Policy;
use super::q_value::{ProgressSignal, QValueTeacher};
use super::reward::{MetaReward, Progress};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// The online teacher: the generic Q-value teacher over [`ReturnChange`].
pub type OnlineTeacher = QValueTeacher<ReturnChange>;

/// Progress = the change of return since the task's previous outcome.
#[derive(Clone, Debug)]
pub struct ReturnChange {
    last: Vec<Option<f64>>,
}

impl ReturnChange {
    pub fn new(n_tasks: usize) -> Self {
        Self {
            last: vec![None; n_tasks],
        }
    }
}

impl ProgressSignal for ReturnChange {
    const NAME: &'static str = "online";

    fn observe(&mut self, task: TaskId, _iteration: u64, mean_return: f64) -> Option<Progress> {
        let prev = self.last[task.0].replace(mean_return)?;
        Some(Progress::exact(mean_return - prev))
    }
}

impl OnlineTeacher {
    pub fn new(
        n_tasks: usize,
        alpha: f64,
        meta: MetaReward,
        policy: Policy,
        costs: CostTracker,
    ) -> Self {
        Self::from_signal(
            ReturnChange::new(n_tasks),
            n_tasks,
            alpha,
            meta,
            policy,
            costs,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::teacher::{Outcome, Teacher};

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
