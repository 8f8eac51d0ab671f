//! `PpoStudent`: ficl-agent's PPO `Agent` behind the [`Student`] seam, with its `Rollout`.
//!
//! A thin adapter: steps go into the agent's rollout storage as they come, `update` learns from
//! the rollout and clears it, checkpoints are the agent's own bytes (parameters, Adam state,
//! normaliser statistics, sampling RNG). Nothing here knows the drone.

use anyhow::{anyhow, Result};
use ficl_agent::{Agent, NetworkConfig, ObsSpec, PpoConfig, Rollout};

use crate::config::ExperimentConfig;
use crate::metrics::UpdateMetrics;
use crate::student::{Act, StepRecord, Student};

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
            .map_err(|e| anyhow!("{e}"))?;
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
        let out = self
            .agent
            .act(vectors, images, n, deterministic)
            .map_err(|e| anyhow!("{e}"))?;
        Ok(Act {
            actions: out.actions,
            samples: out.samples,
            log_probs: out.log_probs,
            values: out.values,
        })
    }

    fn record(&mut self, env: usize, s: &StepRecord) -> Result<()> {
        self.rollout.push(env, s).map_err(|e| anyhow!("{e}"))
    }

    fn cut(&mut self, env: usize, next_vector: &[f32], next_image: &[u8]) -> Result<()> {
        self.rollout
            .cut(env, next_vector, next_image)
            .map_err(|e| anyhow!("{e}"))
    }

    fn update(&mut self, progress: f64) -> Result<UpdateMetrics> {
        let result = self.agent.update(&self.rollout, progress);
        self.rollout.clear();
        let m = result.map_err(|e| anyhow!("{e}"))?;
        Ok(UpdateMetrics {
            policy_loss: m.policy_loss as f64,
            value_loss: m.value_loss as f64,
            entropy: m.entropy as f64,
            approx_kl: m.approx_kl as f64,
            clipfrac: m.clipfrac as f64,
            explained_variance: m.explained_variance as f64,
            learning_rate: m.learning_rate,
        })
    }

    fn to_bytes(&self) -> Result<Vec<u8>> {
        self.agent.to_bytes().map_err(|e| anyhow!("{e}"))
    }

    fn load_bytes(&mut self, bytes: &[u8]) -> Result<()> {
        self.agent.load_bytes(bytes).map_err(|e| anyhow!("{e}"))
    }

    fn describe(&self) -> String {
        format!(
            "PPO actor-critic: {} parameters, {:.2} MFLOP per frame",
            self.agent.num_params(),
            self.agent.flops_per_frame() as f64 / 1e6
        )
    }
}
