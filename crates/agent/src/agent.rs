//! The [`Agent`]: network + optimiser + normalisers + RNG, and acting with it.
//!
//! Acting is batched: one forward pass for `n` observations, built from the caller's flat slices
//! with one tensor per input. Sampling happens on the CPU from the agent's own seeded RNG, so a
//! seed gives the same actions on any backend. The vector observation is normalised with the
//! statistics frozen since the last update (they are refreshed at the end of
//! [`Agent::update`], so acting and learning on one rollout see the same normalisation and PPO's
//! ratio starts at exactly 1). Learning lives in [`crate::ppo`], checkpoints in
//! [`crate::checkpoint`].

use burn::optim::ModuleOptimizer;
use burn::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

use ficl_core::crew::Crew;
use ficl_core::env::{ImagePlanes, ObsSpec};
use ficl_core::ConfigError;

use crate::config::{NetworkConfig, PpoConfig};
use crate::distribution::gaussian_entropy;
use crate::error::AgentError;
use crate::network::{flops_per_frame, images_to_patches, ActorCritic};
use crate::normalize::{RewardScaler, RunningMeanStd};

/// Where the tensors live. Only `Cpu` is compiled by default; the GPU kinds need the `cuda` or
/// `wgpu` cargo feature.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComputeDevice {
    /// burn's pure-Rust `flex` CPU backend (default).
    #[default]
    Cpu,
    /// CUDA device 0 (feature `cuda`).
    Cuda,
    /// The default wgpu adapter (feature `wgpu`).
    Wgpu,
}

impl ComputeDevice {
    pub(crate) fn device(self) -> Result<Device, AgentError> {
        match self {
            #[cfg(feature = "flex")]
            ComputeDevice::Cpu => Ok(Device::flex()),
            #[cfg(feature = "cuda")]
            ComputeDevice::Cuda => Ok(Device::cuda(0)),
            #[cfg(feature = "wgpu")]
            ComputeDevice::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
            #[allow(unreachable_patterns)]
            other => Err(AgentError::Device(format!(
                "{other:?} is not compiled in (build ficl-agent with its cargo feature)"
            ))),
        }
    }
}

/// Largest batch one inference pass takes; larger ones run in parallel chunks of at most this
/// size (see `Agent::forward_infer`). 8 = `run.num_envs` of the default config.
pub const INFER_CHUNK: usize = 8;

/// Rows per chunk of [`Agent::forward_infer`] for a batch of `n`: at least two chunks (a
/// rollout's batch of `run.num_envs` then uses two cores, not one while the other waits for the
/// next environment step), each at most [`INFER_CHUNK`], as equal as whole rows allow.
fn infer_chunk_rows(n: usize) -> usize {
    n.div_ceil(n.div_ceil(INFER_CHUNK).max(2))
}

/// The student's two config tables, for callers that keep them together.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentConfig {
    pub network: NetworkConfig,
    pub ppo: PpoConfig,
}

/// What [`Agent::act`] returns for a batch of `n` observations.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ActOutput {
    /// Actions for the environments, in `[-1, 1]`, `n · action_dim` row-major.
    pub actions: Vec<f32>,
    /// The Gaussian samples the actions came from (store these in the rollout), `n · action_dim`.
    /// Deterministic acting: the means.
    pub samples: Vec<f32>,
    /// `log π(action | obs)` per environment (with the tanh correction when squashing).
    pub log_probs: Vec<f32>,
    /// `V(obs)` per environment.
    pub values: Vec<f32>,
}

/// An actor-critic trained by PPO. See the crate docs for a walk-through.
pub struct Agent {
    pub(crate) network: NetworkConfig,
    pub(crate) ppo: PpoConfig,
    pub(crate) spec: ObsSpec,
    pub(crate) action_dim: usize,
    /// Autodiff device (training) and its plain counterpart (acting).
    pub(crate) device: Device,
    pub(crate) infer_device: Device,
    pub(crate) model: ActorCritic,
    /// `model.valid()`, refreshed after every update.
    pub(crate) infer: ActorCritic,
    pub(crate) optim: ModuleOptimizer,
    pub(crate) obs_rms: RunningMeanStd,
    pub(crate) reward_scaler: RewardScaler,
    pub(crate) rng: ChaCha8Rng,
    /// Cached `log_std` values for sampling.
    pub(crate) log_std: Vec<f32>,
    pub(crate) updates: u64,
}

impl Agent {
    /// A fresh agent on the CPU for observations `spec` and `action_dim`-dimensional actions.
    /// Everything random (initial weights, sampling, minibatch shuffles) derives from `seed`.
    pub fn new(
        network: &NetworkConfig,
        ppo: &PpoConfig,
        spec: ObsSpec,
        action_dim: usize,
        seed: u64,
    ) -> Result<Self, AgentError> {
        Self::new_on(network, ppo, spec, action_dim, seed, ComputeDevice::Cpu)
    }

    /// As [`Agent::new`], on a chosen device.
    pub fn new_on(
        network: &NetworkConfig,
        ppo: &PpoConfig,
        spec: ObsSpec,
        action_dim: usize,
        seed: u64,
        device: ComputeDevice,
    ) -> Result<Self, AgentError> {
        ppo.validate()?;
        if spec.planes != ImagePlanes::RGB {
            return Err(AgentError::Config(ConfigError::new(
                "drone.observations",
                format!(
                    "must be [\"rgb\"] to train: the policy network reads RGB images only, and \
                     this observation carries {:?} (depth and segmentation are for the \
                     environment's users)",
                    spec.planes
                ),
            )));
        }
        let infer_device = device.device()?;
        infer_device.seed(seed);
        let device = infer_device.clone().autodiff();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model = ActorCritic::new(network, spec, action_dim, &mut rng, &device)?;
        let optim = crate::adam::adam(ppo.adam_eps);
        let mut agent = Self {
            network: network.clone(),
            ppo: ppo.clone(),
            spec,
            action_dim,
            infer: model.valid(),
            model,
            device,
            infer_device,
            optim,
            obs_rms: RunningMeanStd::new(spec.vector_len),
            reward_scaler: RewardScaler::default(),
            // A separate stream for sampling, so the init draws do not shift it.
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_a11c_e5ee_d000),
            log_std: Vec::new(),
            updates: 0,
        };
        agent.refresh_inference();
        Ok(agent)
    }

    /// After the training model changed: new inference copy and cached log-std.
    pub(crate) fn refresh_inference(&mut self) {
        self.infer = self.model.valid();
        self.log_std = self
            .infer
            .log_std
            .val()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
    }

    pub fn network_config(&self) -> &NetworkConfig {
        &self.network
    }

    pub fn ppo_config(&self) -> &PpoConfig {
        &self.ppo
    }

    pub fn obs_spec(&self) -> ObsSpec {
        self.spec
    }

    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Number of PPO updates applied so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Number of trainable parameters.
    pub fn num_params(&self) -> usize {
        self.model.num_params()
    }

    /// FLOPs of one forward pass for one observation (2 per multiply-add; see
    /// [`crate::network::flops_per_frame`]).
    pub fn flops_per_frame(&self) -> u64 {
        flops_per_frame(&self.network, self.spec, self.action_dim).unwrap_or(0)
    }

    /// The current state-independent log standard deviations.
    pub fn log_std(&self) -> &[f32] {
        &self.log_std
    }

    /// Entropy of the current Gaussian (the same for every state).
    pub fn entropy(&self) -> f32 {
        gaussian_entropy(&self.log_std)
    }

    pub(crate) fn check_batch(
        &self,
        vectors: &[f32],
        images: &[u8],
        n: usize,
    ) -> Result<(), AgentError> {
        let ve = n * self.spec.vector_len;
        if vectors.len() != ve {
            return Err(AgentError::Shape {
                what: format!("vectors for {n} observations"),
                expected: ve,
                got: vectors.len(),
            });
        }
        let ie = n * self.spec.image_len();
        if images.len() != ie {
            return Err(AgentError::Shape {
                what: format!("images for {n} observations"),
                expected: ie,
                got: images.len(),
            });
        }
        Ok(())
    }

    /// Normalised copy of raw vector observations (frozen statistics).
    pub(crate) fn normalized(&self, vectors: &[f32]) -> Vec<f32> {
        let mut v = vectors.to_vec();
        if self.ppo.normalize_obs {
            self.obs_rms.normalize(&mut v, self.ppo.obs_clip);
        }
        v
    }

    /// Input tensors for `n` observations on `device` (vectors already normalised).
    pub(crate) fn inputs(
        &self,
        norm_vectors: Vec<f32>,
        images: &[u8],
        n: usize,
        device: &Device,
    ) -> (Option<Tensor<4>>, Option<Tensor<2>>) {
        model_inputs(
            self.spec,
            self.infer.image_patch(),
            norm_vectors,
            images,
            n,
            device,
        )
    }

    /// Means (`n · action_dim`) and values (`n`) from the inference network. A batch runs as
    /// chunks of [`infer_chunk_rows`] on a crew of threads, one per core (the rayon pool while
    /// another thread holds the crew). Why chunks: flex hands large products to gemm's internal
    /// threading, which scales badly on our skinny conv shapes, while independent chunks keep
    /// every core busy. Why a crew: a rollout's inference comes between environment steps, when
    /// the rayon workers have fallen asleep, and a crew's parked worker wakes sooner than they
    /// do (benches/README.md, training-speed round 6). A row's result does not depend on the rows
    /// beside it or on the thread that computes it (tested bit for bit), and the chunking
    /// depends on `n` only.
    pub(crate) fn forward_infer(
        &self,
        vectors: &[f32],
        images: &[u8],
        n: usize,
    ) -> (Vec<f32>, Vec<f32>) {
        let crew = infer_crew();
        self.forward_infer_on(vectors, images, n, crew.as_deref())
    }

    /// [`Self::forward_infer`] with its chunks on `crew`, or on the rayon pool for `None`.
    fn forward_infer_on(
        &self,
        vectors: &[f32],
        images: &[u8],
        n: usize,
        crew: Option<&Crew>,
    ) -> (Vec<f32>, Vec<f32>) {
        let rows = infer_chunk_rows(n);
        if rows >= n {
            return self.forward_infer_one(vectors, images, n);
        }
        let (vl, il) = (self.spec.vector_len, self.spec.image_len());
        let count = n.div_ceil(rows);
        let chunk = |c: usize| {
            let (lo, hi) = (c * rows, ((c + 1) * rows).min(n));
            self.forward_infer_one(
                &vectors[lo * vl..hi * vl],
                &images[lo * il..hi * il],
                hi - lo,
            )
        };
        let chunks: Vec<Inferred> = match crew {
            Some(crew) => {
                // Each thread takes the next chunk not yet taken.
                let next = AtomicUsize::new(0);
                let slots: Vec<OnceLock<Inferred>> = (0..count).map(|_| OnceLock::new()).collect();
                crew.run(&|_part| loop {
                    let c = next.fetch_add(1, Ordering::Relaxed);
                    if c >= count {
                        break;
                    }
                    let _ = slots[c].set(chunk(c));
                });
                slots
                    .into_iter()
                    .map(|s| s.into_inner().expect("every chunk ran"))
                    .collect()
            }
            None => (0..count).into_par_iter().map(chunk).collect(),
        };
        let mut means = Vec::with_capacity(n * self.action_dim);
        let mut values = Vec::with_capacity(n);
        for (m, v) in chunks {
            means.extend(m);
            values.extend(v);
        }
        (means, values)
    }

    /// [`Self::forward_infer`] as one batch, one sync.
    fn forward_infer_one(&self, vectors: &[f32], images: &[u8], n: usize) -> (Vec<f32>, Vec<f32>) {
        let a = self.action_dim;
        let (img, vec) = self.inputs(self.normalized(vectors), images, n, &self.infer_device);
        let (mean, value) = self.infer.forward(img, vec);
        let both = Tensor::cat(vec![mean, value], 1)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        let mut means = Vec::with_capacity(n * a);
        let mut values = Vec::with_capacity(n);
        for row in both.chunks_exact(a + 1) {
            means.extend_from_slice(&row[..a]);
            values.push(row[a]);
        }
        (means, values)
    }

    /// Act on `n` observations: `vectors` is `n · vector_len` raw values, `images` is
    /// `n · h · w · 3` RGB bytes (row-major HWC per image; empty when the observation has none).
    /// Stochastic unless `deterministic` (then the mean action, as evaluation uses).
    pub fn act(
        &mut self,
        vectors: &[f32],
        images: &[u8],
        n: usize,
        deterministic: bool,
    ) -> Result<ActOutput, AgentError> {
        self.check_batch(vectors, images, n)?;
        if n == 0 {
            return Ok(ActOutput::default());
        }
        let a = self.action_dim;
        let (means, values) = self.forward_infer(vectors, images, n);
        let bound = self.network.action_bound;
        let mut samples = means.clone();
        if !deterministic {
            for (i, u) in samples.iter_mut().enumerate() {
                let eps: f32 = StandardNormal.sample(&mut self.rng);
                *u += self.log_std[i % a].exp() * eps;
            }
        }
        let actions = samples.iter().map(|&u| bound.squash(u)).collect();
        let log_probs = samples
            .chunks_exact(a)
            .zip(means.chunks_exact(a))
            .map(|(u, m)| bound.log_prob(u, m, &self.log_std))
            .collect();
        Ok(ActOutput {
            actions,
            samples,
            log_probs,
            values,
        })
    }

    /// `V(obs)` for `n` observations (batched as [`Self::forward_infer`] batches).
    pub fn values(&self, vectors: &[f32], images: &[u8], n: usize) -> Result<Vec<f32>, AgentError> {
        self.check_batch(vectors, images, n)?;
        if n == 0 {
            return Ok(Vec::new());
        }
        Ok(self.forward_infer(vectors, images, n).1)
    }
}

/// The network's inputs for `n` observations of shape `spec`: images in `[0, 1]` cut into
/// `patch × patch` patches ([`crate::network::ActorCritic::image_patch`]; 1: NHWC),
/// already-normalised vectors as `[n, vector_len]` (each `None` when the part is absent).
pub(crate) fn model_inputs(
    spec: ObsSpec,
    patch: usize,
    norm_vectors: Vec<f32>,
    images: &[u8],
    n: usize,
    device: &Device,
) -> (Option<Tensor<4>>, Option<Tensor<2>>) {
    let img = spec
        .image
        .map(|hw| images_to_patches(images, n, hw, patch, device));
    let vec = (spec.vector_len > 0)
        .then(|| Tensor::from_data(TensorData::new(norm_vectors, [n, spec.vector_len]), device));
    (img, vec)
}

/// One chunk's inferred means and values.
type Inferred = (Vec<f32>, Vec<f32>);

/// The crew that runs inference chunks, held by one caller at a time (`None` while another
/// thread holds it, or where the OS refused its thread: the chunks then go to the rayon pool).
fn infer_crew() -> Option<std::sync::MutexGuard<'static, Crew>> {
    static CREW: OnceLock<Option<Mutex<Crew>>> = OnceLock::new();
    CREW.get_or_init(|| {
        let workers = rayon::current_num_threads().saturating_sub(1);
        Crew::new(workers, "ficl-infer").ok().map(Mutex::new)
    })
    .as_ref()?
    .try_lock()
    .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_batch_is_cut_into_at_least_two_chunks_of_at_most_infer_chunk_rows() {
        for (n, rows) in [
            (1, 1),
            (2, 1),
            (7, 4),
            (8, 4),
            (9, 5),
            (16, 8),
            (17, 6),
            (19, 7),
        ] {
            assert_eq!(infer_chunk_rows(n), rows, "n = {n}");
        }
    }

    /// Chunked inference gives every row the bits one pass gives it, on a crew or on the rayon
    /// pool: the default and the IMPALA encoder at the project's 64×64, the rollout's batch of 8
    /// and a ragged 19.
    #[test]
    fn chunked_inference_equals_one_pass_bit_for_bit() {
        let spec = ObsSpec {
            vector_len: 3,
            image: Some((64, 64)),
            planes: Default::default(),
        };
        let impala = NetworkConfig {
            encoder: crate::EncoderConfig::impala(),
            ..NetworkConfig::default()
        };
        for network in [NetworkConfig::default(), impala] {
            let agent = Agent::new(&network, &PpoConfig::default(), spec, 2, 1).expect("agent");
            for n in [8, 2 * INFER_CHUNK + 3] {
                let vectors: Vec<f32> = (0..n * 3).map(|i| (i as f32 * 0.37).sin()).collect();
                let images: Vec<u8> = (0..n * spec.image_len())
                    .map(|i| (i * 31 % 251) as u8)
                    .collect();
                let (m_one, v_one) = agent.forward_infer_one(&vectors, &images, n);
                let bits = |x: &[f32]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                // On a crew with a worker, on the rayon pool, and as the caller takes it.
                let crew = Crew::new(1, "test-infer").expect("crew");
                for (path, (m, v)) in [
                    (
                        "crew",
                        agent.forward_infer_on(&vectors, &images, n, Some(&crew)),
                    ),
                    ("rayon", agent.forward_infer_on(&vectors, &images, n, None)),
                    ("default", agent.forward_infer(&vectors, &images, n)),
                ] {
                    assert_eq!((m.len(), v.len()), (n * 2, n), "{path}");
                    assert_eq!(bits(&m), bits(&m_one), "means, n = {n}, {path}");
                    assert_eq!(bits(&v), bits(&v_one), "values, n = {n}, {path}");
                }
                // The rows really differ, so a chunk mix-up would show.
                assert!(
                    v_one.windows(2).any(|w| (w[0] - w[1]).abs() > 1e-4),
                    "{v_one:?}"
                );
            }
        }
    }
}
