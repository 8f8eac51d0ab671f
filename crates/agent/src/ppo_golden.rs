//! Tests only: one fixed-seed PPO update on a tiny network, pinned to golden metrics and a
//! parameter checksum, so that restructuring `ppo.rs` provably changes no number.
//!
//! The rollout has a termination, a truncation (bootstrapped from its final observation) and
//! cuts, the batch splits into three minibatches and each minibatch into two shards, with tanh
//! squashing, reward scaling and observation normalisation on: every branch of the update runs.
//!
//! The golden values were computed by this test on the 2-core x86-64 dev machine (gemm picks its
//! kernel by CPU, AVX-512 there, which changes float rounding). They are compared with a
//! relative tolerance of 1e-5 (floor 1e-8 absolute): far below what a change to the algorithm
//! moves them, and meant to absorb another kernel's rounding over this one small update. On
//! the same machine the update is bit-for-bit deterministic, so there they match exactly.

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;

use crate::config::{
    ActionBound, Downsample, EncoderConfig, NetworkConfig, PpoConfig, StageConfig, StemConfig,
};
use crate::{Agent, ObsSpec, PpoMetrics, Rollout, Transition};

/// `Σ p` and `Σ p · wᵢ` over every parameter value in visiting order, with weights `wᵢ` that
/// vary with the position, so a permutation of values changes the second sum.
#[derive(Default)]
struct Checksum {
    index: u64,
    sum: f64,
    weighted: f64,
}

impl ModuleVisitor for Checksum {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        for v in param.val().into_data().iter::<f32>() {
            let w = (self.index.wrapping_mul(2_654_435_761) % 1000) as f64 / 1000.0;
            self.sum += v as f64;
            self.weighted += v as f64 * w;
            self.index += 1;
        }
    }
}

fn tiny_network() -> NetworkConfig {
    NetworkConfig {
        encoder: EncoderConfig {
            stem: StemConfig {
                channels: 4,
                kernel: 2,
                stride: 2,
            },
            stages: vec![StageConfig {
                channels: 4,
                blocks: 1,
                downsample: Downsample::Stride,
            }],
            embed: 8,
        },
        trunk: vec![8],
        action_bound: ActionBound::Tanh,
        ..NetworkConfig::default()
    }
}

fn tiny_ppo() -> PpoConfig {
    PpoConfig {
        update_epochs: 2,
        minibatch_size: 8,
        minibatch_shards: 2,
        ent_coef: 0.01,
        // Small, so that some ratios leave the clip range and `clipfrac` is not 0.
        clip_coef: 0.01,
        ..PpoConfig::default()
    }
}

/// Observation of env `e` at step `t`: smooth vectors, varied image bytes.
fn observation(spec: ObsSpec, e: usize, t: usize) -> (Vec<f32>, Vec<u8>) {
    let k = (e * 31 + t) as f32;
    let vector = (0..spec.vector_len)
        .map(|i| (k * 0.37 + i as f32).sin() * (1.0 + i as f32))
        .collect();
    let image = (0..spec.image_len())
        .map(|i| ((i * 7 + e * 13 + t * 29) % 256) as u8)
        .collect();
    (vector, image)
}

/// Two environments, 12 steps each: env 0 terminates at step 4, env 1 truncates at step 6;
/// both are cut mid-episode at the end. Actions come from the agent itself.
fn rollout(agent: &mut Agent, spec: ObsSpec) -> Rollout {
    let mut rollout = Rollout::new(spec, agent.action_dim());
    for t in 0..12 {
        for e in 0..2 {
            let (v, img) = observation(spec, e, t);
            let out = agent.act(&v, &img, 1, false).unwrap();
            let terminated = e == 0 && t == 4;
            let truncated = e == 1 && t == 6;
            let (fv, fi) = if truncated {
                observation(spec, e, 100 + t)
            } else {
                (Vec::new(), Vec::new())
            };
            let reward = e as f32 * 0.5 - (v[0] - out.actions[0]).abs();
            rollout
                .push(
                    e,
                    &Transition {
                        vector: &v,
                        image: &img,
                        sample: &out.samples,
                        log_prob: out.log_probs[0],
                        value: out.values[0],
                        reward,
                        terminated,
                        truncated,
                        final_vector: &fv,
                        final_image: &fi,
                    },
                )
                .unwrap();
        }
    }
    for e in 0..2 {
        let (v, img) = observation(spec, e, 12);
        rollout.cut(e, &v, &img).unwrap();
    }
    rollout
}

fn assert_close(what: &str, got: f64, golden: f64) {
    let tol = 1e-5 * golden.abs().max(1e-3);
    assert!(
        (got - golden).abs() <= tol,
        "{what}: got {got:e}, golden {golden:e}"
    );
}

#[test]
fn fixed_seed_update_reproduces_golden_metrics_and_parameters() {
    let spec = ObsSpec {
        vector_len: 3,
        image: Some((8, 8)),
        planes: Default::default(),
    };
    let mut agent = Agent::new(&tiny_network(), &tiny_ppo(), spec, 2, 11).unwrap();
    let rollout = rollout(&mut agent, spec);
    assert_eq!(rollout.len(), 24);
    let mut before = Checksum::default();
    agent.model.visit(&mut before);
    let m = agent.update(&rollout, 0.25).unwrap();
    let mut after = Checksum::default();
    agent.model.visit(&mut after);
    // What the update moved, so the tolerance is relative to the update, not to the init.
    let (moved, moved_weighted) = (after.sum - before.sum, after.weighted - before.weighted);
    println!("{m:?}\nparameters moved: sum {moved:e}, weighted {moved_weighted:e}");

    let PpoMetrics {
        epochs,
        minibatches,
        samples,
        learning_rate,
        ..
    } = m;
    assert_eq!((epochs, minibatches, samples), (2, 6, 24));
    assert_close("learning_rate", learning_rate, 3e-4 * 0.75);
    let metrics: [(&str, f32, f32); 9] = [
        ("policy_loss", m.policy_loss, -0.000_897_485_76),
        ("value_loss", m.value_loss, 0.963_461_76),
        ("entropy", m.entropy, 2.838_863_4),
        ("old_approx_kl", m.old_approx_kl, -0.000_209_281_85),
        ("approx_kl", m.approx_kl, 5.667_408_5e-6),
        ("clipfrac", m.clipfrac, 0.020_833_334),
        ("explained_variance", m.explained_variance, -0.021_115_49),
        ("grad_norm", m.grad_norm, 1.233_547_7),
        ("reward_std", m.reward_std, 0.891_145_7),
    ];
    for (what, got, golden) in metrics {
        assert_close(what, got as f64, golden as f64);
    }
    assert_close("parameter sum moved", moved, -1.031_644_801_787_479_1e-1);
    assert_close(
        "weighted parameter sum moved",
        moved_weighted,
        -4.555_704_210_594_591e-2,
    );
}
