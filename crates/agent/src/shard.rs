//! A minibatch's forward and backward as `ppo.minibatch_shards` shards on the rayon pool, behind
//! one call, [`minibatch_gradients`].
//!
//! Why: burn-flex's own threading barely scales our small layers on the CPU, while independent
//! shards keep every core busy (benches/README.md has the figures). Each shard runs on fresh
//! parameter leaves, so the shards' autodiff graphs share no node and burn keeps them apart,
//! each behind its own lock. Shard gradients and statistics are summed with weights
//! `shard size / minibatch size`, which makes them the whole minibatch's (every loss term and
//! statistic is a mean over samples): equal up to float rounding, tested below. Shard
//! boundaries depend on the minibatch size and the config only, never on the machine.

use burn::module::{Module, ModuleMapper, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;
use rayon::prelude::*;

use crate::agent::model_inputs;
use crate::batch::Minibatch;
use crate::config::PpoConfig;
use crate::grads::add_gradients;
use crate::loss::{ppo_loss, LossInputs, LossStats};
use crate::network::ActorCritic;
use ficl_core::env::ObsSpec;

/// Gradients of the PPO loss of `mb` (its mean over samples) with respect to `model`'s
/// parameters, and its statistics. A shard whose statistics could not be read poisons them with
/// NaN, which the caller reports as a non-finite loss.
pub(crate) fn minibatch_gradients(
    model: &ActorCritic,
    mb: Minibatch,
    spec: ObsSpec,
    cfg: &PpoConfig,
    dev: &Device,
) -> (GradientsParams, LossStats) {
    let b = mb.len();
    let shards = cfg.minibatch_shards.clamp(1, b.max(1));
    if shards == 1 {
        return shard_pass(model, mb, 1.0, spec, cfg, dev);
    }
    let parts: Vec<Minibatch> = (0..shards)
        .map(|k| mb.shard(k * b / shards..(k + 1) * b / shards))
        .collect();
    let models: Vec<ActorCritic> = parts
        .iter()
        .map(|_| model.clone().map(&mut FreshLeaves))
        .collect();
    let results: Vec<(GradientsParams, LossStats, f32)> = parts
        .into_par_iter()
        .zip(models)
        .map(|(part, shard_model)| {
            let weight = part.len() as f32 / b as f32;
            let (g, s) = shard_pass(&shard_model, part, weight, spec, cfg, dev);
            (g, s, weight)
        })
        .collect();
    let mut grads = GradientsParams::new();
    let mut stats = LossStats::<f32>::default();
    for (mut g, s, w) in results {
        add_gradients(&mut grads, &mut g, model);
        stats = stats.zip(s, |acc, v| acc + w * v);
    }
    (grads, stats)
}

/// Forward, PPO loss scaled by `weight` and backward of `model` on `mb` (moved into the
/// tensors, not copied): the parameter gradients and the (unscaled) loss statistics.
fn shard_pass(
    model: &ActorCritic,
    mb: Minibatch,
    weight: f32,
    spec: ObsSpec,
    cfg: &PpoConfig,
    dev: &Device,
) -> (GradientsParams, LossStats) {
    let b = mb.len();
    let ad = mb.samples.len() / b.max(1);
    let t1 = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v, [b]), dev);
    let inputs = LossInputs {
        samples: Tensor::from_data(TensorData::new(mb.samples, [b, ad]), dev),
        old_log_probs: t1(mb.old_log_probs),
        old_values: t1(mb.old_values),
        advantages: t1(mb.advantages),
        returns: t1(mb.returns),
    };
    let (img, vec) = model_inputs(spec, model.image_patch(), mb.vectors, &mb.images, b, dev);
    let (mean, value) = model.forward(img, vec);
    let (loss, stats) = ppo_loss(mean, value, model.log_std.val(), inputs, cfg);
    let stats = stats.read();
    let loss = if weight == 1.0 {
        loss
    } else {
        loss.mul_scalar(weight)
    };
    (GradientsParams::from_grads(loss.backward(), model), stats)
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

#[cfg(test)]
mod tests {
    use burn::module::ModuleVisitor;
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::config::NetworkConfig;
    use crate::Agent;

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
        let spec = ObsSpec {
            vector_len: 3,
            image: Some((16, 16)),
            planes: Default::default(),
        };
        let (b, ad) = (13, 2); // 13 does not split evenly: shards of 4/4/5 or 6/7.
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut f = |len: usize, lo: f32, hi: f32| -> Vec<f32> {
            (0..len).map(|_| rng.random_range(lo..hi)).collect()
        };
        let mb = Minibatch {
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
            let (g, s) = minibatch_gradients(&agent.model, mb.clone(), spec, &ppo, &agent.device);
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
            s1.zip(s, |a, b| {
                assert!((a - b).abs() <= 1e-5 * a.abs().max(1.0), "{a} vs {b}");
            });
        }
    }
}
