//! ficl-agent: the student — an actor-critic with a residual CNN image encoder trained from
//! scratch, optimised by PPO (docs/method.md §6). The only crate that depends on the tensor library
//! (burn, pinned `=0.22.1`; its pure-Rust `flex` CPU backend by default, `cuda`/`wgpu` behind
//! cargo features). It knows observation *shapes* ([`ObsSpec`]) only — no drone, no renderer —
//! and does no IO: checkpoints are bytes.
//!
//! One outer iteration, as the runner drives it:
//!
//! ```
//! use ficl_agent::{Agent, NetworkConfig, PpoConfig, Rollout, Transition};
//! use ficl_core::env::ObsSpec;
//!
//! let spec = ObsSpec { vector_len: 2, image: None, planes: Default::default() };
//! let mut agent = Agent::new(&NetworkConfig::default(), &PpoConfig::default(), spec, 1, 7).unwrap();
//! let mut rollout = Rollout::new(spec, 1);
//! let obs = [0.5f32, -0.5];
//! for t in 0..8 {
//!     let out = agent.act(&obs, &[], 1, false).unwrap(); // batched: n observations at once
//!     assert!(out.actions[0].abs() <= 1.0);
//!     let done = t == 7;
//!     rollout.push(0, &Transition {
//!         vector: &obs, image: &[], sample: &out.samples, log_prob: out.log_probs[0],
//!         value: out.values[0], reward: -out.actions[0].abs(), terminated: done,
//!         truncated: false, final_vector: &[], final_image: &[],
//!     }).unwrap();
//! }
//! let metrics = agent.update(&rollout, 0.0).unwrap();
//! assert_eq!(metrics.samples, 8);
//! let bytes = agent.to_bytes().unwrap(); // the experiment crate writes these atomically
//! let restored = Agent::from_bytes(&bytes).unwrap();
//! assert_eq!(restored.updates(), 1);
//! ```
//!
//! Modules, in the order a step of learning uses them:
//! - [`config`]: the `[network]` and `[ppo]` tables, with validation.
//! - [`init`]: orthogonal initialisation.
//! - [`conv`]: channels-last convolution as im2col + matmul from tensor ops, and on the CPU
//!   backend its gather and product as one op, bit-identical (`conv_host`).
//! - [`network`]: residual CNN encoder, trunks, heads; FLOPs per frame.
//! - [`distribution`]: the Gaussian policy, clipping or tanh squashing.
//! - [`agent`]: [`Agent`], batched acting.
//! - [`rollout`]: variable-length per-environment segments with bootstrap observations.
//! - [`normalize`]: running observation and return statistics.
//! - [`gae`]: advantages with termination ≠ truncation.
//! - [`ppo`]: the clipped-surrogate update and its metrics, in CleanRL's order; it flattens the
//!   rollout into `batch` (the `b_*` arrays and `mb_*` minibatches), runs each minibatch as
//!   `shard`s on the rayon pool — each shard's forward and backward of `loss` (the clipped
//!   losses as a pure function of tensors) — and clips and sums gradients with `grads`.
//! - [`checkpoint`]: to/from bytes.
//! - [`error`]: `AgentError`, the crate's one error type.
//! - [`bench`]: timings for `ficl bench agent`.
//! - Tests only: `ppo_golden` (one fixed-seed update pinned to golden metrics and a parameter
//!   checksum), `backend_checks` (the burn-flex ops `vendor/burn-flex.patch` changes, against
//!   plain references), `wgpu_checks` (the wgpu backend against flex, skipped without a Vulkan
//!   device).

pub mod adam;
pub mod agent;
mod backend_checks;
mod batch;
pub mod bench;
pub mod checkpoint;
pub mod config;
pub mod conv;
#[cfg(feature = "flex")]
mod conv_host;
pub mod distribution;
pub mod error;
pub mod gae;
mod grads;
pub mod init;
mod loss;
pub mod network;
pub mod normalize;
pub mod ppo;
#[cfg(test)]
mod ppo_golden;
pub mod rollout;
mod shard;
mod wgpu_checks;

pub use agent::{ActOutput, Agent, AgentConfig, ComputeDevice};
pub use config::{
    ActionBound, Activation, Downsample, EncoderConfig, NetworkConfig, PpoConfig, StageConfig,
    StemConfig,
};
pub use error::AgentError;
pub use ficl_core::env::ObsSpec;
pub use network::flops_per_frame;
pub use ppo::PpoMetrics;
pub use rollout::{Rollout, Transition};
