//! `PpoStudent`: ficl-agent's PPO `Agent` behind the [`Student`] seam, with its `Rollout`.
//!
//! A thin adapter: steps go into the agent's rollout storage as they come, `update` learns from
//! the rollout and clears it, checkpoints are the agent's own bytes (parameters, Adam state,
//! normaliser statistics, sampling RNG). Nothing here knows the drone.

use anyhow::{Context, Result};
use ficl_agent::{Agent, NetworkConfig, ObsSpec, PpoConfig, Rollout};
use ficl_run_dir::metrics::UpdateMetrics;

use crate::config::ExperimentConfig;
use crate::run::student::{Act, StepRecord, Student};

/// A PPO agent and the rollout it is collecting.
pub struct PpoStudent {
    agent: Agent,
    rollout: Rollout,
}

impl PpoStudent {
    /// A fresh agent for observations `spec` and `action_len` actions, from the config's
    /// `[network]`, `[ppo]` and `run.device`, seeded with `seed`.
    pub fn new(
        network: &NetworkConfig,
        ppo: &PpoConfig,
        device: ficl_agent::ComputeDevice,
        spec: ObsSpec,
        action_len: usize,
        seed: u64,
    ) -> Result<Self> {
        let agent = Agent::new_on(network, ppo, spec, action_len, seed, device)
            .context("while building the PPO agent")?;
        Ok(PpoStudent {
            agent,
            rollout: Rollout::new(spec, action_len),
        })
    }

    /// As [`PpoStudent::new`] from a run config.
    pub fn from_config(
        config: &ExperimentConfig,
        spec: ObsSpec,
        action_len: usize,
    ) -> Result<Self> {
        Self::new(
            &config.network,
            &config.ppo,
            config.run.device,
            spec,
            action_len,
            config.run.seed,
        )
    }

    pub fn agent(&self) -> &Agent {
        &self.agent
    }
}

impl Student for PpoStudent {
    fn act(
        &mut self,
        vectors: &[f32],
        images: &[u8],
        n: usize,
        deterministic: bool,
    ) -> Result<Act> {
        Ok(self.agent.act(vectors, images, n, deterministic)?)
    }

    fn record(&mut self, env: usize, s: &StepRecord) -> Result<()> {
        // A harness's injected NaN (`write_hooks`): the first step of the I-th update gets a
        // NaN reward, as a diverged environment or reward would give.
        if self.rollout.is_empty()
            && ficl_run_dir::write_hooks::nan_at_update(self.agent.updates() + 1)
        {
            let poisoned = StepRecord {
                reward: f32::NAN,
                ..*s
            };
            return Ok(self.rollout.push(env, &poisoned)?);
        }
        Ok(self.rollout.push(env, s)?)
    }

    fn cut(&mut self, env: usize, next_vector: &[f32], next_image: &[u8]) -> Result<()> {
        Ok(self.rollout.cut(env, next_vector, next_image)?)
    }

    fn update(&mut self, progress: f64) -> Result<UpdateMetrics> {
        let result = self.agent.update(&self.rollout, progress);
        self.rollout.clear();
        Ok(update_metrics(&result?))
    }

    fn to_bytes(&self) -> Result<Vec<u8>> {
        Ok(self.agent.to_bytes()?)
    }

    fn load_bytes(&mut self, bytes: &[u8]) -> Result<()> {
        Ok(self.agent.load_bytes(bytes)?)
    }

    fn describe(&self) -> String {
        format!(
            "PPO actor-critic: {} parameters, {:.2} MFLOP per frame",
            self.agent.num_params(),
            self.agent.flops_per_frame() as f64 / 1e6
        )
    }
}
/// Every metric the agent computes that is not already a column of `iterations.csv`
/// (`samples` is `steps`; `minibatches` follows from `epochs` and the config).
fn update_metrics(m: &ficl_agent::PpoMetrics) -> UpdateMetrics {
    UpdateMetrics {
        policy_loss: m.policy_loss as f64,
        value_loss: m.value_loss as f64,
        entropy: m.entropy as f64,
        approx_kl: m.approx_kl as f64,
        clipfrac: m.clipfrac as f64,
        explained_variance: m.explained_variance as f64,
        learning_rate: m.learning_rate,
        old_approx_kl: m.old_approx_kl as f64,
        grad_norm: m.grad_norm as f64,
        epochs: m.epochs as f64,
        reward_std: m.reward_std as f64,
    }
}
