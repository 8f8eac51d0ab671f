//! `gated`: a chain of tasks taken in a stated order, moving on when the student has learned
//! the current one — the hand-made curriculum of multi-fidelity and low-to-high transfer RL, as
//! a teacher so that it runs, resumes and is reported like the others.
//!
//! It samples only its current stage's task. It learns of progress from *gate observations*:
//! the success rate of a periodic evaluation of that task (the runner evaluates
//! [`Teacher::gate_task`] beside the target at every periodic evaluation, on its own seed
//! stream) and the decisions trained so far. The stage ends at the first gate observation at
//! which the mean success of its last `window` evaluations of this stage reaches `level`, or at
//! which the stage has trained `cap` decisions (so a stage can outrun its cap by less than one
//! evaluation interval); the last stage never ends. Training outcomes only feed the cost
//! tracker: the gate is cost-blind. Its state is a function of the gate observations it was
//! given, so a resumed run rebuilds it by replaying them.

use rand::RngCore;

use super::{GateObservation, Outcome, Teacher};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// The chain, its gate, and where it stands.
#[derive(Clone, Debug)]
pub struct GatedTeacher {
    n_tasks: usize,
    stages: Vec<TaskId>,
    level: f64,
    window: usize,
    cap: u64,
    stage: usize,
    /// Decisions trained when the current stage began.
    stage_start: u64,
    /// The current stage's evaluation success rates, oldest first.
    successes: Vec<f64>,
    costs: CostTracker,
}

impl GatedTeacher {
    /// `stages` non-empty with ids < `n_tasks`, `level` in (0, 1], `window` ≥ 1, `cap` ≥ 1
    /// (checked by `TeacherConfig::validate`).
    pub fn new(
        n_tasks: usize,
        stages: Vec<TaskId>,
        level: f64,
        window: usize,
        cap: u64,
        costs: CostTracker,
    ) -> Self {
        assert!(!stages.is_empty() && stages.iter().all(|t| t.0 < n_tasks));
        Self {
            n_tasks,
            stages,
            level,
            window: window.max(1),
            cap,
            stage: 0,
            stage_start: 0,
            successes: Vec::new(),
            costs,
        }
    }

    /// Index of the current stage in the chain.
    pub fn stage(&self) -> usize {
        self.stage
    }

    fn current(&self) -> TaskId {
        self.stages[self.stage]
    }

    /// Mean success of the current stage's last `window` evaluations (fewer while it has fewer);
    /// `None` before its first.
    fn trailing_mean(&self) -> Option<f64> {
        let last = &self.successes[self.successes.len().saturating_sub(self.window)..];
        (!last.is_empty()).then(|| last.iter().sum::<f64>() / last.len() as f64)
    }
}

impl Teacher for GatedTeacher {
    fn name(&self) -> &'static str {
        "gated"
    }

    fn n_tasks(&self) -> usize {
        self.n_tasks
    }

    fn sample(&mut self, _rng: &mut dyn RngCore) -> TaskId {
        self.current()
    }

    fn observe(&mut self, outcome: &Outcome) {
        if outcome.validate(self.n_tasks).is_ok() {
            self.costs.observe(outcome.task, outcome.cost);
        }
    }

    fn probabilities(&self) -> Vec<f64> {
        let mut p = vec![0.0; self.n_tasks];
        p[self.current().0] = 1.0;
        p
    }

    /// The current stage's trailing mean success (0 before its first evaluation), at its task.
    fn q_values(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.n_tasks];
        q[self.current().0] = self.trailing_mean().unwrap_or(0.0);
        q
    }

    fn costs(&self) -> Vec<f64> {
        self.costs.costs()
    }

    fn gate_task(&self) -> Option<TaskId> {
        Some(self.current())
    }

    fn observe_gate(&mut self, obs: &GateObservation) {
        if obs.task != self.current() || !obs.success.is_finite() {
            return;
        }
        self.successes.push(obs.success);
        if self.stage + 1 == self.stages.len() {
            return;
        }
        let learned = self.successes.len() >= self.window
            && self.trailing_mean().is_some_and(|m| m >= self.level);
        let capped = obs.decisions.saturating_sub(self.stage_start) >= self.cap;
        if learned || capped {
            self.stage += 1;
            self.stage_start = obs.decisions;
            self.successes.clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn teacher(cap: u64) -> GatedTeacher {
        let costs = CostTracker::measured(9, 0.1);
        GatedTeacher::new(9, vec![TaskId(0), TaskId(6), TaskId(8)], 0.8, 3, cap, costs)
    }

    fn gate(t: &mut GatedTeacher, task: usize, success: f64, decisions: u64) {
        t.observe_gate(&GateObservation {
            task: TaskId(task),
            success,
            decisions,
        });
    }

    #[test]
    fn a_stage_ends_when_its_trailing_mean_reaches_the_level() {
        let mut t = teacher(1_000_000);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        assert_eq!(t.sample(&mut rng), TaskId(0));
        assert_eq!(t.gate_task(), Some(TaskId(0)));
        // 1.0 and 0.9 are two evaluations: too few for a window of 3.
        gate(&mut t, 0, 1.0, 100);
        gate(&mut t, 0, 0.9, 200);
        assert_eq!(t.stage(), 0);
        // (1.0 + 0.9 + 0.6) / 3 = 0.83: reached.
        gate(&mut t, 0, 0.6, 300);
        assert_eq!(t.stage(), 1);
        assert_eq!(t.sample(&mut rng), TaskId(6));
        assert_eq!(t.probabilities()[6], 1.0);
        // Another task's evaluation is not this stage's.
        gate(&mut t, 0, 1.0, 400);
        gate(&mut t, 0, 1.0, 500);
        gate(&mut t, 0, 1.0, 600);
        assert_eq!(t.stage(), 1);
        // (0.7 + 0.9 + 0.7) / 3 = 0.77 < 0.8, then (0.9 + 0.7 + 0.9) / 3 = 0.83.
        for (s, d) in [(0.7, 700), (0.9, 800), (0.7, 900)] {
            gate(&mut t, 6, s, d);
        }
        assert_eq!(t.stage(), 1);
        gate(&mut t, 6, 0.9, 1000);
        assert_eq!(t.stage(), 2);
        // The last stage never ends.
        for d in 0..10 {
            gate(&mut t, 8, 1.0, 2000 + d);
        }
        assert_eq!((t.stage(), t.gate_task()), (2, Some(TaskId(8))));
        assert_eq!(t.q_values()[8], 1.0);
    }

    #[test]
    fn a_stage_ends_at_its_cap_counted_from_its_own_start() {
        let mut t = teacher(1000);
        gate(&mut t, 0, 0.0, 999);
        assert_eq!(t.stage(), 0);
        gate(&mut t, 0, 0.0, 1000);
        assert_eq!(t.stage(), 1, "1000 decisions in the stage");
        gate(&mut t, 6, 0.0, 1999);
        assert_eq!(t.stage(), 1, "999 decisions in the second stage");
        gate(&mut t, 6, 0.1, 2000);
        assert_eq!(t.stage(), 2);
    }

    #[test]
    fn on_a_synthetic_student_the_chain_advances_as_each_task_is_learned() {
        // A student whose success on stage k's task rises logistically with the decisions it
        // trained on that task (a slower rise for later stages), evaluated every 10k decisions.
        let mut t = teacher(200_000);
        let mut trained = [0u64; 9];
        let mut switches = Vec::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for step in 1..=60u64 {
            let task = t.sample(&mut rng);
            trained[task.0] += 10_000;
            let half = [20_000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 40_000.0, 0.0, 80_000.0][task.0];
            let success = 1.0 / (1.0 + (-(trained[task.0] as f64 - half) / 8_000.0).exp());
            let before = t.stage();
            gate(&mut t, task.0, success, step * 10_000);
            if t.stage() != before {
                switches.push((step * 10_000, success));
            }
        }
        assert_eq!(t.stage(), 2);
        assert_eq!(switches.len(), 2, "{switches:?}");
        // Each stage ends as soon as its last three evaluations average ≥ 0.8: later for the
        // slower task, and not at the cap.
        assert!(switches[0].0 < switches[1].0 - 30_000, "{switches:?}");
        assert!(switches[1].0 - switches[0].0 < 200_000, "{switches:?}");
        assert!(switches.iter().all(|&(_, s)| s >= 0.8), "{switches:?}");
    }
}
