//! Channels-last (NHWC) 2D convolution as im2col + one matrix multiply, built from burn tensor
//! ops, so it runs and differentiates on every backend (flex, cuda, wgpu). On the flex CPU
//! backend a gathered (non-patchify) convolution instead runs its gather and product as one op
//! (`conv_host.rs`) with bit-identical outputs and gradients (tested here).
//!
//! Why: on burn 0.22.1's flex CPU backend the stock `Conv2d` backward goes through generic
//! `conv_transpose2d` and a batch-as-channels weight-gradient convolution on NCHW tensors; a PPO
//! step of the default network was several times slower than PyTorch's. Here a convolution is:
//! one row gather (`select`) of the `[n·h·w + 1, c]` input rows (the extra row is zeros, for
//! taps in the padding) into the im2col matrix (rows = output pixels, columns ordered
//! (ky, kx, c)) → `matmul` with a `[k·k·c_in, c_out]` weight → bias. A patchify layer (kernel =
//! stride, no padding) needs no gather at all: one reshape and one permute. Autodiff of these
//! ops is the backward pass (a row scatter-add and two matmuls), and burn's matmul is a tuned
//! gemm on every backend. One gather, not k·k strided slices and a concat, because the slices'
//! backward costs k·k zero-filled, copied and summed input-sized buffers (benches/README.md,
//! "Figures behind the agent's design comments", has the measurements). Tests compare outputs
//! and gradients with burn's `Conv2d`.

use burn::module::Param;
use burn::prelude::*;

/// A 2D convolution on `[n, h, w, c]` tensors (square kernel, equal stride and padding on
/// both axes, zero padding, no dilation or groups: all our encoder needs).
#[derive(Module, Debug)]
pub struct ConvNhwc {
    /// `[kernel·kernel·c_in, c_out]`, rows ordered (ky, kx, c_in).
    pub weight: Param<Tensor<2>>,
    /// `[c_out]`.
    pub bias: Param<Tensor<1>>,
    #[module(skip)]
    kernel: usize,
    #[module(skip)]
    stride: usize,
    #[module(skip)]
    padding: usize,
}

/// Output size of a convolution along one axis; `None` when the kernel does not fit.
pub fn conv_out_size(x: usize, kernel: usize, stride: usize, padding: usize) -> Option<usize> {
    (x + 2 * padding)
        .checked_sub(kernel)
        .map(|d| d / stride + 1)
}

impl ConvNhwc {
    /// A convolution from an OIHW weight (`[c_out, c_in, k, k]`, row-major, the layout of
    /// burn's `Conv2d` and PyTorch) and a bias of `c_out` values.
    pub fn from_oihw(
        weight_oihw: &[f32],
        bias: &[f32],
        [c_out, c_in, kernel]: [usize; 3],
        stride: usize,
        padding: usize,
        device: &Device,
    ) -> Self {
        assert_eq!(weight_oihw.len(), c_out * c_in * kernel * kernel);
        assert_eq!(bias.len(), c_out);
        assert!(kernel >= 1 && stride >= 1);
        let rows = kernel * kernel * c_in;
        let mut w = vec![0.0f32; rows * c_out];
        for o in 0..c_out {
            for c in 0..c_in {
                for ky in 0..kernel {
                    for kx in 0..kernel {
                        let src = ((o * c_in + c) * kernel + ky) * kernel + kx;
                        let row = (ky * kernel + kx) * c_in + c;
                        w[row * c_out + o] = weight_oihw[src];
                    }
                }
            }
        }
        Self {
            weight: Param::from_tensor(Tensor::from_data(
                TensorData::new(w, [rows, c_out]),
                device,
            )),
            bias: Param::from_tensor(Tensor::from_data(
                TensorData::new(bias.to_vec(), [c_out]),
                device,
            )),
            kernel,
            stride,
            padding,
        }
    }

    /// Output channels.
    pub fn channels_out(&self) -> usize {
        self.weight.dims()[1]
    }

    /// Whether this is a patchify layer (kernel = stride, no padding), whose im2col matrix is a
    /// rearrangement of its input that the caller may do instead (see [`Self::forward`]).
    pub fn is_patchify(&self) -> bool {
        self.kernel == self.stride && self.padding == 0
    }

    /// Kernel side (= stride for a patchify layer).
    pub fn kernel(&self) -> usize {
        self.kernel
    }

    /// `[n, h, w, c_in]` → `[n, oh, ow, c_out]`. A patchify layer with kernel k > 1 also takes
    /// its input already cut into patches, `[n, oh, ow, k·k·c_in]` with each patch in
    /// (ky, kx, c) order (what [`crate::network::images_to_patches`] makes from raw images),
    /// and then skips the rearrangement; the two shapes cannot be confused, as their last
    /// dimensions differ. Panics if the kernel does not fit the input (the network checks
    /// sizes from the config before building layers).
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let host = host_op_available(&x.device());
        self.forward_on(x, host)
    }

    /// [`Self::forward`], with the im2col gather and product as the CPU backend's one op
    /// ([`crate::conv_host`]) when `host`, as tensor ops otherwise (same values either way).
    fn forward_on(&self, x: Tensor<4>, host: bool) -> Tensor<4> {
        let [n, h, w, c] = x.dims();
        let (k, s, p) = (self.kernel, self.stride, self.padding);
        let c_in = self.weight.dims()[0] / (k * k);
        if self.is_patchify() && k > 1 && c == k * k * c_in {
            let y = x.reshape([n * h * w, c]).matmul(self.weight.val())
                + self.bias.val().unsqueeze::<2>();
            return y.reshape([n, h, w, self.channels_out()]);
        }
        let (oh, ow) = match (conv_out_size(h, k, s, p), conv_out_size(w, k, s, p)) {
            (Some(a), Some(b)) => (a, b),
            _ => panic!("ConvNhwc: kernel {k} does not fit a {h}×{w} input with padding {p}"),
        };
        #[cfg(not(feature = "flex"))]
        let _ = host; // the one-op path exists only on the CPU backend
        #[cfg(feature = "flex")]
        if host && !self.is_patchify() {
            let window = crate::conv_host::Window {
                kernel: k,
                stride: s,
                padding: p,
                out: (oh, ow),
            };
            let y = crate::conv_host::im2col_matmul(x, self.weight.val(), window)
                + self.bias.val().unsqueeze::<2>();
            return y.reshape([n, oh, ow, self.channels_out()]);
        }
        let cols = if self.is_patchify() {
            // Non-overlapping patches: im2col is a pure rearrangement.
            let x = if oh * k != h || ow * k != w {
                x.slice([0..n, 0..oh * k, 0..ow * k, 0..c])
            } else {
                x
            };
            x.reshape([n, oh, k, ow, k, c])
                .permute([0, 1, 3, 2, 4, 5])
                .reshape([n * oh * ow, k * k * c])
        } else {
            // One row gather builds the whole im2col matrix: rows of the `[n·h·w + 1, c]` input
            // (the extra row is zeros, for taps that fall in the padding), in (n, oy, ox, ky, kx)
            // order. Its backward is one row scatter-add, where k·k strided slices would cost
            // k·k zero-filled, copied and summed input-sized buffers.
            // `cat` with one zero row, not `pad`: burn's generic pad fills a host buffer
            // element by element and then slice-assigns into it (profile in benches/README.md).
            let device = x.device();
            let rows = Tensor::cat(
                vec![x.reshape([n * h * w, c]), Tensor::zeros([1, c], &device)],
                0,
            );
            let index = im2col_rows(n, (h, w), (oh, ow), k, s, p);
            let index = Tensor::<1, Int>::from_data(
                TensorData::new(index, [n * oh * ow * k * k]),
                &rows.device(),
            );
            rows.select(0, index).reshape([n * oh * ow, k * k * c])
        };
        let y = cols.matmul(self.weight.val()) + self.bias.val().unsqueeze::<2>();
        y.reshape([n, oh, ow, self.channels_out()])
    }
}

/// Whether the im2col gather and product can run as the CPU backend's one op.
fn host_op_available(device: &Device) -> bool {
    #[cfg(feature = "flex")]
    {
        crate::conv_host::runs_on_host(device)
    }
    #[cfg(not(feature = "flex"))]
    {
        let _ = device;
        false
    }
}

/// Row indices into the `[n·h·w + 1, c]` row matrix of an NHWC input for each output pixel
/// and tap, in (n, oy, ox, ky, kx) order; taps in the zero padding point at the last row.
fn im2col_rows(
    n: usize,
    (h, w): (usize, usize),
    (oh, ow): (usize, usize),
    k: usize,
    s: usize,
    p: usize,
) -> Vec<i64> {
    let zero_row = (n * h * w) as i64;
    let mut index = Vec::with_capacity(n * oh * ow * k * k);
    for b in 0..n {
        for oy in 0..oh {
            for ox in 0..ow {
                for ky in 0..k {
                    // Unsigned arithmetic: a tap in the top/left padding wraps above `h`/`w`.
                    let iy = (oy * s + ky).wrapping_sub(p);
                    for kx in 0..k {
                        let ix = (ox * s + kx).wrapping_sub(p);
                        index.push(if iy < h && ix < w {
                            ((b * h + iy) * w + ix) as i64
                        } else {
                            zero_row
                        });
                    }
                }
            }
        }
    }
    index
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::conv::Conv2dConfig;
    use burn::nn::PaddingConfig2d;
    use rand::{Rng, SeedableRng};

    /// Max |a − b| over two equal-length vectors.
    fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    }

    fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    /// Our layer and burn's `Conv2d` with the same weights, on the same random input: outputs,
    /// input gradients and parameter gradients of `sum(y · g)` for a random `g` agree within
    /// 1e-4 (f32, sums of up to 288 products of O(1) terms).
    fn compare_with_burn(
        n: usize,
        hw: (usize, usize),
        cin: usize,
        cout: usize,
        k: usize,
        s: usize,
        p: usize,
    ) {
        let dev = Device::flex().autodiff();
        let mut rng = rand::rngs::StdRng::seed_from_u64((k * 100 + s * 10 + p) as u64);
        let w: Vec<f32> = (0..cout * cin * k * k)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let b: Vec<f32> = (0..cout).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (h, wd) = hw;
        let x: Vec<f32> = (0..n * cin * h * wd)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();

        let mut reference = Conv2dConfig::new([cin, cout], [k, k])
            .with_stride([s, s])
            .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
            .init(&dev);
        reference.weight = Param::from_tensor(Tensor::from_data(
            TensorData::new(w.clone(), [cout, cin, k, k]),
            &dev,
        ));
        reference.bias = Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(b.clone(), [cout]),
            &dev,
        )));
        let ours = ConvNhwc::from_oihw(&w, &b, [cout, cin, k], s, p, &dev);

        let x_nchw =
            Tensor::<4>::from_data(TensorData::new(x, [n, cin, h, wd]), &dev).require_grad();
        let x_nhwc = Tensor::<4>::from_data(x_nchw.clone().permute([0, 2, 3, 1]).into_data(), &dev)
            .require_grad();
        let y_ref = reference.forward(x_nchw.clone()); // NCHW
        let y_ours = ours.forward(x_nhwc.clone()); // NHWC
        let [_, _, oh, ow] = y_ref.dims();
        assert_eq!(y_ours.dims(), [n, oh, ow, cout]);
        let g: Vec<f32> = (0..n * cout * oh * ow)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let g_nchw = Tensor::<4>::from_data(TensorData::new(g, [n, cout, oh, ow]), &dev);
        let g_nhwc = g_nchw.clone().permute([0, 2, 3, 1]);

        let out_diff = max_abs_diff(
            &to_vec(y_ref.clone().permute([0, 2, 3, 1])),
            &to_vec(y_ours.clone()),
        );
        assert!(out_diff < 1e-4, "forward differs by {out_diff}");

        let grads_ref = (y_ref * g_nchw).sum().backward();
        let grads_ours = (y_ours * g_nhwc).sum().backward();
        let gx_ref = x_nchw.grad(&grads_ref).unwrap().permute([0, 2, 3, 1]);
        let gx_ours = x_nhwc.grad(&grads_ours).unwrap();
        let d = max_abs_diff(&to_vec(gx_ref), &to_vec(gx_ours));
        assert!(d < 1e-4, "input gradient differs by {d}");

        let gw_ref = to_vec(reference.weight.val().grad(&grads_ref).unwrap());
        let gw_ours = to_vec(ours.weight.val().grad(&grads_ours).unwrap());
        // Bring the reference's OIHW gradient into our (ky, kx, c) × o layout.
        let mut gw_ref_ours = vec![0.0; gw_ref.len()];
        for o in 0..cout {
            for c in 0..cin {
                for ky in 0..k {
                    for kx in 0..k {
                        gw_ref_ours[((ky * k + kx) * cin + c) * cout + o] =
                            gw_ref[((o * cin + c) * k + ky) * k + kx];
                    }
                }
            }
        }
        let d = max_abs_diff(&gw_ref_ours, &gw_ours);
        let scale = gw_ref.iter().fold(1.0f32, |m, v| m.max(v.abs()));
        assert!(
            d < 1e-4 * scale.max(1.0),
            "weight gradient differs by {d} (scale {scale})"
        );
        let gb_ref = to_vec(
            reference
                .bias
                .as_ref()
                .unwrap()
                .val()
                .grad(&grads_ref)
                .unwrap(),
        );
        let gb_ours = to_vec(ours.bias.val().grad(&grads_ours).unwrap());
        let d = max_abs_diff(&gb_ref, &gb_ours);
        assert!(d < 1e-3, "bias gradient differs by {d}");
    }

    #[test]
    fn patchify_stem_matches_burn_conv2d() {
        compare_with_burn(3, (16, 16), 3, 16, 4, 4, 0);
    }

    #[test]
    fn patchify_with_a_ragged_edge_matches_burn_conv2d() {
        compare_with_burn(2, (10, 9), 3, 4, 4, 4, 0);
    }

    /// A patchify layer given its input already cut into patches (by
    /// `network::images_to_patches`) computes exactly what it computes from NHWC: the same
    /// output and parameter gradients, bit for bit, on whole and ragged sizes.
    #[test]
    fn patchify_on_cut_patches_is_bit_identical_to_patchify_on_nhwc() {
        use crate::network::{images_to_patches, images_to_tensor};
        let dev = Device::flex().autodiff();
        let mut rng = rand::rngs::StdRng::seed_from_u64(17);
        for (n, (h, w), k, cout) in [(3, (16, 16), 4, 16), (2, (10, 9), 4, 5), (2, (6, 6), 2, 3)] {
            let wt: Vec<f32> = (0..cout * 3 * k * k)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            let b: Vec<f32> = (0..cout).map(|_| rng.random_range(-1.0..1.0)).collect();
            let images: Vec<u8> = (0..n * h * w * 3).map(|_| rng.random()).collect();
            let run = |x: Tensor<4>| {
                let conv = ConvNhwc::from_oihw(&wt, &b, [cout, 3, k], k, 0, &dev);
                let y = conv.forward(x);
                let g = y.clone().mul_scalar(0.5).sin(); // a fixed, varied upstream gradient
                let grads = (y.clone() * g.detach()).sum().backward();
                (
                    y.dims(),
                    to_vec(y),
                    to_vec(conv.weight.val().grad(&grads).unwrap()),
                    to_vec(conv.bias.val().grad(&grads).unwrap()),
                )
            };
            let from_nhwc = run(images_to_tensor(&images, n, (h, w), &dev));
            let from_patches = run(images_to_patches(&images, n, (h, w), k, &dev));
            assert_eq!(from_nhwc.0, [n, h / k, w / k, cout]);
            assert_eq!(from_nhwc, from_patches, "n {n}, {h}×{w}, k {k}");
        }
    }

    #[test]
    fn strided_3x3_matches_burn_conv2d() {
        compare_with_burn(2, (16, 16), 16, 32, 3, 2, 1);
        compare_with_burn(2, (7, 9), 5, 6, 3, 2, 1);
    }

    #[test]
    fn same_3x3_matches_burn_conv2d() {
        compare_with_burn(3, (8, 8), 32, 32, 3, 1, 1);
        compare_with_burn(1, (5, 6), 4, 3, 3, 1, 1);
    }

    /// The CPU backend's one-op path (`conv_host`) against the tensor-op path, with the same
    /// weights and input: output and every gradient (input, weight, bias) equal bit for bit,
    /// on each convolution shape of the default and IMPALA encoders at 64×64 and on ragged,
    /// strided, unpadded and wide-kernel ones; without autodiff too (inference).
    #[cfg(feature = "flex")]
    #[test]
    fn host_op_is_bit_identical_to_tensor_ops() {
        // (n, (h, w), c_in, c_out, kernel, stride, padding)
        let shapes = [
            // Batches that the one-op path cuts into several chunks of whole samples, the last
            // one short (chunks of 7 and of 3 samples at these two shapes).
            (9, (16, 16), 16, 32, 3, 2, 1), // default: the stage's downsampling conv
            (7, (8, 8), 32, 32, 3, 1, 1),   // default: the residual block's convs
            (2, (64, 64), 3, 16, 3, 1, 1),  // IMPALA stage 1
            (2, (32, 32), 16, 32, 3, 1, 1), // IMPALA stage 2
            (2, (16, 16), 32, 32, 3, 1, 1), // IMPALA stage 3
            (2, (8, 8), 32, 32, 3, 1, 1),   // IMPALA stage 3's blocks after pooling
            (2, (7, 9), 5, 6, 3, 2, 1),
            (1, (5, 6), 4, 3, 3, 1, 1),
            (2, (6, 5), 3, 2, 1, 1, 0),
            (1, (9, 9), 2, 3, 5, 2, 2),
            (2, (4, 5), 2, 2, 3, 1, 0),
            (2, (3, 4), 2, 3, 1, 1, 1), // padding wider than the kernel: a border of bias only
        ];
        let mut rng = rand::rngs::StdRng::seed_from_u64(29);
        for (n, (h, w), cin, cout, k, s, p) in shapes {
            let wt: Vec<f32> = (0..cout * cin * k * k)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            let b: Vec<f32> = (0..cout).map(|_| rng.random_range(-1.0..1.0)).collect();
            let x: Vec<f32> = (0..n * h * w * cin)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            let run = |host: bool| {
                let dev = Device::flex().autodiff();
                let conv = ConvNhwc::from_oihw(&wt, &b, [cout, cin, k], s, p, &dev);
                let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), [n, h, w, cin]), &dev)
                    .require_grad();
                let y = conv.forward_on(xt.clone(), host);
                let g = y.clone().mul_scalar(0.7).sin(); // a fixed, varied upstream gradient
                let grads = (y.clone() * g.detach()).sum().backward();
                (
                    y.dims(),
                    to_vec(y),
                    to_vec(xt.grad(&grads).unwrap()),
                    to_vec(conv.weight.val().grad(&grads).unwrap()),
                    to_vec(conv.bias.val().grad(&grads).unwrap()),
                )
            };
            let what = format!("n {n}, {h}×{w}, {cin}→{cout}, k {k} s {s} p {p}");
            let (host, ops) = (run(true), run(false));
            assert_eq!(host.0, ops.0, "{what}: output shape");
            assert_eq!(host.1, ops.1, "{what}: output");
            assert_eq!(host.2, ops.2, "{what}: input gradient");
            assert_eq!(host.3, ops.3, "{what}: weight gradient");
            assert_eq!(host.4, ops.4, "{what}: bias gradient");

            let dev = Device::flex();
            let conv = ConvNhwc::from_oihw(&wt, &b, [cout, cin, k], s, p, &dev);
            let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), [n, h, w, cin]), &dev);
            let (a, b) = (
                to_vec(conv.forward_on(xt.clone(), true)),
                to_vec(conv.forward_on(xt, false)),
            );
            assert_eq!(a, b, "{what}: inference output");
        }
    }

    /// The one-op path with only one side tracked: an input that needs no gradient (the weight
    /// still gets its own), and a frozen weight (the input still gets its own), both equal to
    /// the tensor-op path's.
    #[cfg(feature = "flex")]
    #[test]
    fn host_op_with_one_side_untracked() {
        let (n, h, w, cin, cout) = (2, 6, 7, 3, 4);
        let mut rng = rand::rngs::StdRng::seed_from_u64(31);
        let mut f =
            |len: usize| -> Vec<f32> { (0..len).map(|_| rng.random_range(-1.0..1.0)).collect() };
        let (wt, x) = (f(9 * cin * cout), f(n * h * w * cin));
        let dev = Device::flex().autodiff();
        let grad_weight_of_untracked_input = |host: bool| {
            let conv = ConvNhwc::from_oihw(&wt, &vec![0.0; cout], [cout, cin, 3], 1, 1, &dev);
            let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), [n, h, w, cin]), &dev);
            let y = conv.forward_on(xt, host);
            let grads = (y.clone() * y).sum().backward();
            to_vec(
                conv.weight
                    .val()
                    .grad(&grads)
                    .expect("the weight has a gradient"),
            )
        };
        assert_eq!(
            grad_weight_of_untracked_input(true),
            grad_weight_of_untracked_input(false)
        );
        let grad_x_with_frozen_weight = |host: bool| {
            let conv = ConvNhwc::from_oihw(&wt, &vec![0.0; cout], [cout, cin, 3], 1, 1, &dev);
            let conv = ConvNhwc {
                weight: Param::from_tensor(conv.weight.val().detach()),
                ..conv
            };
            let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), [n, h, w, cin]), &dev)
                .require_grad();
            let y = conv.forward_on(xt.clone(), host);
            let grads = (y.clone() * y).sum().backward();
            to_vec(xt.grad(&grads).unwrap())
        };
        assert_eq!(
            grad_x_with_frozen_weight(true),
            grad_x_with_frozen_weight(false)
        );
    }

    #[test]
    fn im2col_rows_of_a_padded_3x3_on_2x2() {
        // One 2×2 image, 3×3 kernel, stride 1, padding 1: output pixel (0, 0) sees the
        // padding row above and column left (index 4 = zero row), then pixels 0, 1, 2, 3.
        let idx = im2col_rows(1, (2, 2), (2, 2), 3, 1, 1);
        assert_eq!(idx.len(), 4 * 9);
        assert_eq!(&idx[..9], &[4, 4, 4, 4, 0, 1, 4, 2, 3]);
        // Output pixel (1, 1): rows 0..2 and columns 0..2 inside, the rest padding.
        assert_eq!(&idx[27..], &[0, 1, 4, 2, 3, 4, 4, 4, 4]);
    }

    #[test]
    fn hand_computed_1x1_and_3x3() {
        let dev = Device::flex();
        // 1×1 conv, 2 → 1 channels: y = 2·x0 − x1 + 0.5.
        let c = ConvNhwc::from_oihw(&[2.0, -1.0], &[0.5], [1, 2, 1], 1, 0, &dev);
        let x = Tensor::<4>::from_data(
            TensorData::new(vec![1.0, 3.0, 4.0, 2.0], [1, 1, 2, 2]),
            &dev,
        );
        assert_eq!(to_vec(c.forward(x)), vec![-0.5, 6.5]);
        // 3×3 box filter with zero padding on a 2×2 image of ones: every output sees all 4.
        let c = ConvNhwc::from_oihw(&[1.0; 9], &[0.0], [1, 1, 3], 1, 1, &dev);
        let x = Tensor::<4>::ones([1, 2, 2, 1], &dev);
        assert_eq!(to_vec(c.forward(x)), vec![4.0; 4]);
    }
}
