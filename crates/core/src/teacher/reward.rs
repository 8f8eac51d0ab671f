//! The arithmetic the Q-value teachers share: a progress measurement ([`Progress`], with its
//! noise-aware discount), the least-squares slope with its standard error, and the (cost-aware)
//! meta-reward.
//!
//! `r = β·|progress|` (TSCL, eq. 2.16) or `β·|progress| / s(a)` (FICL, eq. 3.2), signed without
//! the absolute value. The Q update `Q ← α·r + (1 − α)·Q` (eq. 2.15 / 3.1) is in `q_value.rs`.

/// A learning-progress measurement of one task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// The progress `c` (a slope, a change of return, a difference of moving averages).
    pub value: f64,
    /// Standard error of `value`, where the signal can estimate one (least-squares slopes of 3
    /// points or more).
    pub standard_error: Option<f64>,
}

impl Progress {
    /// A progress without a standard error.
    pub fn exact(value: f64) -> Self {
        Self {
            value,
            standard_error: None,
        }
    }

    /// The noise-aware progress `sign(c)·max(0, |c| − z·se)` (docs/method.md §8.2): a slope within `z`
    /// standard errors of 0 counts as no progress, so a flat noisy curve scores ≈ 0 instead of
    /// its expected `|c| > 0`. `z = 0` returns `c` itself; with `z > 0` and no standard error
    /// (too few points to tell progress from noise) it is 0.
    pub fn discounted(self, z: f64) -> f64 {
        if z == 0.0 {
            return self.value;
        }
        match self.standard_error {
            Some(se) => self.value.signum() * (self.value.abs() - z * se).max(0.0),
            None => 0.0,
        }
    }
}

/// Slope of the least-squares line through `(x, y)` points; 0 for fewer than 2 points or when
/// every x is equal.
pub fn least_squares_slope(points: impl Iterator<Item = (f64, f64)> + Clone) -> f64 {
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (x, y) in points.clone() {
        n += 1.0;
        sx += x;
        sy += y;
    }
    if n < 2.0 {
        return 0.0;
    }
    let (mx, my) = (sx / n, sy / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (x, y) in points {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
    }
    if sxx == 0.0 {
        0.0
    } else {
        sxy / sxx
    }
}

/// The least-squares slope of `(x, y)` points with its standard error
/// `se = √( Σ residual² / (n − 2) / Σ (x − x̄)² )` (ordinary least squares; `None` for fewer
/// than 3 points or when every x is equal, where the residuals cannot estimate the noise). The
/// slope is exactly [`least_squares_slope`]'s.
pub fn least_squares_fit(points: impl Iterator<Item = (f64, f64)> + Clone) -> Progress {
    let slope = least_squares_slope(points.clone());
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (x, y) in points.clone() {
        n += 1.0;
        sx += x;
        sy += y;
    }
    if n < 3.0 {
        return Progress::exact(slope);
    }
    let (mx, my) = (sx / n, sy / n);
    let (mut ssr, mut sxx) = (0.0, 0.0);
    for (x, y) in points {
        let residual = y - my - slope * (x - mx);
        ssr += residual * residual;
        sxx += (x - mx) * (x - mx);
    }
    let standard_error = (sxx > 0.0).then(|| (ssr / (n - 2.0) / sxx).sqrt());
    Progress {
        value: slope,
        standard_error,
    }
}

/// The meta-reward `r` of a learning-progress signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetaReward {
    /// Scale β > 0.
    pub beta: f64,
    /// Divide by the task's sampling cost (FICL).
    pub cost_aware: bool,
    /// Keep the sign of the progress instead of its absolute value.
    pub signed: bool,
}

impl MetaReward {
    /// `β·|progress|` (or signed), divided by `cost` when cost-aware.
    pub fn reward(&self, progress: f64, cost: f64) -> f64 {
        let p = if self.signed {
            progress
        } else {
            progress.abs()
        };
        let r = self.beta * p;
        if self.cost_aware {
            r / cost
        } else {
            r
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discounted_progress_by_hand() {
        let p = Progress {
            value: -0.5,
            standard_error: Some(0.1),
        };
        assert_eq!(p.discounted(0.0), -0.5);
        assert!((p.discounted(2.0) - -0.3).abs() < 1e-15);
        assert_eq!(p.discounted(6.0), 0.0);
        assert_eq!(Progress::exact(0.5).discounted(1.0), 0.0);
        assert_eq!(Progress::exact(0.5).discounted(0.0), 0.5);
    }

    #[test]
    fn slope_by_hand() {
        // (1,1),(2,3),(4,4): x̄ = 7/3, ȳ = 8/3; Σ(x−x̄)(y−ȳ) = (20 − 1 + 20)/9 = 13/3,
        // Σ(x−x̄)² = (16 + 1 + 25)/9 = 14/3 → slope 13/14.
        let pts = [(1.0, 1.0), (2.0, 3.0), (4.0, 4.0)];
        let s = least_squares_slope(pts.iter().copied());
        assert!((s - 13.0 / 14.0).abs() < 1e-14, "{s}");
        assert_eq!(least_squares_slope([(3.0, 1.0)].iter().copied()), 0.0);
        assert_eq!(
            least_squares_slope([(3.0, 1.0), (3.0, 2.0)].iter().copied()),
            0.0
        );
        let s = least_squares_slope([(0.0, 5.0), (10.0, 0.0)].iter().copied());
        assert_eq!(s, -0.5);
    }

    #[test]
    fn standard_error_by_hand() {
        // (0,0),(1,1),(2,1): x̄ = 1, ȳ = 2/3, slope 1/2; residuals −1/6, 1/3, −1/6 → SSR = 1/6,
        // s² = SSR/(n−2) = 1/6, Sxx = 2 → se = √(1/12).
        let fit = least_squares_fit([(0.0, 0.0), (1.0, 1.0), (2.0, 1.0)].into_iter());
        assert!((fit.value - 0.5).abs() < 1e-15);
        let se = fit.standard_error.unwrap();
        assert!((se - (1.0f64 / 12.0).sqrt()).abs() < 1e-15, "{se}");
        // A straight line has no residual; 2 points or equal x have no estimate.
        let line = least_squares_fit([(0.0, 1.0), (2.0, 2.0), (3.0, 2.5)].into_iter());
        assert!((line.value - 0.5).abs() < 1e-15 && line.standard_error.unwrap() < 1e-15);
        let two = least_squares_fit([(0.0, 0.0), (1.0, 1.0)].into_iter());
        assert_eq!((two.value, two.standard_error), (1.0, None));
        let same_x = least_squares_fit([(1.0, 0.0), (1.0, 1.0), (1.0, 2.0)].into_iter());
        assert_eq!((same_x.value, same_x.standard_error), (0.0, None));
    }

    #[test]
    fn meta_reward_variants() {
        let tscl = MetaReward {
            beta: 2.0,
            cost_aware: false,
            signed: false,
        };
        assert_eq!(tscl.reward(-0.25, 4.0), 0.5);
        let ficl = MetaReward {
            cost_aware: true,
            ..tscl
        };
        assert_eq!(ficl.reward(-0.25, 4.0), 0.125);
        let signed = MetaReward {
            signed: true,
            ..ficl
        };
        assert_eq!(signed.reward(-0.25, 4.0), -0.125);
    }
}
