//! Statistics across seeds: mean and a 95% confidence interval from Student's t distribution.
//!
//! With `n` seeds the interval is `mean ± t(0.975, n−1) · s / √n`, `s` the sample standard
//! deviation. One seed has no interval (`half_width = None`); the report then prints the value
//! alone and says `n = 1`.

/// Mean, 95% CI half-width and count of a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeanCi {
    pub mean: f64,
    /// `t · s / √n`; `None` for fewer than two values.
    pub half_width: Option<f64>,
    pub n: usize,
}

impl MeanCi {
    /// Of the finite values in `xs`; `None` when there is none.
    pub fn of(xs: &[f64]) -> Option<MeanCi> {
        let v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return None;
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let half_width = (n >= 2).then(|| {
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            t_975(n - 1) * (var / n as f64).sqrt()
        });
        Some(MeanCi {
            mean,
            half_width,
            n,
        })
    }

    /// `lo, hi` of the interval (`mean, mean` without one).
    pub fn bounds(&self) -> (f64, f64) {
        let h = self.half_width.unwrap_or(0.0);
        (self.mean - h, self.mean + h)
    }

    /// `1.23 ± 0.45` with `digits` significant decimals; `1.23` alone for n = 1.
    pub fn display(&self, digits: usize) -> String {
        match self.half_width {
            Some(h) => format!("{:.*} ± {:.*}", digits, self.mean, digits, h),
            None => format!("{:.*}", digits, self.mean),
        }
    }
}

/// Two-sided 95% quantile of Student's t with `df` degrees of freedom (`t(0.975, df)`).
/// Exact table values for df 1–30, then 40, 60, 120 (linear in 1/df between) and 1.95996 beyond.
pub fn t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281, 2.2010,
        2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860, 2.0796, 2.0739,
        2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423,
    ];
    const TAIL: [(f64, f64); 4] = [
        (30.0, 2.0423),
        (40.0, 2.0211),
        (60.0, 2.0003),
        (120.0, 1.9799),
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df - 1],
        _ => {
            let d = df as f64;
            for w in TAIL.windows(2) {
                let ((d0, t0), (d1, t1)) = (w[0], w[1]);
                if d <= d1 {
                    let x = (1.0 / d - 1.0 / d0) / (1.0 / d1 - 1.0 / d0);
                    return t0 + x * (t1 - t0);
                }
            }
            let (d0, t0) = TAIL[3];
            let x = (1.0 / d) / (1.0 / d0);
            1.95996 + x * (t0 - 1.95996)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_ci_by_hand() {
        // 1, 2, 3: mean 2, s = 1, t(2) = 4.3027 → half width 4.3027 / √3 = 2.48417
        let m = MeanCi::of(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(m.mean, 2.0);
        assert!((m.half_width.unwrap() - 2.484_17).abs() < 1e-4);
        assert_eq!(m.n, 3);
        assert_eq!(m.display(2), "2.00 ± 2.48");
    }

    #[test]
    fn one_value_has_no_interval_and_nan_is_skipped() {
        let m = MeanCi::of(&[5.0, f64::NAN]).unwrap();
        assert_eq!((m.mean, m.half_width, m.n), (5.0, None, 1));
        assert_eq!(m.bounds(), (5.0, 5.0));
        assert!(MeanCi::of(&[]).is_none());
    }

    #[test]
    fn t_quantiles() {
        assert_eq!(t_975(1), 12.7062);
        assert_eq!(t_975(10), 2.2281);
        assert!((t_975(40) - 2.0211).abs() < 1e-9);
        assert!(t_975(50) < 2.0211 && t_975(50) > 2.0003);
        assert!((t_975(1_000_000) - 1.96).abs() < 1e-3);
    }
}
