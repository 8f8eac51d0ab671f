//! Statistics across seeds.
//!
//! - Mean and a 95% confidence interval from Student's t distribution: with `n` seeds the
//!   interval is `mean ± t(0.975, n−1) · s / √n`, `s` the sample standard deviation. One seed has
//!   no interval (`half_width = None`); the report then prints the value alone and says `n = 1`.
//! - The robust estimates of Agarwal et al. 2021 ("Deep RL at the edge of the statistical
//!   precipice", the `rliable` library), docs/method.md §8.4: the interquartile mean ([`iqm`]), percentile
//!   intervals from a stratified bootstrap ([`bootstrap_ci`]: runs are resampled with
//!   replacement within each task), and the probability of improvement
//!   `P(X > Y) = mean over pairs of [x > y] + ½[x = y]` ([`probability_of_improvement`], with its
//!   own bootstrap interval). Resampling draws from a seeded ChaCha8 stream, so a report is
//!   reproducible.
//! - Costs to a threshold (docs/method.md §9.5): [`first_reaching`] finds the first evaluation whose
//!   value (raw, or the trailing mean of the last [`SMOOTHING`] evaluations) reaches τ; a run
//!   that never does is *censored* and costs `+∞`. [`iqm`] and the bootstrap take `∞` as a value
//!   like any other: it sorts last, so the IQM is finite while the censored seeds stay in the
//!   cut quarter, and an interval end is `∞` when that many resamples have a censored middle.
//! - [`mean_of_curve`]: the mean of a piecewise-linear curve over `[0, c]` (the area under it
//!   divided by `c`).
//! - A proportion's Wilson score interval ([`wilson`]: unlike the normal approximation it stays
//!   inside [0, 1] and does not collapse to a point at 0 or n successes), and a mean's standard
//!   error ([`standard_error`]).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Bootstrap resamples the report uses (rliable's default is 2,000 as well).
pub const BOOTSTRAP_REPS: usize = 2000;
/// Seed of the report's bootstrap, fixed so that rebuilding a report gives the same intervals.
pub const BOOTSTRAP_SEED: u64 = 2021;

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

/// Interquartile mean: the mean of the middle half of the values, as `scipy.stats.trim_mean(x,
/// 0.25)` computes it (`⌊n/4⌋` values cut from each end of the sorted sample). NaN when empty.
pub fn iqm(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    let mid = &v[cut..v.len() - cut];
    mid.iter().sum::<f64>() / mid.len() as f64
}

/// A point estimate with its 95% percentile-bootstrap interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Estimate {
    /// `0.123 [0.100, 0.150]` with `digits` decimals.
    pub fn display(&self, digits: usize) -> String {
        format!(
            "{:.*} [{:.*}, {:.*}]",
            digits, self.value, digits, self.lo, digits, self.hi
        )
    }
}

/// `stat` of the scores (`scores[task]` = one value per run of that task) with a 95% interval
/// from `reps` stratified-bootstrap resamples: each resample draws, for every task separately,
/// as many runs as it has, with replacement, and applies `stat` to all drawn values together.
pub fn bootstrap_ci(
    scores: &[Vec<f64>],
    stat: impl Fn(&[f64]) -> f64,
    reps: usize,
    seed: u64,
) -> Estimate {
    let all: Vec<f64> = scores.iter().flatten().copied().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draws: Vec<f64> = (0..reps)
        .map(|_| {
            let sample: Vec<f64> = scores
                .iter()
                .flat_map(|runs| resample(runs, &mut rng))
                .collect();
            stat(&sample)
        })
        .collect();
    let (lo, hi) = percentile_interval(&mut draws);
    Estimate {
        value: stat(&all),
        lo,
        hi,
    }
}

/// `P(X > Y)` for one task: the fraction of (x, y) pairs with `x > y`, ties counting ½ (the
/// Mann–Whitney U statistic over `n·m`). NaN when either side is empty.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    let mut wins = 0.0;
    for a in x {
        for b in y {
            wins += match a.total_cmp(b) {
                std::cmp::Ordering::Greater => 1.0,
                std::cmp::Ordering::Equal => 0.5,
                std::cmp::Ordering::Less => 0.0,
            };
        }
    }
    wins / (x.len() * y.len()) as f64
}

/// [`probability_of_improvement`] with a 95% interval from `reps` bootstrap resamples of both
/// sides (each resampled independently, as rliable does).
pub fn probability_of_improvement_ci(x: &[f64], y: &[f64], reps: usize, seed: u64) -> Estimate {
    pairwise_ci(x, y, reps, seed, probability_of_improvement)
}

/// `P(X cheaper than Y)` to a threshold, over (x, y) pairs of the seeds' costs to it, `∞` for
/// a seed that never reached it: a pair counts 1 when `x < y`, ½ when both reached it at the
/// same cost, 0 otherwise. A censored seed never wins, and a pair of censored seeds is a win for
/// neither, so P(X cheaper) + P(Y cheaper) is 1 minus the share of pairs where neither reached.
/// NaN when either side is empty.
pub fn probability_cheaper(x: &[f64], y: &[f64]) -> f64 {
    let mut wins = 0.0;
    for a in x {
        for b in y {
            wins += if a < b {
                1.0
            } else if a == b && a.is_finite() {
                0.5
            } else {
                0.0
            };
        }
    }
    wins / (x.len() * y.len()) as f64
}

/// [`probability_cheaper`] with a 95% interval from `reps` bootstrap resamples of both sides.
pub fn probability_cheaper_ci(x: &[f64], y: &[f64], reps: usize, seed: u64) -> Estimate {
    pairwise_ci(x, y, reps, seed, probability_cheaper)
}

/// `stat(x, y)` with the 2.5th–97.5th percentiles of `stat` over `reps` draws that resample
/// `x` and `y` independently (x first, then y, each draw).
fn pairwise_ci(
    x: &[f64],
    y: &[f64],
    reps: usize,
    seed: u64,
    stat: fn(&[f64], &[f64]) -> f64,
) -> Estimate {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draws: Vec<f64> = (0..reps)
        .map(|_| {
            let (rx, ry) = (resample(x, &mut rng), resample(y, &mut rng));
            stat(&rx, &ry)
        })
        .collect();
    let (lo, hi) = percentile_interval(&mut draws);
    Estimate {
        value: stat(x, y),
        lo,
        hi,
    }
}

/// `values.len()` draws from `values` with replacement.
fn resample(values: &[f64], rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..values.len())
        .map(|_| values[rng.random_range(0..values.len())])
        .collect()
}

/// The 2.5th and 97.5th percentiles (linear interpolation between order statistics, numpy's
/// default) of `draws`.
fn percentile_interval(draws: &mut [f64]) -> (f64, f64) {
    draws.sort_by(f64::total_cmp);
    (percentile(draws, 2.5), percentile(draws, 97.5))
}

/// The `q`-th percentile of sorted `v` (numpy's `linear` method; between two equal or
/// infinite neighbours it is that neighbour, never `∞ − ∞`).
pub fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = q / 100.0 * (v.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos - pos.floor());
    match v.get(i + 1) {
        Some(&next) if frac > 0.0 && next != v[i] => {
            if next.is_infinite() {
                next
            } else {
                v[i] + frac * (next - v[i])
            }
        }
        _ => v[i],
    }
}

/// Evaluations averaged by the smoothed threshold crossing (docs/method.md §9.5's 3-point average).
pub const SMOOTHING: usize = 3;

/// Index of the first value that reaches `tau` (`values[k] >= tau`), or with `smooth` the first
/// `k` whose trailing mean of `values[k+1−SMOOTHING ..= k]` (fewer at the start) does; `None`
/// when none does (the run is censored).
pub fn first_reaching(values: &[f64], tau: f64, smooth: bool) -> Option<usize> {
    (0..values.len()).find(|&k| {
        let from = if smooth {
            (k + 1).saturating_sub(SMOOTHING)
        } else {
            k
        };
        let window = &values[from..=k];
        window.iter().sum::<f64>() / window.len() as f64 >= tau
    })
}

/// Linear interpolation of `(x, y)` points (x ascending) at `x`; clamps at the ends.
pub fn interpolate(points: &[(f64, f64)], x: f64) -> f64 {
    match points {
        [] => f64::NAN,
        [(_, y)] => *y,
        _ => {
            if x <= points[0].0 {
                return points[0].1;
            }
            for w in points.windows(2) {
                let ((x0, y0), (x1, y1)) = (w[0], w[1]);
                if x <= x1 {
                    if x1 - x0 <= 0.0 {
                        return y1;
                    }
                    return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
                }
            }
            points[points.len() - 1].1
        }
    }
}

/// The mean of the piecewise-linear curve through `points` (x ascending, held constant beyond
/// its ends) over `[0, c]`: the trapezoid area under it up to `c`, divided by `c`.
pub fn mean_of_curve(points: &[(f64, f64)], c: f64) -> f64 {
    if points.is_empty() || c.is_nan() || c <= 0.0 {
        return f64::NAN;
    }
    let mut xs: Vec<f64> = std::iter::once(0.0)
        .chain(points.iter().map(|p| p.0).filter(|&x| x > 0.0 && x < c))
        .chain(std::iter::once(c))
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let area: f64 = xs
        .windows(2)
        .map(|w| (w[1] - w[0]) * (interpolate(points, w[0]) + interpolate(points, w[1])) / 2.0)
        .sum();
    area / c
}

/// `stat(x, y)` of two independent samples with a 95% interval from `reps` bootstrap resamples,
/// each side resampled on its own (as for the probability of improvement).
pub fn bootstrap_two<T: Copy>(
    x: &[T],
    y: &[T],
    stat: impl Fn(&[T], &[T]) -> f64,
    reps: usize,
    seed: u64,
) -> Estimate {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = |v: &[T]| -> Vec<T> {
        (0..v.len())
            .map(|_| v[rng.random_range(0..v.len())])
            .collect()
    };
    let mut draws: Vec<f64> = (0..reps)
        .map(|_| {
            let (rx, ry) = (draw(x), draw(y));
            stat(&rx, &ry)
        })
        .collect();
    let (lo, hi) = percentile_interval(&mut draws);
    Estimate {
        value: stat(x, y),
        lo,
        hi,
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

/// z of a two-sided 95% normal interval, Φ⁻¹(0.975).
pub const Z_95: f64 = 1.959_963_984_540_054;

/// Wilson score interval of `successes` out of `n` trials at normal quantile `z` (95%:
/// [`Z_95`]): `(p + z²/2n ± z·√(p(1−p)/n + z²/4n²)) / (1 + z²/n)`, clamped to [0, 1].
/// `(0, 1)` for `n = 0` (nothing is known).
pub fn wilson(successes: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (successes.min(n) as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Standard error of the mean of `xs`: the sample standard deviation (n − 1) over √n; 0 for
/// fewer than two values.
pub fn standard_error(xs: &[f64]) -> f64 {
    let n = xs.len();
    if n < 2 {
        return 0.0;
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (var / n as f64).sqrt()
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

    #[test]
    fn iqm_by_hand() {
        // n = 8: cut 2 from each end of the sorted sample, mean of the middle 4.
        assert_eq!(
            iqm(&[8.0, 1.0, 2.0, 7.0, 3.0, 100.0, 4.0, -50.0]),
            (2.0 + 3.0 + 4.0 + 7.0) / 4.0
        );
        // n = 5: cut 1 from each end; n = 3: nothing is cut.
        assert_eq!(iqm(&[5.0, 1.0, 9.0, 2.0, 3.0]), (2.0 + 3.0 + 5.0) / 3.0);
        assert_eq!(iqm(&[1.0, 2.0, 6.0]), 3.0);
        assert!(iqm(&[]).is_nan());
    }

    #[test]
    fn thresholds_are_crossed_raw_and_on_the_trailing_average() {
        let v = [0.0, 0.6, 0.2, 0.5, 0.7, 0.9];
        assert_eq!(first_reaching(&v, 0.5, false), Some(1));
        // Trailing means: 0, 0.3, 0.2667, 0.4333, 0.4667, 0.7.
        assert_eq!(first_reaching(&v, 0.5, true), Some(5));
        assert_eq!(first_reaching(&v, 0.4, true), Some(3));
        assert_eq!(first_reaching(&v, 0.95, false), None, "censored");
        assert_eq!(first_reaching(&[], 0.1, true), None);
        // A first evaluation already at τ counts (k = 0 averages itself).
        assert_eq!(first_reaching(&[0.3, 0.0], 0.3, true), Some(0));
    }

    #[test]
    fn censored_costs_sort_last_in_the_iqm_and_its_interval() {
        // 8 seeds, 2 censored: both fall in the cut top quarter, the IQM stays finite.
        let inf = f64::INFINITY;
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, inf, inf];
        assert_eq!(iqm(&v), (3.0 + 4.0 + 5.0 + 6.0) / 4.0);
        // 4 seeds, 2 censored: one sits in the middle half, so the IQM is ∞.
        assert_eq!(iqm(&[1.0, 2.0, inf, inf]), inf);
        let e = bootstrap_ci(&[v.to_vec()], iqm, 2000, 1);
        assert!(
            e.value.is_finite() && e.lo.is_finite() && e.hi == inf,
            "{e:?}"
        );
        assert_eq!(percentile(&[1.0, inf], 50.0), inf);
        assert_eq!(percentile(&[inf, inf], 50.0), inf);
        assert_eq!(percentile(&[1.0, 1.0, inf], 25.0), 1.0);
    }

    #[test]
    fn curve_means_by_hand() {
        // (0,0) → (2,1) → (4,1): area up to 4 = 1 + 2 = 3, mean 0.75; up to 1: 0.25, mean 0.25.
        let pts = [(0.0, 0.0), (2.0, 1.0), (4.0, 1.0)];
        assert!((mean_of_curve(&pts, 4.0) - 0.75).abs() < 1e-12);
        assert!((mean_of_curve(&pts, 1.0) - 0.25).abs() < 1e-12);
        // Beyond the last point the curve is held: up to 6 the area is 3 + 2 = 5.
        assert!((mean_of_curve(&pts, 6.0) - 5.0 / 6.0).abs() < 1e-12);
        assert!(mean_of_curve(&[], 1.0).is_nan());
    }

    #[test]
    fn two_sample_bootstrap_keeps_separated_samples_apart() {
        let ratio = |x: &[f64], y: &[f64]| iqm(x) / iqm(y);
        let e = bootstrap_two(&[2.0, 2.0], &[1.0, 1.0], ratio, 200, 3);
        assert_eq!((e.value, e.lo, e.hi), (2.0, 2.0, 2.0));
        let e = bootstrap_two(&[2.0, 4.0, 3.0], &[1.0, 2.0], ratio, 2000, 3);
        assert!(e.lo < e.value && e.value < e.hi, "{e:?}");
    }

    #[test]
    fn percentiles_as_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        // numpy.percentile([1,2,3,4,5], [2.5, 50, 97.5]) = [1.1, 3.0, 4.9]
        assert!((percentile(&v, 2.5) - 1.1).abs() < 1e-12);
        assert_eq!(percentile(&v, 50.0), 3.0);
        assert!((percentile(&v, 97.5) - 4.9).abs() < 1e-12);
    }

    #[test]
    fn probability_of_improvement_by_hand() {
        // Pairs: (3,1) (3,2) (3,3)=½ (0,1) (0,2) (0,3): 2.5 wins of 6.
        assert_eq!(
            probability_of_improvement(&[3.0, 0.0], &[1.0, 2.0, 3.0]),
            2.5 / 6.0
        );
        assert_eq!(probability_of_improvement(&[5.0], &[1.0, 2.0]), 1.0);
        let e = probability_of_improvement_ci(&[5.0, 6.0], &[1.0, 2.0], 500, 1);
        assert_eq!(
            (e.value, e.lo, e.hi),
            (1.0, 1.0, 1.0),
            "separated samples stay separated"
        );
        let e = probability_of_improvement_ci(&[1.0, 2.0, 3.0], &[1.5, 2.5, 3.5], 2000, 1);
        assert!(e.lo < e.value && e.value < e.hi, "{e:?}");
    }

    #[test]
    fn bootstrap_intervals_cover_the_estimate_and_are_reproducible() {
        let runs = vec![vec![0.1, 0.5, 0.2, 0.9, 0.4, 0.3]];
        let a = bootstrap_ci(&runs, iqm, BOOTSTRAP_REPS, BOOTSTRAP_SEED);
        assert_eq!(a, bootstrap_ci(&runs, iqm, BOOTSTRAP_REPS, BOOTSTRAP_SEED));
        assert_eq!(a.value, iqm(&runs[0]));
        assert!(a.lo <= a.value && a.value <= a.hi && a.lo < a.hi, "{a:?}");
        assert!(a.lo >= 0.1 && a.hi <= 0.9);
        // A constant sample has a zero-width interval; strata are resampled separately, so two
        // tasks with constant but different scores keep their mean exactly.
        let c = bootstrap_ci(
            &[vec![2.0; 4], vec![4.0; 4]],
            |v| v.iter().sum::<f64>() / v.len() as f64,
            300,
            7,
        );
        assert_eq!((c.value, c.lo, c.hi), (3.0, 3.0, 3.0));
        // One run: every resample is that run.
        let one = bootstrap_ci(&[vec![0.7]], iqm, 50, 3);
        assert_eq!((one.lo, one.hi), (0.7, 0.7));
    }

    #[test]
    fn wilson_matches_hand_computed_intervals() {
        // 5 of 10: p = 0.5, z² = 3.841459, denominator 1 + z²/10 = 1.3841459, centre
        // (0.5 + 0.1920729) / 1.3841459 = 0.5, half-width 1.959964 / 1.3841459 ·
        // √(0.025 + 0.0096036) = 1.4160 · 0.186020 = 0.263407.
        let (lo, hi) = wilson(5, 10, Z_95);
        assert!(
            (lo - 0.236593).abs() < 1e-6 && (hi - 0.763407).abs() < 1e-6,
            "{lo} {hi}"
        );
        // 0 of 10: centre = half-width = 0.1920729 / 1.3841459 = 0.138766 → [0, 0.277533].
        let (lo, hi) = wilson(0, 10, Z_95);
        assert!(lo == 0.0 && (hi - 0.277533).abs() < 1e-6, "{hi}");
        // 40 of 40 (the blind search on the thesis task): [0.912378, 1].
        let (lo, hi) = wilson(40, 40, Z_95);
        assert!((lo - 0.912378).abs() < 1e-6 && hi == 1.0, "{lo} {hi}");
        // 24 of 40: [0.445959, 0.736517].
        let (lo, hi) = wilson(24, 40, Z_95);
        assert!((lo - 0.445959).abs() < 1e-6 && (hi - 0.736517).abs() < 1e-6);
        assert_eq!(wilson(0, 0, Z_95), (0.0, 1.0));
    }

    #[test]
    fn standard_error_by_hand() {
        // 1, 2, 3, 4: mean 2.5, sample variance (2.25 + 0.25 + 0.25 + 2.25) / 3 = 5/3,
        // se = √(5/12) = 0.645497.
        assert!((standard_error(&[1.0, 2.0, 3.0, 4.0]) - (5.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert_eq!(standard_error(&[3.0]), 0.0);
    }

    #[test]
    fn a_censored_seed_never_wins_the_race_to_a_threshold() {
        let inf = f64::INFINITY;
        // x: 10, 30, ∞; y: 20, ∞. Pairs: (10,20) 1, (10,∞) 1, (30,20) 0, (30,∞) 1, (∞,20) 0,
        // (∞,∞) 0 → 3/6.
        assert_eq!(probability_cheaper(&[10.0, 30.0, inf], &[20.0, inf]), 0.5);
        // y's view: (20,10) 0, (20,30) 1, (20,∞) 1, (∞,·) 0 → 2/6; the (∞,∞) pair is nobody's.
        assert!((probability_cheaper(&[20.0, inf], &[10.0, 30.0, inf]) - 2.0 / 6.0).abs() < 1e-12);
        assert_eq!(probability_cheaper(&[5.0], &[5.0]), 0.5);
        assert_eq!(probability_cheaper(&[inf], &[inf]), 0.0);
        let e = probability_cheaper_ci(&[1.0, 2.0, 3.0], &[inf, inf, inf], 200, 1);
        assert_eq!((e.value, e.lo, e.hi), (1.0, 1.0, 1.0));
    }
}
