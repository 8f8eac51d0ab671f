//! The flattened batch of one update (CleanRL's `b_*` arrays) and the minibatches `mb_*` drawn
//! from it, on the host. Nothing here touches tensors: [`crate::shard`] turns a [`Minibatch`]
//! into them.

use std::ops::Range;

use crate::config::ActionBound;
use crate::distribution::tanh_log_det;
use crate::rollout::Rollout;

/// Every step of a rollout, sample-major, as the epochs read it.
pub(crate) struct Batch<'a> {
    /// Vector observations, normalised with the statistics the rollout acted with.
    vectors: Vec<f32>,
    images: &'a [u8],
    /// Gaussian samples `u`, `action_dim` per step.
    samples: &'a [f32],
    /// Stored log-probs with the tanh squashing correction removed.
    old_log_probs: Vec<f32>,
    old_values: &'a [f32],
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    vector_len: usize,
    image_len: usize,
    action_dim: usize,
}

impl<'a> Batch<'a> {
    /// `rollout` flattened, with its normalised vectors and its GAE advantages and returns.
    pub fn new(
        rollout: &'a Rollout,
        normalized_vectors: Vec<f32>,
        advantages: Vec<f32>,
        returns: Vec<f32>,
        bound: ActionBound,
    ) -> Self {
        let ad = rollout.action_dim;
        // The stored log-prob of a squashed action includes −Σ log(1 − tanh²u); it depends on
        // u only, so it is removed here and the ratio compares the Gaussian densities.
        let old_log_probs = rollout
            .log_probs
            .iter()
            .enumerate()
            .map(|(t, &lp)| match bound {
                ActionBound::Clip => lp,
                ActionBound::Tanh => lp + tanh_log_det(&rollout.samples[t * ad..(t + 1) * ad]),
            })
            .collect();
        Batch {
            vectors: normalized_vectors,
            images: &rollout.images,
            samples: &rollout.samples,
            old_log_probs,
            old_values: &rollout.values,
            advantages,
            returns,
            vector_len: rollout.spec.vector_len,
            image_len: rollout.spec.image_len(),
            action_dim: ad,
        }
    }

    /// The steps `idx` as one minibatch, advantages normalised over it when `norm_adv`.
    pub fn minibatch(&self, idx: &[usize], norm_adv: bool) -> Minibatch {
        let (vl, il, ad) = (self.vector_len, self.image_len, self.action_dim);
        let b = idx.len();
        let mut mb = Minibatch {
            vectors: Vec::with_capacity(b * vl),
            images: Vec::with_capacity(b * il),
            samples: Vec::with_capacity(b * ad),
            old_log_probs: Vec::with_capacity(b),
            old_values: Vec::with_capacity(b),
            advantages: Vec::with_capacity(b),
            returns: Vec::with_capacity(b),
        };
        for &t in idx {
            mb.vectors
                .extend_from_slice(&self.vectors[t * vl..(t + 1) * vl]);
            mb.images
                .extend_from_slice(&self.images[t * il..(t + 1) * il]);
            mb.samples
                .extend_from_slice(&self.samples[t * ad..(t + 1) * ad]);
            mb.old_log_probs.push(self.old_log_probs[t]);
            mb.old_values.push(self.old_values[t]);
            mb.advantages.push(self.advantages[t]);
            mb.returns.push(self.returns[t]);
        }
        if norm_adv {
            normalize_advantages(&mut mb.advantages);
        }
        mb
    }
}

/// One minibatch, sample-major: normalised vectors, raw images, Gaussian samples, stored
/// log-probs (squash correction removed), values, advantages and returns.
// Clone only for tests: in `update` each minibatch is built once and moved into its tensors.
#[cfg_attr(test, derive(Clone))]
pub(crate) struct Minibatch {
    pub vectors: Vec<f32>,
    pub images: Vec<u8>,
    pub samples: Vec<f32>,
    pub old_log_probs: Vec<f32>,
    pub old_values: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
}

impl Minibatch {
    pub fn len(&self) -> usize {
        self.old_log_probs.len()
    }

    /// Samples `r` as a minibatch of their own.
    pub fn shard(&self, r: Range<usize>) -> Minibatch {
        let b = self.len();
        let per = |len: usize| len / b.max(1);
        let rows = |v: &[f32], w: usize| v[r.start * w..r.end * w].to_vec();
        Minibatch {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advantage_normalisation_uses_unbiased_std() {
        let mut a = [1.0f32, 2.0, 3.0];
        normalize_advantages(&mut a);
        assert!((a[0] + 1.0).abs() < 1e-6 && a[1].abs() < 1e-6 && (a[2] - 1.0).abs() < 1e-6);
    }
}
