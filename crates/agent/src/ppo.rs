//! PPO (Schulman et al. 2017), read like CleanRL's `ppo_continuous_action.py`.
//!
//! [`Agent::update`]: bootstrap values for truncations and cuts (one batched pass) → reward
//! scaling → GAE per segment → flatten to `b_*` → epochs × shuffled minibatches `mb_*` →
//! clipped surrogate, (clipped) value loss, entropy bonus → global gradient-norm clip → Adam →
//! optional target-KL stop. A NaN/inf in the loss or a gradient abandons the update and restores
//! the parameters, optimiser and statistics it started from. The loss itself is
//! [`ppo_loss`], a pure function of tensors, tested against hand-computed values.
//!
//! A minibatch's forward and backward run as `ppo.minibatch_shards` shards on the rayon pool
//! (gradients summed, weighted by shard size; tested equal to the whole minibatch's): the one
//! place the learner uses both CPU cores well (`ficl bench agent`: the PPO step at 64 samples
//! fell from 20–30 ms to 12–15 ms on 2 cores).

use std::ops::Range;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;
use rand::Rng;
use rayon::prelude::*;

use crate::agent::{model_inputs, Agent};
use crate::config::{ActionBound, PpoConfig};
use crate::distribution::{tanh_log_det, HALF_LN_2PI};
use crate::error::AgentError;
use crate::gae::gae;
use crate::network::ActorCritic;
use crate::rollout::Rollout;
use ficl_core::env::ObsSpec;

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

/// The tensors of one minibatch besides the network outputs.
pub(crate) struct Minibatch {
    /// Gaussian samples `[b, action_dim]`.
    pub samples: Tensor<2>,
    pub old_log_probs: Tensor<1>,
    pub old_values: Tensor<1>,
    pub advantages: Tensor<1>,
    pub returns: Tensor<1>,
}

/// Indices into the stats tensor returned by [`ppo_loss`].
pub(crate) mod stat {
    #[allow(dead_code)]
    pub const LOSS: usize = 0;
    pub const PG: usize = 1;
    pub const V: usize = 2;
    pub const ENT: usize = 3;
    pub const KL: usize = 4;
    pub const OLD_KL: usize = 5;
    pub const CLIPFRAC: usize = 6;
}

/// The PPO loss `pg − ent_coef·entropy + vf_coef·v_loss` for network outputs `mean` `[b, a]`,
/// `value` `[b, 1]` and `log_std` `[a]`, and detached statistics
/// `[loss, pg, v_loss, entropy, approx_kl, old_approx_kl, clipfrac]` (read with one sync).
///
/// `mb.old_log_probs` are Gaussian log-densities of the stored samples: with tanh squashing the
/// caller removes the correction, which depends on the sample only and cancels in the ratio.
pub(crate) fn ppo_loss(
    mean: Tensor<2>,
    value: Tensor<2>,
    log_std: Tensor<1>,
    mb: Minibatch,
    cfg: &PpoConfig,
) -> (Tensor<1>, Tensor<1>) {
    let [b, a] = mean.dims();
    let c = cfg.clip_coef;
    let ls = log_std.clone().unsqueeze::<2>();
    // log N(u; μ, σ) summed over action dimensions.
    let z = (mb.samples - mean) * ls.clone().neg().exp();
    let logp = (z.square().mul_scalar(-0.5) - ls)
        .sum_dim(1)
        .reshape([b])
        .sub_scalar(a as f32 * HALF_LN_2PI);
    let logratio = logp - mb.old_log_probs;
    let ratio = logratio.clone().exp();
    // Clipped surrogate (PPO paper eq. 7), as a loss to minimise.
    let neg_adv = mb.advantages.neg();
    let pg1 = neg_adv.clone() * ratio.clone();
    let pg2 = neg_adv * ratio.clone().clamp(1.0 - c, 1.0 + c);
    let pg = pg1.max_pair(pg2).mean();
    // Value loss, optionally clipped around the old values (CleanRL; Engstrom et al. 2020 §3).
    let v = value.reshape([b]);
    let v_loss = if cfg.clip_vloss {
        let unclipped = (v.clone() - mb.returns.clone()).square();
        let v_clipped = mb.old_values.clone() + (v - mb.old_values).clamp(-c, c);
        let clipped = (v_clipped - mb.returns).square();
        unclipped.max_pair(clipped).mean().mul_scalar(0.5)
    } else {
        (v - mb.returns).square().mean().mul_scalar(0.5)
    };
    // Entropy of the state-independent Gaussian: Σ (log σ + ½ + ½ ln 2π).
    let entropy = log_std.add_scalar(0.5 + HALF_LN_2PI).sum();
    let loss = pg.clone() - entropy.clone().mul_scalar(cfg.ent_coef)
        + v_loss.clone().mul_scalar(cfg.vf_coef);

    let lr = logratio.detach();
    let r = ratio.detach();
    let approx_kl = (r.clone().sub_scalar(1.0) - lr.clone()).mean();
    let old_approx_kl = lr.neg().mean();
    let clipfrac = r.sub_scalar(1.0).abs().greater_elem(c).float().mean();
    let stats = Tensor::cat(
        vec![
            loss.clone().detach(),
            pg.detach(),
            v_loss.detach(),
            entropy.detach(),
            approx_kl,
            old_approx_kl,
            clipfrac,
        ],
        0,
    );
    (loss, stats)
}

/// Squared L2 norm of every parameter's gradient, with the parameter's module path.
struct GradNorms<'a> {
    grads: &'a GradientsParams,
    path: Vec<String>,
    names: Vec<String>,
    squares: Vec<Tensor<1>>,
}

impl ModuleVisitor for GradNorms<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.get::<D>(param.id) {
            self.names.push(self.path.join("."));
            self.squares.push(g.square().sum());
        }
    }
}

/// Multiplies every gradient by `scale`.
struct GradScale<'a> {
    grads: &'a mut GradientsParams,
    scale: f32,
}

impl ModuleVisitor for GradScale<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.remove::<D>(param.id) {
            self.grads.register::<D>(param.id, g.mul_scalar(self.scale));
        }
    }
}

/// Global gradient norm (one sync), or the path of the first parameter whose gradient is not
/// finite.
fn global_grad_norm<M: Module>(grads: &GradientsParams, model: &M) -> Result<f32, String> {
    let mut v = GradNorms {
        grads,
        path: Vec::new(),
        names: Vec::new(),
        squares: Vec::new(),
    };
    model.visit(&mut v);
    if v.squares.is_empty() {
        return Ok(0.0);
    }
    let sq = Tensor::cat(v.squares, 0)
        .into_data()
        .try_to_vec::<f32>()
        .unwrap_or_default();
    if let Some(i) = sq.iter().position(|x| !x.is_finite()) {
        return Err(v.names[i].clone());
    }
    Ok(sq.iter().map(|&x| x as f64).sum::<f64>().sqrt() as f32)
}

fn variance(x: &[f32]) -> f64 {
    let n = x.len() as f64;
    let m = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    x.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / n
}

/// Advantage normalisation per minibatch (CleanRL: `(a - mean) / (std + 1e-8)`, unbiased std).
fn normalize_advantages(adv: &mut [f32]) {
    let n = adv.len();
    if n < 2 {
        return;
    }
    let m = adv.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
    let var = adv.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    let s = var.sqrt() + 1e-8;
    adv.iter_mut()
        .for_each(|a| *a = ((*a as f64 - m) / s) as f32);
}

/// One minibatch on the host, sample-major: normalised vectors, raw images, Gaussian samples,
/// stored log-probs (squash correction removed), values, advantages (normalised) and returns.
// Clone only for tests: in `update` each minibatch is built once and moved into its tensors.
#[cfg_attr(test, derive(Clone))]
struct HostMinibatch {
    vectors: Vec<f32>,
    images: Vec<u8>,
    samples: Vec<f32>,
    old_log_probs: Vec<f32>,
    old_values: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
}

impl HostMinibatch {
    fn len(&self) -> usize {
        self.old_log_probs.len()
    }

    /// Samples `r` as a minibatch of their own.
    fn shard(&self, r: Range<usize>) -> HostMinibatch {
        let b = self.len();
        let per = |len: usize| len / b.max(1);
        let rows = |v: &[f32], w: usize| v[r.start * w..r.end * w].to_vec();
        HostMinibatch {
            vectors: rows(&self.vectors, per(self.vectors.len())),
            images: {
                let w = per(self.images.len());
                self.images[r.start * w..r.end * w].to_vec()
            },
            samples: rows(&self.samples, per(self.samples.len())),
            old_log_probs: rows(&self.old_log_probs, 1),
            old_values: rows(&self.old_values, 1),
            advantages: rows(&self.advantages, 1),
            returns: rows(&self.returns, 1),
        }
    }
}

/// Forward, PPO loss scaled by `weight` and backward of `model` on `mb` (moved into the
/// tensors, not copied): the parameter gradients and the (unscaled) loss statistics, in the
/// order of [`stat`].
fn shard_pass(
    model: &ActorCritic,
    mb: HostMinibatch,
    weight: f32,
    spec: ObsSpec,
    cfg: &PpoConfig,
    dev: &Device,
) -> (GradientsParams, Vec<f32>) {
    let b = mb.len();
    let ad = mb.samples.len() / b.max(1);
    let t1 = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v, [b]), dev);
    let tensors = Minibatch {
        samples: Tensor::from_data(TensorData::new(mb.samples, [b, ad]), dev),
        old_log_probs: t1(mb.old_log_probs),
        old_values: t1(mb.old_values),
        advantages: t1(mb.advantages),
        returns: t1(mb.returns),
    };
    let (img, vec) = model_inputs(spec, mb.vectors, &mb.images, b, dev);
    let (mean, value) = model.forward(img, vec);
    let (loss, stats) = ppo_loss(mean, value, model.log_std.val(), tensors, cfg);
    let s = stats.into_data().try_to_vec::<f32>().unwrap_or_default();
    let loss = if weight == 1.0 {
        loss
    } else {
        loss.mul_scalar(weight)
    };
    (GradientsParams::from_grads(loss.backward(), model), s)
}

/// The same parameters as fresh autodiff leaves (same ids and data, new graph nodes), so that
/// a shard's graph shares no node with another's and burn keeps them in separate graphs, each
/// behind its own lock, instead of merging them into one.
struct FreshLeaves;

impl ModuleMapper for FreshLeaves {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.map(|t| t.detach().require_grad())
    }
}

/// Adds every gradient of `from` into `into` (parameters of `model`).
struct GradSum<'a> {
    into: &'a mut GradientsParams,
    from: &'a mut GradientsParams,
}

impl ModuleVisitor for GradSum<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.from.remove::<D>(param.id) {
            let sum = match self.into.remove::<D>(param.id) {
                Some(acc) => acc + g,
                None => g,
            };
            self.into.register::<D>(param.id, sum);
        }
    }
}

impl Agent {
    /// Gradients of the minibatch's mean PPO loss and its statistics. With
    /// `ppo.minibatch_shards` > 1 the minibatch is split into near-equal shards whose passes run
    /// on scoped threads, each on its own copy of the parameter leaves; shard gradients and
    /// statistics are summed with weights `shard size / minibatch size`, which makes them the
    /// whole minibatch's (every loss term and statistic is a mean over samples).
    fn minibatch_gradients(
        &self,
        mb: HostMinibatch,
        cfg: &PpoConfig,
    ) -> (GradientsParams, Vec<f32>) {
        let b = mb.len();
        let shards = cfg.minibatch_shards.clamp(1, b.max(1));
        if shards == 1 {
            return shard_pass(&self.model, mb, 1.0, self.spec, cfg, &self.device);
        }
        let parts: Vec<HostMinibatch> = (0..shards)
            .map(|k| mb.shard(k * b / shards..(k + 1) * b / shards))
            .collect();
        let models: Vec<ActorCritic> = parts
            .iter()
            .map(|_| self.model.clone().map(&mut FreshLeaves))
            .collect();
        let (spec, dev) = (self.spec, &self.device);
        let results: Vec<(GradientsParams, Vec<f32>, f32)> = parts
            .into_par_iter()
            .zip(models)
            .map(|(part, model)| {
                let weight = part.len() as f32 / b as f32;
                let (g, s) = shard_pass(&model, part, weight, spec, cfg, dev);
                (g, s, weight)
            })
            .collect();
        let mut grads = GradientsParams::new();
        let mut stats = vec![0.0f32; 7];
        for (mut g, s, w) in results {
            self.model.visit(&mut GradSum {
                into: &mut grads,
                from: &mut g,
            });
            // A shard whose statistics could not be read (empty) poisons them with NaN, which
            // the caller reports as a non-finite loss.
            for (acc, v) in stats
                .iter_mut()
                .zip(s.iter().chain(std::iter::repeat(&f32::NAN)))
            {
                *acc += w * v;
            }
        }
        (grads, stats)
    }

    /// One PPO update on `rollout`. `progress` is the fraction of the training budget used
    /// before this update, in `[0, 1]`; with `anneal_lr` the learning rate is
    /// `learning_rate · (1 − progress)`.
    ///
    /// Afterwards the observation statistics absorb the rollout's vectors (used from the next
    /// `act` on). On error nothing changes: parameters, optimiser and statistics are as before.
    pub fn update(&mut self, rollout: &Rollout, progress: f64) -> Result<PpoMetrics, AgentError> {
        if rollout.spec() != self.spec || rollout.action_dim() != self.action_dim {
            return Err(AgentError::Rollout(format!(
                "rollout holds {:?} observations and {} actions, the agent expects {:?} and {}",
                rollout.spec(),
                rollout.action_dim(),
                self.spec,
                self.action_dim
            )));
        }
        rollout.check_complete()?;
        let cfg = self.ppo.clone();
        let bound = self.network.action_bound;
        let n = rollout.len();
        let (vl, il, ad) = (self.spec.vector_len, self.spec.image_len(), self.action_dim);

        // Values to bootstrap from at truncations and cuts, in one batched pass.
        let boot = self.values(
            &rollout.boot_vectors,
            &rollout.boot_images,
            rollout.num_boot(),
        )?;

        // Reward scaling by the running std of the discounted return (gym NormalizeReward).
        let mut scaler = self.reward_scaler.clone();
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
        let reward_std = if cfg.scale_rewards { scaler.std() } else { 1.0 };

        // GAE per segment; b_* arrays are indexed by step.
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

        let b_vec = self.normalized(&rollout.vectors);
        let lr = if cfg.anneal_lr {
            cfg.learning_rate * (1.0 - progress.clamp(0.0, 1.0))
        } else {
            cfg.learning_rate
        };
        let backup = (self.model.clone(), self.optim.clone());
        let restore = |agent: &mut Agent, at: String| {
            agent.model = backup.0.clone();
            agent.optim = backup.1.clone();
            AgentError::NonFinite { at }
        };

        let num_mb = n.div_ceil(cfg.minibatch_size);
        let mut idx: Vec<usize> = (0..n).collect();
        let mut sums = [0.0f64; 7];
        let (mut steps, mut epochs, mut grad_norm_sum) = (0usize, 0usize, 0.0f64);
        for epoch in 0..cfg.update_epochs {
            // Fisher–Yates with the agent's RNG.
            for i in (1..n).rev() {
                let j = self.rng.random_range(0..=i);
                idx.swap(i, j);
            }
            let mut epoch_kl = 0.0f64;
            for m in 0..num_mb {
                let mb_idx = &idx[m * n / num_mb..(m + 1) * n / num_mb];
                let b = mb_idx.len();
                let mut mb_vec = Vec::with_capacity(b * vl);
                let mut mb_img = Vec::with_capacity(b * il);
                let mut mb_u = Vec::with_capacity(b * ad);
                let (mut mb_lp, mut mb_v, mut mb_adv, mut mb_ret) = (
                    Vec::with_capacity(b),
                    Vec::with_capacity(b),
                    Vec::with_capacity(b),
                    Vec::with_capacity(b),
                );
                for &t in mb_idx {
                    mb_vec.extend_from_slice(&b_vec[t * vl..(t + 1) * vl]);
                    mb_img.extend_from_slice(&rollout.images[t * il..(t + 1) * il]);
                    mb_u.extend_from_slice(&rollout.samples[t * ad..(t + 1) * ad]);
                    // The stored log-prob of a squashed action includes −Σ log(1 − tanh²u);
                    // it depends on u only, so it is removed here and the ratio compares the
                    // Gaussian densities.
                    let lp = rollout.log_probs[t];
                    mb_lp.push(match bound {
                        ActionBound::Clip => lp,
                        ActionBound::Tanh => {
                            lp + tanh_log_det(&rollout.samples[t * ad..(t + 1) * ad])
                        }
                    });
                    mb_v.push(rollout.values[t]);
                    mb_adv.push(b_adv[t]);
                    mb_ret.push(b_ret[t]);
                }
                if cfg.norm_adv {
                    normalize_advantages(&mut mb_adv);
                }
                let host = HostMinibatch {
                    vectors: mb_vec,
                    images: mb_img,
                    samples: mb_u,
                    old_log_probs: mb_lp,
                    old_values: mb_v,
                    advantages: mb_adv,
                    returns: mb_ret,
                };
                let (mut grads, s) = self.minibatch_gradients(host, &cfg);
                if let Some(k) = s.iter().position(|x| !x.is_finite()) {
                    let names = [
                        "total loss",
                        "policy loss",
                        "value loss",
                        "entropy",
                        "approx_kl",
                        "old_approx_kl",
                        "clipfrac",
                    ];
                    return Err(restore(
                        self,
                        format!("{} (epoch {epoch}, minibatch {m})", names[k]),
                    ));
                }
                let norm = match global_grad_norm(&grads, &self.model) {
                    Ok(v) => v,
                    Err(p) => {
                        return Err(restore(
                            self,
                            format!("gradient of {p} (epoch {epoch}, minibatch {m})"),
                        ))
                    }
                };
                // Global gradient-norm clipping (torch.nn.utils.clip_grad_norm_).
                if norm > cfg.max_grad_norm {
                    let scale = cfg.max_grad_norm / (norm + 1e-6);
                    self.model.visit(&mut GradScale {
                        grads: &mut grads,
                        scale,
                    });
                }
                let model = self.model.clone();
                self.model = self.optim.step(lr, model, grads);
                for (acc, v) in sums.iter_mut().zip(&s) {
                    *acc += *v as f64;
                }
                epoch_kl += s[stat::KL] as f64;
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

        // Explained variance of the rollout's value predictions (CleanRL).
        let var_y = variance(&b_ret);
        let resid: Vec<f32> = b_ret
            .iter()
            .zip(&rollout.values)
            .map(|(r, v)| r - v)
            .collect();
        let explained_variance = if var_y == 0.0 {
            f32::NAN
        } else {
            (1.0 - variance(&resid) / var_y) as f32
        };

        // Commit the statistics and the inference copy.
        if cfg.normalize_obs {
            self.obs_rms.update(&rollout.vectors);
        }
        self.reward_scaler = scaler;
        self.refresh_inference();
        self.updates += 1;
        let mean = |k: usize| (sums[k] / steps.max(1) as f64) as f32;
        Ok(PpoMetrics {
            policy_loss: mean(stat::PG),
            value_loss: mean(stat::V),
            entropy: mean(stat::ENT),
            old_approx_kl: mean(stat::OLD_KL),
            approx_kl: mean(stat::KL),
            clipfrac: mean(stat::CLIPFRAC),
            explained_variance,
            learning_rate: lr,
            grad_norm: (grad_norm_sum / steps.max(1) as f64) as f32,
            epochs,
            minibatches: steps,
            samples: n,
            reward_std,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t1(v: &[f32], dev: &Device) -> Tensor<1> {
        Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), dev)
    }

    /// Every parameter gradient, in visiting order, flattened.
    struct CollectGrads<'a> {
        grads: &'a GradientsParams,
        out: Vec<Vec<f32>>,
    }

    impl ModuleVisitor for CollectGrads<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let g = self
                .grads
                .get::<D>(param.id)
                .expect("every parameter has a gradient");
            self.out.push(g.into_data().try_to_vec::<f32>().unwrap());
        }
    }

    #[test]
    fn sharded_minibatch_gradients_equal_the_whole_minibatch() {
        use crate::config::NetworkConfig;
        use rand::SeedableRng;
        let spec = ObsSpec {
            vector_len: 3,
            image: Some((16, 16)),
        };
        let (b, ad) = (13, 2); // 13 does not split evenly: shards of 4/4/5 or 6/7.
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut f = |len: usize, lo: f32, hi: f32| -> Vec<f32> {
            (0..len).map(|_| rng.random_range(lo..hi)).collect()
        };
        let mb = HostMinibatch {
            vectors: f(b * 3, -1.0, 1.0),
            images: f(b * 16 * 16 * 3, 0.0, 255.0)
                .iter()
                .map(|&x| x as u8)
                .collect(),
            samples: f(b * ad, -1.0, 1.0),
            old_log_probs: f(b, -3.0, -1.0),
            old_values: f(b, -1.0, 1.0),
            advantages: f(b, -2.0, 2.0),
            returns: f(b, -1.0, 1.0),
        };
        let grads_and_stats = |shards: usize| {
            let ppo = PpoConfig {
                minibatch_shards: shards,
                ..Default::default()
            };
            let agent = Agent::new(&NetworkConfig::default(), &ppo, spec, ad, 5).unwrap();
            let (g, s) = agent.minibatch_gradients(mb.clone(), &ppo);
            let mut c = CollectGrads {
                grads: &g,
                out: Vec::new(),
            };
            agent.model.visit(&mut c);
            (c.out, s)
        };
        let (whole, s1) = grads_and_stats(1);
        assert!(whole.len() >= 10, "{} parameters", whole.len());
        for shards in [2, 3] {
            let (sharded, s) = grads_and_stats(shards);
            assert_eq!(sharded.len(), whole.len());
            for (k, (a, b)) in whole.iter().zip(&sharded).enumerate() {
                let scale = a.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
                let d = a
                    .iter()
                    .zip(b)
                    .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
                assert!(
                    d <= 1e-4 * scale,
                    "{shards} shards, parameter {k}: {d} (scale {scale})"
                );
            }
            for (k, (a, b)) in s1.iter().zip(&s).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-5 * a.abs().max(1.0),
                    "stat {k}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn clipped_loss_on_a_toy_batch_matches_hand_computation() {
        let dev = Device::flex();
        // Two samples, 1-D action, σ = 1 (log_std 0), μ = 0.
        // Sample 0: u = 0 → log p = −½ ln 2π; old log p chosen so that ratio = 1.5.
        // Sample 1: u = 1 → log p = −½ − ½ ln 2π; ratio = 0.6.
        let lp0 = -HALF_LN_2PI;
        let lp1 = -0.5 - HALF_LN_2PI;
        let old = [lp0 - 1.5f32.ln(), lp1 - 0.6f32.ln()];
        let toy = || Minibatch {
            samples: Tensor::from_data(TensorData::new(vec![0.0f32, 1.0], [2, 1]), &dev),
            old_log_probs: t1(&old, &dev),
            old_values: t1(&[0.0, 1.0], &dev),
            advantages: t1(&[2.0, -1.0], &dev),
            returns: t1(&[1.0, 0.0], &dev),
        };
        let mean = Tensor::<2>::zeros([2, 1], &dev);
        let value = Tensor::from_data(TensorData::new(vec![0.5f32, 0.5], [2, 1]), &dev);
        let cfg = PpoConfig {
            clip_coef: 0.2,
            ent_coef: 0.01,
            vf_coef: 0.5,
            clip_vloss: true,
            ..Default::default()
        };
        let (loss, stats) = ppo_loss(
            mean.clone(),
            value.clone(),
            Tensor::zeros([1], &dev),
            toy(),
            &cfg,
        );
        let s = stats.into_data().try_to_vec::<f32>().unwrap();
        // pg: sample 0: max(−2·1.5, −2·1.2) = −2.4; sample 1: max(1·0.6, 1·0.8) = 0.8;
        //     mean = −0.8.
        assert!((s[stat::PG] + 0.8).abs() < 1e-5, "pg {}", s[stat::PG]);
        // v: sample 0: unclipped (0.5−1)² = 0.25, clipped v = 0 + clamp(0.5, ±0.2) = 0.2 →
        //    (0.2−1)² = 0.64 → 0.64; sample 1: unclipped 0.25, clipped 1 + clamp(−0.5) = 0.8 →
        //    0.64 → 0.64; v_loss = ½ · 0.64 = 0.32.
        assert!((s[stat::V] - 0.32).abs() < 1e-5, "v {}", s[stat::V]);
        // entropy of N(0, 1): 1.4189385.
        assert!((s[stat::ENT] - 1.418_938_5).abs() < 1e-5);
        // total = −0.8 − 0.01·1.4189385 + 0.5·0.32 = −0.65418939
        assert!((s[stat::LOSS] + 0.654_189_4).abs() < 1e-5);
        assert!((loss.into_scalar::<f32>() + 0.654_189_4).abs() < 1e-5);
        // approx_kl: ((1.5−1) − ln 1.5 + (0.6−1) − ln 0.6) / 2 = (0.0945349 + 0.1108256) / 2
        assert!(
            (s[stat::KL] - 0.102_680_3).abs() < 1e-5,
            "kl {}",
            s[stat::KL]
        );
        // old_approx_kl: −(ln 1.5 + ln 0.6) / 2 = 0.0526803
        assert!((s[stat::OLD_KL] - 0.052_680_3).abs() < 1e-5);
        assert_eq!(s[stat::CLIPFRAC], 1.0);
        // Without value clipping: ½ · mean(0.25, 0.25) = 0.125.
        let cfg = PpoConfig {
            clip_vloss: false,
            ..cfg
        };
        let (_, stats) = ppo_loss(mean, value, Tensor::zeros([1], &dev), toy(), &cfg);
        let s = stats.into_data().try_to_vec::<f32>().unwrap();
        assert!((s[stat::V] - 0.125).abs() < 1e-5);
    }

    #[test]
    fn advantage_normalisation_uses_unbiased_std() {
        let mut a = [1.0f32, 2.0, 3.0];
        normalize_advantages(&mut a);
        assert!((a[0] + 1.0).abs() < 1e-6 && a[1].abs() < 1e-6 && (a[2] - 1.0).abs() < 1e-6);
    }
}
