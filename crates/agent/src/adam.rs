//! Adam with burn's exact arithmetic and state, computed in one pass over each parameter's
//! values on the CPU backend ([`HostAdam`], built by [`adam`]).
//!
//! Why: burn's `Adam` runs a parameter's step as about a dozen tensor ops (two moment updates,
//! a square, a square root, a division, scalings), each a pass over memory and a dispatch, which
//! for our small parameters costs more than the arithmetic (benches/README.md, training-speed round 4).
//! Here the CPU backend's values are read once (without a copy where the tensor alone owns its
//! buffer, as burn's CPU tensors hand it over: the gradient and the moments always, the
//! parameter when the caller moved the module in), updated element by element, and handed back.
//! The arithmetic is burn's, operation for operation in the same order, with no
//! fused multiply-adds, so every parameter and moment is bit-identical to `AdamConfig`'s
//! optimiser (tested); a large parameter's values are cut into one part per core, which no
//! element's arithmetic depends on. The state is burn's own `AdamState`, so the optimiser's
//! record, and with it the checkpoint format, is unchanged. On other devices (wgpu, cuda) the
//! step is burn's tensor ops, as before.

use burn::optim::{AdamState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer};
use burn::prelude::*;
use rayon::prelude::*;

/// Adam without weight decay or AMSGrad, as PPO uses it (`torch.optim.Adam` defaults but ε).
#[derive(Clone, Debug)]
pub struct HostAdam {
    beta_1: f32,
    beta_2: f32,
    epsilon: f32,
}

/// The PPO optimiser: Adam with β = (0.9, 0.999) and `epsilon`, as a module optimiser.
pub fn adam(epsilon: f32) -> ModuleOptimizer {
    ModuleOptimizer::from(HostAdam {
        beta_1: 0.9,
        beta_2: 0.999,
        epsilon,
    })
}

impl HostAdam {
    /// Whether a parameter on `device` takes the one-pass host step.
    pub fn runs_on_host(device: &Device) -> bool {
        #[cfg(feature = "flex")]
        {
            *device == Device::flex()
        }
        #[cfg(not(feature = "flex"))]
        {
            let _ = device;
            false
        }
    }

    /// `(β₂ᵗ bias correction)^½` and the factor on the first moment at step `time`, as burn
    /// computes them.
    fn factors(&self, time: usize) -> (f32, f32) {
        let time = time as i32;
        let bias_correction2_sqrt = (1.0 - self.beta_2.powi(time)).sqrt();
        let combined = bias_correction2_sqrt / (1.0 - self.beta_1.powi(time));
        (bias_correction2_sqrt, combined)
    }

    /// The step on the host: the same IEEE operations as [`Self::tensor_step`], element by
    /// element.
    fn host_step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<AdamState<D>>,
    ) -> (Tensor<D>, AdamState<D>) {
        let device = tensor.device();
        let shape = tensor.shape();
        let values = |t: Tensor<D>| -> Vec<f32> {
            t.into_data()
                .try_into_vec::<f32>()
                .expect("HostAdam: parameters are f32")
        };
        let mut param = values(tensor);
        let g = values(grad);
        let (mut m1, mut m2, time) = match state {
            Some(s) => {
                let s = s.momentum;
                (values(s.moment_1), values(s.moment_2), s.time + 1)
            }
            None => (vec![0.0; g.len()], vec![0.0; g.len()], 1),
        };
        let (bc2_sqrt, combined) = self.factors(time);
        let step = ElementStep {
            beta_1: self.beta_1,
            beta_2: self.beta_2,
            combined,
            eps: self.epsilon * bc2_sqrt,
            lr: lr as f32,
            first: time == 1,
        };
        // Every element's step is independent of the others', so cutting the values into parts
        // changes no bit: a large parameter's step is shared between the cores (the other one
        // would wait otherwise), a small one is not worth the hand-off.
        if param.len() >= PARALLEL_MIN_VALUES {
            let part = param.len().div_ceil(rayon::current_num_threads().max(1));
            param
                .par_chunks_mut(part)
                .zip(g.par_chunks(part))
                .zip(m1.par_chunks_mut(part))
                .zip(m2.par_chunks_mut(part))
                .for_each(|(((p, g), m1), m2)| step.apply(p, g, m1, m2));
        } else {
            step.apply(&mut param, &g, &mut m1, &mut m2);
        }
        let back = |v: Vec<f32>| Tensor::<D>::from_data(TensorData::new(v, shape.clone()), &device);
        let state = AdamState::new(AdaptiveMomentumState::new(time, back(m1), back(m2)));
        (back(param), state)
    }

    /// The step as burn's `Adam` computes it, in tensor ops (for devices other than the CPU
    /// backend, and as the reference of the tests).
    fn tensor_step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<AdamState<D>>,
    ) -> (Tensor<D>, AdamState<D>) {
        let (f1, f2) = (1.0 - self.beta_1, 1.0 - self.beta_2);
        let (m1, m2, time) = match state {
            Some(s) => {
                let s = s.momentum;
                (
                    s.moment_1
                        .mul_scalar(self.beta_1)
                        .add(grad.clone().mul_scalar(f1)),
                    s.moment_2
                        .mul_scalar(self.beta_2)
                        .add(grad.square().mul_scalar(f2)),
                    s.time + 1,
                )
            }
            None => (grad.clone().mul_scalar(f1), grad.square().mul_scalar(f2), 1),
        };
        let (bc2_sqrt, combined) = self.factors(time);
        let update = m1
            .clone()
            .mul_scalar(combined)
            .div(m2.clone().sqrt().add_scalar(self.epsilon * bc2_sqrt));
        let state = AdamState::new(AdaptiveMomentumState::new(time, m1, m2));
        (tensor - update.mul_scalar(lr), state)
    }
}

/// One step's constants, applied element by element (burn's operations, in burn's order).
struct ElementStep {
    beta_1: f32,
    beta_2: f32,
    combined: f32,
    eps: f32,
    lr: f32,
    first: bool,
}

impl ElementStep {
    fn apply(&self, param: &mut [f32], grad: &[f32], m1: &mut [f32], m2: &mut [f32]) {
        let (f1, f2) = (1.0 - self.beta_1, 1.0 - self.beta_2);
        for (((p, &g), m1), m2) in param.iter_mut().zip(grad).zip(m1).zip(m2) {
            if self.first {
                *m1 = g * f1;
                *m2 = (g * g) * f2;
            } else {
                *m1 = *m1 * self.beta_1 + g * f1;
                *m2 = *m2 * self.beta_2 + (g * g) * f2;
            }
            let update = (*m1 * self.combined) / (m2.sqrt() + self.eps);
            *p -= update * self.lr;
        }
    }
}

/// Parameters with at least this many values have their step shared between the cores.
const PARALLEL_MIN_VALUES: usize = 32 * 1024;

impl Optimizer for HostAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        let (tensor, state) = if Self::runs_on_host(&tensor.device()) {
            self.host_step(lr, tensor, grad, state)
        } else {
            self.tensor_step(lr, tensor, grad, state)
        };
        (tensor, Some(state))
    }

    fn to_device<const D: usize>(mut state: Self::State<D>, device: &Device) -> Self::State<D> {
        state.momentum = state.momentum.to_device(device);
        state
    }
}

#[cfg(test)]
mod tests {
    use burn::module::{Module, ModuleVisitor, Param};
    use burn::optim::{AdamConfig, GradientsParams};
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::config::{NetworkConfig, PpoConfig};
    use crate::{Agent, ObsSpec};

    /// Every parameter's values as bits, in visiting order.
    struct ParamBits(Vec<Vec<u32>>);

    impl ModuleVisitor for ParamBits {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.0.push(bits(param.val()));
        }
    }

    fn bits<const D: usize>(t: Tensor<D>) -> Vec<u32> {
        t.into_data()
            .try_into_vec::<f32>()
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect()
    }

    /// What the optimiser receives on the CPU, an agent's parameter without its autodiff
    /// wrapper, is on the device that takes the host step.
    #[test]
    fn an_agents_parameters_take_the_host_step_on_the_cpu() {
        let spec = ObsSpec {
            vector_len: 3,
            image: Some((16, 16)),
            planes: Default::default(),
        };
        let agent =
            Agent::new(&NetworkConfig::default(), &PpoConfig::default(), spec, 2, 1).unwrap();
        assert!(HostAdam::runs_on_host(
            &agent.model.log_std.val().inner().device()
        ));
    }

    /// One step by hand: g = 0.5 on p = 1, lr 0.1, ε = 1e-8. m₁ = 0.1 · 0.5 = 0.05,
    /// m₂ = 0.001 · 0.25 = 0.00025; bias-corrected m̂ = 0.5, v̂ = 0.25, so
    /// p ← 1 − 0.1 · 0.5 / (√0.25 + ε) ≈ 0.9 (in f32, 1 − 0.999 is 0.00099999 to 5 digits).
    #[test]
    fn first_step_by_hand() {
        let dev = Device::flex();
        let opt = HostAdam {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-8,
        };
        let p = Tensor::<1>::from_data(TensorData::new(vec![1.0f32], [1]), &dev);
        let g = Tensor::<1>::from_data(TensorData::new(vec![0.5f32], [1]), &dev);
        let (p, state) = opt.step(0.1, p, g, None);
        let p = p.into_data().try_into_vec::<f32>().unwrap()[0];
        assert!((p - 0.9).abs() < 1e-6, "{p}");
        let s = state.unwrap().momentum;
        assert_eq!(s.time, 1);
        let m1 = s.moment_1.into_data().try_into_vec::<f32>().unwrap()[0];
        let m2 = s.moment_2.into_data().try_into_vec::<f32>().unwrap()[0];
        assert!((m1 - 0.05).abs() < 1e-6, "{m1}");
        assert!((m2 - 0.00025).abs() < 1e-8, "{m2}");
    }

    /// The host step and burn's tensor ops give the same bits, parameters and moments, over
    /// steps with gradients from tiny to large (and zeros): a small parameter stepped in one
    /// part, and one large enough to be cut into a part per core (a ragged last part).
    #[test]
    fn host_step_is_bit_identical_to_the_tensor_ops() {
        assert_same_steps_as_tensor_ops(97, 13);
        let rows = PARALLEL_MIN_VALUES / 13 + 7;
        assert!(rows * 13 >= PARALLEL_MIN_VALUES && (rows * 13) % 2 == 1);
        assert_same_steps_as_tensor_ops(rows, 13);
    }

    fn assert_same_steps_as_tensor_ops(rows: usize, cols: usize) {
        let dev = Device::flex();
        let opt = HostAdam {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-5,
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let n = rows * cols;
        let init: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut a = Tensor::<2>::from_data(TensorData::new(init.clone(), [rows, cols]), &dev);
        let mut b = a.clone();
        let (mut sa, mut sb) = (None, None);
        for step in 0..25 {
            let scale = 10f32.powi(step % 7 - 4);
            let g: Vec<f32> = (0..n)
                .map(|i| {
                    if i % 17 == 0 {
                        0.0
                    } else {
                        scale * rng.random_range(-1.0..1.0)
                    }
                })
                .collect();
            let g = Tensor::<2>::from_data(TensorData::new(g, [rows, cols]), &dev);
            let lr = 3e-4 * (1.0 - step as f64 / 30.0);
            let (na, s) = opt.host_step(lr, a, g.clone(), sa);
            (a, sa) = (na, Some(s));
            let (nb, s) = opt.tensor_step(lr, b, g, sb);
            (b, sb) = (nb, Some(s));
            assert_eq!(bits(a.clone()), bits(b.clone()), "{n} values, step {step}");
            let (ma, mb) = (
                &sa.as_ref().unwrap().momentum,
                &sb.as_ref().unwrap().momentum,
            );
            assert_eq!(ma.time, mb.time);
            assert_eq!(bits(ma.moment_1.clone()), bits(mb.moment_1.clone()));
            assert_eq!(bits(ma.moment_2.clone()), bits(mb.moment_2.clone()));
        }
    }

    /// Whole agents: PPO-like gradient steps with this optimiser and with burn's `Adam` leave
    /// bit-identical parameters, and each resumes from the other's saved record to take the
    /// same next step (the checkpoint format is burn's).
    #[test]
    fn matches_burns_adam_on_the_default_network_and_shares_its_record() {
        let spec = ObsSpec {
            vector_len: 3,
            image: Some((16, 16)),
            planes: Default::default(),
        };
        let ppo = PpoConfig::default();
        let agent = Agent::new(&NetworkConfig::default(), &ppo, spec, 2, 3).unwrap();
        let x = Tensor::<4>::ones([4, 16, 16, 3], &agent.device).mul_scalar(0.3);
        let v = Tensor::<2>::ones([4, 3], &agent.device).mul_scalar(-0.2);
        let grads = |m: &crate::network::ActorCritic, k: f32| {
            let (mean, value) = m.forward(Some(x.clone()), Some(v.clone()));
            let loss = (mean.sin().sum() + value.mul_scalar(k).sum()).mul_scalar(k);
            GradientsParams::from_grads(loss.backward(), m)
        };
        let mut ours = adam(ppo.adam_eps);
        let mut burns = AdamConfig::new().with_epsilon(ppo.adam_eps).init();
        let (mut a, mut b) = (agent.model.clone(), agent.model.clone());
        for k in [1.0, -0.5, 2.0] {
            let (ga, gb) = (grads(&a, k), grads(&b, k));
            a = ours.step(2.5e-4, a, ga);
            b = burns.step(2.5e-4, b, gb);
        }
        let params = |m: &crate::network::ActorCritic| {
            let mut c = ParamBits(Vec::new());
            m.visit(&mut c);
            c.0
        };
        assert_eq!(params(&a), params(&b));
        // Each optimiser resumes from the other's record and takes the same next step.
        let (ra, rb) = (ours.into_bytes().unwrap(), burns.into_bytes().unwrap());
        let mut ours2 = adam(ppo.adam_eps).from_bytes(rb).unwrap();
        let mut burns2 = AdamConfig::new()
            .with_epsilon(ppo.adam_eps)
            .init()
            .from_bytes(ra)
            .unwrap();
        let (ga, gb) = (grads(&a, 0.7), grads(&b, 0.7));
        let a2 = ours2.step(1e-4, a, ga);
        let b2 = burns2.step(1e-4, b, gb);
        assert_eq!(params(&a2), params(&b2));
    }
}
