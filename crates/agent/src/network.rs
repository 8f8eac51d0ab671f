//! The actor-critic network: residual CNN encoder → trunk MLP(s) → Gaussian mean and value.
//!
//! Built from a [`NetworkConfig`] (config → init, every size in the config), orthogonally
//! initialised as CleanRL (gain √2 for hidden layers, 0.01 for the policy head, 1.0 for the value
//! head, zero biases). The image arrives as RGB `u8` HWC and is scaled to `[0, 1]` here, once
//! per batch (cut into the stem's patches in the same pass when the stem is a patchify layer),
//! staying channels-last (NHWC) through the encoder: its convolutions are
//! [`ConvNhwc`] (im2col + matmul, see [`crate::conv`]), which burn's flex CPU backend runs several
//! times faster than its NCHW `Conv2d`, so no layout change is ever paid. The vector arrives already normalised (see [`crate::normalize`]). This file
//! also counts FLOPs per frame from the config alone ([`flops_per_frame`]); it knows nothing of
//! PPO or of how actions are sampled.

use burn::module::Param;
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{Initializer, Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::{relu, tanh};
use rand::Rng;

use ficl_core::env::ObsSpec;
use ficl_core::ConfigError;

use crate::config::{Activation, Downsample, EncoderConfig, NetworkConfig};
use crate::conv::{conv_out_size as out_size, ConvNhwc};
use crate::error::AgentError;
use crate::init::orthogonal;

const SQRT_2: f32 = std::f32::consts::SQRT_2;

fn ortho_linear(
    d_in: usize,
    d_out: usize,
    gain: f32,
    rng: &mut impl Rng,
    device: &Device,
) -> Linear {
    let mut l = LinearConfig::new(d_in, d_out)
        .with_initializer(Initializer::Zeros)
        .init(device);
    let w = orthogonal(d_in, d_out, gain, rng);
    l.weight = Param::from_tensor(Tensor::from_data(TensorData::new(w, [d_in, d_out]), device));
    l
}

fn ortho_conv(
    cin: usize,
    cout: usize,
    k: usize,
    stride: usize,
    pad: usize,
    rng: &mut impl Rng,
    device: &Device,
) -> ConvNhwc {
    // Orthogonal over the flattened OIHW filter, as CleanRL initialises `nn.Conv2d`.
    let w = orthogonal(cout, cin * k * k, SQRT_2, rng);
    ConvNhwc::from_oihw(&w, &vec![0.0; cout], [cout, cin, k], stride, pad, device)
}

/// `x + conv(relu(conv(relu(x))))` (IMPALA's residual block).
#[derive(Module, Debug)]
pub struct ResBlock {
    c1: ConvNhwc,
    c2: ConvNhwc,
}

impl ResBlock {
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let h = self.c1.forward(relu(x.clone()));
        x + self.c2.forward(relu(h))
    }
}

#[derive(Module, Debug)]
pub struct Stage {
    conv: ConvNhwc,
    pool: Option<MaxPool2d>,
    blocks: Vec<ResBlock>,
}

impl Stage {
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let mut x = self.conv.forward(x);
        if let Some(p) = &self.pool {
            // burn's max-pool is NCHW; only the IMPALA layout pays these two permutes.
            x = p.forward(x.permute([0, 3, 1, 2])).permute([0, 2, 3, 1]);
        }
        for b in &self.blocks {
            x = b.forward(x);
        }
        x
    }
}

/// The residual CNN on NHWC images: optional strided stem, stages, ReLU, flatten (h, w, c
/// order), linear + ReLU.
#[derive(Module, Debug)]
pub struct Encoder {
    stem: Option<ConvNhwc>,
    stages: Vec<Stage>,
    fc: Linear,
}

impl Encoder {
    fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let mut x = x;
        if let Some(s) = &self.stem {
            x = relu(s.forward(x));
        }
        for s in &self.stages {
            x = s.forward(x);
        }
        let x: Tensor<2> = relu(x).flatten(1, 3);
        relu(self.fc.forward(x))
    }
}

/// A stack of linear layers, each followed by the activation.
#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
}

impl Mlp {
    fn new(d_in: usize, sizes: &[usize], rng: &mut impl Rng, device: &Device) -> Self {
        let mut layers = Vec::new();
        let mut d = d_in;
        for &h in sizes {
            layers.push(ortho_linear(d, h, SQRT_2, rng, device));
            d = h;
        }
        Self { layers }
    }

    fn forward(&self, x: Tensor<2>, act: Activation) -> Tensor<2> {
        let mut x = x;
        for l in &self.layers {
            x = l.forward(x);
            x = match act {
                Activation::Tanh => tanh(x),
                Activation::Relu => relu(x),
            };
        }
        x
    }
}

/// The actor-critic. `forward` gives the Gaussian mean `[n, action_dim]` and value `[n, 1]`;
/// `log_std` `[action_dim]` is state-independent.
#[derive(Module, Debug)]
pub struct ActorCritic {
    encoder: Option<Encoder>,
    actor: Mlp,
    /// `None`: the trunk is shared with the actor.
    critic: Option<Mlp>,
    pi: Linear,
    v: Linear,
    pub log_std: Param<Tensor<1>>,
    /// 0: tanh, 1: relu (a plain integer: module fields must be modules or parameters).
    #[module(skip)]
    activation: usize,
}

/// Per layer of the encoder: (input h, w, output h, w, cin, cout, k) — for FLOP counting and
/// to reject images too small for the encoder.
struct ConvPlan {
    convs: Vec<(usize, usize, usize, usize, usize)>, // out_h, out_w, cin, cout, k
    out_hw: (usize, usize),
    out_channels: usize,
}

fn plan(e: &EncoderConfig, (h, w): (usize, usize)) -> Result<ConvPlan, AgentError> {
    let too_small = |what: String, h: usize, w: usize| {
        AgentError::Config(ConfigError::new(
            "network.encoder",
            format!("{what} does not fit the {h}×{w} feature map (the image is too small for it)"),
        ))
    };
    let (mut h, mut w, mut c) = (h, w, 3usize);
    let mut convs = Vec::new();
    if let Some(s) = e.stem() {
        let (oh, ow) = match (
            out_size(h, s.kernel, s.stride, 0),
            out_size(w, s.kernel, s.stride, 0),
        ) {
            (Some(a), Some(b)) => (a, b),
            _ => {
                return Err(too_small(
                    format!("network.encoder.stem.kernel {}", s.kernel),
                    h,
                    w,
                ))
            }
        };
        convs.push((oh, ow, c, s.channels, s.kernel));
        (h, w, c) = (oh, ow, s.channels);
    }
    for (i, st) in e.stages.iter().enumerate() {
        let stride = if st.downsample == Downsample::Stride {
            2
        } else {
            1
        };
        let (oh, ow) = (
            out_size(h, 3, stride, 1).unwrap_or(0),
            out_size(w, 3, stride, 1).unwrap_or(0),
        );
        if oh == 0 || ow == 0 {
            return Err(too_small(format!("network.encoder.stages[{i}]"), h, w));
        }
        convs.push((oh, ow, c, st.channels, 3));
        (h, w, c) = (oh, ow, st.channels);
        if st.downsample == Downsample::MaxPool {
            (h, w) = (
                out_size(h, 3, 2, 1).unwrap_or(1),
                out_size(w, 3, 2, 1).unwrap_or(1),
            );
        }
        for _ in 0..st.blocks * 2 {
            convs.push((h, w, c, c, 3));
        }
    }
    Ok(ConvPlan {
        convs,
        out_hw: (h, w),
        out_channels: c,
    })
}

/// Floating-point operations (multiply and add counted separately, 2 per MAC) of one forward
/// pass for one frame: convolutions, linear layers and heads; activations, pools and residual
/// adds are not counted.
pub fn flops_per_frame(
    config: &NetworkConfig,
    spec: ObsSpec,
    action_dim: usize,
) -> Result<u64, AgentError> {
    let mut macs = 0u64;
    let mut features = spec.vector_len;
    if let Some(hw) = spec.image {
        let p = plan(&config.encoder, hw)?;
        for &(oh, ow, cin, cout, k) in &p.convs {
            macs += (oh * ow * cout * cin * k * k) as u64;
        }
        let flat = p.out_hw.0 * p.out_hw.1 * p.out_channels;
        macs += (flat * config.encoder.embed) as u64;
        features += config.encoder.embed;
    }
    let trunk_macs = |mut d: usize| {
        let mut m = 0u64;
        for &h in &config.trunk {
            m += (d * h) as u64;
            d = h;
        }
        (m, d)
    };
    let (m, d) = trunk_macs(features);
    macs += m + (d * action_dim) as u64;
    let (m, d) = if config.shared_trunk {
        (0, d)
    } else {
        trunk_macs(features)
    };
    macs += m + d as u64;
    Ok(2 * macs)
}

impl ActorCritic {
    /// Build and orthogonally initialise the network for observations `spec`.
    pub fn new(
        config: &NetworkConfig,
        spec: ObsSpec,
        action_dim: usize,
        rng: &mut impl Rng,
        device: &Device,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if action_dim == 0 {
            return Err(AgentError::Config(ConfigError::new(
                "action_dim",
                "must be >= 1 (got 0)",
            )));
        }
        if spec.vector_len == 0 && spec.image.is_none() {
            return Err(AgentError::Config(ConfigError::new(
                "observation",
                "has neither a vector nor an image",
            )));
        }
        let mut features = spec.vector_len;
        let encoder = match spec.image {
            None => None,
            Some(hw) => {
                let e = &config.encoder;
                let p = plan(e, hw)?;
                let mut c = 3;
                let stem = e.stem().map(|s| {
                    let conv = ortho_conv(c, s.channels, s.kernel, s.stride, 0, rng, device);
                    c = s.channels;
                    conv
                });
                let mut stages = Vec::new();
                for st in &e.stages {
                    let stride = if st.downsample == Downsample::Stride {
                        2
                    } else {
                        1
                    };
                    let conv = ortho_conv(c, st.channels, 3, stride, 1, rng, device);
                    c = st.channels;
                    let pool = (st.downsample == Downsample::MaxPool).then(|| {
                        MaxPool2dConfig::new([3, 3])
                            .with_strides([2, 2])
                            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                            .init()
                    });
                    let blocks = (0..st.blocks)
                        .map(|_| ResBlock {
                            c1: ortho_conv(c, c, 3, 1, 1, rng, device),
                            c2: ortho_conv(c, c, 3, 1, 1, rng, device),
                        })
                        .collect();
                    stages.push(Stage { conv, pool, blocks });
                }
                let flat = p.out_hw.0 * p.out_hw.1 * p.out_channels;
                let fc = ortho_linear(flat, e.embed, SQRT_2, rng, device);
                features += e.embed;
                Some(Encoder { stem, stages, fc })
            }
        };
        let actor = Mlp::new(features, &config.trunk, rng, device);
        let critic = (!config.shared_trunk).then(|| Mlp::new(features, &config.trunk, rng, device));
        let d = config.trunk.last().copied().unwrap_or(features);
        let pi = ortho_linear(d, action_dim, 0.01, rng, device);
        let v = ortho_linear(d, 1, 1.0, rng, device);
        let log_std = Param::from_tensor(Tensor::full([action_dim], config.log_std_init, device));
        let activation = match config.activation {
            Activation::Tanh => 0,
            Activation::Relu => 1,
        };
        Ok(Self {
            encoder,
            actor,
            critic,
            pi,
            v,
            log_std,
            activation,
        })
    }

    /// Side of the patches [`Self::forward`] prefers its images cut into
    /// ([`images_to_patches`]): the kernel of a patchify stem, else 1 (plain NHWC).
    pub fn image_patch(&self) -> usize {
        match self.encoder.as_ref().and_then(|e| e.stem.as_ref()) {
            Some(stem) if stem.is_patchify() => stem.kernel(),
            _ => 1,
        }
    }

    fn act_fn(&self) -> Activation {
        if self.activation == 1 {
            Activation::Relu
        } else {
            Activation::Tanh
        }
    }

    /// Gaussian mean `[n, action_dim]` and value `[n, 1]`. `images` must be given exactly when
    /// the network has an encoder, as NHWC ([`images_to_tensor`]) or cut into the stem's
    /// patches ([`images_to_patches`] with [`Self::image_patch`], the same result without a
    /// copy); `vectors` is `[n, vector_len]` (already normalised).
    pub fn forward(
        &self,
        images: Option<Tensor<4>>,
        vectors: Option<Tensor<2>>,
    ) -> (Tensor<2>, Tensor<2>) {
        let feats = match (&self.encoder, images) {
            (Some(e), Some(img)) => Some(e.forward(img)),
            _ => None,
        };
        let x = match (feats, vectors) {
            (Some(f), Some(v)) => Tensor::cat(vec![f, v], 1),
            (Some(f), None) => f,
            (None, Some(v)) => v,
            (None, None) => unreachable!("ActorCritic::new rejects observations with neither part"),
        };
        let act = self.act_fn();
        let ha = self.actor.forward(x.clone(), act);
        let hc = match &self.critic {
            Some(c) => c.forward(x, act),
            None => ha.clone(),
        };
        (self.pi.forward(ha), self.v.forward(hc))
    }
}

/// RGB `u8` HWC images (`n·h·w·3` bytes) → the input of an encoder whose first layer is a
/// `k × k`, stride-`k` patchify convolution, already cut into its patches:
/// `[n, h / k, w / k, k·k·3]` in `[0, 1]`, each patch's values in (ky, kx, c) order — that
/// layer's im2col matrix, made in the same scaling pass as [`images_to_tensor`] instead of by a
/// tensor permute and copy per forward pass. Rows and columns beyond the last whole patch are
/// dropped, as the convolution drops them. `k = 1` is [`images_to_tensor`].
pub fn images_to_patches(
    images: &[u8],
    n: usize,
    (h, w): (usize, usize),
    k: usize,
    device: &Device,
) -> Tensor<4> {
    if k <= 1 {
        return images_to_tensor(images, n, (h, w), device);
    }
    let (oh, ow) = (h / k, w / k);
    let mut out = Vec::with_capacity(n * oh * ow * k * k * 3);
    for image in images[..n * h * w * 3].chunks_exact(h * w * 3) {
        for oy in 0..oh {
            for ox in 0..ow {
                for ky in 0..k {
                    let start = ((oy * k + ky) * w + ox * k) * 3;
                    out.extend(
                        image[start..start + k * 3]
                            .iter()
                            .map(|&b| b as f32 / 255.0),
                    );
                }
            }
        }
    }
    Tensor::from_data(TensorData::new(out, [n, oh, ow, k * k * 3]), device)
}

/// RGB `u8` HWC images (`n·h·w·3` bytes) → `[n, h, w, 3]` (NHWC) in `[0, 1]`: the byte order
/// is kept, so this is one scaling pass.
pub fn images_to_tensor(
    images: &[u8],
    n: usize,
    (h, w): (usize, usize),
    device: &Device,
) -> Tensor<4> {
    let len = n * h * w * 3;
    let out: Vec<f32> = images[..len].iter().map(|&b| b as f32 / 255.0).collect();
    Tensor::from_data(TensorData::new(out, [n, h, w, 3]), device)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::NetworkConfig;

    #[test]
    fn flop_counts_of_the_default_and_impala_networks() {
        let spec = ObsSpec {
            vector_len: 8,
            image: Some((64, 64)),
            planes: Default::default(),
        };
        let d = flops_per_frame(&NetworkConfig::default(), spec, 4).unwrap();
        // Stem 4×4/4: 16·16·16·3·16 MAC = 196 608; stage conv 3×3/2 to 8×8: 8·8·32·16·9 = 294 912;
        // one block: 2 × 8·8·32·32·9 = 1 179 648; fc 2048→128: 262 144;
        // trunks 2 × (136·128 + 128·128) = 67 584; heads 128·4 + 128 = 640.
        let macs = 196_608 + 294_912 + 1_179_648 + 262_144 + 67_584 + 640;
        assert_eq!(d, 2 * macs);
        assert!(
            d <= 8_000_000,
            "default network must stay <= 8 MFLOP per 64×64 frame"
        );
        let i = flops_per_frame(&NetworkConfig::impala(), spec, 4).unwrap();
        assert!((55e6..70e6).contains(&(i as f64)), "impala: {i}");
        let tiny = ObsSpec {
            vector_len: 8,
            image: Some((3, 3)),
            planes: Default::default(),
        };
        let e = flops_per_frame(&NetworkConfig::default(), tiny, 4)
            .unwrap_err()
            .to_string();
        assert!(e.contains("network.encoder.stem.kernel"), "{e}");
    }

    #[test]
    fn image_conversion_is_nhwc_in_unit_range() {
        let dev = Device::flex();
        // Two 1×2 images: pixels (r,g,b).
        let img = [255u8, 0, 51, 0, 255, 102, 10, 20, 30, 40, 50, 60];
        let t = images_to_tensor(&img, 2, (1, 2), &dev);
        assert_eq!(t.dims(), [2, 1, 2, 3]);
        let v = t.into_data().try_to_vec::<f32>().unwrap();
        let want = [
            1.0, 0.0, 0.2, 0.0, 1.0, 0.4, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0,
        ];
        for (k, (a, b)) in v.iter().zip(want).enumerate() {
            let b = if k >= 6 { b / 255.0 } else { b };
            assert!((a - b).abs() < 1e-6, "{k}: {a} vs {b}");
        }
    }

    #[test]
    fn images_are_cut_into_patches_in_ky_kx_c_order_and_ragged_edges_dropped() {
        let dev = Device::flex();
        // One 3×5 image (rows 0..3, columns 0..5), pixel (y, x) = (10y + x, 100 + 10y + x, 200),
        // cut into 2×2 patches: 1×2 of them; row 2 and column 4 are dropped.
        let mut img = Vec::new();
        for y in 0..3u8 {
            for x in 0..5u8 {
                img.extend([10 * y + x, 100 + 10 * y + x, 200]);
            }
        }
        let t = images_to_patches(&img, 1, (3, 5), 2, &dev);
        assert_eq!(t.dims(), [1, 1, 2, 12]);
        let got: Vec<u8> = t
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
            .iter()
            .map(|v| (v * 255.0).round() as u8)
            .collect();
        let px = |y: u8, x: u8| [10 * y + x, 100 + 10 * y + x, 200];
        let patch = |ox: u8| {
            [
                px(0, 2 * ox),
                px(0, 2 * ox + 1),
                px(1, 2 * ox),
                px(1, 2 * ox + 1),
            ]
        };
        let want: Vec<u8> = [patch(0), patch(1)]
            .into_iter()
            .flatten()
            .flatten()
            .collect();
        assert_eq!(got, want);
        // The values are the NHWC conversion's, bit for bit.
        let nhwc = images_to_tensor(&img, 1, (3, 5), &dev)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let p = images_to_patches(&img, 1, (3, 5), 2, &dev)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(p[3], nhwc[3]); // pixel (0, 1), red
        assert_eq!(p[6], nhwc[5 * 3]); // pixel (1, 0), red
    }

    #[test]
    fn forward_shapes_and_head_init() {
        let dev = Device::flex();
        let mut rng = rand::rngs::StdRng::seed_from_u64(0);
        use rand::SeedableRng;
        let spec = ObsSpec {
            vector_len: 3,
            image: Some((16, 16)),
            planes: Default::default(),
        };
        let net = ActorCritic::new(&NetworkConfig::default(), spec, 2, &mut rng, &dev).unwrap();
        let img = images_to_tensor(&vec![128u8; 5 * 16 * 16 * 3], 5, (16, 16), &dev);
        let vec = Tensor::<2>::zeros([5, 3], &dev);
        let (mean, value) = net.forward(Some(img), Some(vec));
        assert_eq!(mean.dims(), [5, 2]);
        assert_eq!(value.dims(), [5, 1]);
        // Policy head gain 0.01: its weight columns have norm 0.01.
        let w = net.pi.weight.val().into_data().try_to_vec::<f32>().unwrap();
        let col0: f32 = w.iter().step_by(2).map(|x| x * x).sum::<f32>().sqrt();
        assert!((col0 - 0.01).abs() < 1e-4, "{col0}");
    }
}
