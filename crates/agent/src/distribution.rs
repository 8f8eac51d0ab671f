//! The diagonal Gaussian policy with a state-independent log-std, and how its sample becomes an
//! action in `[-1, 1]` ([`ActionBound`]).
//!
//! These are scalar closed forms used while acting (sampling happens on the CPU from the agent's
//! own RNG, so it is reproducible whatever the backend) and as the reference in tests; the
//! training-time log-prob is the same formula on tensors in [`crate::ppo`].
//!
//! With `tanh` squashing, `log π(a) = log N(u; μ, σ) − Σ log(1 − tanh(u)²)` for `a = tanh(u)`.
//! The correction depends on the stored pre-squash sample `u` only, not on the parameters, so it
//! cancels in PPO's ratio; it is included in the reported log-probs. The entropy reported is the
//! Gaussian's (the squashed distribution has no closed form; SAC and CleanRL do the same).

use crate::config::ActionBound;

/// `½ ln(2π)`.
pub const HALF_LN_2PI: f32 = 0.918_938_5;

/// Log density of the diagonal Gaussian `N(mean, exp(log_std)²)` at `u`, summed over dimensions.
pub fn gaussian_log_prob(u: &[f32], mean: &[f32], log_std: &[f32]) -> f32 {
    u.iter()
        .zip(mean)
        .zip(log_std)
        .map(|((&u, &m), &ls)| {
            let z = (u - m) / ls.exp();
            -0.5 * z * z - ls - HALF_LN_2PI
        })
        .sum()
}

/// Entropy of the diagonal Gaussian: `Σ (½ + ½ ln 2π + log σ)`.
pub fn gaussian_entropy(log_std: &[f32]) -> f32 {
    log_std.iter().map(|&ls| 0.5 + HALF_LN_2PI + ls).sum()
}

/// `Σ log(1 − tanh(u)²)`, computed stably as `Σ 2 (ln 2 − u − softplus(−2u))`.
pub fn tanh_log_det(u: &[f32]) -> f32 {
    u.iter()
        .map(|&u| {
            let x = -2.0 * u;
            let softplus = if x > 20.0 { x } else { x.exp().ln_1p() };
            2.0 * (std::f32::consts::LN_2 - u - softplus)
        })
        .sum()
}

impl ActionBound {
    /// The action in `[-1, 1]` for the Gaussian sample `u`.
    pub fn squash(self, u: f32) -> f32 {
        match self {
            ActionBound::Clip => u.clamp(-1.0, 1.0),
            ActionBound::Tanh => u.tanh(),
        }
    }

    /// Log-prob of the action produced from `u`: the Gaussian's, minus the tanh log-det when
    /// squashing. (Clipping keeps the unclipped sample's density, as CleanRL.)
    pub fn log_prob(self, u: &[f32], mean: &[f32], log_std: &[f32]) -> f32 {
        let lp = gaussian_log_prob(u, mean, log_std);
        match self {
            ActionBound::Clip => lp,
            ActionBound::Tanh => lp - tanh_log_det(u),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_log_prob_matches_closed_form() {
        // 1-D standard normal at 0: -½ ln 2π.
        assert!((gaussian_log_prob(&[0.0], &[0.0], &[0.0]) + 0.918_938_5).abs() < 1e-6);
        // N(1, 0.5²) at 2: z = 2, log p = -2 - ln 0.5 - ½ ln 2π = -2.225791
        let ls = 0.5f32.ln();
        assert!((gaussian_log_prob(&[2.0], &[1.0], &[ls]) + 2.225_791).abs() < 1e-5);
        // Two dimensions add: the sum of the two cases above.
        let lp = gaussian_log_prob(&[0.0, 2.0], &[0.0, 1.0], &[0.0, ls]);
        assert!((lp + 0.918_938_5 + 2.225_791).abs() < 1e-5);
    }

    #[test]
    fn gaussian_entropy_matches_closed_form() {
        // Standard normal: ½ ln(2πe) = 1.4189385 per dimension.
        assert!((gaussian_entropy(&[0.0, 0.0]) - 2.0 * 1.418_938_5).abs() < 1e-5);
        // σ = 2: ½ ln(2πe) + ln 2 = 2.1120857
        assert!((gaussian_entropy(&[2f32.ln()]) - 2.112_085_7).abs() < 1e-5);
    }

    #[test]
    fn tanh_correction_matches_direct_formula_and_is_stable() {
        for u in [-3.0f32, -0.7, 0.0, 0.4, 2.5] {
            let direct = (1.0 - u.tanh().powi(2)).ln();
            assert!((tanh_log_det(&[u]) - direct).abs() < 1e-4, "u={u}");
        }
        // At u = 0 the Jacobian is 1.
        assert!(tanh_log_det(&[0.0]).abs() < 1e-6);
        // Far in the tail the direct formula gives -inf; the stable one ≈ 2(ln2 - |u|).
        let v = tanh_log_det(&[30.0]);
        assert!(v.is_finite() && (v - 2.0 * (std::f32::consts::LN_2 - 30.0)).abs() < 1e-3);
        // Squashed log-prob = Gaussian log-prob − log-det.
        let (u, m, ls) = ([0.4f32], [0.1f32], [-0.3f32]);
        let want = gaussian_log_prob(&u, &m, &ls) - (1.0 - 0.4f32.tanh().powi(2)).ln();
        assert!((ActionBound::Tanh.log_prob(&u, &m, &ls) - want).abs() < 1e-5);
        assert_eq!(
            ActionBound::Clip.log_prob(&u, &m, &ls),
            gaussian_log_prob(&u, &m, &ls)
        );
    }

    #[test]
    fn squash_bounds_actions() {
        assert_eq!(ActionBound::Clip.squash(3.0), 1.0);
        assert_eq!(ActionBound::Clip.squash(-0.5), -0.5);
        assert!((ActionBound::Tanh.squash(0.5) - 0.5f32.tanh()).abs() < 1e-7);
        assert!(ActionBound::Tanh.squash(100.0) <= 1.0);
    }
}
