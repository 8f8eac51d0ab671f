//! The report's headline (docs/method.md §9.5): RQ1 as the cost to a declared threshold and the area under
//! the return curve up to an equal cost, not the cost to the best evaluation (which a fixed step
//! budget turns into the price of the whole run).
//!
//! - **Cost to a threshold τ**: the first evaluation whose return (or, separately, success rate)
//!   reaches τ — on the trailing 3-evaluation average (the headline) and raw — in training
//!   seconds, env steps and frames at the target's fidelity ("HF frames"). A run that never
//!   reaches τ is censored at `∞`: counted in the "reached" column and ranked last by the IQM
//!   (see `stats`). Thresholds come from the comparison's `[report]` table (`compare.json`).
//! - **Price per step × steps to τ**: over the seeds that reach τ, a method's IQM seconds to τ
//!   divided by its IQM steps to τ is its price per step; against the regime's cheapest method,
//!   the cost ratio is exactly the price ratio times the steps ratio — whether a method wins by
//!   cheaper samples or by fewer of them.
//! - **Equal cost**: within a regime, *c* = the last evaluation of its shortest run; the mean of
//!   the IQM return curve over `[0, c]` (its area ÷ c) with a bootstrap interval over seeds,
//!   the return at c/2 and c, and what c buys each arm (env steps and HF frames at c). The same
//!   area on the env-steps axis, which no cost regime changes.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use ficl_run_dir::layout::ReportSection;
use ficl_run_dir::metrics::EvalRow;

use crate::curves::{
    eval_series, interpolate, iqm_cell, same_on_the_steps_axis, shared_grid, Axis,
};
use crate::curves::{ENV_STEPS, TRAIN_SECONDS};
use crate::plots::{self, Curve};
use crate::runs::{in_regime, regimes_of, RunData};
use crate::stats::{
    bootstrap_ci, bootstrap_two, first_reaching, iqm, mean_of_curve, probability_cheaper_ci,
    wilson, Estimate, BOOTSTRAP_REPS, BOOTSTRAP_SEED, Z_95,
};

type Groups<'a, 'b> = &'b [(String, Vec<&'a RunData>)];

/// What a threshold is on.
#[derive(Clone, Copy)]
enum Metric {
    Return,
    Success,
}

impl Metric {
    fn of(self, e: &EvalRow) -> f64 {
        match self {
            Metric::Return => e.mean_return,
            Metric::Success => e.success_rate,
        }
    }
}

/// The cost of a run at the evaluation where it first reaches a threshold; `∞` when censored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Crossing {
    pub train_s: f64,
    pub env_steps: f64,
    /// `NaN` where the run's logs do not say (see `RunData::target_frames`).
    pub frames: f64,
}

impl Crossing {
    const CENSORED: Crossing = Crossing {
        train_s: f64::INFINITY,
        env_steps: f64::INFINITY,
        frames: f64::INFINITY,
    };

    fn reached(&self) -> bool {
        self.env_steps.is_finite()
    }
}

/// Where `run` first reaches `tau` on `metric` (trailing average when `smooth`).
fn crossing(run: &RunData, metric: Metric, tau: f64, smooth: bool) -> Crossing {
    let values: Vec<f64> = run.evals.iter().map(|e| metric.of(e)).collect();
    match first_reaching(&values, tau, smooth) {
        Some(k) => Crossing {
            train_s: run.evals[k].cum_train_s,
            env_steps: run.evals[k].cum_steps as f64,
            frames: run.target_frames.as_ref().map_or(f64::NAN, |f| f[k]),
        },
        None => Crossing::CENSORED,
    }
}

/// A number, `∞` for an infinite one.
fn num(v: f64, digits: usize) -> String {
    if v.is_infinite() {
        "∞".into()
    } else {
        format!("{v:.digits$}")
    }
}

fn estimate_cell(e: Estimate, digits: usize) -> String {
    format!(
        "{} [{}, {}]",
        num(e.value, digits),
        num(e.lo, digits),
        num(e.hi, digits)
    )
}

/// IQM [95% bootstrap interval] of per-seed costs with `∞` for censored seeds; `n/a` when a
/// value is unknown (NaN) or there is none.
fn cost_cell(values: &[f64], digits: usize) -> String {
    if values.is_empty() || values.iter().any(|v| v.is_nan()) {
        return "n/a".into();
    }
    estimate_cell(
        bootstrap_ci(&[values.to_vec()], iqm, BOOTSTRAP_REPS, BOOTSTRAP_SEED),
        digits,
    )
}

fn reached_cell(crossings: &[Crossing]) -> String {
    let k = crossings.iter().filter(|c| c.reached()).count();
    let (lo, hi) = wilson(k as u64, crossings.len() as u64, Z_95);
    format!("{k}/{} [{lo:.2}, {hi:.2}]", crossings.len())
}

/// Thresholds `taus` on `metric` as (metric, τ, its label).
fn labelled(metric: Metric, taus: &[f64]) -> Vec<(Metric, f64, String)> {
    let name = match metric {
        Metric::Return => "return",
        Metric::Success => "success",
    };
    taus.iter()
        .map(|&tau| (metric, tau, format!("{name} ≥ {tau}")))
        .collect()
}

/// Every declared threshold as (metric, τ, its label), returns first.
fn thresholds(t: &ReportSection) -> Vec<(Metric, f64, String)> {
    let mut all = labelled(Metric::Return, &t.return_thresholds);
    all.extend(labelled(Metric::Success, &t.success_thresholds));
    all
}

/// The declared primary analysis (`[report.primary]`), the report's first section: per primary
/// threshold, every arm's cost to it in the declared regime and the probability that the
/// reference arm reaches it cheaper than that arm.
pub(crate) fn primary_section(
    md: &mut String,
    groups: Groups,
    declared: &ReportSection,
) -> Result<()> {
    let Some(primary) = &declared.primary else {
        return Ok(());
    };
    let (regime, reference) = (&primary.regime, &primary.reference);
    writeln!(
        md,
        "## Primary analysis (declared before the runs)
"
    )?;
    writeln!(md, "Declared in the comparison's `[report.primary]`. In `{regime}` costs, what each arm had spent when the **trailing average of its last 3 target-task evaluations** first reached the threshold: training seconds, decisions (env steps) and frames rendered at the target's fidelity (*HF frames*), IQM over seeds [95% bootstrap interval, {BOOTSTRAP_REPS} resamples]; a seed that never reaches it is censored, counted as ∞. *Reached* = seeds reaching it [Wilson 95%]. *P({reference} cheaper)* = over pairs of seeds, the share in which {reference}'s seed reaches the threshold at fewer training seconds than the arm's (½ for a tie; a censored seed never wins, so a pair where neither reaches it counts for neither), with a 95% interval from {BOOTSTRAP_REPS} resamples of both arms' seeds (seed {BOOTSTRAP_SEED}). The sections below give every declared threshold in every regime.\n")?;
    let in_r = in_regime(groups, regime);
    let cost_to = |rs: &[&RunData], metric: Metric, tau: f64| -> Vec<Crossing> {
        rs.iter().map(|r| crossing(r, metric, tau, true)).collect()
    };
    let reference_runs = in_r.iter().find(|(m, _)| m == reference).map(|(_, rs)| rs);
    if reference_runs.is_none() {
        writeln!(
            md,
            "*{reference} has no finished run in `{regime}` costs yet, so no P(cheaper).*\n"
        )?;
    }
    let mut primary_thresholds = labelled(Metric::Success, &primary.success_thresholds);
    primary_thresholds.extend(labelled(Metric::Return, &primary.return_thresholds));
    for (metric, tau, label) in primary_thresholds {
        writeln!(md, "**{label}** (`{regime}` costs)\n")?;
        writeln!(md, "| arm | reached | train s to it | decisions to it | HF frames to it | P({reference} cheaper) |")?;
        writeln!(md, "| --- | --- | --- | --- | --- | --- |")?;
        let reference_costs: Option<Vec<f64>> =
            reference_runs.map(|rs| cost_to(rs, metric, tau).iter().map(|c| c.train_s).collect());
        for (m, rs) in &in_r {
            let c = cost_to(rs, metric, tau);
            let seconds: Vec<f64> = c.iter().map(|c| c.train_s).collect();
            let p = match &reference_costs {
                Some(x) if m != reference => {
                    probability_cheaper_ci(x, &seconds, BOOTSTRAP_REPS, BOOTSTRAP_SEED).display(2)
                }
                _ => "–".into(),
            };
            writeln!(
                md,
                "| {m} | {} | {} | {} | {} | {p} |",
                reached_cell(&c),
                cost_cell(&seconds, 0),
                cost_cell(&c.iter().map(|c| c.env_steps).collect::<Vec<_>>(), 0),
                cost_cell(&c.iter().map(|c| c.frames).collect::<Vec<_>>(), 0),
            )?;
        }
        writeln!(md)?;
    }
    Ok(())
}

/// The headline: cost to every threshold, the price × steps split and the equal-cost areas,
/// per cost regime, with the threshold figures.
pub(crate) fn headline_section(
    md: &mut String,
    dir: &Path,
    groups: Groups,
    declared: &ReportSection,
    footer: &[String],
) -> Result<()> {
    let ts = thresholds(declared);
    writeln!(
        md,
        "## Headline: cost to a threshold (RQ1, docs/method.md §9.5)\n"
    )?;
    writeln!(md, "The first evaluation of the target task whose **trailing average of the last 3 evaluations** reaches the threshold, and what the run had spent by then: training seconds (in the run's cost regime, so compare seconds only within a regime), environment steps, and frames rendered at the target's fidelity (*HF frames*; n/a where the episode schedule mixes fidelities, whose logs keep no steps per fidelity). Thresholds are declared in the comparison's `[report]` table: return {:?} (0.25 and 0.5 × the ≈ 0.12 a reached goal earns by default), success rate {:?}. A seed that never reaches a threshold is **censored**: it counts as ∞, so it ranks last; the IQM is finite while the censored seeds stay in the cut top quarter, and an interval's upper end is ∞ when enough resamples put a censored seed in the middle half. *Reached* = seeds reaching it, with a Wilson 95% interval. IQM over seeds [95% bootstrap interval, {BOOTSTRAP_REPS} resamples].\n", declared.return_thresholds, declared.success_thresholds)?;
    for regime in regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied())) {
        let in_r = in_regime(groups, &regime);
        writeln!(md, "### `{regime}` costs\n")?;
        crossing_table(md, &in_r, &ts, true)?;
    }
    writeln!(
        md,
        "### The same without smoothing (first single evaluation at the threshold)\n"
    )?;
    writeln!(md, "One evaluation's mean is noisy, so a raw crossing can be a lucky draw; shown for completeness.\n")?;
    for regime in regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied())) {
        writeln!(md, "`{regime}` costs:\n")?;
        crossing_table(md, &in_regime(groups, &regime), &ts, false)?;
    }
    price_section(md, groups, &ts)?;
    if declared.p_cheaper {
        cheaper_section(md, groups, &ts)?;
    }
    equal_cost_section(md, groups)?;
    if declared.success_area {
        success_area_section(md, groups)?;
    }
    threshold_figures(md, dir, groups, declared, footer)?;
    Ok(())
}

fn crossing_table(
    md: &mut String,
    groups: &[(String, Vec<&RunData>)],
    ts: &[(Metric, f64, String)],
    smooth: bool,
) -> Result<()> {
    writeln!(
        md,
        "| threshold | method | reached | train s to it | env steps to it | HF frames to it |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- |")?;
    for (metric, tau, label) in ts {
        for (m, rs) in groups {
            let c: Vec<Crossing> = rs
                .iter()
                .map(|r| crossing(r, *metric, *tau, smooth))
                .collect();
            writeln!(
                md,
                "| {label} | {m} | {} | {} | {} | {} |",
                reached_cell(&c),
                cost_cell(&c.iter().map(|c| c.train_s).collect::<Vec<_>>(), 0),
                cost_cell(&c.iter().map(|c| c.env_steps).collect::<Vec<_>>(), 0),
                cost_cell(&c.iter().map(|c| c.frames).collect::<Vec<_>>(), 0),
            )?;
        }
    }
    writeln!(md)?;
    Ok(())
}

/// IQM seconds over IQM steps of `pairs` (seconds, steps) of seeds that reached a threshold.
fn price(pairs: &[(f64, f64)]) -> f64 {
    let s: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let n: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    iqm(&s) / iqm(&n)
}

fn steps(pairs: &[(f64, f64)]) -> f64 {
    iqm(&pairs.iter().map(|p| p.1).collect::<Vec<_>>())
}

fn seconds(pairs: &[(f64, f64)]) -> f64 {
    iqm(&pairs.iter().map(|p| p.0).collect::<Vec<_>>())
}

/// Price per step × steps to each threshold (smoothed), against the regime's cheapest method.
fn price_section(md: &mut String, groups: Groups, ts: &[(Metric, f64, String)]) -> Result<()> {
    writeln!(
        md,
        "### Cheaper steps or fewer steps? Price per step × steps to the threshold\n"
    )?;
    writeln!(md, "Over the seeds that reach the threshold (smoothed; their count in *n*): *price* = IQM training seconds to it ÷ IQM env steps to it. Against the regime's method with the lowest IQM seconds (*ref*), a method's cost ratio is exactly its price ratio × its steps ratio; the ratios' 95% intervals resample both methods' reaching seeds. A method that wins on price but not on steps wins by cheaper samples, not by learning from fewer.\n")?;
    for regime in regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied())) {
        let in_r = in_regime(groups, &regime);
        writeln!(md, "`{regime}` costs:\n")?;
        writeln!(md, "| threshold | method | n | train s to it | env steps to it | ms per step | cost ÷ ref | = price ÷ ref | × steps ÷ ref |")?;
        writeln!(
            md,
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        )?;
        for (metric, tau, label) in ts {
            let reached: Vec<(&String, Vec<(f64, f64)>)> = in_r
                .iter()
                .map(|(m, rs)| {
                    let pairs = rs
                        .iter()
                        .map(|r| crossing(r, *metric, *tau, true))
                        .filter(Crossing::reached)
                        .map(|c| (c.train_s, c.env_steps))
                        .collect();
                    (m, pairs)
                })
                .collect();
            let reference = reached
                .iter()
                .filter(|(_, p)| !p.is_empty())
                .min_by(|a, b| seconds(&a.1).total_cmp(&seconds(&b.1)));
            for (m, pairs) in &reached {
                if pairs.is_empty() {
                    writeln!(md, "| {label} | {m} | 0 | – | – | – | – | – | – |")?;
                    continue;
                }
                let (ref_name, ref_pairs) = reference.expect("a method reached it");
                let ratio = |stat: fn(&[(f64, f64)]) -> f64| -> String {
                    if m == ref_name {
                        return "ref".into();
                    }
                    let e = bootstrap_two(
                        pairs,
                        ref_pairs,
                        |x, y| stat(x) / stat(y),
                        BOOTSTRAP_REPS,
                        BOOTSTRAP_SEED,
                    );
                    estimate_cell(e, 2)
                };
                writeln!(
                    md,
                    "| {label} | {m} | {} | {:.0} | {:.0} | {:.3} | {} | {} | {} |",
                    pairs.len(),
                    seconds(pairs),
                    steps(pairs),
                    price(pairs) * 1e3,
                    ratio(seconds),
                    ratio(price),
                    ratio(steps),
                )?;
            }
        }
        writeln!(md)?;
    }
    Ok(())
}

/// Seeds' curves of `metric` against `x` interpolated onto `grid` (seed-major).
fn on_grid(runs: &[&RunData], x: Axis, metric: fn(&EvalRow) -> f64, grid: &[f64]) -> Vec<Vec<f64>> {
    eval_series(runs, x, metric)
        .iter()
        .map(|s| grid.iter().map(|&g| interpolate(s, g)).collect())
        .collect()
}

/// The mean over `[0, c]` of the IQM curve of `runs`' returns against `x`, with a bootstrap
/// interval over seeds (each resample's IQM curve, then its mean).
fn area_estimate(runs: &[&RunData], x: Axis, c: f64) -> Option<Estimate> {
    area_of(runs, x, |e| e.mean_return, c)
}

/// [`area_estimate`] of any evaluation metric.
fn area_of(runs: &[&RunData], x: Axis, metric: fn(&EvalRow) -> f64, c: f64) -> Option<Estimate> {
    let grid = shared_grid(c, runs.iter().flat_map(|r| r.evals.iter().map(x)));
    let ys = on_grid(runs, x, metric, &grid);
    if ys.is_empty() {
        return None;
    }
    let area = |seeds: &[f64]| -> f64 {
        let curve: Vec<(f64, f64)> = grid
            .iter()
            .enumerate()
            .map(|(g, &xg)| {
                let at: Vec<f64> = seeds.iter().map(|&i| ys[i as usize][g]).collect();
                (xg, iqm(&at))
            })
            .collect();
        mean_of_curve(&curve, c)
    };
    let seeds: Vec<f64> = (0..ys.len()).map(|i| i as f64).collect();
    Some(bootstrap_ci(&[seeds], area, BOOTSTRAP_REPS, BOOTSTRAP_SEED))
}

/// Per seed, `y(e)` at `x = c` (linear between evaluations).
fn at_cost(runs: &[&RunData], x: Axis, y: impl Fn(&RunData, usize) -> f64, c: f64) -> Vec<f64> {
    runs.iter()
        .map(|r| {
            let pts: Vec<(f64, f64)> = (0..r.evals.len())
                .map(|k| (x(&r.evals[k]), y(r, k)))
                .collect();
            interpolate(&pts, c)
        })
        .collect()
}

fn equal_cost_section(md: &mut String, groups: Groups) -> Result<()> {
    writeln!(
        md,
        "### RQ1 at equal cost: the area under the return curve\n"
    )?;
    writeln!(md, "Within a cost regime, *c* = the last evaluation of the regime's shortest run (every run's curve reaches that far). *Mean return over [0, c]* = the area under the method's IQM return curve up to c, divided by c, with a 95% bootstrap interval over seeds; a method that learns earlier for the same cost has the larger area. Beside it the IQM return at c/2 and at c, and what c buys each arm: its env steps and HF frames by then (IQM), which is what *equal cost* means for it.\n")?;
    writeln!(md, "| method | seeds | cost regime | c (train s) | mean return over [0, c] | return at c/2 | return at c | env steps at c | HF frames at c |")?;
    writeln!(
        md,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    for regime in regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied())) {
        let in_r = in_regime(groups, &regime);
        let c = shortest_end(&in_r, TRAIN_SECONDS);
        if !c.is_finite() {
            continue;
        }
        for (m, rs) in &in_r {
            let Some(area) = area_estimate(rs, TRAIN_SECONDS, c) else {
                continue;
            };
            let ret = |x: f64| at_cost(rs, TRAIN_SECONDS, |r, k| r.evals[k].mean_return, x);
            let steps = at_cost(rs, TRAIN_SECONDS, |r, k| r.evals[k].cum_steps as f64, c);
            let frames = at_cost(
                rs,
                TRAIN_SECONDS,
                |r, k| r.target_frames.as_ref().map_or(f64::NAN, |f| f[k]),
                c,
            );
            writeln!(
                md,
                "| {m} | {} | {regime} | {c:.1} | {} | {} | {} | {} | {} |",
                rs.len(),
                area.display(4),
                iqm_cell(&ret(c / 2.0), 4),
                iqm_cell(&ret(c), 4),
                iqm_cell(&steps, 0),
                if frames.iter().any(|f| f.is_nan()) {
                    "n/a".into()
                } else {
                    iqm_cell(&frames, 0)
                },
            )?;
        }
    }
    writeln!(md, "\nOn the env-steps axis (no cost regime moves it; a cost-blind method and its re-costed copies are one row), *c* = the shortest run's last evaluation in steps:\n")?;
    writeln!(
        md,
        "| method | seeds | c (env steps) | mean return over [0, c] | return at c |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- |")?;
    let merged = same_on_the_steps_axis(groups);
    let c = shortest_end(&merged, ENV_STEPS);
    if c.is_finite() {
        for (m, rs) in &merged {
            if let Some(area) = area_estimate(rs, ENV_STEPS, c) {
                let ret = at_cost(rs, ENV_STEPS, |r, k| r.evals[k].mean_return, c);
                writeln!(
                    md,
                    "| {m} | {} | {c:.0} | {} | {} |",
                    rs.len(),
                    area.display(4),
                    iqm_cell(&ret, 4)
                )?;
            }
        }
    }
    writeln!(md)?;
    Ok(())
}

/// Per cost regime and threshold, P(row reaches it cheaper than column) in training seconds
/// (smoothed crossings, censored seeds never win), with bootstrap intervals.
fn cheaper_section(md: &mut String, groups: Groups, ts: &[(Metric, f64, String)]) -> Result<()> {
    writeln!(
        md,
        "### Which arm reaches a threshold cheaper: P(row cheaper than column)
"
    )?;
    writeln!(md, "Over pairs of seeds, the share in which the row's seed reaches the threshold (smoothed, as above) at fewer training seconds than the column's: ½ for an equal cost, and a seed that never reaches it never wins, so a pair where neither reaches it counts for neither (P(A cheaper) + P(B cheaper) ≤ 1). 95% interval from {BOOTSTRAP_REPS} resamples of both arms' seeds (seed {BOOTSTRAP_SEED}).\n")?;
    for regime in regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied())) {
        let in_r = in_regime(groups, &regime);
        for (metric, tau, label) in ts {
            let costs: Vec<Vec<f64>> = in_r
                .iter()
                .map(|(_, rs)| {
                    rs.iter()
                        .map(|r| crossing(r, *metric, *tau, true).train_s)
                        .collect()
                })
                .collect();
            writeln!(md, "`{regime}` costs, {label}:\n")?;
            let names: Vec<&str> = in_r.iter().map(|(m, _)| m.as_str()).collect();
            writeln!(md, "| P(row cheaper) | {} |", names.join(" | "))?;
            writeln!(md, "| --- |{}", " --- |".repeat(names.len()))?;
            for (a, row) in names.iter().enumerate() {
                let cells: Vec<String> = (0..names.len())
                    .map(|b| {
                        if a == b {
                            "–".to_string()
                        } else {
                            probability_cheaper_ci(
                                &costs[a],
                                &costs[b],
                                BOOTSTRAP_REPS,
                                BOOTSTRAP_SEED,
                            )
                            .display(2)
                        }
                    })
                    .collect();
                writeln!(md, "| {row} | {} |", cells.join(" | "))?;
            }
            writeln!(md)?;
        }
    }
    Ok(())
}

/// Per cost regime, the mean of the IQM success-rate curve over `[0, c]`, c the regime's
/// shortest run's last evaluation (the common budget when every run has the same one).
fn success_area_section(md: &mut String, groups: Groups) -> Result<()> {
    writeln!(
        md,
        "### The area under the success curve to the common budget
"
    )?;
    writeln!(md, "*Mean success over [0, c]* = the area under the method's IQM success-rate curve (target task, periodic evaluations) up to c, divided by c: c = the last evaluation of the regime's shortest run, the common budget when every run spent it. 95% bootstrap interval over seeds.\n")?;
    writeln!(
        md,
        "| method | seeds | cost regime | c (train s) | mean success over [0, c] | success at c |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- |")?;
    for regime in regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied())) {
        let in_r = in_regime(groups, &regime);
        let c = shortest_end(&in_r, TRAIN_SECONDS);
        if !c.is_finite() {
            continue;
        }
        for (m, rs) in &in_r {
            let Some(area) = area_of(rs, TRAIN_SECONDS, |e| e.success_rate, c) else {
                continue;
            };
            let at_c = at_cost(rs, TRAIN_SECONDS, |r, k| r.evals[k].success_rate, c);
            writeln!(
                md,
                "| {m} | {} | {regime} | {c:.1} | {} | {} |",
                rs.len(),
                area.display(3),
                iqm_cell(&at_c, 3)
            )?;
        }
    }
    writeln!(md)?;
    Ok(())
}

/// The earliest last evaluation on axis `x` over every run of `groups` (`∞` when none).
fn shortest_end(groups: &[(String, Vec<&RunData>)], x: Axis) -> f64 {
    groups
        .iter()
        .flat_map(|(_, rs)| rs.iter().filter_map(|r| r.evals.last().map(x)))
        .fold(f64::INFINITY, f64::min)
}

/// IQM (with its bootstrap band) of `pick` of each seed's smoothed crossing of every return
/// threshold in `taus`; the curve ends where the IQM becomes ∞ (censored).
fn cost_curve(label: &str, rs: &[&RunData], taus: &[f64], pick: fn(&Crossing) -> f64) -> Curve {
    let mut curve = Curve {
        label: format!("{label} (n={})", rs.len()),
        ..Curve::default()
    };
    for &tau in taus {
        let v: Vec<f64> = rs
            .iter()
            .map(|r| pick(&crossing(r, Metric::Return, tau, true)))
            .collect();
        let e = bootstrap_ci(&[v], iqm, BOOTSTRAP_REPS / 4, BOOTSTRAP_SEED);
        if !e.value.is_finite() {
            break;
        }
        curve.x.push(tau);
        curve.mean.push(e.value);
        curve.lo.push(e.lo);
        curve.hi.push(e.hi);
    }
    curve
}

/// Draws an interval open to ∞ to twice the largest finite IQM of the figure.
fn clamp_open_intervals(curves: &mut [Curve]) {
    let cap = curves
        .iter()
        .flat_map(|c| c.mean.iter().copied())
        .fold(0.0, f64::max)
        * 2.0;
    for c in curves.iter_mut() {
        for h in &mut c.hi {
            *h = h.min(cap);
        }
    }
}

/// Cost to a return threshold against the threshold (per regime, seconds; and env steps), and
/// the fraction of seeds reaching it, over a fine grid of return thresholds.
fn threshold_figures(
    md: &mut String,
    dir: &Path,
    groups: Groups,
    declared: &ReportSection,
    footer: &[String],
) -> Result<()> {
    let top = declared
        .return_thresholds
        .iter()
        .copied()
        .fold(0.0, f64::max)
        .max(0.01)
        * 2.0;
    let taus: Vec<f64> = (1..=24).map(|k| top * k as f64 / 24.0).collect();
    writeln!(md, "Cost to a return threshold against the threshold (smoothed crossing, IQM with a 95% bootstrap band; a curve ends where its IQM becomes ∞, an interval open to ∞ is drawn to twice the figure's largest IQM), and the fraction of seeds that reach it (Wilson 95% band):\n")?;
    for regime in regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied())) {
        let mut curves: Vec<Curve> = in_regime(groups, &regime)
            .iter()
            .map(|(m, rs)| cost_curve(m, rs, &taus, |c| c.train_s))
            .collect();
        clamp_open_intervals(&mut curves);
        let file = format!("threshold_cost_{regime}.png");
        plots::line_with_bands(
            &dir.join(&file),
            &format!("Training seconds ({regime} costs) until the target-task return reaches τ"),
            "return threshold τ (trailing 3-evaluation average)",
            "training seconds to τ (IQM over seeds)",
            footer,
            &curves,
        )?;
        writeln!(
            md,
            "![cost to a return threshold, {regime} costs]({file})\n"
        )?;
    }
    let merged = same_on_the_steps_axis(groups);
    let mut curves: Vec<Curve> = merged
        .iter()
        .map(|(m, rs)| cost_curve(m, rs, &taus, |c| c.env_steps))
        .collect();
    clamp_open_intervals(&mut curves);
    plots::line_with_bands(
        &dir.join("threshold_steps.png"),
        "Env steps until the target-task return reaches τ",
        "return threshold τ (trailing 3-evaluation average)",
        "env steps to τ (IQM over seeds)",
        footer,
        &curves,
    )?;
    let reach: Vec<Curve> = merged
        .iter()
        .map(|(m, rs)| {
            let mut curve = Curve {
                label: format!("{m} (n={})", rs.len()),
                ..Curve::default()
            };
            for &tau in &taus {
                let k = rs
                    .iter()
                    .filter(|r| crossing(r, Metric::Return, tau, true).reached())
                    .count();
                let (lo, hi) = wilson(k as u64, rs.len() as u64, Z_95);
                curve.x.push(tau);
                curve.mean.push(k as f64 / rs.len() as f64);
                curve.lo.push(lo);
                curve.hi.push(hi);
            }
            curve
        })
        .collect();
    plots::line_with_bands(
        &dir.join("threshold_reached.png"),
        "Fraction of seeds whose target-task return reaches τ within the run",
        "return threshold τ (trailing 3-evaluation average)",
        "fraction of seeds (Wilson 95% band)",
        footer,
        &reach,
    )?;
    writeln!(
        md,
        "![env steps to a return threshold](threshold_steps.png)\n"
    )?;
    writeln!(
        md,
        "![fraction of seeds reaching a return threshold](threshold_reached.png)\n"
    )?;
    Ok(())
}
