//! Elementwise passes over the values of CPU tensors, shared between the cores: the values are
//! cut into one contiguous part per rayon thread when there are enough of them to be worth the
//! hand-off. No element's arithmetic depends on the cut, so the results are bit-identical to one
//! pass on one thread. Used by the optimiser step ([`crate::adam`]) and the gradients' sum,
//! norm and clip ([`crate::grads`]), which run between two minibatches' sharded passes while
//! the other core would otherwise wait.

use burn::prelude::*;
use rayon::prelude::*;

/// Passes over at least this many values are shared between the cores.
pub(crate) const PARALLEL_MIN_VALUES: usize = 32 * 1024;

/// Values per part for a pass over `len` values: all of them below [`PARALLEL_MIN_VALUES`],
/// else a share per rayon thread.
fn part_len(len: usize) -> usize {
    if len < PARALLEL_MIN_VALUES {
        len.max(1)
    } else {
        len.div_ceil(rayon::current_num_threads().max(1))
    }
}

/// `f(a, b)` over equal-length parts of `a` and `b`.
pub(crate) fn zip_parts(a: &mut [f32], b: &[f32], f: impl Fn(&mut [f32], &[f32]) + Sync) {
    assert_eq!(a.len(), b.len(), "zip_parts: lengths differ");
    let part = part_len(a.len());
    if part >= a.len() {
        f(a, b);
    } else {
        a.par_chunks_mut(part)
            .zip(b.par_chunks(part))
            .for_each(|(a, b)| f(a, b));
    }
}

/// `f(a)` over parts of `a`.
pub(crate) fn parts(a: &mut [f32], f: impl Fn(&mut [f32]) + Sync) {
    let part = part_len(a.len());
    if part >= a.len() {
        f(a);
    } else {
        a.par_chunks_mut(part).for_each(&f);
    }
}

/// The values of a CPU tensor, without a copy when it alone holds them.
pub(crate) fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .try_into_vec::<f32>()
        .expect("parameters and gradients are f32")
}

/// A tensor of `shape` holding `values`, on `device`.
pub(crate) fn tensor<const D: usize>(
    values: Vec<f32>,
    shape: burn::tensor::Shape,
    device: &Device,
) -> Tensor<D> {
    Tensor::from_data(TensorData::new(values, shape), device)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_is_visited_once_whatever_the_length() {
        for len in [
            0,
            1,
            PARALLEL_MIN_VALUES - 1,
            PARALLEL_MIN_VALUES,
            3 * PARALLEL_MIN_VALUES + 1,
        ] {
            let mut a = vec![1.0f32; len];
            let b: Vec<f32> = (0..len).map(|i| i as f32).collect();
            zip_parts(&mut a, &b, |a, b| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x += y)
            });
            parts(&mut a, |a| a.iter_mut().for_each(|x| *x *= 2.0));
            for (i, x) in a.iter().enumerate() {
                assert_eq!(*x, 2.0 * (1.0 + i as f32), "len {len}, value {i}");
            }
        }
    }
}
