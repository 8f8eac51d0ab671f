//! TSCL Sampling teacher (Matiisen et al.), a Thompson-sampling-like bandit.
//!
//! Per task a FIFO buffer of its last `k` meta-rewards `r = β|Δ|` (÷ `s(a)` when cost-aware;
//! `Δ` the change of return since the task was last trained, as in Online). `sample` draws one
//! reward uniformly from each buffer and picks the task with the largest draw (ties uniformly).
//! A task with an empty buffer draws +∞, so every task is tried (twice: its first outcome only
//! records a baseline) before the draws compete — Matiisen et al. draw 1 there, which assumes
//! returns in [0, 1].
//!
//! [`Teacher::probabilities`] is exact, not estimated: for each task `a` and each value `v` in its
//! buffer, the chance that every other task draws below `v`, with ties shared, computed from the
//! generating polynomial `Π_j (P_j(< v) + P_j(= v)·x)`. [`Teacher::q_values`] is the mean of each
//! buffer (0 when empty), for logging.

use std::collections::VecDeque;

use rand::{Rng, RngCore};

use super::reward::MetaReward;
use super::{Outcome, Teacher};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// See the module docs.
#[derive(Clone, Debug)]
pub struct SamplingTeacher {
    meta: MetaReward,
    costs: CostTracker,
    window: usize,
    last: Vec<Option<f64>>,
    rewards: Vec<VecDeque<f64>>,
}

impl SamplingTeacher {
    /// `window` ≥ 1 rewards kept per task.
    pub fn new(n_tasks: usize, window: usize, meta: MetaReward, costs: CostTracker) -> Self {
        Self {
            meta,
            costs,
            window,
            last: vec![None; n_tasks],
            // Not preallocated: `window` is any count a config gives.
            rewards: vec![VecDeque::new(); n_tasks],
        }
    }

    /// The values task `j` can draw, each with probability `1/len` (+∞ once if empty).
    fn support(&self, j: usize) -> Vec<f64> {
        if self.rewards[j].is_empty() {
            vec![f64::INFINITY]
        } else {
            self.rewards[j].iter().copied().collect()
        }
    }
}

impl Teacher for SamplingTeacher {
    fn name(&self) -> &'static str {
        "sampling"
    }

    fn n_tasks(&self) -> usize {
        self.rewards.len()
    }

    fn sample(&mut self, rng: &mut dyn RngCore) -> TaskId {
        let mut best = f64::NEG_INFINITY;
        let mut winners = Vec::new();
        for j in 0..self.n_tasks() {
            let s = self.support(j);
            let v = s[rng.random_range(0..s.len())];
            if v > best {
                best = v;
                winners.clear();
            }
            if v == best {
                winners.push(j);
            }
        }
        TaskId(winners[rng.random_range(0..winners.len())])
    }

    fn observe(&mut self, outcome: &Outcome) {
        if outcome.validate(self.n_tasks()).is_err() {
            return;
        }
        let a = outcome.task;
        self.costs.observe(a, outcome.cost);
        if let Some(prev) = self.last[a.0].replace(outcome.mean_return) {
            let r = self
                .meta
                .reward(outcome.mean_return - prev, self.costs.cost(a));
            let buf = &mut self.rewards[a.0];
            if buf.len() == self.window {
                buf.pop_front();
            }
            buf.push_back(r);
        }
    }

    fn probabilities(&self) -> Vec<f64> {
        let n = self.n_tasks();
        let supports: Vec<Vec<f64>> = (0..n).map(|j| self.support(j)).collect();
        (0..n)
            .map(|a| {
                let w = 1.0 / supports[a].len() as f64;
                supports[a]
                    .iter()
                    .map(|&v| {
                        // poly[k] = P(exactly k other tasks tie at v and none exceeds v).
                        let mut poly = vec![1.0];
                        for (_, s) in supports.iter().enumerate().filter(|(j, _)| *j != a) {
                            let len = s.len() as f64;
                            let below = s.iter().filter(|&&x| x < v).count() as f64 / len;
                            let equal = s.iter().filter(|&&x| x == v).count() as f64 / len;
                            let mut next = vec![0.0; poly.len() + 1];
                            for (k, c) in poly.iter().enumerate() {
                                next[k] += c * below;
                                next[k + 1] += c * equal;
                            }
                            poly = next;
                        }
                        w * poly
                            .iter()
                            .enumerate()
                            .map(|(k, c)| c / (k + 1) as f64)
                            .sum::<f64>()
                    })
                    .sum()
            })
            .collect()
    }

    fn q_values(&self) -> Vec<f64> {
        self.rewards
            .iter()
            .map(|b| {
                if b.is_empty() {
                    0.0
                } else {
                    b.iter().sum::<f64>() / b.len() as f64
                }
            })
            .collect()
    }

    fn costs(&self) -> Vec<f64> {
        self.costs.costs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn teacher() -> SamplingTeacher {
        SamplingTeacher::new(
            3,
            2,
            MetaReward {
                beta: 1.0,
                cost_aware: true,
                signed: false,
            },
            CostTracker::fixed(vec![1.0, 1.0, 2.0]),
        )
    }

    fn feed(t: &mut SamplingTeacher, task: usize, returns: &[f64]) {
        for (i, &e) in returns.iter().enumerate() {
            t.observe(&Outcome {
                task: TaskId(task),
                iteration: i as u64,
                mean_return: e,
                cost: 1.0,
            });
        }
    }

    #[test]
    fn exact_probabilities_by_hand() {
        let mut t = teacher();
        assert_eq!(t.probabilities(), vec![1.0 / 3.0; 3]);
        feed(&mut t, 0, &[0.0, 0.2, 0.6]); // rewards [0.2, 0.4]
        feed(&mut t, 1, &[0.0, 0.3]); // rewards [0.3]
                                      // Task 2 untried: draws +∞, always wins.
        assert_eq!(t.probabilities(), vec![0.0, 0.0, 1.0]);
        feed(&mut t, 2, &[0.0, 0.6]); // reward 0.6/2 = 0.3
        for q in t.q_values() {
            assert!((q - 0.3).abs() < 1e-15);
        }
        // Task 0 wins when it draws 0.4 (p 1/2). If it draws 0.2, tasks 1 and 2 tie at 0.3.
        let p = t.probabilities();
        assert!((p[0] - 0.5).abs() < 1e-15, "{p:?}");
        assert!((p[1] - 0.25).abs() < 1e-15 && (p[2] - 0.25).abs() < 1e-15);
        // Sampling frequencies match.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let n = 40_000;
        let mut counts = [0usize; 3];
        for _ in 0..n {
            counts[t.sample(&mut rng).0] += 1;
        }
        for i in 0..3 {
            let f = counts[i] as f64 / n as f64;
            assert!((f - p[i]).abs() < 0.01, "task {i}: {f} vs {}", p[i]);
        }
    }
}
