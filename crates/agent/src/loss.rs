//! The PPO loss of one minibatch as a pure function of tensors ([`ppo_loss`]): clipped
//! surrogate (PPO paper eq. 7), (clipped) value loss, entropy bonus, and the statistics CleanRL
//! logs ([`LossStats`]), tested against hand-computed values.
//!
//! It knows tensors and the `[ppo]` coefficients only: `ppo` drives the update, `shard` runs
//! this loss's forward and backward on parts of a minibatch.

use burn::prelude::*;

use crate::config::PpoConfig;
use crate::distribution::HALF_LN_2PI;

/// The tensors of one minibatch that the loss needs besides the network outputs.
pub(crate) struct LossInputs {
    /// Gaussian samples `[b, action_dim]`.
    pub samples: Tensor<2>,
    pub old_log_probs: Tensor<1>,
    pub old_values: Tensor<1>,
    pub advantages: Tensor<1>,
    pub returns: Tensor<1>,
}

/// The PPO loss `pg − ent_coef·entropy + vf_coef·v_loss` for network outputs `mean` `[b, a]`,
/// `value` `[b, 1]` and `log_std` `[a]`, and its detached statistics (read them with
/// [`LossStats::read`], one sync).
///
/// `mb.old_log_probs` are Gaussian log-densities of the stored samples: with tanh squashing the
/// caller removes the correction, which depends on the sample only and cancels in the ratio.
pub(crate) fn ppo_loss(
    mean: Tensor<2>,
    value: Tensor<2>,
    log_std: Tensor<1>,
    mb: LossInputs,
    cfg: &PpoConfig,
) -> (Tensor<1>, LossStats<Tensor<1>>) {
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
    let stats = LossStats {
        loss: loss.clone().detach(),
        policy_loss: pg.detach(),
        value_loss: v_loss.detach(),
        entropy: entropy.detach(),
        approx_kl: (r.clone().sub_scalar(1.0) - lr.clone()).mean(),
        old_approx_kl: lr.neg().mean(),
        clipfrac: r.sub_scalar(1.0).abs().greater_elem(c).float().mean(),
    };
    (loss, stats)
}

/// The loss and its parts for one minibatch, each a mean over its samples: one-element tensors
/// while on the device, `f32` once read, `f64` sums over an update.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct LossStats<T = f32> {
    pub loss: T,
    pub policy_loss: T,
    pub value_loss: T,
    pub entropy: T,
    pub approx_kl: T,
    pub old_approx_kl: T,
    pub clipfrac: T,
}

impl<T> LossStats<T> {
    /// Each statistic's name for error messages, in the order of [`Self::into_array`].
    const NAMES: [&'static str; 7] = [
        "total loss",
        "policy loss",
        "value loss",
        "entropy",
        "approx_kl",
        "old_approx_kl",
        "clipfrac",
    ];

    fn into_array(self) -> [T; 7] {
        [
            self.loss,
            self.policy_loss,
            self.value_loss,
            self.entropy,
            self.approx_kl,
            self.old_approx_kl,
            self.clipfrac,
        ]
    }

    fn from_array(
        [loss, policy_loss, value_loss, entropy, approx_kl, old_approx_kl, clipfrac]: [T; 7],
    ) -> Self {
        LossStats {
            loss,
            policy_loss,
            value_loss,
            entropy,
            approx_kl,
            old_approx_kl,
            clipfrac,
        }
    }

    /// `f` applied to each pair of corresponding statistics.
    pub fn zip<U, V>(self, other: LossStats<U>, mut f: impl FnMut(T, U) -> V) -> LossStats<V> {
        let mut other = other.into_array().into_iter();
        LossStats::from_array(
            self.into_array()
                .map(|a| f(a, other.next().expect("7 stats"))),
        )
    }
}

impl LossStats<Tensor<1>> {
    /// Every statistic on the host, with one device sync. A statistic that could not be read
    /// is NaN, so the update reports it as non-finite.
    pub fn read(self) -> LossStats {
        let values = Tensor::cat(self.into_array().to_vec(), 0)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        let mut values = values.into_iter().chain(std::iter::repeat(f32::NAN));
        LossStats::from_array(std::array::from_fn(|_| values.next().unwrap_or(f32::NAN)))
    }
}

impl LossStats {
    /// The name of the first statistic that is NaN or infinite.
    pub fn first_non_finite(&self) -> Option<&'static str> {
        let k = self.into_array().iter().position(|x| !x.is_finite())?;
        Some(Self::NAMES[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t1(v: &[f32], dev: &Device) -> Tensor<1> {
        Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), dev)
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
        let toy = || LossInputs {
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
        let s = stats.read();
        // pg: sample 0: max(−2·1.5, −2·1.2) = −2.4; sample 1: max(1·0.6, 1·0.8) = 0.8;
        //     mean = −0.8.
        assert!((s.policy_loss + 0.8).abs() < 1e-5, "pg {}", s.policy_loss);
        // v: sample 0: unclipped (0.5−1)² = 0.25, clipped v = 0 + clamp(0.5, ±0.2) = 0.2 →
        //    (0.2−1)² = 0.64 → 0.64; sample 1: unclipped 0.25, clipped 1 + clamp(−0.5) = 0.8 →
        //    0.64 → 0.64; v_loss = ½ · 0.64 = 0.32.
        assert!((s.value_loss - 0.32).abs() < 1e-5, "v {}", s.value_loss);
        // entropy of N(0, 1): 1.4189385.
        assert!((s.entropy - 1.418_938_5).abs() < 1e-5);
        // total = −0.8 − 0.01·1.4189385 + 0.5·0.32 = −0.65418939
        assert!((s.loss + 0.654_189_4).abs() < 1e-5);
        assert!((loss.into_scalar::<f32>() + 0.654_189_4).abs() < 1e-5);
        // approx_kl: ((1.5−1) − ln 1.5 + (0.6−1) − ln 0.6) / 2 = (0.0945349 + 0.1108256) / 2
        assert!(
            (s.approx_kl - 0.102_680_3).abs() < 1e-5,
            "kl {}",
            s.approx_kl
        );
        // old_approx_kl: −(ln 1.5 + ln 0.6) / 2 = 0.0526803
        assert!((s.old_approx_kl - 0.052_680_3).abs() < 1e-5);
        assert_eq!(s.clipfrac, 1.0);
        assert_eq!(s.first_non_finite(), None);
        // Without value clipping: ½ · mean(0.25, 0.25) = 0.125.
        let cfg = PpoConfig {
            clip_vloss: false,
            ..cfg
        };
        let (_, stats) = ppo_loss(mean, value, Tensor::zeros([1], &dev), toy(), &cfg);
        assert!((stats.read().value_loss - 0.125).abs() < 1e-5);
    }

    #[test]
    fn a_non_finite_statistic_is_named() {
        let stats = LossStats {
            old_approx_kl: f32::NAN,
            clipfrac: f32::INFINITY,
            ..LossStats::default()
        };
        assert_eq!(stats.first_non_finite(), Some("old_approx_kl"));
    }
}
