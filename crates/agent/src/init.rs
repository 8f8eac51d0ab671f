//! Orthogonal initialisation (Saxe et al. 2014), as `torch.nn.init.orthogonal_`.
//!
//! burn has no orthogonal initialiser, so the matrix is built here on the CPU: a random normal
//! matrix is orthonormalised by modified Gram–Schmidt (the QR decomposition with a positive
//! diagonal in R, which is what PyTorch's sign correction gives) and scaled by the gain. A
//! convolution kernel `[out, in, k, k]` is treated as the `out × (in·k·k)` matrix, as PyTorch
//! does. This file builds plain `Vec<f32>`s; [`crate::network`] puts them into parameters.

use rand::Rng;
use rand_distr::StandardNormal;

/// A `rows × cols` row-major matrix `gain · Q`: orthonormal rows when `rows <= cols`, orthonormal
/// columns otherwise.
pub fn orthogonal(rows: usize, cols: usize, gain: f32, rng: &mut impl Rng) -> Vec<f32> {
    // Work on a tall n × m matrix (n >= m) held as m columns of length n.
    let (n, m) = if rows >= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut q: Vec<Vec<f64>> = Vec::with_capacity(m);
    while q.len() < m {
        let mut v: Vec<f64> = (0..n)
            .map(|_| rng.sample::<f64, _>(StandardNormal))
            .collect();
        let norm0 = dot(&v, &v).sqrt();
        for u in &q {
            let p = dot(&v, u);
            v.iter_mut().zip(u).for_each(|(a, b)| *a -= p * b);
        }
        let norm = dot(&v, &v).sqrt();
        // A (probability-zero) nearly dependent draw is simply redrawn.
        if norm > 1e-6 * norm0.max(1e-12) {
            v.iter_mut().for_each(|a| *a /= norm);
            q.push(v);
        }
    }
    let mut w = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let x = if rows >= cols { q[c][r] } else { q[r][c] };
            w[r * cols + c] = (x * gain as f64) as f32;
        }
    }
    w
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Gram matrix of the rows (`wide`) or columns (`tall`), divided by gain².
    fn gram(w: &[f32], rows: usize, cols: usize, gain: f32, of_rows: bool) -> Vec<Vec<f64>> {
        let k = if of_rows { rows } else { cols };
        let at = |i: usize, t: usize| {
            if of_rows {
                w[i * cols + t] as f64
            } else {
                w[t * cols + i] as f64
            }
        };
        let len = if of_rows { cols } else { rows };
        (0..k)
            .map(|i| {
                (0..k)
                    .map(|j| {
                        (0..len).map(|t| at(i, t) * at(j, t)).sum::<f64>() / (gain as f64).powi(2)
                    })
                    .collect()
            })
            .collect()
    }

    fn assert_identity(g: &[Vec<f64>]) {
        for (i, row) in g.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((x - want).abs() < 1e-5, "gram[{i}][{j}] = {x}");
            }
        }
    }

    #[test]
    fn wide_matrix_has_orthonormal_rows_scaled_by_gain() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let g = 2f32.sqrt();
        let w = orthogonal(5, 12, g, &mut rng);
        assert_identity(&gram(&w, 5, 12, g, true));
    }

    #[test]
    fn tall_and_square_matrices_have_orthonormal_columns() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let w = orthogonal(40, 7, 0.01, &mut rng);
        assert_identity(&gram(&w, 40, 7, 0.01, false));
        let w = orthogonal(9, 9, 1.0, &mut rng);
        assert_identity(&gram(&w, 9, 9, 1.0, false));
        assert_identity(&gram(&w, 9, 9, 1.0, true));
        // A 1×n head (the value head) is a unit vector.
        let w = orthogonal(1, 30, 1.0, &mut rng);
        let n: f32 = w.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-5);
    }

    #[test]
    fn same_seed_same_matrix() {
        let a = orthogonal(3, 4, 1.0, &mut ChaCha8Rng::seed_from_u64(7));
        let b = orthogonal(3, 4, 1.0, &mut ChaCha8Rng::seed_from_u64(7));
        assert_eq!(a, b);
    }
}
