//! Absolute learning progress (Kanitscheider et al. 2021; Portelas et al. 2019 "ALP"; the
//! learning-progress curricula of Syllabus and TeachMyAgent): the gap between a fast and a slow
//! exponential moving average of each task's return.
//!
//! Per task, on each outcome with return `x`: `f ← f + a_f (x − f)`, `s ← s + a_s (x − s)`
//! (`a_f = lp_fast` > `a_s = lp_slow`), progress `c = f − s`; the generic teacher (`q_value.rs`)
//! makes it `r = β|c|` (÷ `s(a)` when cost-aware, signed on request) and `Q(a) ← αr + (1−α)Q(a)`
//! (α = 1 samples on the current learning progress itself, as the cited methods do).
//!
//! On a return rising steadily by `g` per outcome, an EMA of rate `a` lags `g(1 − a)/a` behind,
//! so `c → g (1/a_s − 1/a_f)`: learning progress is a slope in units of return per outcome times
//! a constant, and 0 on a flat curve (up to noise).
//!
//! **Initialisation:** both averages start at the task's first return, which only records that
//! baseline (Q unchanged), as the online teacher does. Starting them at 0 (Syllabus) would make
//! the first outcomes' progress the return's distance from 0 — an artefact of the return's units
//! that decays at the slow rate — and a bias-corrected EMA (Adam's `1 − (1−a)^t`) weighs the
//! first noisy returns as heavily as a long history. Both EMAs are plain two-state recursions, so
//! a teacher is a function of its outcomes (runs resume by replaying them).

use super::q_value::{ProgressSignal, QValueTeacher};
use super::reward::Progress;
use crate::task::TaskId;

/// The learning-progress teacher: the generic Q-value teacher over [`LearningProgress`].
pub type LearningProgressTeacher = QValueTeacher<LearningProgress>;

/// Progress = fast EMA − slow EMA of the task's returns.
#[derive(Clone, Debug)]
pub struct LearningProgress {
    fast_rate: f64,
    slow_rate: f64,
    /// `(fast, slow)` per task; `None` until its first outcome.
    averages: Vec<Option<(f64, f64)>>,
}

impl LearningProgress {
    /// `slow_rate` < `fast_rate`, both in (0, 1] (checked by `TeacherConfig::validate`).
    pub fn new(n_tasks: usize, fast_rate: f64, slow_rate: f64) -> Self {
        Self {
            fast_rate,
            slow_rate,
            averages: vec![None; n_tasks],
        }
    }

    /// The `(fast, slow)` averages of each task, `None` before its first outcome.
    pub fn averages(&self) -> &[Option<(f64, f64)>] {
        &self.averages
    }
}

impl ProgressSignal for LearningProgress {
    const NAME: &'static str = "learning_progress";

    fn observe(&mut self, task: TaskId, _iteration: u64, mean_return: f64) -> Option<Progress> {
        let slot = &mut self.averages[task.0];
        let Some((fast, slow)) = slot else {
            *slot = Some((mean_return, mean_return));
            return None;
        };
        *fast += self.fast_rate * (mean_return - *fast);
        *slow += self.slow_rate * (mean_return - *slow);
        Some(Progress::exact(*fast - *slow))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::CostTracker;
    use crate::teacher::{MetaReward, Outcome, Policy, Teacher};

    fn outcome(task: usize, iteration: u64, mean_return: f64) -> Outcome {
        Outcome {
            task: TaskId(task),
            iteration,
            mean_return,
            cost: 1.0,
        }
    }

    #[test]
    fn hand_computed_emas() {
        // a_f = 0.5, a_s = 0.25, α = 0.5, β = 2, cost-aware, costs [1, 4].
        let mut t = LearningProgressTeacher::from_signal(
            LearningProgress::new(2, 0.5, 0.25),
            2,
            0.5,
            MetaReward {
                beta: 2.0,
                cost_aware: true,
                signed: false,
            },
            Policy::Boltzmann { temperature: 1.0 },
            CostTracker::fixed(vec![1.0, 4.0]),
        );
        t.observe(&outcome(0, 0, 1.0)); // baseline: f = s = 1, Q unchanged
        assert_eq!(t.signal().averages()[0], Some((1.0, 1.0)));
        assert_eq!(t.q_values(), vec![0.0, 0.0]);
        // x = 3: f = 1 + 0.5·2 = 2, s = 1 + 0.25·2 = 1.5, c = 0.5, r = 2·0.5 = 1, Q0 = 0.5.
        t.observe(&outcome(0, 1, 3.0));
        assert_eq!(t.signal().averages()[0], Some((2.0, 1.5)));
        assert_eq!(t.q_values()[0], 0.5);
        // x = 0: f = 2 − 1 = 1, s = 1.5 − 0.375 = 1.125, c = −0.125 → |c|: r = 0.25,
        // Q0 = 0.125 + 0.25 = 0.375.
        t.observe(&outcome(0, 2, 0.0));
        assert_eq!(t.signal().averages()[0], Some((1.0, 1.125)));
        assert_eq!(t.q_values()[0], 0.375);
        // Task 1 (cost 4): baseline 0, then x = 2: f = 1, s = 0.5, r = 2·0.5/4 = 0.25, Q1 = 0.125.
        t.observe(&outcome(1, 3, 0.0));
        t.observe(&outcome(1, 4, 2.0));
        assert_eq!(t.q_values(), vec![0.375, 0.125]);
        let (e0, e1) = (0.375f64.exp(), 0.125f64.exp());
        let p = t.probabilities();
        assert!((p[0] - e0 / (e0 + e1)).abs() < 1e-15, "{p:?}");
    }

    #[test]
    fn steady_ramp_converges_to_slope_times_lag_gap() {
        let mut s = LearningProgress::new(1, 0.2, 0.05);
        let g = 0.01;
        let mut c = 0.0;
        for k in 0..2000 {
            c = s
                .observe(TaskId(0), k, 5.0 + g * k as f64)
                .map_or(0.0, |p| p.value);
        }
        // g·(1/a_s − 1/a_f) = 0.01·(20 − 5) = 0.15, whatever the return's offset.
        assert!((c - 0.15).abs() < 1e-9, "{c}");
        let mut flat = LearningProgress::new(1, 0.2, 0.05);
        for k in 0..50 {
            let c = flat.observe(TaskId(0), k, -300.0).map_or(0.0, |p| p.value);
            assert_eq!(c, 0.0, "a flat curve far from 0 has no progress");
        }
    }
}
