//! The wgpu backend against flex, the backend everything else is tested on: the same agent
//! (same seed, hence the same initial weights, drawn on the host) must give the same forward
//! pass, the same gradients and, after one PPO update, parameters that agree to about two
//! Adam steps. Run on any Vulkan device, e.g. Mesa's software rasteriser lavapipe
//! (`scripts/wgpu-check.sh` installs it and runs these tests); skipped with the reason printed
//! where no wgpu adapter can be opened.

#![cfg(all(test, feature = "wgpu", feature = "flex"))]

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::agent::{Agent, ComputeDevice};
use crate::config::{EncoderConfig, NetworkConfig, PpoConfig, StageConfig};
use crate::rollout::{Rollout, Transition};
use ficl_core::env::ObsSpec;

const SPEC: ObsSpec = ObsSpec {
    vector_len: 8,
    image: Some((16, 16)),
    planes: ficl_core::env::ImagePlanes::RGB,
};
const ACTIONS: usize = 5;
const N: usize = 6;

/// A small encoder (stem, two strided stages with a residual block each), so every layer
/// kind runs.
fn network() -> NetworkConfig {
    let mut net = NetworkConfig::default();
    let stage = StageConfig {
        channels: 8,
        blocks: 1,
        ..StageConfig::default()
    };
    net.encoder = EncoderConfig {
        stages: vec![stage.clone(), stage],
        ..net.encoder.clone()
    };
    net
}

fn ppo() -> PpoConfig {
    PpoConfig {
        update_epochs: 1,
        minibatch_size: 2 * N,
        ..PpoConfig::default()
    }
}

/// The agent on `device`, or the reason it cannot be made (no adapter: wgpu panics).
fn agent_on(device: ComputeDevice) -> Result<Agent, String> {
    std::panic::catch_unwind(|| Agent::new_on(&network(), &ppo(), SPEC, ACTIONS, 11, device))
        .map_err(|p| {
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "wgpu panicked".into())
        })?
        .map_err(|e| e.to_string())
}

fn pair() -> Option<(Agent, Agent)> {
    let flex = agent_on(ComputeDevice::Cpu).unwrap();
    match agent_on(ComputeDevice::Wgpu) {
        Ok(gpu) => Some((flex, gpu)),
        Err(why) => {
            eprintln!("skipped: no wgpu device could be opened ({why})");
            None
        }
    }
}

fn observations(seed: u64, n: usize) -> (Vec<f32>, Vec<u8>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let v = (0..n * SPEC.vector_len)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let im = (0..n * SPEC.image_len()).map(|_| rng.random()).collect();
    (v, im)
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Every float parameter (and, given gradients, its gradient) flattened, in visiting order.
struct Flatten<'a> {
    grads: Option<&'a GradientsParams>,
    out: Vec<Vec<f32>>,
}

impl ModuleVisitor for Flatten<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = match self.grads {
            Some(g) => match g.get::<D>(param.id) {
                Some(t) => t,
                None => return,
            },
            None => param.val(),
        };
        self.out
            .push(t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap());
    }
}

fn flatten<M: Module>(model: &M, grads: Option<&GradientsParams>) -> Vec<Vec<f32>> {
    let mut v = Flatten {
        grads,
        out: Vec::new(),
    };
    model.visit(&mut v);
    v.out
}

#[test]
fn forward_matches_flex() {
    let Some((mut flex, mut gpu)) = pair() else {
        return;
    };
    let (v, im) = observations(1, N);
    let a = flex.act(&v, &im, N, true).unwrap();
    let b = gpu.act(&v, &im, N, true).unwrap();
    let (da, dv) = (
        max_abs_diff(&a.actions, &b.actions),
        max_abs_diff(&a.values, &b.values),
    );
    assert!(
        da < 1e-4 && dv < 1e-4,
        "actions differ by {da}, values by {dv}"
    );
}

#[test]
fn gradients_match_flex() {
    let Some((flex, gpu)) = pair() else {
        return;
    };
    let (v, im) = observations(2, N);
    let grads_of = |agent: &Agent| {
        let (img, vec) = agent.inputs(agent.normalized(&v), &im, N, &agent.device);
        let (mean, value) = agent.model.forward(img, vec);
        let loss = mean.powi_scalar(2).sum() + value.sum();
        let grads = GradientsParams::from_grads(loss.backward(), &agent.model);
        flatten(&agent.model, Some(&grads))
    };
    let (ga, gb) = (grads_of(&flex), grads_of(&gpu));
    assert_eq!(ga.len(), gb.len());
    assert!(!ga.is_empty());
    for (k, (a, b)) in ga.iter().zip(&gb).enumerate() {
        let scale = a.iter().map(|x| x.abs()).fold(1e-3, f32::max);
        let d = max_abs_diff(a, b);
        assert!(
            d <= 1e-3 * scale,
            "gradient {k}: differs by {d} (scale {scale})"
        );
    }
}

#[test]
fn one_ppo_update_matches_flex_to_two_adam_steps() {
    let Some((mut flex, mut gpu)) = pair() else {
        return;
    };
    // One rollout, recorded from flex's samples, learnt by both agents.
    let mut rollout = Rollout::new(SPEC, ACTIONS);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for t in 0..2 {
        let (v, im) = observations(10 + t, N);
        let out = flex.act(&v, &im, N, false).unwrap();
        for e in 0..N {
            let vl = SPEC.vector_len;
            let il = SPEC.image_len();
            rollout
                .push(
                    e,
                    &Transition {
                        vector: &v[e * vl..(e + 1) * vl],
                        image: &im[e * il..(e + 1) * il],
                        sample: &out.samples[e * ACTIONS..(e + 1) * ACTIONS],
                        log_prob: out.log_probs[e],
                        value: out.values[e],
                        reward: rng.random_range(-1.0..1.0),
                        terminated: t == 1,
                        truncated: false,
                        final_vector: &[],
                        final_image: &[],
                    },
                )
                .unwrap();
        }
    }
    let before = flatten(&flex.model, None);
    let ma = flex.update(&rollout, 0.0).unwrap();
    let mb = gpu.update(&rollout, 0.0).unwrap();
    for (name, a, b) in [
        ("policy loss", ma.policy_loss, mb.policy_loss),
        ("value loss", ma.value_loss, mb.value_loss),
        ("gradient norm", ma.grad_norm, mb.grad_norm),
    ] {
        assert!(
            (a - b).abs() <= 1e-3 * a.abs().max(1e-2),
            "{name}: flex {a}, wgpu {b}"
        );
    }
    let lr = ppo().learning_rate as f32;
    let (pa, pb) = (flatten(&flex.model, None), flatten(&gpu.model, None));
    let mut moved = 0.0f32;
    for ((a, b), p0) in pa.iter().zip(&pb).zip(&before) {
        let d = max_abs_diff(a, b);
        assert!(
            d <= 2.0 * lr + 1e-6,
            "parameters differ by {d} > 2·lr = {}",
            2.0 * lr
        );
        moved = moved.max(max_abs_diff(a, p0));
    }
    assert!(
        moved > 0.5 * lr,
        "the update moved the parameters ({moved})"
    );
}
