//! The one Q-value teacher: a [`ProgressSignal`] per kind, one meta-reward, one Q update, one
//! sampling policy with its exploration options.
//!
//! On each valid outcome of task `a`: the cost tracker takes the outcome's cost, the signal folds
//! in `(iteration, mean return)` and may answer a progress `c` (with its standard error `se` when
//! the signal has one), the noise-aware option shrinks it to `sign(c)·max(0, |c| − z·se)`, the
//! meta-reward is `r = β|c|` (÷ `s(a)` when cost-aware, signed on request) and
//! `Q(a) ← αr + (1−α)Q(a)` (docs/method.md §3). Only the observed task's Q changes.
//!
//! Sampling: the policy (Boltzmann or ε-greedy) over Q — or, with the running temperature scale,
//! over `Q / S` with `S` the largest `|Q|` held so far — mixed with uniform by the exploration
//! floor `f`: `p ← (1 − f)·p + f/N`, so no task is below `f/N` whatever the Q values (docs/method.md §8.2).
//! `S` is a running maximum rather than a current spread so that it never shrinks: when every
//! curve flattens, `Q → 0`, `Q/S → 0` and sampling returns to uniform as docs/method.md §3 wants, where a
//! scale such as `max Q − min Q` would blow the noise of a flat curriculum up to full contrast.
//! Until some Q is non-zero, `S = 0` and Q (all zero) is used as it is.
//!
//! A signal may pin the next task (the naive teacher's open batch): `sample` then returns it
//! without a draw and [`Teacher::probabilities`] is one-hot on it.

use std::fmt::Debug;

use rand::RngCore;

use super::policy::{sample_index, with_floor, Policy, TemperatureScale};
use super::reward::{MetaReward, Progress};
use super::{Outcome, Teacher};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// What distinguishes the Q-value teachers: how an outcome becomes a progress.
pub trait ProgressSignal: Clone + Debug + Send {
    /// The kind's name, as in the config.
    const NAME: &'static str;
    /// Folds in one outcome of `task`; `Some(progress)` when `Q(task)` should be updated.
    fn observe(&mut self, task: TaskId, iteration: u64, mean_return: f64) -> Option<Progress>;
    /// A task the next sample must return without a policy draw, if any.
    fn pinned(&self) -> Option<TaskId> {
        None
    }
    /// Told which task a policy draw picked.
    fn drawn(&mut self, _task: TaskId) {}
}

/// The exploration and noise options every Q-value teacher has (defaults: docs/method.md §3 exactly).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QOptions {
    /// Exploration floor `f` in [0, 1]: `p ← (1 − f)·p + f/N`.
    pub floor: f64,
    /// Whether τ is in Q's units or relative to the largest |Q| so far.
    pub temperature_scale: TemperatureScale,
    /// `z` ≥ 0 of the noise-aware progress (0: off).
    pub progress_z: f64,
}

/// See the module docs.
#[derive(Clone, Debug)]
pub struct QValueTeacher<P> {
    signal: P,
    q: Vec<f64>,
    alpha: f64,
    meta: MetaReward,
    policy: Policy,
    options: QOptions,
    /// The largest |Q| held so far: the running temperature scale `S`.
    peak: f64,
    costs: CostTracker,
}

impl<P: ProgressSignal> QValueTeacher<P> {
    /// A teacher over `signal` with Q = 0 for `n_tasks` tasks and default options; `alpha` in
    /// (0, 1] (checked by `TeacherConfig::validate`).
    pub fn from_signal(
        signal: P,
        n_tasks: usize,
        alpha: f64,
        meta: MetaReward,
        policy: Policy,
        costs: CostTracker,
    ) -> Self {
        Self {
            signal,
            q: vec![0.0; n_tasks],
            alpha,
            meta,
            policy,
            options: QOptions::default(),
            peak: 0.0,
            costs,
        }
    }

    /// Sets the exploration and noise options.
    pub fn with_options(mut self, options: QOptions) -> Self {
        self.options = options;
        self
    }

    /// The progress signal and its state.
    pub fn signal(&self) -> &P {
        &self.signal
    }

    /// The running temperature scale `S` (largest |Q| so far).
    pub fn temperature_scale(&self) -> f64 {
        self.peak
    }

    /// The policy's distribution over Q (scaled when the scale is running), with the floor.
    fn policy_probabilities(&self) -> Vec<f64> {
        let p = match self.options.temperature_scale {
            TemperatureScale::Running if self.peak > 0.0 => {
                let scaled: Vec<f64> = self.q.iter().map(|q| q / self.peak).collect();
                self.policy.probabilities(&scaled)
            }
            _ => self.policy.probabilities(&self.q),
        };
        with_floor(p, self.options.floor)
    }
}

impl<P: ProgressSignal> Teacher for QValueTeacher<P> {
    fn name(&self) -> &'static str {
        P::NAME
    }

    fn n_tasks(&self) -> usize {
        self.q.len()
    }

    fn sample(&mut self, rng: &mut dyn RngCore) -> TaskId {
        if let Some(task) = self.signal.pinned() {
            return task;
        }
        let task = TaskId(sample_index(&self.policy_probabilities(), rng));
        self.signal.drawn(task);
        task
    }

    fn observe(&mut self, outcome: &Outcome) {
        if outcome.validate(self.n_tasks()).is_err() {
            return;
        }
        let a = outcome.task;
        self.costs.observe(a, outcome.cost);
        let Some(progress) = self
            .signal
            .observe(a, outcome.iteration, outcome.mean_return)
        else {
            return;
        };
        let c = progress.discounted(self.options.progress_z);
        let r = self.meta.reward(c, self.costs.cost(a));
        let q = &mut self.q[a.0];
        *q = self.alpha * r + (1.0 - self.alpha) * *q;
        self.peak = self.peak.max(q.abs());
    }

    fn probabilities(&self) -> Vec<f64> {
        match self.signal.pinned() {
            Some(task) => {
                let mut p = vec![0.0; self.n_tasks()];
                p[task.0] = 1.0;
                p
            }
            None => self.policy_probabilities(),
        }
    }

    fn q_values(&self) -> Vec<f64> {
        self.q.clone()
    }

    fn costs(&self) -> Vec<f64> {
        self.costs.costs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Progress = the return itself: lets a test set Q directly.
    #[derive(Clone, Debug)]
    struct Level;

    impl ProgressSignal for Level {
        const NAME: &'static str = "level";
        fn observe(&mut self, _: TaskId, _: u64, mean_return: f64) -> Option<Progress> {
            Some(Progress::exact(mean_return))
        }
    }

    fn teacher(n: usize, policy: Policy, options: QOptions) -> QValueTeacher<Level> {
        let meta = MetaReward {
            beta: 1.0,
            cost_aware: false,
            signed: true,
        };
        QValueTeacher::from_signal(
            Level,
            n,
            1.0,
            meta,
            policy,
            CostTracker::fixed(vec![1.0; n]),
        )
        .with_options(options)
    }

    fn set_q(t: &mut QValueTeacher<Level>, q: &[f64]) {
        for (i, &v) in q.iter().enumerate() {
            t.observe(&Outcome {
                task: TaskId(i),
                iteration: 0,
                mean_return: v,
                cost: 1.0,
            });
        }
        assert_eq!(t.q_values(), q, "α = 1: Q is the last progress");
    }

    #[test]
    fn floor_holds_for_any_q() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for policy in [
            Policy::Boltzmann { temperature: 1e-3 },
            Policy::EpsilonGreedy { epsilon: 0.0 },
        ] {
            for scale in [TemperatureScale::Absolute, TemperatureScale::Running] {
                for floor in [0.05, 0.3, 1.0] {
                    let options = QOptions {
                        floor,
                        temperature_scale: scale,
                        progress_z: 0.0,
                    };
                    for _ in 0..200 {
                        let mut t = teacher(5, policy, options);
                        let e = rng.random_range(-6..6);
                        let q: Vec<f64> = (0..5)
                            .map(|_| rng.random_range(-1.0..1.0) * 10f64.powi(e))
                            .collect();
                        set_q(&mut t, &q);
                        let p = t.probabilities();
                        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{p:?}");
                        let min = p.iter().copied().fold(f64::INFINITY, f64::min);
                        assert!(min >= floor / 5.0 * (1.0 - 1e-12), "{q:?} → {p:?}");
                    }
                }
            }
        }
        // Greedy over Q = [1, 0, 0, 0] with floor 0.2: the mixture by hand.
        let options = QOptions {
            floor: 0.2,
            ..QOptions::default()
        };
        let mut t = teacher(4, Policy::EpsilonGreedy { epsilon: 0.0 }, options);
        set_q(&mut t, &[1.0, 0.0, 0.0, 0.0]);
        let p = t.probabilities();
        assert!(
            (p[0] - 0.85).abs() < 1e-15 && (p[1] - 0.05).abs() < 1e-15,
            "{p:?}"
        );
    }

    #[test]
    fn running_scale_is_unit_free_and_flat_goes_uniform() {
        let running = QOptions {
            temperature_scale: TemperatureScale::Running,
            ..QOptions::default()
        };
        let boltzmann = Policy::Boltzmann { temperature: 0.5 };
        // The same Q in units 1 and 1e-6 gives the same distribution: softmax(Q/S / τ).
        let mut a = teacher(3, boltzmann, running);
        let mut b = teacher(3, boltzmann, running);
        set_q(&mut a, &[0.2, 1.0, 0.5]);
        set_q(&mut b, &[0.2e-6, 1e-6, 0.5e-6]);
        assert_eq!(a.temperature_scale(), 1.0);
        let (pa, pb) = (a.probabilities(), b.probabilities());
        let w = [(0.4f64).exp(), (2.0f64).exp(), 1.0f64.exp()];
        let z: f64 = w.iter().sum();
        for i in 0..3 {
            assert!((pa[i] - w[i] / z).abs() < 1e-15, "{pa:?}");
            assert!((pa[i] - pb[i]).abs() < 1e-12, "{pa:?} vs {pb:?}");
        }
        // Every curve flattens: Q → tiny, S keeps its peak, sampling is ≈ uniform (an absolute
        // τ of the same contrast would not be; a current-spread scale would blow it up).
        set_q(&mut a, &[1e-9, 3e-9, 2e-9]);
        assert_eq!(a.temperature_scale(), 1.0);
        for p in a.probabilities() {
            assert!((p - 1.0 / 3.0).abs() < 1e-7, "{p}");
        }
        // Before any progress S = 0: uniform, no division by zero.
        let t = teacher(3, boltzmann, running);
        assert_eq!(t.probabilities(), vec![1.0 / 3.0; 3]);
    }
}
