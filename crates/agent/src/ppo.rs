//! PPO (Schulman et al. 2017), read like CleanRL's `ppo_continuous_action.py`.
//!
//! [`Agent::update`], top to bottom: bootstrap values for truncations and cuts (one batched
//! pass) → reward scaling → GAE per segment → flatten to `b_*` ([`crate::batch`]) → epochs ×
//! shuffled minibatches `mb_*` → clipped surrogate, (clipped) value loss, entropy bonus
//! ([`crate::loss`], a pure function of tensors, tested against hand-computed values) → global
//! gradient-norm clip → Adam → optional target-KL stop. A NaN/inf in the loss or a gradient
//! abandons the update and restores the parameters, optimiser and statistics it started from.
//!
//! Each minibatch's forward and backward run as `ppo.minibatch_shards` shards on the rayon pool
//! ([`crate::shard`]): the one place the learner uses every CPU core well (benches/README.md
//! has the figures).

use rand::Rng;

use crate::agent::Agent;
use crate::batch::{Batch, Minibatch};
use crate::config::PpoConfig;
use crate::error::AgentError;
use crate::gae::gae;
use crate::grads::{global_grad_norm, scale_gradients};
use crate::loss::LossStats;
use crate::normalize::RewardScaler;
use crate::rollout::Rollout;
use crate::shard::minibatch_gradients;

/// CleanRL's logged quantities for one update. Losses, entropy, KLs and clip fraction are
/// means over every minibatch step taken (CleanRL logs the last minibatch's; the mean is
/// steadier for an iteration's single CSV row).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PpoMetrics {
    pub policy_loss: f32,
    pub value_loss: f32,
    pub entropy: f32,
    /// `mean(-log r)` (CleanRL's `old_approx_kl`).
    pub old_approx_kl: f32,
    /// `mean((r - 1) - log r)` (Schulman's k3 estimator, CleanRL's `approx_kl`).
    pub approx_kl: f32,
    /// Fraction of samples whose ratio was clipped.
    pub clipfrac: f32,
    /// `1 - Var(returns - values) / Var(returns)` over the batch (NaN when returns are constant).
    pub explained_variance: f32,
    /// Learning rate used (after annealing).
    pub learning_rate: f64,
    /// Mean global gradient norm before clipping.
    pub grad_norm: f32,
    /// Epochs run (fewer than configured after a target-KL stop).
    pub epochs: usize,
    /// Minibatch steps taken.
    pub minibatches: usize,
    /// Samples in the batch.
    pub samples: usize,
    /// The divisor applied to rewards (1 when reward scaling is off).
    pub reward_std: f32,
}

impl Agent {
    /// One PPO update on `rollout`. `progress` is the fraction of the training budget used
    /// before this update, in `[0, 1]`; with `anneal_lr` the learning rate is
    /// `learning_rate · (1 − progress)`.
    ///
    /// Afterwards the observation statistics absorb the rollout's vectors (used from the next
    /// `act` on). On error nothing changes: parameters, optimiser and statistics are as before.
    pub fn update(&mut self, rollout: &Rollout, progress: f64) -> Result<PpoMetrics, AgentError> {
        // Run on a worker of the rayon pool: from any other thread every minibatch's shards
        // would be handed to the pool and this thread parked until both were done, paying a
        // wake-up of a worker and of this thread in each minibatch (benches/README.md, training-speed
        // round 6). On a worker the first shard starts at once, on this thread.
        if rayon::current_thread_index().is_none() {
            return rayon::scope(|_| self.update(rollout, progress));
        }
        self.check_rollout(rollout)?;
        let cfg = self.ppo.clone();
        let n = rollout.len();

        // Values to bootstrap from at truncations and cuts, in one batched pass.
        let boot = self.values(
            &rollout.boot_vectors,
            &rollout.boot_images,
            rollout.num_boot(),
        )?;

        // Reward scaling by the running std of the discounted return (gym NormalizeReward).
        let mut scaler = self.reward_scaler.clone();
        let rewards = scaled_rewards(rollout, &mut scaler, &cfg);
        let reward_std = if cfg.scale_rewards { scaler.std() } else { 1.0 };

        // GAE per segment, then the whole rollout flattened to `b_*`.
        let (b_adv, b_ret) = advantages_and_returns(rollout, &rewards, &boot, &cfg);
        let b_vec = self.normalized(&rollout.vectors);
        let batch = Batch::new(rollout, b_vec, b_adv, b_ret, self.network.action_bound);

        let lr = if cfg.anneal_lr {
            cfg.learning_rate * (1.0 - progress.clamp(0.0, 1.0))
        } else {
            cfg.learning_rate
        };
        let backup = (self.model.clone(), self.optim.clone());
        let num_mb = n.div_ceil(cfg.minibatch_size);
        let mut idx: Vec<usize> = (0..n).collect();
        let mut sums = LossStats::<f64>::default();
        let (mut steps, mut epochs, mut grad_norm_sum) = (0usize, 0usize, 0.0f64);
        for epoch in 0..cfg.update_epochs {
            // Fisher–Yates with the agent's RNG.
            for i in (1..n).rev() {
                let j = self.rng.random_range(0..=i);
                idx.swap(i, j);
            }
            let mut epoch_kl = 0.0f64;
            for m in 0..num_mb {
                let mb = batch.minibatch(&idx[m * n / num_mb..(m + 1) * n / num_mb], cfg.norm_adv);
                let (stats, norm) = match self.minibatch_step(mb, lr, &cfg) {
                    Ok(done) => done,
                    Err(at) => {
                        self.model = backup.0;
                        self.optim = backup.1;
                        return Err(AgentError::NonFinite {
                            at: format!("{at} (epoch {epoch}, minibatch {m})"),
                        });
                    }
                };
                sums = sums.zip(stats, |acc, v| acc + v as f64);
                epoch_kl += stats.approx_kl as f64;
                grad_norm_sum += norm as f64;
                steps += 1;
            }
            epochs += 1;
            // Target-KL early stop (CleanRL checks after each epoch).
            if let Some(kl) = cfg.target_kl {
                if epoch_kl / num_mb as f64 > kl as f64 {
                    break;
                }
            }
        }
        let explained_variance = explained_variance(&batch.returns, &rollout.values);

        // Commit the statistics and the inference copy.
        if cfg.normalize_obs {
            self.obs_rms.update(&rollout.vectors);
        }
        self.reward_scaler = scaler;
        self.refresh_inference();
        self.updates += 1;
        let mean = |sum: f64| (sum / steps.max(1) as f64) as f32;
        Ok(PpoMetrics {
            policy_loss: mean(sums.policy_loss),
            value_loss: mean(sums.value_loss),
            entropy: mean(sums.entropy),
            old_approx_kl: mean(sums.old_approx_kl),
            approx_kl: mean(sums.approx_kl),
            clipfrac: mean(sums.clipfrac),
            explained_variance,
            learning_rate: lr,
            grad_norm: mean(grad_norm_sum),
            epochs,
            minibatches: steps,
            samples: n,
            reward_std,
        })
    }

    /// The rollout has this agent's shapes and every segment can be bootstrapped.
    fn check_rollout(&self, rollout: &Rollout) -> Result<(), AgentError> {
        if rollout.spec() != self.spec || rollout.action_dim() != self.action_dim {
            return Err(AgentError::Rollout(format!(
                "rollout holds {:?} observations and {} actions, the agent expects {:?} and {}",
                rollout.spec(),
                rollout.action_dim(),
                self.spec,
                self.action_dim
            )));
        }
        rollout.check_complete()
    }

    /// One minibatch step: loss gradients (sharded), global gradient-norm clip, Adam. Returns
    /// the loss statistics and the gradient norm before clipping, or, before stepping, the name
    /// of the first loss term or gradient that is not finite.
    fn minibatch_step(
        &mut self,
        mb: Minibatch,
        lr: f64,
        cfg: &PpoConfig,
    ) -> Result<(LossStats, f32), String> {
        let (mut grads, stats) = minibatch_gradients(&self.model, mb, self.spec, cfg, &self.device);
        if let Some(name) = stats.first_non_finite() {
            return Err(name.to_string());
        }
        let norm = global_grad_norm(&grads, &self.model).map_err(|p| format!("gradient of {p}"))?;
        // Global gradient-norm clipping (torch.nn.utils.clip_grad_norm_).
        if norm > cfg.max_grad_norm {
            scale_gradients(&mut grads, &self.model, cfg.max_grad_norm / (norm + 1e-6));
        }
        // Moved, not cloned, into the step: a parameter nothing else holds is updated in its
        // own buffer (see `crate::adam`) instead of being copied first. `update` holds the
        // backup it restores on error; `infer` stands in for the few instructions in between.
        let model = std::mem::replace(&mut self.model, self.infer.clone());
        self.model = self.optim.step(lr, model, grads);
        Ok((stats, norm))
    }
}

/// The rollout's rewards, scaled by `scaler` (which first observes them) when
/// `cfg.scale_rewards`.
fn scaled_rewards(rollout: &Rollout, scaler: &mut RewardScaler, cfg: &PpoConfig) -> Vec<f32> {
    let mut rewards = rollout.rewards.clone();
    if cfg.scale_rewards {
        for seg in &rollout.segments {
            let r: Vec<f32> = seg.steps.iter().map(|&t| rollout.rewards[t]).collect();
            let d: Vec<bool> = seg
                .steps
                .iter()
                .map(|&t| rollout.terminated[t] || rollout.truncated[t])
                .collect();
            scaler.observe(seg.env, &r, &d, cfg.gamma);
        }
        scaler.scale(&mut rewards, cfg.reward_clip);
    }
    rewards
}

/// GAE advantages and returns per segment, indexed by step. The value after a step is 0 after a
/// termination, the bootstrapped value of the final observation after a truncation, the next
/// step's value inside a segment, and the bootstrapped next observation at a cut.
fn advantages_and_returns(
    rollout: &Rollout,
    rewards: &[f32],
    boot: &[f32],
    cfg: &PpoConfig,
) -> (Vec<f32>, Vec<f32>) {
    let n = rollout.len();
    let mut b_adv = vec![0.0f32; n];
    let mut b_ret = vec![0.0f32; n];
    for seg in &rollout.segments {
        let len = seg.steps.len();
        let (mut r, mut v, mut nv) = (
            Vec::with_capacity(len),
            Vec::with_capacity(len),
            Vec::with_capacity(len),
        );
        let (mut term, mut end) = (Vec::with_capacity(len), Vec::with_capacity(len));
        for (j, &t) in seg.steps.iter().enumerate() {
            let last = j + 1 == len;
            let next = if rollout.terminated[t] {
                0.0
            } else if let Some(b) = rollout.final_obs[t] {
                boot[b]
            } else if !last {
                rollout.values[seg.steps[j + 1]]
            } else {
                seg.cut.map_or(0.0, |b| boot[b])
            };
            r.push(rewards[t]);
            v.push(rollout.values[t]);
            nv.push(next);
            term.push(rollout.terminated[t]);
            end.push(rollout.terminated[t] || rollout.truncated[t] || last);
        }
        let (adv, ret) = gae(&r, &v, &nv, &term, &end, cfg.gamma, cfg.gae_lambda);
        for (j, &t) in seg.steps.iter().enumerate() {
            b_adv[t] = adv[j];
            b_ret[t] = ret[j];
        }
    }
    (b_adv, b_ret)
}

/// `1 − Var(returns − values) / Var(returns)` (CleanRL's explained variance of the rollout's
/// value predictions), NaN when the returns are constant.
fn explained_variance(returns: &[f32], values: &[f32]) -> f32 {
    let var_y = variance(returns);
    let resid: Vec<f32> = returns.iter().zip(values).map(|(r, v)| r - v).collect();
    if var_y == 0.0 {
        f32::NAN
    } else {
        (1.0 - variance(&resid) / var_y) as f32
    }
}

fn variance(x: &[f32]) -> f64 {
    let n = x.len() as f64;
    let m = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    x.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / n
}
