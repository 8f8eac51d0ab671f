//! The im2col convolution's gather and product as one differentiable op on the CPU backend
//! ([`im2col_matmul`]), for [`crate::conv::ConvNhwc`] on burn's flex device.
//!
//! Why: built from tensor ops (see [`crate::conv`]), one 3×3 convolution is a `cat` with a zero
//! row, an index tensor of n·oh·ow·k·k rows built on the host every pass, a row gather that
//! copies each c-float row by itself, and in the backward pass a zero-filled buffer, a row
//! scatter-add and a slice — several passes over buffers larger than the layer's input, and a
//! node each in the autodiff graph (benches/README.md, its training-speed round 5, has the profile). Here
//! a chunk of whole samples at a time, small enough to stay in the core's L2 cache, has its
//! im2col rows written straight from the NHWC input (each tap row of k·c contiguous floats in
//! one copy) and multiplied at once; the backward pass multiplies the output gradient's chunk
//! by the transposed weight and adds it straight into the input gradient (col2im), and takes
//! the weight's gradient as burn's matmul backward does, from the whole saved im2col matrix.
//! Each product is gemm called as burn-flex calls it, whose sums do not depend on how many rows
//! are computed together, and col2im adds in the order of burn's scatter-add: every output and
//! gradient is bit-identical to the tensor-op path (tested on every shape of the default and
//! IMPALA encoders, chunked and whole), so training results do not move. Other devices keep
//! the tensor ops.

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

/// Appends the im2col rows of samples `samples` of an NHWC input to `cols`: row (b, oy, ox),
/// columns (ky, kx, c), zeros for taps in the padding. The same values, in the same places, as
/// the tensor path's row gather.
fn im2col_append(x: &[f32], g: &Geometry, samples: std::ops::Range<usize>, cols: &mut Vec<f32>) {
    let (c, k) = (g.c, g.kernel);
    // Every value is written once, in order: no zero-fill pass first, which would be one more
    // pass over a matrix larger than the layer's input.
    let zeros = |cols: &mut Vec<f32>, len: usize| cols.extend(std::iter::repeat_n(0.0, len));
    for b in samples {
        for oy in 0..g.oh {
            for ox in 0..g.ow {
                let (kx0, kx1) = g.inside_taps(ox);
                for ky in 0..k {
                    match (g.input_y(oy, ky), g.input_x(ox, kx0)) {
                        (Some(iy), Some(ix0)) if kx0 < kx1 => {
                            let src = ((b * g.h + iy) * g.w + ix0) * c;
                            zeros(cols, kx0 * c);
                            cols.extend_from_slice(&x[src..src + (kx1 - kx0) * c]);
                            zeros(cols, (k - kx1) * c);
                        }
                        _ => zeros(cols, k * c),
                    }
                }
            }
        }
    }
}

/// The im2col matrix `[n·oh·ow, k·k·c]` of a whole NHWC input (see [`im2col_append`]).
#[cfg(test)]
fn im2col(x: &[f32], g: &Geometry) -> Vec<f32> {
    let mut cols = Vec::with_capacity(g.rows() * g.cols());
    im2col_append(x, g, 0..g.n, &mut cols);
    cols
}

/// Adds the im2col matrix's gradient `dcols` of `g.n` samples into their input gradient `dx`
/// (`[g.n, h, w, c]`): every inside tap's row added into its input pixel, row by row in
/// (b, oy, ox, ky, kx) order — the order of the tensor path's scatter-add, so each input pixel
/// sums the same terms in the same order.
fn col2im_add(dcols: &[f32], g: &Geometry, dx: &mut [f32]) {
    let (c, k) = (g.c, g.kernel);
    let mut rows = dcols.chunks_exact(g.cols());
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
}

/// The input gradient `[n, h, w, c]` of a whole im2col gradient (see [`col2im_add`]).
#[cfg(test)]
fn col2im(dcols: &[f32], g: &Geometry) -> Vec<f32> {
    let mut dx = vec![0.0f32; g.n * g.h * g.w * g.c];
    col2im_add(dcols, g, &mut dx);
    dx
}

/// Samples per chunk of the chunked products: as many whole samples as keep a chunk's im2col
/// rows within 256 KiB, so that what one step writes (im2col's rows, the input-gradient
/// product's rows) is still in the core's L2 cache when the next step reads it. Whole samples,
/// so that chunks never share an input pixel.
fn samples_per_chunk(g: &Geometry) -> usize {
    const CHUNK_FLOATS: usize = 64 * 1024;
    (CHUNK_FLOATS / (g.oh * g.ow * g.cols()).max(1)).clamp(1, g.n.max(1))
}

/// burn-flex's rule for a product's threading (`ops/matmul.rs`): gemm's own rayon split from
/// 192³ multiply-adds on.
fn parallelism(m: usize, n: usize, k: usize) -> gemm::Parallelism {
    if m.saturating_mul(n).saturating_mul(k) >= 192 * 192 * 192 {
        gemm::Parallelism::Rayon(0)
    } else {
        gemm::Parallelism::None
    }
}

/// `dst[m, n] = lhs[m, k] · rhs[k, n]` into row-major `dst`, with gemm called as burn-flex's
/// 2D matmul calls it (no read of `dst`, α = 0, β = 1): gemm's k blocks do not depend on m,
/// and each row of the product is the same sum in the same order whichever rows are computed
/// with it, so products of row chunks equal burn's whole product bit for bit (tested).
/// Strides are (row, column) in elements.
///
/// # Safety
/// `dst` must be valid for `m·n` writes, `lhs` and `rhs` for reads at every offset their
/// strides give inside `m × k` and `k × n`.
unsafe fn gemm_rows(
    (m, n, k): (usize, usize, usize),
    dst: *mut f32,
    lhs: *const f32,
    (lhs_rs, lhs_cs): (usize, usize),
    rhs: *const f32,
    (rhs_rs, rhs_cs): (usize, usize),
) {
    if k == 0 {
        // An empty sum (gemm would write nothing): zeros, as burn-flex's matmul returns.
        // SAFETY: the caller's contract on `dst`.
        unsafe { std::ptr::write_bytes(dst, 0, m * n) };
        return;
    }
    // SAFETY: the caller's contract.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst,
            1,
            n as isize,
            false,
            lhs,
            lhs_cs as isize,
            lhs_rs as isize,
            rhs,
            rhs_cs as isize,
            rhs_rs as isize,
            0.0,
            1.0,
            false,
            false,
            false,
            parallelism(m, n, k),
        );
    }
}

/// `im2col(x) · weight` chunk by chunk (each chunk's im2col rows multiplied while they are in
/// cache): the product `[n·oh·ow, c_out]` and, when `keep_cols`, the whole im2col matrix for
/// the weight's gradient.
fn forward(
    x: &[f32],
    weight: &[f32],
    c_out: usize,
    g: &Geometry,
    keep_cols: bool,
) -> (Vec<f32>, Vec<f32>) {
    let (kkc, rows_per_sample) = (g.cols(), g.oh * g.ow);
    let per = samples_per_chunk(g);
    let mut cols = Vec::with_capacity(
        if keep_cols {
            g.rows()
        } else {
            per * rows_per_sample
        } * kkc,
    );
    let mut y: Vec<f32> = Vec::with_capacity(g.rows() * c_out);
    for b0 in (0..g.n).step_by(per) {
        let b1 = (b0 + per).min(g.n);
        if !keep_cols {
            cols.clear();
        }
        let first = cols.len();
        im2col_append(x, g, b0..b1, &mut cols);
        let (row0, rows) = (b0 * rows_per_sample, (b1 - b0) * rows_per_sample);
        // SAFETY: `y` has capacity for all n·oh·ow rows and this chunk writes rows
        // row0..row0 + rows; `cols` holds this chunk's `rows × kkc` values from `first`;
        // `weight` is `kkc × c_out`, row-major.
        unsafe {
            gemm_rows(
                (rows, c_out, kkc),
                y.as_mut_ptr().add(row0 * c_out),
                cols.as_ptr().add(first),
                (kkc, 1),
                weight.as_ptr(),
                (c_out, 1),
            );
        }
    }
    // SAFETY: the chunks have written every one of the n·oh·ow rows (`gemm_rows` writes every
    // output it is given).
    unsafe { y.set_len(g.rows() * c_out) };
    (y, cols)
}

/// The input gradient `[n, h, w, c]` from the output gradient `[n·oh·ow, c_out]`: chunk by
/// chunk, `grad · weightᵀ` (burn's operands and layouts: the weight read transposed in place)
/// and at once its col2im, so the im2col-sized gradient never leaves the cache.
fn input_grad(grad: &[f32], weight: &[f32], c_out: usize, g: &Geometry) -> Vec<f32> {
    let (kkc, rows_per_sample) = (g.cols(), g.oh * g.ow);
    let per = samples_per_chunk(g);
    let pixels = g.h * g.w * g.c;
    let mut dx = vec![0.0f32; g.n * pixels];
    let mut dcols: Vec<f32> = Vec::with_capacity(per * rows_per_sample * kkc);
    for b0 in (0..g.n).step_by(per) {
        let b1 = (b0 + per).min(g.n);
        let (row0, rows) = (b0 * rows_per_sample, (b1 - b0) * rows_per_sample);
        dcols.clear();
        // SAFETY: `dcols` has capacity for `rows × kkc`; `grad` holds rows row0..row0 + rows
        // of `c_out` values; `weight` is `kkc × c_out` row-major, read as its transpose.
        unsafe {
            gemm_rows(
                (rows, kkc, c_out),
                dcols.as_mut_ptr(),
                grad.as_ptr().add(row0 * c_out),
                (c_out, 1),
                weight.as_ptr(),
                (1, c_out),
            );
            dcols.set_len(rows * kkc);
        }
        let chunk = Geometry { n: b1 - b0, ..*g };
        col2im_add(&dcols, &chunk, &mut dx[b0 * pixels..b1 * pixels]);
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

/// A convolution's window: square kernel, stride and zero padding on both axes, and the
/// output's `(oh, ow)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub kernel: usize,
    pub stride: usize,
    pub padding: usize,
    pub out: (usize, usize),
}

/// The op as a backend extension: implemented for the flex backend and its autodiff wrapper,
/// the only devices [`im2col_matmul`] sends it to.
#[backend_extension(Flex, Autodiff)]
pub trait Im2colMatmulBackend: Backend {
    /// `im2col(x) · weight`: `x` `[n, h, w, c]`, `weight` `[k·k·c, c_out]` → `[n·oh·ow, c_out]`.
    fn im2col_matmul(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        window: Window,
    ) -> FloatTensor<Self>;
}

fn geometry(x: &FlexTensor, window: Window) -> Geometry {
    let s = x.layout().shape();
    Geometry {
        n: s[0],
        h: s[1],
        w: s[2],
        c: s[3],
        kernel: window.kernel,
        stride: window.stride,
        padding: window.padding,
        oh: window.out.0,
        ow: window.out.1,
    }
}

impl Im2colMatmulBackend for Flex {
    fn im2col_matmul(x: FlexTensor, weight: FlexTensor, window: Window) -> FlexTensor {
        let g = geometry(&x, window);
        let c_out = weight.layout().shape()[1];
        let (y, _) = forward(&values(&x), &values(&weight), c_out, &g, false);
        flex_tensor(y, vec![g.rows(), c_out])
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
            let c_out = weight.layout().shape()[1];
            let dx = input_grad(&values(&grad), &values(&weight), c_out, &g);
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
        window: Window,
    ) -> FloatTensor<Self> {
        let (x_tracked, weight_tracked) = (x.is_tracked(), weight.is_tracked());
        match Im2colMatmulStep
            .prepare::<C>([x.node(), weight.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let g = geometry(x.primitive(), window);
                let weight = weight.into_primitive();
                let c_out = weight.layout().shape()[1];
                let (y, cols) = forward(
                    &values(x.primitive()),
                    &values(&weight),
                    c_out,
                    &g,
                    weight_tracked,
                );
                let cols = weight_tracked.then(|| flex_tensor(cols, vec![g.rows(), g.cols()]));
                prep.finish(
                    (cols, x_tracked.then_some(weight), g),
                    flex_tensor(y, vec![g.rows(), c_out]),
                )
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::im2col_matmul(
                x.into_primitive(),
                weight.into_primitive(),
                window,
            )),
        }
    }
}

/// Whether tensors on `device` take [`im2col_matmul`]: burn's flex CPU backend, with or without
/// autodiff, unless the environment variable `FICL_CONV_TENSOR_OPS` is set and not empty (it
/// makes every convolution take the tensor path, so that both can be timed in one binary, as
/// `benches/README.md` does; read once per process).
pub(crate) fn runs_on_host(device: &Device) -> bool {
    static TENSOR_OPS: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let forced = *TENSOR_OPS
        .get_or_init(|| std::env::var_os("FICL_CONV_TENSOR_OPS").is_some_and(|v| !v.is_empty()));
    !forced && (*device == Device::flex() || *device == Device::flex().autodiff())
}

/// `im2col(x) · weight` as one op: `x` `[n, h, w, c]` on a device where [`runs_on_host`],
/// `weight` `[k·k·c, c_out]`, output `[n·oh·ow, c_out]`.
pub(crate) fn im2col_matmul(x: Tensor<4>, weight: Tensor<2>, window: Window) -> Tensor<2> {
    Tensor::from_dispatch(<Dispatch as Im2colMatmulBackend>::im2col_matmul(
        x.into_dispatch(),
        weight.into_dispatch(),
        window,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chunks of whole samples within 64 Ki floats of im2col rows: 3 samples of the residual
    /// block's 8×8 × 288 rows, 7 of the downsampling conv's 8×8 × 144, never fewer than one
    /// (an IMPALA stage-1 sample alone is 64×64 × 27) nor more than the batch.
    #[test]
    fn chunks_hold_whole_samples_within_the_cache_budget() {
        let g = |n, c, oh| Geometry {
            n,
            h: oh,
            w: oh,
            c,
            kernel: 3,
            stride: 1,
            padding: 1,
            oh,
            ow: oh,
        };
        assert_eq!(samples_per_chunk(&g(32, 32, 8)), 3);
        assert_eq!(samples_per_chunk(&g(32, 16, 8)), 7);
        assert_eq!(samples_per_chunk(&g(32, 3, 64)), 1);
        assert_eq!(samples_per_chunk(&g(2, 16, 8)), 2);
    }

    /// A 2×3 product by hand, and an empty sum (k = 0) that is zeros, not what the buffer held.
    #[test]
    fn gemm_rows_by_hand_and_with_an_empty_sum() {
        let (lhs, rhs) = ([1.0f32, 2.0, 3.0, 4.0], [1.0f32, 0.0, -1.0, 2.0, 1.0, 0.5]);
        let product = |k: usize| {
            let mut dst = vec![f32::NAN; 6];
            // SAFETY: dst holds 2 × 3 values; lhs is 2 × 2 and rhs 2 × 3, row-major, and a
            // k of 0 or 2 reads inside them.
            unsafe {
                gemm_rows(
                    (2, 3, k),
                    dst.as_mut_ptr(),
                    lhs.as_ptr(),
                    (2, 1),
                    rhs.as_ptr(),
                    (3, 1),
                )
            };
            dst
        };
        assert_eq!(product(2), vec![5.0, 2.0, 0.0, 11.0, 4.0, -1.0]);
        assert_eq!(product(0), vec![0.0; 6]);
    }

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
