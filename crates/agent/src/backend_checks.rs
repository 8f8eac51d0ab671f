//! Tests of the few CPU-backend operations that ficl patches in `vendor/burn-flex` (see
//! vendor/README.md): `tanh` (a vectorisable rational approximation instead of libm's), the
//! row scatter-add behind `select_assign` (the im2col backward) and the output allocation of
//! matmul. Each is checked against a plain reference computed here, so a patch that drifts from
//! the op's meaning fails here, not somewhere deep in a training run.

#![cfg(test)]

use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest |tanh_flex(x) − tanh_f64(x)| allowed: libm's `tanhf` is within ≈ 1e-7; the patched
/// rational form measured 4.1e-7 at worst (near |x| = 6, where tanh is 1 − 1.3e-5). Both are
/// far below what a tanh activation's output or its gradient 1 − y² could notice.
const TANH_TOLERANCE: f64 = 5e-7;

fn tanh_on_flex(xs: &[f32]) -> Vec<f32> {
    let t = Tensor::<1>::from_data(TensorData::new(xs.to_vec(), [xs.len()]), &Device::flex());
    t.tanh().into_data().try_to_vec::<f32>().unwrap()
}

#[test]
fn tanh_matches_f64_tanh_across_its_range() {
    // Every 1e-4 over [-20, 20]: through the tiny-|x| branch, the polynomial and the clamp.
    let xs: Vec<f32> = (-200_000..=200_000).map(|i| i as f32 * 1e-4).collect();
    let ys = tanh_on_flex(&xs);
    let mut worst = (0.0f64, 0.0f32);
    for (&x, &y) in xs.iter().zip(&ys) {
        let err = (y as f64 - (x as f64).tanh()).abs();
        if err > worst.0 {
            worst = (err, x);
        }
        assert!(y.abs() <= 1.0, "tanh({x}) = {y} is outside [-1, 1]");
    }
    assert!(
        worst.0 <= TANH_TOLERANCE,
        "tanh error {:.2e} at x = {} exceeds {TANH_TOLERANCE:.0e}",
        worst.0,
        worst.1
    );
    // Odd, exactly: the rational form is x · p(x²) / q(x²).
    let neg: Vec<f32> = xs.iter().map(|x| -x).collect();
    for (a, b) in ys.iter().zip(tanh_on_flex(&neg)) {
        assert_eq!(*a, -b);
    }
}

#[test]
fn tanh_is_exact_at_tiny_inputs_saturates_at_infinity_and_keeps_nan() {
    let ys = tanh_on_flex(&[
        0.0,
        1e-30,
        -3e-4,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
    ]);
    assert_eq!(&ys[..3], &[0.0, 1e-30, -3e-4]);
    assert_eq!(&ys[3..5], &[1.0, -1.0]);
    // A NaN must survive: the trainer's NaN guard relies on it reaching the loss.
    assert!(ys[5].is_nan());
}

#[test]
fn tanh_gradient_is_one_minus_its_square() {
    let xs: Vec<f32> = (-60..=60).map(|i| i as f32 * 0.1).collect();
    let dev = Device::flex().autodiff();
    let x = Tensor::<1>::from_data(TensorData::new(xs.clone(), [xs.len()]), &dev).require_grad();
    let grads = x.clone().tanh().sum().backward();
    let g: Vec<f32> = x
        .grad(&grads)
        .unwrap()
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    for (&x, &g) in xs.iter().zip(&g) {
        let want = 1.0 - (x as f64).tanh().powi(2);
        assert!(
            (g as f64 - want).abs() < 2e-6,
            "d tanh/dx at {x}: {g} vs {want}"
        );
    }
}

#[test]
fn select_assign_adds_rows_like_a_plain_scatter_add() {
    // Repeated indices must accumulate (im2col points many taps at the same input row).
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (rows, cols, picks) = (7usize, 19usize, 40usize);
    let base: Vec<f32> = (0..rows * cols)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let values: Vec<f32> = (0..picks * cols)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let index: Vec<i64> = (0..picks)
        .map(|_| rng.random_range(0..rows as i64))
        .collect();

    let mut want = base.clone();
    for (i, &r) in index.iter().enumerate() {
        for c in 0..cols {
            want[r as usize * cols + c] += values[i * cols + c];
        }
    }

    let dev = Device::flex();
    let t = Tensor::<2>::from_data(TensorData::new(base, [rows, cols]), &dev);
    let v = Tensor::<2>::from_data(TensorData::new(values, [picks, cols]), &dev);
    let idx = Tensor::<1, Int>::from_data(TensorData::new(index, [picks]), &dev);
    let got: Vec<f32> = t
        .select_assign(0, idx, v, burn::tensor::IndexingUpdateOp::Add)
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-5, "{g} vs {w}");
    }
}

/// `a @ w` for row-major `[b, m, k]` and `[b, k, n]`, by the definition.
fn naive_matmul(a: &[f32], w: &[f32], (b, m, k, n): (usize, usize, usize, usize)) -> Vec<f32> {
    let mut out = vec![0.0f32; b * m * n];
    for bi in 0..b {
        for i in 0..m {
            for j in 0..n {
                out[(bi * m + i) * n + j] = (0..k)
                    .map(|p| a[(bi * m + i) * k + p] * w[(bi * k + p) * n + j])
                    .sum();
            }
        }
    }
    out
}

#[test]
fn matmul_of_odd_shapes_matches_a_triple_loop() {
    // Odd sizes, so no output length is a multiple of a vector width; 2D products take the
    // patched path that skips zero-filling the output, 3D ones the batched path. k = 0 must
    // still give zeros.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let dev = Device::flex();
    for dims @ (b, m, k, n) in [
        (1, 1, 1, 1),
        (1, 3, 5, 7),
        (1, 64, 288, 32),
        (3, 13, 9, 11),
        (1, 3, 0, 4),
    ] {
        let a: Vec<f32> = (0..b * m * k)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let w: Vec<f32> = (0..b * k * n)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let want = naive_matmul(&a, &w, dims);
        let got: Vec<f32> = if b == 1 {
            let ta = Tensor::<2>::from_data(TensorData::new(a, [m, k]), &dev);
            let tw = Tensor::<2>::from_data(TensorData::new(w, [k, n]), &dev);
            ta.matmul(tw).into_data().try_to_vec::<f32>().unwrap()
        } else {
            let ta = Tensor::<3>::from_data(TensorData::new(a, [b, m, k]), &dev);
            let tw = Tensor::<3>::from_data(TensorData::new(w, [b, k, n]), &dev);
            ta.matmul(tw).into_data().try_to_vec::<f32>().unwrap()
        };
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-4, "{dims:?}: {g} vs {w}");
        }
    }
}
