//! TSCL Window teacher with the moving average (docs/method.md §3); FICL when cost-aware.
//!
//! The progress signal: per task a buffer of its last `k` (iteration, mean return) pairs; each
//! outcome of task `a` enters `a`'s buffer and the progress is `c(a)`, the least-squares slope of
//! return against iteration over the buffer (0 with fewer than 2 points), with its standard error
//! for the noise-aware option. The generic teacher (`q_value.rs`) turns it into
//! `r = β|c(a)|` (÷ `s(a)` when cost-aware) and `Q(a) ← αr + (1−α)Q(a)`. Unlike the public TSCL
//! code (raw slope as Q) this keeps the thesis' moving average.

use std::collections::VecDeque;

use super::policy::Policy;
use super::q_value::{ProgressSignal, QValueTeacher};
use super::reward::{least_squares_fit, least_squares_slope, MetaReward, Progress};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// The window teacher: the generic Q-value teacher over [`WindowSlope`].
pub type WindowTeacher = QValueTeacher<WindowSlope>;

/// Progress = the slope over each task's last `window` (iteration, return) pairs.
#[derive(Clone, Debug)]
pub struct WindowSlope {
    window: usize,
    buffers: Vec<VecDeque<(u64, f64)>>,
}

impl WindowSlope {
    /// `window` ≥ 2 pairs per task.
    pub fn new(n_tasks: usize, window: usize) -> Self {
        Self {
            window,
            // Not preallocated: `window` is any count a config gives (2^63 aborted here once).
            buffers: vec![VecDeque::new(); n_tasks],
        }
    }
}

fn points(buffer: &VecDeque<(u64, f64)>) -> impl Iterator<Item = (f64, f64)> + Clone + '_ {
    buffer.iter().map(|&(i, e)| (i as f64, e))
}

impl ProgressSignal for WindowSlope {
    const NAME: &'static str = "window";

    fn observe(&mut self, task: TaskId, iteration: u64, mean_return: f64) -> Option<Progress> {
        let buf = &mut self.buffers[task.0];
        if buf.len() == self.window {
            buf.pop_front();
        }
        buf.push_back((iteration, mean_return));
        Some(least_squares_fit(points(buf)))
    }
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
        Self::from_signal(
            WindowSlope::new(n_tasks, window),
            n_tasks,
            alpha,
            meta,
            policy,
            costs,
        )
    }

    /// The current slope `c(a)` of each task's buffer.
    pub fn slopes(&self) -> Vec<f64> {
        self.signal()
            .buffers
            .iter()
            .map(|b| least_squares_slope(points(b)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::teacher::{Outcome, Teacher};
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

    /// A standard normal draw (Box–Muller), for the noisy curves below.
    fn normal(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
        use rand::Rng;
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The progress a window-10 signal reports after 10 outcomes `y(i) + N(0, σ²)`, with `z`.
    fn noisy_progress(
        y: impl Fn(f64) -> f64,
        sigma: f64,
        z: f64,
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> f64 {
        let mut s = WindowSlope::new(1, 10);
        let mut last = None;
        for i in 0..10u64 {
            last = s.observe(TaskId(0), i, y(i as f64) + sigma * normal(rng));
        }
        last.unwrap().discounted(z)
    }

    #[test]
    fn noise_aware_progress_is_zero_on_flat_noise_and_positive_on_a_rise() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let draws = 2000;
        // Flat noisy curve: the raw |slope| is positive in expectation (≈ σ·√(12/k³)·√(2/π)
        // with Sxx = 82.5 here), the noise-aware one is exactly 0 unless |t| > 2, which a t
        // with 8 degrees of freedom exceeds in about 8% of draws.
        let (mut zero, mut raw, mut aware) = (0, 0.0, 0.0);
        for _ in 0..draws {
            let mut copy = rng.clone();
            raw += noisy_progress(|_| 0.3, 0.05, 0.0, &mut copy).abs();
            let c = noisy_progress(|_| 0.3, 0.05, 2.0, &mut rng);
            zero += usize::from(c == 0.0);
            aware += c.abs();
        }
        let expected_raw = 0.05 / 82.5f64.sqrt() * (2.0 / std::f64::consts::PI).sqrt();
        let raw = raw / draws as f64;
        assert!(
            (raw / expected_raw - 1.0).abs() < 0.1,
            "{raw} vs {expected_raw}"
        );
        assert!(zero as f64 > 0.85 * draws as f64, "{zero} of {draws} zero");
        assert!(aware / (draws as f64) < 0.15 * raw, "{aware} vs {raw}");
        // Steadily rising (0.05 per iteration, se = σ/√Sxx ≈ 0.0055): positive in every draw,
        // on average the slope less about z·se.
        let mut mean = 0.0;
        for _ in 0..200 {
            let c = noisy_progress(|i| 0.05 * i, 0.05, 2.0, &mut rng);
            assert!(c > 0.0, "{c}");
            mean += c / 200.0;
        }
        assert!((0.05 - 2.0 * 0.0055 - mean).abs() < 0.003, "{mean}");
    }
}
