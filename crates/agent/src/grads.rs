//! Gradients as PPO handles them between backward and the optimiser step: their global norm
//! (with the first non-finite one named), scaling for norm clipping, and sums of shards'.
//! On the CPU backend the elementwise parts (the sum, the squares, the scaling) are passes
//! over the values shared between the cores ([`crate::parts`]), with the same IEEE operations
//! as the tensor ops; each parameter's sum of squares is still the backend's own `sum`, so the
//! norm keeps its bits.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;

use crate::adam::HostAdam;
use crate::parts::{parts, tensor, values, zip_parts};

/// `a + b`, elementwise.
fn add<const D: usize>(a: Tensor<D>, b: Tensor<D>) -> Tensor<D> {
    if !HostAdam::runs_on_host(&a.device()) {
        return a + b;
    }
    let (device, shape) = (a.device(), a.shape());
    let mut sum = values(a);
    zip_parts(&mut sum, &values(b), |a, b| {
        a.iter_mut().zip(b).for_each(|(x, &y)| *x += y)
    });
    tensor(sum, shape, &device)
}

/// The sum of `g`'s squared values, as a one-element tensor.
fn sum_of_squares<const D: usize>(g: Tensor<D>) -> Tensor<1> {
    if !HostAdam::runs_on_host(&g.device()) {
        return g.square().sum();
    }
    let (device, shape) = (g.device(), g.shape());
    let mut squares = values(g);
    parts(&mut squares, |v| v.iter_mut().for_each(|x| *x = *x * *x));
    tensor::<D>(squares, shape, &device).sum()
}

/// `g · scale`, elementwise.
fn scaled<const D: usize>(g: Tensor<D>, scale: f32) -> Tensor<D> {
    if !HostAdam::runs_on_host(&g.device()) {
        return g.mul_scalar(scale);
    }
    let (device, shape) = (g.device(), g.shape());
    let mut v = values(g);
    parts(&mut v, |v| v.iter_mut().for_each(|x| *x *= scale));
    tensor(v, shape, &device)
}

/// Squared L2 norm of every parameter's gradient, with the parameter's module path.
struct GradNorms<'a> {
    grads: &'a GradientsParams,
    path: Vec<String>,
    names: Vec<String>,
    squares: Vec<Tensor<1>>,
}

impl ModuleVisitor for GradNorms<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.get::<D>(param.id) {
            self.names.push(self.path.join("."));
            self.squares.push(sum_of_squares(g));
        }
    }
}

/// Global gradient norm (one sync), or the path of the first parameter whose gradient is not
/// finite.
pub(crate) fn global_grad_norm<M: Module>(
    grads: &GradientsParams,
    model: &M,
) -> Result<f32, String> {
    let mut v = GradNorms {
        grads,
        path: Vec::new(),
        names: Vec::new(),
        squares: Vec::new(),
    };
    model.visit(&mut v);
    if v.squares.is_empty() {
        return Ok(0.0);
    }
    let sq = Tensor::cat(v.squares, 0)
        .into_data()
        .try_to_vec::<f32>()
        .unwrap_or_default();
    if let Some(i) = sq.iter().position(|x| !x.is_finite()) {
        return Err(v.names[i].clone());
    }
    Ok(sq.iter().map(|&x| x as f64).sum::<f64>().sqrt() as f32)
}

/// Multiplies every gradient by `scale`.
struct GradScale<'a> {
    grads: &'a mut GradientsParams,
    scale: f32,
}

impl ModuleVisitor for GradScale<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.remove::<D>(param.id) {
            self.grads.register::<D>(param.id, scaled(g, self.scale));
        }
    }
}

/// Multiplies every gradient of `model`'s parameters by `scale`.
pub(crate) fn scale_gradients<M: Module>(grads: &mut GradientsParams, model: &M, scale: f32) {
    model.visit(&mut GradScale { grads, scale });
}

/// Adds every gradient of `from` into `into` (parameters of `model`).
struct GradSum<'a> {
    into: &'a mut GradientsParams,
    from: &'a mut GradientsParams,
}

impl ModuleVisitor for GradSum<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.from.remove::<D>(param.id) {
            let sum = match self.into.remove::<D>(param.id) {
                Some(acc) => add(acc, g),
                None => g,
            };
            self.into.register::<D>(param.id, sum);
        }
    }
}

/// `into += from` for every gradient of `model`'s parameters (`from` is emptied).
pub(crate) fn add_gradients<M: Module>(
    into: &mut GradientsParams,
    from: &mut GradientsParams,
    model: &M,
) {
    model.visit(&mut GradSum { into, from });
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::parts::PARALLEL_MIN_VALUES;

    fn bits<const D: usize>(t: Tensor<D>) -> Vec<u32> {
        t.into_data()
            .try_into_vec::<f32>()
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect()
    }

    /// The host passes give the tensor ops' bits: on a small gradient (one part) and on one cut
    /// into a part per core, with zeros, signed values and magnitudes from 1e-20 to 1e15 (whose
    /// squares overflow to infinity).
    #[test]
    fn host_sum_squares_and_scaling_equal_the_tensor_ops_bit_for_bit() {
        let dev = Device::flex();
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for rows in [13, PARALLEL_MIN_VALUES / 7 + 51] {
            let n = rows * 7;
            let mut draw = || -> Tensor<2> {
                let v: Vec<f32> = (0..n)
                    .map(|i| match i % 11 {
                        0 => 0.0,
                        1 => -0.0,
                        _ => rng.random_range(-1.0f32..1.0) * 10f32.powi(rng.random_range(-20..15)),
                    })
                    .collect();
                Tensor::from_data(TensorData::new(v, [rows, 7]), &dev)
            };
            let (a, b) = (draw(), draw());
            assert_eq!(
                bits(add(a.clone(), b.clone())),
                bits(a.clone() + b.clone()),
                "sum, {n} values"
            );
            assert_eq!(
                bits(sum_of_squares(a.clone())),
                bits(a.clone().square().sum()),
                "squares, {n} values"
            );
            assert_eq!(
                bits(scaled(a.clone(), 0.37)),
                bits(a.mul_scalar(0.37)),
                "scaled, {n} values"
            );
        }
    }
}
