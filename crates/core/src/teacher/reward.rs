//! The pieces the Q-value teachers share: the least-squares slope, the (cost-aware) meta-reward
//! and the moving-average Q update with its policy.
//!
//! `r = β·|progress|` (TSCL, eq. 2.16) or `β·|progress| / s(a)` (FICL, eq. 3.2), signed without
//! the absolute value; `Q ← α·r + (1 − α)·Q` (eq. 2.15 / 3.1).

use rand::RngCore;

use super::policy::{sample_index, Policy};
use crate::cost::CostTracker;
use crate::task::TaskId;

/// Slope of the least-squares line through `(x, y)` points; 0 for fewer than 2 points or when
/// every x is equal.
pub fn least_squares_slope(points: impl Iterator<Item = (f64, f64)> + Clone) -> f64 {
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (x, y) in points.clone() {
        n += 1.0;
        sx += x;
        sy += y;
    }
    if n < 2.0 {
        return 0.0;
    }
    let (mx, my) = (sx / n, sy / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (x, y) in points {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
    }
    if sxx == 0.0 {
        0.0
    } else {
        sxy / sxx
    }
}

/// The meta-reward `r` of a learning-progress signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetaReward {
    /// Scale β > 0.
    pub beta: f64,
    /// Divide by the task's sampling cost (FICL).
    pub cost_aware: bool,
    /// Keep the sign of the progress instead of its absolute value.
    pub signed: bool,
}

impl MetaReward {
    /// `β·|progress|` (or signed), divided by `cost` when cost-aware.
    pub fn reward(&self, progress: f64, cost: f64) -> f64 {
        let p = if self.signed {
            progress
        } else {
            progress.abs()
        };
        let r = self.beta * p;
        if self.cost_aware {
            r / cost
        } else {
            r
        }
    }
}

/// Q-values with their moving-average update, policy and cost tracker.
#[derive(Clone, Debug)]
pub(crate) struct QCore {
    pub q: Vec<f64>,
    pub alpha: f64,
    pub meta: MetaReward,
    pub policy: Policy,
    pub costs: CostTracker,
}

impl QCore {
    pub fn new(
        n_tasks: usize,
        alpha: f64,
        meta: MetaReward,
        policy: Policy,
        costs: CostTracker,
    ) -> Self {
        Self {
            q: vec![0.0; n_tasks],
            alpha,
            meta,
            policy,
            costs,
        }
    }

    /// `Q(task) ← α·r + (1 − α)·Q(task)` with `r` the meta-reward of `progress` at the task's
    /// current cost. Returns `r`.
    pub fn update(&mut self, task: TaskId, progress: f64) -> f64 {
        let r = self.meta.reward(progress, self.costs.cost(task));
        let q = &mut self.q[task.0];
        *q = self.alpha * r + (1.0 - self.alpha) * *q;
        r
    }

    pub fn probabilities(&self) -> Vec<f64> {
        self.policy.probabilities(&self.q)
    }

    pub fn sample(&self, rng: &mut dyn RngCore) -> TaskId {
        TaskId(sample_index(&self.probabilities(), rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_by_hand() {
        // (1,1),(2,3),(4,4): x̄ = 7/3, ȳ = 8/3; Σ(x−x̄)(y−ȳ) = (20 − 1 + 20)/9 = 13/3,
        // Σ(x−x̄)² = (16 + 1 + 25)/9 = 14/3 → slope 13/14.
        let pts = [(1.0, 1.0), (2.0, 3.0), (4.0, 4.0)];
        let s = least_squares_slope(pts.iter().copied());
        assert!((s - 13.0 / 14.0).abs() < 1e-14, "{s}");
        assert_eq!(least_squares_slope([(3.0, 1.0)].iter().copied()), 0.0);
        assert_eq!(
            least_squares_slope([(3.0, 1.0), (3.0, 2.0)].iter().copied()),
            0.0
        );
        let s = least_squares_slope([(0.0, 5.0), (10.0, 0.0)].iter().copied());
        assert_eq!(s, -0.5);
    }

    #[test]
    fn meta_reward_variants() {
        let tscl = MetaReward {
            beta: 2.0,
            cost_aware: false,
            signed: false,
        };
        assert_eq!(tscl.reward(-0.25, 4.0), 0.5);
        let ficl = MetaReward {
            cost_aware: true,
            ..tscl
        };
        assert_eq!(ficl.reward(-0.25, 4.0), 0.125);
        let signed = MetaReward {
            signed: true,
            ..ficl
        };
        assert_eq!(signed.reward(-0.25, 4.0), -0.125);
    }
}
