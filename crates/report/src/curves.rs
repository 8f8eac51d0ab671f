//! Curves over seeds: each run's evaluations as (x, metric) points on an axis (training seconds
//! or env steps), interpolated onto a shared grid and summarised per grid point (mean with a
//! Student-t band, or IQM with a bootstrap band), and the table cells of one value per seed.

use ficl_run_dir::metrics::EvalRow;

use crate::plots::Curve;
use crate::runs::RunData;
pub use crate::stats::interpolate;
use crate::stats::{bootstrap_ci, iqm, MeanCi, BOOTSTRAP_REPS, BOOTSTRAP_SEED};

/// What a curve's x-axis measures an evaluation by.
pub type Axis = fn(&EvalRow) -> f64;

/// Cumulative training seconds (in the run's cost regime).
pub const TRAIN_SECONDS: Axis = |e| e.cum_train_s;

/// Cumulative environment steps (the same in every cost regime).
pub const ENV_STEPS: Axis = |e| e.cum_steps as f64;

/// One run's (x, metric) points, x ascending.
pub(crate) type Series = Vec<(f64, f64)>;

/// Per run with any finite value: (x, metric) of its evaluations.
pub(crate) fn eval_series(runs: &[&RunData], x: Axis, metric: fn(&EvalRow) -> f64) -> Vec<Series> {
    runs.iter()
        .map(|r| {
            r.evals
                .iter()
                .map(|e| (x(e), metric(e)))
                .filter(|p| p.1.is_finite())
                .collect()
        })
        .filter(|s: &Vec<(f64, f64)>| !s.is_empty())
        .collect()
}

/// Mean and 95% band of an eval metric against cumulative training seconds, over seeds.
pub fn band(label: &str, runs: &[&RunData], metric: fn(&EvalRow) -> f64) -> Curve {
    seed_curve(label, runs, TRAIN_SECONDS, metric, |_, ys| {
        let m = MeanCi::of(ys)?;
        let (lo, hi) = m.bounds();
        Some((m.mean, lo, hi))
    })
}

/// IQM and 95% stratified-bootstrap band of an eval metric against `x` (training seconds or
/// env steps), over seeds (rliable's sample-efficiency curve), on the same grid as [`band`].
pub fn iqm_band(label: &str, runs: &[&RunData], x: Axis, metric: fn(&EvalRow) -> f64) -> Curve {
    seed_curve(label, runs, x, metric, |k, ys| {
        // Fewer resamples per grid point than for the tables: ~60 points per curve.
        let e = bootstrap_ci(
            &[ys.to_vec()],
            iqm,
            BOOTSTRAP_REPS / 4,
            BOOTSTRAP_SEED + k as u64,
        );
        Some((e.value, e.lo, e.hi))
    })
}

/// A metric's curve over seeds: every run's evaluations interpolated onto one grid (60 even
/// steps up to the shortest run's end, plus every evaluation time), and at the `k`-th grid point
/// `summary(k, values)` = (centre, lo, hi) of the runs' values there.
fn seed_curve(
    label: &str,
    runs: &[&RunData],
    x: Axis,
    metric: fn(&EvalRow) -> f64,
    summary: impl Fn(usize, &[f64]) -> Option<(f64, f64, f64)>,
) -> Curve {
    let series = eval_series(runs, x, metric);
    let mut curve = Curve {
        label: format!("{label} (n={})", series.len()),
        raw: series.iter().flatten().copied().collect(),
        ..Curve::default()
    };
    if series.is_empty() {
        return curve;
    }
    let end = series
        .iter()
        .map(|s| s[s.len() - 1].0)
        .fold(f64::INFINITY, f64::min);
    for x in shared_grid(end, series.iter().flatten().map(|p| p.0)) {
        let ys: Vec<f64> = series.iter().map(|s| interpolate(s, x)).collect();
        if let Some((mid, lo, hi)) = summary(curve.x.len(), &ys) {
            curve.x.push(x);
            curve.mean.push(mid);
            curve.lo.push(lo);
            curve.hi.push(hi);
        }
    }
    curve
}

/// The x values seeds are compared at up to `end`: 60 even steps from 0 (just 0 when `end` is
/// not positive) and every one of `xs` (the evaluations' own x) within `[0, end]`, ascending.
pub(crate) fn shared_grid(end: f64, xs: impl Iterator<Item = f64>) -> Vec<f64> {
    let steps = if end > 0.0 { 60 } else { 0 };
    let mut grid: Vec<f64> = (0..=steps)
        .map(|k| {
            if steps == 0 {
                0.0
            } else {
                end * k as f64 / steps as f64
            }
        })
        .chain(xs.filter(|&x| x <= end))
        .collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

/// `IQM [lo, hi]` of `xs` (one value per seed), or `n/a`.
pub(crate) fn iqm_cell(xs: &[f64], digits: usize) -> String {
    let v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return "n/a".into();
    }
    bootstrap_ci(&[v], iqm, BOOTSTRAP_REPS, BOOTSTRAP_SEED).display(digits)
}

pub(crate) fn ci_cell(xs: &[f64], digits: usize) -> String {
    MeanCi::of(xs).map_or("n/a".into(), |m| m.display(digits))
}

/// `groups` with those whose runs evaluate identically on the env-steps axis (a cost-blind
/// method and its re-costed copies) merged into one, labelled `a = b`: one curve, not two
/// drawn over each other.
pub(crate) fn same_on_the_steps_axis<'a>(
    groups: &[(String, Vec<&'a RunData>)],
) -> Vec<(String, Vec<&'a RunData>)> {
    let key = |rs: &[&RunData]| -> Vec<(u64, Vec<(u64, u64)>)> {
        rs.iter()
            .map(|r| {
                let evals = r
                    .evals
                    .iter()
                    .map(|e| (e.cum_steps, e.mean_return.to_bits()));
                (r.seed, evals.collect())
            })
            .collect()
    };
    let mut out: Vec<(String, Vec<&RunData>)> = Vec::new();
    let mut keys = Vec::new();
    for (m, rs) in groups {
        let k = key(rs);
        match keys.iter().position(|other| *other == k) {
            Some(i) => {
                let label: &mut String = &mut out[i].0;
                label.push_str(" = ");
                label.push_str(m);
            }
            None => {
                keys.push(k);
                out.push((m.clone(), rs.clone()));
            }
        }
    }
    out
}
