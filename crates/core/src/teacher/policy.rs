//! Turning Q-values into a sampling distribution (Boltzmann or ε-greedy), and drawing from it.
//!
//! The softmax is numerically stable: it exponentiates `(Q(a) − max Q) / τ`, which is ≤ 0, so
//! nothing overflows, the best task always gets `exp(0) = 1` in the numerator, and the result
//! is finite and sums to 1 for any finite Q and τ > 0 (Q/τ up to 1e6 and beyond).
//!
//! Two exploration options sit on top (docs/method.md §8.2; the teacher applies them, see `q_value.rs`):
//! the floor mixes any distribution with uniform ([`with_floor`]), and [`TemperatureScale`]
//! says whether τ is in Q's units or relative to a running scale of Q.

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

/// A sampling policy over Q-values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Policy {
    /// `P(a) = exp(Q(a)/τ) / Σ_j exp(Q(a_j)/τ)` (thesis eq. 2.17).
    Boltzmann { temperature: f64 },
    /// `ε/n` for every task, plus `(1 − ε)` split evenly among the tasks of maximal Q.
    EpsilonGreedy { epsilon: f64 },
}

impl Policy {
    /// The distribution over task ids for these Q-values.
    pub fn probabilities(&self, q: &[f64]) -> Vec<f64> {
        match *self {
            Policy::Boltzmann { temperature } => softmax(q, temperature),
            Policy::EpsilonGreedy { epsilon } => {
                let n = q.len() as f64;
                let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let n_best = q.iter().filter(|&&v| v == best).count() as f64;
                q.iter()
                    .map(|&v| {
                        epsilon / n
                            + if v == best {
                                (1.0 - epsilon) / n_best
                            } else {
                                0.0
                            }
                    })
                    .collect()
            }
        }
    }
}

/// The values of `teacher.temperature_scale`: what the Boltzmann temperature τ is measured in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TemperatureScale {
    /// τ in the units of Q (return per iteration, ÷ cost when cost-aware): docs/method.md §3.
    #[default]
    Absolute,
    /// τ relative to the largest |Q| the teacher has held so far, so it does not depend on
    /// the units of the returns or costs.
    Running,
}

impl TemperatureScale {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Absolute => "absolute",
            Self::Running => "running",
        }
    }
}

/// The exploration floor: `(1 − floor)·p + floor/n`, so every entry is at least `floor/n`
/// (`floor` in [0, 1]). A floor of 0 returns `p` untouched, bit for bit.
pub fn with_floor(p: Vec<f64>, floor: f64) -> Vec<f64> {
    if floor == 0.0 {
        return p;
    }
    let n = p.len() as f64;
    p.iter().map(|v| (1.0 - floor) * v + floor / n).collect()
}

/// Stable Boltzmann distribution of `values` at temperature `temperature` (> 0).
pub fn softmax(values: &[f64], temperature: f64) -> Vec<f64> {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let weights: Vec<f64> = values
        .iter()
        .map(|&v| ((v - max) / temperature).exp())
        .collect();
    let total: f64 = weights.iter().sum();
    weights.iter().map(|w| w / total).collect()
}

/// Draws an index from the distribution `p` (non-negative, summing to ~1). Falls back to the
/// last index with positive mass when rounding leaves the cumulative sum just below the draw.
pub fn sample_index(p: &[f64], rng: &mut dyn RngCore) -> usize {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (i, &pi) in p.iter().enumerate() {
        acc += pi;
        if u < acc {
            return i;
        }
    }
    p.iter().rposition(|&pi| pi > 0.0).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn softmax_matches_hand_values() {
        // exp(0)=1, exp(1)=e: p = [1, e] / (1 + e).
        let p = softmax(&[0.0, 0.01], 0.01);
        let e = std::f64::consts::E;
        assert!((p[0] - 1.0 / (1.0 + e)).abs() < 1e-15);
        assert!((p[1] - e / (1.0 + e)).abs() < 1e-15);
        assert_eq!(softmax(&[0.0; 4], 0.5), vec![0.25; 4]);
    }

    #[test]
    fn softmax_is_stable_for_huge_ratios() {
        // Q/τ = 1e6: a naive exp would overflow to inf and give NaN.
        let p = softmax(&[1e4, 0.0, 1e4 - 1e-3], 1e-2);
        assert!(p.iter().all(|v| v.is_finite()));
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((p[0] - 1.0 / (1.0 + (-0.1f64).exp())).abs() < 1e-9);
        assert_eq!(p[1], 0.0);
        let p = softmax(&[1e6, -1e6], 1.0);
        assert_eq!(p, vec![1.0, 0.0]);
        let p = softmax(&[3.0, 3.0], 1e-300);
        assert_eq!(p, vec![0.5, 0.5]);
    }

    #[test]
    fn epsilon_greedy_splits_ties() {
        let p = Policy::EpsilonGreedy { epsilon: 0.2 }.probabilities(&[1.0, 3.0, 3.0, 0.0]);
        assert_eq!(p, vec![0.05, 0.05 + 0.4, 0.05 + 0.4, 0.05]);
        let p = Policy::EpsilonGreedy { epsilon: 0.3 }.probabilities(&[0.0; 3]);
        assert!(p.iter().all(|v| (v - 1.0 / 3.0).abs() < 1e-15));
    }

    #[test]
    fn floor_mixes_with_uniform() {
        let p = with_floor(vec![1.0, 0.0, 0.0, 0.0], 0.2);
        let want = [0.85, 0.05, 0.05, 0.05];
        assert!(
            p.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-15),
            "{p:?}"
        );
        assert_eq!(with_floor(vec![0.3, 0.7], 1.0), vec![0.5, 0.5]);
        let q = vec![0.1, 0.2, 0.7];
        assert_eq!(with_floor(q.clone(), 0.0), q);
    }

    #[test]
    fn sampling_frequencies_match_p() {
        let p = [0.5, 0.1, 0.0, 0.3, 0.1];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 100_000;
        let mut counts = [0usize; 5];
        for _ in 0..n {
            counts[sample_index(&p, &mut rng)] += 1;
        }
        assert_eq!(counts[2], 0);
        // Chi-square over the 4 cells with mass (3 dof): the 99.9% quantile is 16.27.
        let chi2: f64 = p
            .iter()
            .zip(counts)
            .filter(|(pi, _)| **pi > 0.0)
            .map(|(pi, c)| (c as f64 - pi * n as f64).powi(2) / (pi * n as f64))
            .sum();
        assert!(chi2 < 16.27, "chi2 = {chi2}, counts {counts:?}");
    }
}
