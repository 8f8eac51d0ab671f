//! TSCL Window teacher with the moving average (SPEC §3); FICL when cost-aware.
//!
//! Per task a buffer of its last `k` (iteration, mean return) pairs. On each outcome of task `a`:
//! the cost tracker takes the outcome's cost, the pair enters `a`'s buffer, `c(a)` is the
//! least-squares slope of return against iteration over the buffer (0 with fewer than 2 points),
//! `r = β|c(a)|` (÷ `s(a)` when cost-aware) and `Q(a) ← αr + (1−α)Q(a)`. Only the observed task's
//! Q changes. Unlike the public TSCL code (raw slope as Q) this keeps the thesis' moving average.

use std::collections::VecDeque;

use rand::RngCore;

use super::policy::Policy;
use super::reward::{least_squares_slope, MetaReward, QCore};
use super::{Outcome, Teacher};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// See the module docs.
#[derive(Clone, Debug)]
pub struct WindowTeacher {
    core: QCore,
    window: usize,
    buffers: Vec<VecDeque<(u64, f64)>>,
}

impl WindowTeacher {
    /// `window` ≥ 2, `alpha` in (0, 1] (checked by `TeacherConfig::validate`).
    pub fn new(
        n_tasks: usize,
        window: usize,
        alpha: f64,
        meta: MetaReward,
        policy: Policy,
        costs: CostTracker,
    ) -> Self {
        Self {
            core: QCore::new(n_tasks, alpha, meta, policy, costs),
            window,
            buffers: vec![VecDeque::with_capacity(window); n_tasks],
        }
    }

    /// The current slope `c(a)` of each task's buffer.
    pub fn slopes(&self) -> Vec<f64> {
        self.buffers.iter().map(slope).collect()
    }
}

fn slope(buffer: &VecDeque<(u64, f64)>) -> f64 {
    least_squares_slope(buffer.iter().map(|&(i, e)| (i as f64, e)))
}

impl Teacher for WindowTeacher {
    fn name(&self) -> &'static str {
        "window"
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
        let buf = &mut self.buffers[a.0];
        if buf.len() == self.window {
            buf.pop_front();
        }
        buf.push_back((outcome.iteration, outcome.mean_return));
        let c = slope(buf);
        self.core.update(a, c);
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
    use rand::SeedableRng;

    fn outcome(task: usize, iteration: u64, mean_return: f64, cost: f64) -> Outcome {
        Outcome {
            task: TaskId(task),
            iteration,
            mean_return,
            cost,
        }
    }

    fn ficl(n: usize, window: usize, costs: Vec<f64>) -> WindowTeacher {
        WindowTeacher::new(
            n,
            window,
            0.5,
            MetaReward {
                beta: 2.0,
                cost_aware: true,
                signed: false,
            },
            Policy::Boltzmann { temperature: 0.1 },
            CostTracker::fixed(costs),
        )
    }

    #[test]
    fn hand_computed_events() {
        // 2 tasks, window 3, α = 0.5, β = 2, τ = 0.1, costs [1, 4].
        let mut t = ficl(2, 3, vec![1.0, 4.0]);
        t.observe(&outcome(0, 0, 0.0, 9.9)); // one point: slope 0, Q0 = 0
        assert_eq!(t.q_values(), vec![0.0, 0.0]);
        t.observe(&outcome(0, 1, 0.2, 9.9)); // slope 0.2, r = 0.4, Q0 = 0.2
        assert!((t.q_values()[0] - 0.2).abs() < 1e-15);
        t.observe(&outcome(1, 2, 1.0, 9.9));
        t.observe(&outcome(1, 4, 0.0, 9.9)); // slope −0.5, r = 2·0.5/4 = 0.25, Q1 = 0.125
        assert!((t.q_values()[1] - 0.125).abs() < 1e-15);
        // Task 0: (0,0),(1,0.2),(5,0.2) → x̄=2, ȳ=0.4/3; Sxy = −2·(−0.4/3) + −1·(0.2/3)
        // + 3·(0.2/3) = 1.2/3 = 0.4; Sxx = 4+1+9 = 14 → slope 0.4/14 = 1/35.
        t.observe(&outcome(0, 5, 0.2, 9.9));
        let r = 2.0 / 35.0;
        let q0 = 0.5 * r + 0.5 * 0.2;
        assert!((t.q_values()[0] - q0).abs() < 1e-15);
        // Window 3: a fourth point drops (0, 0.0): (1,0.2),(5,0.2),(6,0.2) → slope 0.
        t.observe(&outcome(0, 6, 0.2, 9.9));
        assert!((t.q_values()[0] - 0.5 * q0).abs() < 1e-15);
        assert_eq!(t.slopes()[0], 0.0);
        // p = softmax(Q/τ).
        let q = t.q_values();
        let (e0, e1) = ((q[0] / 0.1).exp(), (q[1] / 0.1).exp());
        let p = t.probabilities();
        assert!((p[0] - e0 / (e0 + e1)).abs() < 1e-15);
        assert!((p[1] - e1 / (e0 + e1)).abs() < 1e-15);
    }

    #[test]
    fn forgetting_task_gains_probability() {
        let mut t = ficl(3, 5, vec![1.0; 3]);
        // Task 1 learnt and then flat; its Q decays towards 0.
        for i in 0..30 {
            let e = (i as f64 / 10.0).min(1.0);
            t.observe(&outcome(1, i, e, 1.0));
        }
        let before = t.probabilities()[1];
        // Now its return falls: |slope| > 0 makes it attractive again.
        for i in 30..36 {
            t.observe(&outcome(1, i, 1.0 - 0.05 * (i - 29) as f64, 1.0));
        }
        let after = t.probabilities()[1];
        assert!(after > before + 0.2, "before {before}, after {after}");
    }

    #[test]
    fn uniform_at_start_and_frequencies_match_p() {
        let mut t = ficl(3, 4, vec![1.0, 2.0, 5.0]);
        assert_eq!(t.probabilities(), vec![1.0 / 3.0; 3]);
        t.observe(&outcome(0, 0, 0.0, 1.0));
        t.observe(&outcome(0, 1, 0.05, 1.0));
        t.observe(&outcome(2, 2, 0.0, 1.0));
        t.observe(&outcome(2, 3, 0.1, 1.0));
        let p = t.probabilities();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 60_000;
        let mut counts = [0usize; 3];
        for _ in 0..n {
            counts[t.sample(&mut rng).0] += 1;
        }
        for i in 0..3 {
            let f = counts[i] as f64 / n as f64;
            let sd = (p[i] * (1.0 - p[i]) / n as f64).sqrt();
            assert!((f - p[i]).abs() < 4.0 * sd, "task {i}: {f} vs {}", p[i]);
        }
    }
}
