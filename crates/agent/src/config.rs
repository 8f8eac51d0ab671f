//! Configuration of the student: the network (`[network]`) and PPO (`[ppo]`) tables.
//!
//! Both are plain serde structs with `deny_unknown_fields` and defaults, so the experiment crate
//! embeds them as TOML tables and a typo is an error naming the field. `validate()` checks ranges
//! and names the offending field with its table path. Nothing here builds tensors: the network
//! is built from a [`NetworkConfig`] in [`crate::network`], PPO runs in [`crate::ppo`].
//!
//! PPO defaults are CleanRL's `ppo_continuous_action.py` except where a comment says otherwise
//! (update epochs, for CPU throughput with an image encoder).

use serde::{Deserialize, Serialize};

use crate::error::AgentError;
use ficl_core::ConfigError;

/// How a Gaussian sample becomes an action in `[-1, 1]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionBound {
    /// Clip the Gaussian sample to `[-1, 1]` (CleanRL / SB3). PPO's log-prob is that of the
    /// unclipped sample, which the rollout stores.
    Clip,
    /// `tanh`-squash the sample; the log-prob gets the change-of-variables correction
    /// `-Σ log(1 - tanh(u)²)` (SAC, appendix C).
    Tanh,
}

/// Activation of the trunk MLPs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    Tanh,
    Relu,
}

/// How a residual stage reduces the spatial size before its residual blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Downsample {
    /// 3×3 convolution with stride 1, no reduction.
    None,
    /// 3×3 convolution with stride 2 (padding 1).
    Stride,
    /// 3×3 convolution (stride 1) then 3×3 max-pool with stride 2 (IMPALA, Espeholt et al. 2018).
    MaxPool,
}

/// The strided stem: one convolution + ReLU that cheaply shrinks the image. `channels = 0`
/// means no stem (IMPALA).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StemConfig {
    /// Output channels (default: 16; 0 = no stem).
    pub channels: usize,
    /// Square kernel size (default: 4 = the stride: a "patchify" stem as ConvNeXt's, which
    /// needs no im2col gather, so it trains cheaper in burn-flex than the Nature-DQN 8×8/4 at
    /// equal output size; benches/README.md has the figure).
    pub kernel: usize,
    /// Stride (default: 4).
    pub stride: usize,
}

impl Default for StemConfig {
    fn default() -> Self {
        Self {
            channels: 16,
            kernel: 4,
            stride: 4,
        }
    }
}

/// One residual stage: a 3×3 convolution to `channels` (downsampling as `downsample` says),
/// then `blocks` residual blocks `x + conv(relu(conv(relu(x))))`.
/// Defaults: 32 channels, 1 block, stride-2 downsampling.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StageConfig {
    pub channels: usize,
    pub blocks: usize,
    pub downsample: Downsample,
}

impl Default for StageConfig {
    fn default() -> Self {
        Self {
            channels: 32,
            blocks: 1,
            downsample: Downsample::Stride,
        }
    }
}

/// The residual CNN image encoder. The image (u8 RGB scaled to `[0, 1]`) goes through the stem,
/// the stages, a ReLU, a flatten and a linear layer + ReLU to `embed` features.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderConfig {
    /// Strided stem (`[network.encoder.stem]`; `channels = 0` for none).
    pub stem: StemConfig,
    /// Residual stages, in order.
    pub stages: Vec<StageConfig>,
    /// Width of the encoder's output features (default: 128).
    pub embed: usize,
}

impl Default for EncoderConfig {
    /// The cheap CPU default: patchify stem 4×4/4 to 16 channels, one stage of 32 channels
    /// (stride 2) with one residual block, 128 features: 4.0 MFLOP a 64×64 frame (see
    /// `flops_per_frame`).
    fn default() -> Self {
        Self {
            stem: StemConfig::default(),
            stages: vec![StageConfig {
                channels: 32,
                blocks: 1,
                downsample: Downsample::Stride,
            }],
            embed: 128,
        }
    }
}

impl EncoderConfig {
    /// The stem, unless disabled by `channels = 0`.
    pub fn stem(&self) -> Option<&StemConfig> {
        (self.stem.channels > 0).then_some(&self.stem)
    }

    /// The IMPALA ResNet (Espeholt et al. 2018): stages of 16, 32, 32 channels, each a conv,
    /// a 3×3/2 max-pool and two residual blocks, then 256 features. ≈ 61 MFLOP at 64×64.
    pub fn impala() -> Self {
        let stage = |channels| StageConfig {
            channels,
            blocks: 2,
            downsample: Downsample::MaxPool,
        };
        Self {
            stem: StemConfig {
                channels: 0,
                ..StemConfig::default()
            },
            stages: vec![stage(16), stage(32), stage(32)],
            embed: 256,
        }
    }
}

/// The `[network]` table: encoder, trunks, policy head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Image encoder (`[network.encoder]`); unused when the observation has no image.
    pub encoder: EncoderConfig,
    /// Hidden sizes of the trunk MLP(s) on `[encoder features, normalised vector]`
    /// (default: `[128, 128]`; CleanRL uses `[64, 64]` without images).
    pub trunk: Vec<usize>,
    /// One trunk shared by the policy and value heads (`true`), or one each (`false`, default,
    /// as CleanRL's continuous agent). The encoder is always shared.
    pub shared_trunk: bool,
    /// Trunk activation (default: tanh, as CleanRL).
    pub activation: Activation,
    /// Initial value of the state-independent log standard deviation (default: 0).
    pub log_std_init: f32,
    /// Clip or tanh-squash actions into `[-1, 1]` (default: clip, as CleanRL).
    pub action_bound: ActionBound,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            encoder: EncoderConfig::default(),
            trunk: vec![128, 128],
            shared_trunk: false,
            activation: Activation::Tanh,
            log_std_init: 0.0,
            action_bound: ActionBound::Clip,
        }
    }
}

impl NetworkConfig {
    /// The default trunk and head with the IMPALA encoder.
    pub fn impala() -> Self {
        Self {
            encoder: EncoderConfig::impala(),
            ..Self::default()
        }
    }

    /// Check every size; errors name the field, e.g. `network.trunk[1] must be >= 1 (got 0)`.
    pub fn validate(&self) -> Result<(), AgentError> {
        let e = &self.encoder;
        if let Some(stem) = e.stem() {
            positive("network.encoder.stem.kernel", stem.kernel)?;
            positive("network.encoder.stem.stride", stem.stride)?;
        }
        for (i, s) in e.stages.iter().enumerate() {
            positive(&format!("network.encoder.stages[{i}].channels"), s.channels)?;
        }
        positive("network.encoder.embed", e.embed)?;
        for (i, &h) in self.trunk.iter().enumerate() {
            positive(&format!("network.trunk[{i}]"), h)?;
        }
        if !(-5.0..=2.0).contains(&self.log_std_init) {
            return Err(AgentError::Config(ConfigError::new(
                "network.log_std_init",
                format!("must be in [-5, 2] (got {})", self.log_std_init),
            )));
        }
        Ok(())
    }
}

fn positive(field: &str, v: usize) -> Result<(), AgentError> {
    if v == 0 {
        return Err(AgentError::Config(ConfigError::new(
            field,
            "must be >= 1 (got 0)",
        )));
    }
    Ok(())
}

/// The `[ppo]` table. Defaults: CleanRL `ppo_continuous_action.py` unless noted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Adam learning rate (default: 3e-4).
    pub learning_rate: f64,
    /// Anneal the learning rate linearly to 0 over the run (default: true). The caller passes
    /// the progress fraction to `Agent::update`.
    pub anneal_lr: bool,
    /// Discount γ (default: 0.99).
    pub gamma: f32,
    /// GAE λ (default: 0.95).
    pub gae_lambda: f32,
    /// Surrogate clipping coefficient ε (default: 0.2).
    pub clip_coef: f32,
    /// Clip the value loss around the old values with `clip_coef` (default: true).
    pub clip_vloss: bool,
    /// Entropy bonus coefficient (default: 0.0).
    pub ent_coef: f32,
    /// Value loss coefficient (default: 0.5).
    pub vf_coef: f32,
    /// Global gradient-norm clipping threshold (default: 0.5).
    pub max_grad_norm: f32,
    /// Stop the epochs early once the approximate KL exceeds this (default: none).
    pub target_kl: Option<f32>,
    /// Passes over the batch (default: 4; CleanRL's continuous default is 10, its Atari default
    /// 4 — 4 keeps CPU training with an image encoder practical).
    pub update_epochs: usize,
    /// Samples per minibatch (default: 64 = CleanRL's 2048 / 32). The batch is split into
    /// `ceil(batch / minibatch_size)` minibatches of near-equal size.
    pub minibatch_size: usize,
    /// Normalise advantages per minibatch (default: true).
    pub norm_adv: bool,
    /// Scale rewards by the running std of the discounted return (gym `NormalizeReward`;
    /// default: true).
    pub scale_rewards: bool,
    /// Clip scaled rewards to `[-reward_clip, reward_clip]` (default: 10, as CleanRL).
    pub reward_clip: f32,
    /// Normalise the vector observation by its running mean/std (default: true).
    pub normalize_obs: bool,
    /// Clip normalised observations to `[-obs_clip, obs_clip]` (default: 10, as CleanRL).
    pub obs_clip: f32,
    /// Adam ε (default: 1e-5, as CleanRL).
    pub adam_eps: f32,
    /// Each minibatch is split into this many near-equal shards whose forward and backward
    /// passes run on threads of their own; their gradients are summed, weighted by shard size,
    /// which equals the whole minibatch's gradient up to float rounding (default: 2). Why: on
    /// the CPU, burn's per-op threading barely scales our small layers, while two independent
    /// shards use two cores fully. Results depend on this value (summation order), never on the
    /// machine. 1 runs the minibatch as one pass on the calling thread.
    pub minibatch_shards: usize,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            learning_rate: 3e-4,
            anneal_lr: true,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_coef: 0.2,
            clip_vloss: true,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: None,
            update_epochs: 4,
            minibatch_size: 64,
            norm_adv: true,
            scale_rewards: true,
            reward_clip: 10.0,
            normalize_obs: true,
            obs_clip: 10.0,
            adam_eps: 1e-5,
            minibatch_shards: 2,
        }
    }
}

impl PpoConfig {
    /// Check every range; errors name the field, e.g. `ppo.gamma must be in [0, 1] (got 1.5)`.
    pub fn validate(&self) -> Result<(), AgentError> {
        let err = |field: &str, problem: String| {
            Err(AgentError::Config(ConfigError::new(field, problem)))
        };
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return err(
                "ppo.learning_rate",
                format!("must be > 0 (got {})", self.learning_rate),
            );
        }
        for (name, v) in [
            ("ppo.gamma", self.gamma),
            ("ppo.gae_lambda", self.gae_lambda),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return err(name, format!("must be in [0, 1] (got {v})"));
            }
        }
        if !(self.clip_coef > 0.0 && self.clip_coef.is_finite()) {
            return err(
                "ppo.clip_coef",
                format!("must be > 0 (got {})", self.clip_coef),
            );
        }
        for (name, v) in [
            ("ppo.ent_coef", self.ent_coef),
            ("ppo.vf_coef", self.vf_coef),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return err(name, format!("must be >= 0 (got {v})"));
            }
        }
        for (name, v) in [
            ("ppo.max_grad_norm", self.max_grad_norm),
            ("ppo.reward_clip", self.reward_clip),
            ("ppo.obs_clip", self.obs_clip),
            ("ppo.adam_eps", self.adam_eps),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return err(name, format!("must be > 0 (got {v})"));
            }
        }
        if let Some(kl) = self.target_kl {
            if !(kl > 0.0 && kl.is_finite()) {
                return err("ppo.target_kl", format!("must be > 0 when set (got {kl})"));
            }
        }
        if self.update_epochs == 0 {
            return err("ppo.update_epochs", "must be >= 1 (got 0)".into());
        }
        if self.minibatch_size == 0 {
            return err("ppo.minibatch_size", "must be >= 1 (got 0)".into());
        }
        if self.minibatch_shards == 0 || self.minibatch_shards > self.minibatch_size {
            return err(
                "ppo.minibatch_shards",
                format!(
                    "must be in [1, ppo.minibatch_size = {}] (got {})",
                    self.minibatch_size, self.minibatch_shards
                ),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml() {
        let n = NetworkConfig::default();
        let p = PpoConfig::default();
        let n2: NetworkConfig = toml::from_str(&toml::to_string(&n).unwrap()).unwrap();
        let p2: PpoConfig = toml::from_str(&toml::to_string(&p).unwrap()).unwrap();
        assert_eq!(n, n2);
        assert_eq!(p, p2);
        let imp = NetworkConfig::impala();
        let imp2: NetworkConfig = toml::from_str(&toml::to_string(&imp).unwrap()).unwrap();
        assert_eq!(imp, imp2);
    }

    #[test]
    fn partial_tables_take_defaults_and_unknown_fields_are_errors() {
        let p: PpoConfig = toml::from_str("gamma = 0.9\ntarget_kl = 0.02").unwrap();
        assert_eq!(p.gamma, 0.9);
        assert_eq!(p.target_kl, Some(0.02));
        assert_eq!(p.clip_coef, 0.2);
        let e = toml::from_str::<PpoConfig>("gama = 0.9")
            .unwrap_err()
            .to_string();
        assert!(e.contains("gama"), "{e}");
        let n: NetworkConfig = toml::from_str(
            "trunk = [32]\naction_bound = \"tanh\"\n[encoder]\nembed = 64\n\
             [[encoder.stages]]\nchannels = 8\nblocks = 0\ndownsample = \"max_pool\"\n",
        )
        .unwrap();
        assert_eq!(n.action_bound, ActionBound::Tanh);
        assert_eq!(n.encoder.stages[0].downsample, Downsample::MaxPool);
        assert_eq!(n.encoder.stem, StemConfig::default());
        assert!(toml::from_str::<NetworkConfig>("[encoder]\nstem_size = 3").is_err());
    }

    #[test]
    fn validation_names_the_field() {
        let p = PpoConfig {
            gamma: 1.5,
            ..Default::default()
        };
        assert_eq!(
            p.validate().unwrap_err().to_string(),
            "config field ppo.gamma must be in [0, 1] (got 1.5)"
        );
        let p = PpoConfig {
            minibatch_size: 0,
            ..Default::default()
        };
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("ppo.minibatch_size"));
        let p = PpoConfig {
            minibatch_shards: 0,
            ..Default::default()
        };
        assert_eq!(
            p.validate().unwrap_err().to_string(),
            "config field ppo.minibatch_shards must be in [1, ppo.minibatch_size = 64] (got 0)"
        );
        let p = PpoConfig {
            target_kl: Some(-1.0),
            ..Default::default()
        };
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("ppo.target_kl"));
        let n = NetworkConfig {
            trunk: vec![64, 0],
            ..Default::default()
        };
        assert_eq!(
            n.validate().unwrap_err().to_string(),
            "config field network.trunk[1] must be >= 1 (got 0)"
        );
        let mut n = NetworkConfig::default();
        n.encoder.stages[0].channels = 0;
        assert!(n
            .validate()
            .unwrap_err()
            .to_string()
            .contains("network.encoder.stages[0].channels"));
        assert!(PpoConfig::default().validate().is_ok());
        assert!(NetworkConfig::default().validate().is_ok());
        assert!(NetworkConfig::impala().validate().is_ok());
    }
}
