//! Gradients as PPO handles them between backward and the optimiser step: their global norm
//! (with the first non-finite one named), scaling for norm clipping, and sums of shards'.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;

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
            self.squares.push(g.square().sum());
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
            self.grads.register::<D>(param.id, g.mul_scalar(self.scale));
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
                Some(acc) => acc + g,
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
