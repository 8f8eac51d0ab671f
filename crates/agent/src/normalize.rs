//! Running statistics: the vector-observation normaliser and the reward scaler.
//!
//! [`RunningMeanStd`] is the parallel (Chan et al.) mean/variance update of gym's
//! `RunningMeanStd`, starting from `count = 1e-4`. [`RewardScaler`] is gym's `NormalizeReward`:
//! rewards are divided by the running std of the discounted return, kept per environment and
//! reset at episode ends. Both are saved in the checkpoint. Plain `f64` arithmetic, no tensors.

/// Mean and variance of a stream of `dim`-vectors.
#[derive(Clone, Debug, PartialEq)]
pub struct RunningMeanStd {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

/// Added to the variance before the square root (gym's ε).
const VAR_EPS: f64 = 1e-8;

impl RunningMeanStd {
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Fold in a batch of `xs.len() / dim` row-major vectors.
    pub fn update(&mut self, xs: &[f32]) {
        let dim = self.dim();
        if dim == 0 || xs.is_empty() {
            return;
        }
        let n = xs.len() / dim;
        let mut bmean = vec![0.0f64; dim];
        for row in xs.chunks_exact(dim) {
            bmean.iter_mut().zip(row).for_each(|(m, &x)| *m += x as f64);
        }
        bmean.iter_mut().for_each(|m| *m /= n as f64);
        let mut bvar = vec![0.0f64; dim];
        for row in xs.chunks_exact(dim) {
            for ((v, &x), &m) in bvar.iter_mut().zip(row).zip(&bmean) {
                *v += (x as f64 - m).powi(2);
            }
        }
        bvar.iter_mut().for_each(|v| *v /= n as f64);
        let (na, nb) = (self.count, n as f64);
        let tot = na + nb;
        for i in 0..dim {
            let delta = bmean[i] - self.mean[i];
            let m2 = self.var[i] * na + bvar[i] * nb + delta * delta * na * nb / tot;
            self.mean[i] += delta * nb / tot;
            self.var[i] = m2 / tot;
        }
        self.count = tot;
    }

    /// `clip((x - mean) / sqrt(var + ε), ±clip)` in place, row by row.
    pub fn normalize(&self, xs: &mut [f32], clip: f32) {
        let dim = self.dim();
        if dim == 0 {
            return;
        }
        let inv: Vec<f64> = self
            .var
            .iter()
            .map(|v| 1.0 / (v + VAR_EPS).sqrt())
            .collect();
        for row in xs.chunks_exact_mut(dim) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&inv) {
                *x = (((*x as f64 - m) * s) as f32).clamp(-clip, clip);
            }
        }
    }
}

/// Scales rewards by the running std of the per-environment discounted return.
#[derive(Clone, Debug, PartialEq)]
pub struct RewardScaler {
    pub stats: RunningMeanStd,
    /// Discounted return so far of each environment's current episode.
    pub returns: Vec<f64>,
}

impl Default for RewardScaler {
    fn default() -> Self {
        Self {
            stats: RunningMeanStd::new(1),
            returns: Vec::new(),
        }
    }
}

impl RewardScaler {
    /// Advance environment `env`'s discounted returns over its `rewards` (`done[t]`: the episode
    /// ended after step t), fold them into the statistics, and return nothing: call
    /// [`RewardScaler::scale`] once every segment of the rollout has been observed.
    pub fn observe(&mut self, env: usize, rewards: &[f32], done: &[bool], gamma: f32) {
        if self.returns.len() <= env {
            self.returns.resize(env + 1, 0.0);
        }
        let mut rets = Vec::with_capacity(rewards.len());
        let mut g = self.returns[env];
        for (&r, &d) in rewards.iter().zip(done) {
            g = g * gamma as f64 + r as f64;
            rets.push(g as f32);
            if d {
                g = 0.0;
            }
        }
        self.returns[env] = g;
        self.stats.update(&rets);
    }

    /// The current divisor, `sqrt(var + ε)`.
    pub fn std(&self) -> f32 {
        (self.stats.var[0] + VAR_EPS).sqrt() as f32
    }

    /// `clip(r / std, ±clip)` in place.
    pub fn scale(&self, rewards: &mut [f32], clip: f32) {
        let s = self.std();
        rewards
            .iter_mut()
            .for_each(|r| *r = (*r / s).clamp(-clip, clip));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_stats_match_batch_statistics() {
        let mut rms = RunningMeanStd::new(2);
        let xs = [1.0f32, 10.0, 3.0, 20.0, 5.0, 30.0, 7.0, 40.0];
        rms.update(&xs[..4]);
        rms.update(&xs[4..]);
        // Population stats of [1,3,5,7] and [10,20,30,40] (count 1e-4 prior is negligible).
        assert!((rms.mean[0] - 4.0).abs() < 1e-3 && (rms.mean[1] - 25.0).abs() < 1e-2);
        assert!((rms.var[0] - 5.0).abs() < 1e-2 && (rms.var[1] - 125.0).abs() < 1e-1);
        assert!((rms.count - 4.0).abs() < 1e-3);
        let mut x = [4.0f32, 25.0 + 3.0 * 125f32.sqrt()];
        rms.normalize(&mut x, 2.0);
        assert!(x[0].abs() < 1e-3);
        assert_eq!(x[1], 2.0, "clipped");
    }

    #[test]
    fn reward_scaler_tracks_discounted_returns_and_resets_at_done() {
        let mut s = RewardScaler::default();
        // Returns: 1, 1 + 0.5·1 = 1.5, then reset: 2 → observed [1, 1.5, 2].
        s.observe(0, &[1.0, 1.0, 2.0], &[false, true, false], 0.5);
        assert_eq!(s.returns[0], 2.0);
        let var = ((1.0f64 - 1.5).powi(2) + 0.0 + 0.25) / 3.0;
        assert!((s.stats.var[0] - var).abs() < 1e-3);
        let mut r = [1.0f32];
        s.scale(&mut r, 10.0);
        assert!((r[0] - 1.0 / var.sqrt() as f32).abs() < 1e-2);
    }
}
