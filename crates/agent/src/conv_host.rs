//! The im2col convolution's gather and product as one differentiable op on the CPU backend
//! ([`im2col_matmul`]), for [`crate::conv::ConvNhwc`] on burn's flex device.
//!
//! Why: built from tensor ops (see [`crate::conv`]), one 3×3 convolution is a `cat` with a zero
//! row, an index tensor of n·oh·ow·k·k rows built on the host every pass, a row gather that
//! copies each c-float row by itself, and in the backward pass a zero-filled buffer, a row
//! scatter-add and a slice — several passes over buffers larger than the layer's input, and a
//! node each in the autodiff graph (benches/README.md, issue 24 round 5, has the profile). Here
//! the forward pass writes the im2col matrix straight from the NHWC input (each tap row of
//! k·c contiguous floats in one copy) and multiplies it with burn-flex's own matmul; the
//! backward pass is burn's matmul backward (the same two products, with the same operands in
//! the same layouts) and a col2im that adds each tap's gradient row into the input gradient in
//! the order burn's scatter-add does. Every output and gradient is therefore bit-identical to
//! the tensor-op path (tested on every shape of the default and IMPALA encoders), so training
//! results do not move. Other devices keep the tensor ops.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::ops::FloatTensorOps;
use burn::backend::tensor::FloatTensor;
use burn::backend::{backend_extension, Autodiff, Backend, Dispatch, Flex};
use burn::prelude::*;
use burn::tensor::DType;
use burn_flex::{FlexTensor, Layout};

/// The geometry of one convolution: input `[n, h, w, c]`, square kernel, stride and zero padding
/// on both axes, output `oh × ow`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Geometry {
    pub n: usize,
    pub h: usize,
    pub w: usize,
    pub c: usize,
    pub kernel: usize,
    pub stride: usize,
    pub padding: usize,
    pub oh: usize,
    pub ow: usize,
}

impl Geometry {
    /// Rows of the im2col matrix (output pixels).
    fn rows(&self) -> usize {
        self.n * self.oh * self.ow
    }

    /// Columns of the im2col matrix: taps in (ky, kx, c) order.
    fn cols(&self) -> usize {
        self.kernel * self.kernel * self.c
    }

    /// The input column of tap `kx` of output column `ox`, `None` in the padding.
    fn input_x(&self, ox: usize, kx: usize) -> Option<usize> {
        // Unsigned arithmetic: a tap in the left padding wraps above `w`.
        let ix = (ox * self.stride + kx).wrapping_sub(self.padding);
        (ix < self.w).then_some(ix)
    }

    /// The input row of tap `ky` of output row `oy`, `None` in the padding.
    fn input_y(&self, oy: usize, ky: usize) -> Option<usize> {
        let iy = (oy * self.stride + ky).wrapping_sub(self.padding);
        (iy < self.h).then_some(iy)
    }

    /// The taps `kx` of output column `ox` that fall inside the image: a contiguous run
    /// `kx0..kx1` (the padding is only ever at the ends).
    fn inside_taps(&self, ox: usize) -> (usize, usize) {
        let k = self.kernel;
        let kx0 = (0..k)
            .find(|&kx| self.input_x(ox, kx).is_some())
            .unwrap_or(k);
        let kx1 = (kx0..k)
            .find(|&kx| self.input_x(ox, kx).is_none())
            .unwrap_or(k);
        (kx0, kx1)
    }
}

/// The im2col matrix `[n·oh·ow, k·k·c]` of an NHWC input: row (b, oy, ox), columns (ky, kx, c),
/// zeros for taps in the padding. The same values, in the same places, as the tensor path's
/// row gather.
fn im2col(x: &[f32], g: &Geometry) -> Vec<f32> {
    let (c, k) = (g.c, g.kernel);
    // Every value is written once, in order (no zero-fill pass first: the matrix is larger
    // than the layer's input, and a fresh buffer's first touch is most of its cost).
    let mut cols = Vec::with_capacity(g.rows() * g.cols());
    let zeros = |cols: &mut Vec<f32>, len: usize| cols.extend(std::iter::repeat_n(0.0, len));
    for b in 0..g.n {
        for oy in 0..g.oh {
            for ox in 0..g.ow {
                let (kx0, kx1) = g.inside_taps(ox);
                for ky in 0..k {
                    match (g.input_y(oy, ky), g.input_x(ox, kx0)) {
                        (Some(iy), Some(ix0)) if kx0 < kx1 => {
                            let src = ((b * g.h + iy) * g.w + ix0) * c;
                            zeros(&mut cols, kx0 * c);
                            cols.extend_from_slice(&x[src..src + (kx1 - kx0) * c]);
                            zeros(&mut cols, (k - kx1) * c);
                        }
                        _ => zeros(&mut cols, k * c),
                    }
                }
            }
        }
    }
    debug_assert_eq!(cols.len(), g.rows() * g.cols());
    cols
}

/// The input gradient `[n, h, w, c]` from the im2col matrix's gradient: every inside tap's row
/// added into its input pixel, row by row in (b, oy, ox, ky, kx) order — the order of the
/// tensor path's scatter-add, so each input pixel sums the same terms in the same order.
fn col2im(dcols: &[f32], g: &Geometry) -> Vec<f32> {
    let (c, k) = (g.c, g.kernel);
    let row_len = g.cols();
    let mut dx = vec![0.0f32; g.n * g.h * g.w * c];
    let mut rows = dcols.chunks_exact(row_len);
    for b in 0..g.n {
        for oy in 0..g.oh {
            for ox in 0..g.ow {
                let row = rows.next().expect("one gradient row per output pixel");
                for ky in 0..k {
                    let Some(iy) = g.input_y(oy, ky) else {
                        continue;
                    };
                    for kx in 0..k {
                        let Some(ix) = g.input_x(ox, kx) else {
                            continue;
                        };
                        let dst = ((b * g.h + iy) * g.w + ix) * c;
                        let src = &row[(ky * k + kx) * c..][..c];
                        for (d, s) in dx[dst..dst + c].iter_mut().zip(src) {
                            *d += *s;
                        }
                    }
                }
            }
        }
    }
    dx
}

/// A flex tensor's f32 values in row-major order (copied only when it is a strided view).
fn values(t: &FlexTensor) -> std::borrow::Cow<'_, [f32]> {
    match t.as_slice::<f32>() {
        Some(s) => std::borrow::Cow::Borrowed(s),
        None => std::borrow::Cow::Owned(
            t.to_contiguous()
                .as_slice::<f32>()
                .expect("a contiguous copy has a slice")
                .to_vec(),
        ),
    }
}

fn flex_tensor(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
    FlexTensor::new(
        burn::tensor::Bytes::from_elems(values),
        Layout::contiguous(shape.into()),
        DType::F32,
    )
}

fn flex_im2col(x: &FlexTensor, g: &Geometry) -> FlexTensor {
    flex_tensor(im2col(&values(x), g), vec![g.rows(), g.cols()])
}

/// The op as a backend extension: implemented for the flex backend and its autodiff wrapper,
/// the only devices [`im2col_matmul`] sends it to.
#[backend_extension(Flex, Autodiff)]
pub trait Im2colMatmulBackend: Backend {
    /// `im2col(x) · weight`: `x` `[n, h, w, c]`, `weight` `[k·k·c, c_out]` → `[n·oh·ow, c_out]`.
    #[allow(clippy::too_many_arguments)]
    fn im2col_matmul(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        kernel: usize,
        stride: usize,
        padding: usize,
        oh: usize,
        ow: usize,
    ) -> FloatTensor<Self>;
}

fn geometry(
    x: &FlexTensor,
    kernel: usize,
    stride: usize,
    padding: usize,
    oh: usize,
    ow: usize,
) -> Geometry {
    let s = x.layout().shape();
    Geometry {
        n: s[0],
        h: s[1],
        w: s[2],
        c: s[3],
        kernel,
        stride,
        padding,
        oh,
        ow,
    }
}

impl Im2colMatmulBackend for Flex {
    fn im2col_matmul(
        x: FlexTensor,
        weight: FlexTensor,
        kernel: usize,
        stride: usize,
        padding: usize,
        oh: usize,
        ow: usize,
    ) -> FlexTensor {
        let g = geometry(&x, kernel, stride, padding, oh, ow);
        Flex::float_matmul(flex_im2col(&x, &g), weight)
    }
}

/// The backward step: burn's matmul backward on the saved im2col matrix and weight, then col2im.
#[derive(Debug)]
struct Im2colMatmulStep;

impl Backward<Flex, 2> for Im2colMatmulStep {
    /// The im2col matrix (kept when the weight needs a gradient), the weight (kept when the
    /// input needs one), the geometry.
    type State = (Option<FlexTensor>, Option<FlexTensor>, Geometry);

    fn backward(
        self,
        ops: Ops<Self::State, 2>,
        grads: &mut Gradients,
        _checkpointer: &mut Checkpointer,
    ) {
        let (cols, weight, g) = ops.state;
        let [node_x, node_weight] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        // The order and the operands of burn's `Matmul` backward: the input side first.
        if let Some(node) = node_x {
            let weight = weight.expect("the weight is kept when the input is tracked");
            let dcols = Flex::float_matmul(grad.clone(), Flex::float_transpose(weight));
            let dx = col2im(&values(&dcols), &g);
            grads.register::<Flex>(node.id, flex_tensor(dx, vec![g.n, g.h, g.w, g.c]));
        }
        if let Some(node) = node_weight {
            let cols = cols.expect("the im2col matrix is kept when the weight is tracked");
            let dweight = Flex::float_matmul(Flex::float_transpose(cols), grad);
            grads.register::<Flex>(node.id, dweight);
        }
    }
}

impl<C: CheckpointStrategy> Im2colMatmulBackend for Autodiff<Flex, C> {
    fn im2col_matmul(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        kernel: usize,
        stride: usize,
        padding: usize,
        oh: usize,
        ow: usize,
    ) -> FloatTensor<Self> {
        let (x_tracked, weight_tracked) = (x.is_tracked(), weight.is_tracked());
        match Im2colMatmulStep
            .prepare::<C>([x.node(), weight.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let g = geometry(x.primitive(), kernel, stride, padding, oh, ow);
                let cols = flex_im2col(x.primitive(), &g);
                let weight = weight.into_primitive();
                let y = Flex::float_matmul(cols.clone(), weight.clone());
                prep.finish(
                    (
                        weight_tracked.then_some(cols),
                        x_tracked.then_some(weight),
                        g,
                    ),
                    y,
                )
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::im2col_matmul(
                x.into_primitive(),
                weight.into_primitive(),
                kernel,
                stride,
                padding,
                oh,
                ow,
            )),
        }
    }
}

/// Whether tensors on `device` take [`im2col_matmul`]: burn's flex CPU backend, with or without
/// autodiff.
pub(crate) fn runs_on_host(device: &Device) -> bool {
    *device == Device::flex() || *device == Device::flex().autodiff()
}

/// `im2col(x) · weight` as one op: `x` `[n, h, w, c]` on a device where [`runs_on_host`],
/// `weight` `[k·k·c, c_out]`, output `[n·oh·ow, c_out]`.
pub(crate) fn im2col_matmul(
    x: Tensor<4>,
    weight: Tensor<2>,
    kernel: usize,
    stride: usize,
    padding: usize,
    (oh, ow): (usize, usize),
) -> Tensor<2> {
    Tensor::from_dispatch(<Dispatch as Im2colMatmulBackend>::im2col_matmul(
        x.into_dispatch(),
        weight.into_dispatch(),
        kernel,
        stride,
        padding,
        oh,
        ow,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One 2×2 single-channel image, 3×3 kernel, stride 1, padding 1 (the layout of
    /// `conv::tests::im2col_rows_of_a_padded_3x3_on_2x2`): rows by hand, and col2im of a matrix
    /// of ones counts how many output pixels see each input pixel (all four see all four).
    #[test]
    fn im2col_and_col2im_by_hand() {
        let g = Geometry {
            n: 1,
            h: 2,
            w: 2,
            c: 1,
            kernel: 3,
            stride: 1,
            padding: 1,
            oh: 2,
            ow: 2,
        };
        let cols = im2col(&[1.0, 2.0, 3.0, 4.0], &g);
        assert_eq!(cols.len(), 4 * 9);
        assert_eq!(&cols[..9], &[0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.0, 3.0, 4.0]);
        assert_eq!(&cols[27..], &[1.0, 2.0, 0.0, 3.0, 4.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(col2im(&[1.0; 36], &g), vec![4.0; 4]);
        // Two channels, stride 2, no padding on a 3×3 image: one output pixel whose row is the
        // top-left 3×3 window, channels interleaved as in the input.
        let g = Geometry {
            c: 2,
            h: 3,
            w: 3,
            padding: 0,
            stride: 2,
            oh: 1,
            ow: 1,
            ..g
        };
        let x: Vec<f32> = (0..18).map(|v| v as f32).collect();
        assert_eq!(im2col(&x, &g), x);
        assert_eq!(col2im(&x, &g), x);
    }
}
