//! The report's secondary tables: final and best (selected) evaluations, the probability of
//! improvement, cost to the convergence points, converged quality, one row per run, and the
//! measured sampling cost per step.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use ficl_run_dir::metrics::EvalRow;
use ficl_run_dir::summary::{best_frac_tmax, best_return};

use crate::curves::{ci_cell, iqm_cell};
use crate::runs::{regimes_of, RunData};
use crate::stats::{probability_of_improvement_ci, BOOTSTRAP_REPS, BOOTSTRAP_SEED};

/// The last evaluation's `f` of every run.
fn finals(rs: &[&RunData], f: fn(&EvalRow) -> f64) -> Vec<f64> {
    rs.iter().filter_map(|r| r.evals.last().map(f)).collect()
}

/// Final and best evaluations per method, IQM with bootstrap intervals; "best" labelled as
/// selected.
pub(crate) fn final_and_best_section(
    md: &mut String,
    groups: &[(String, Vec<&RunData>)],
) -> Result<()> {
    writeln!(
        md,
        "## Final and best evaluations (secondary: \"best\" is selected)\n"
    )?;
    writeln!(md, "As recommended by Agarwal et al. 2021 (rliable, docs/method.md §8.4): the interquartile mean (IQM) over seeds with a 95% percentile interval from {BOOTSTRAP_REPS} stratified-bootstrap resamples (seed {BOOTSTRAP_SEED}, so rebuilding the report gives the same intervals). Target task; *final* = the last evaluation; *best* = the evaluation with the highest mean return, **selected** on the same evaluation episodes it is scored on (so biased upwards), and the training seconds to it depend on the run's length (a fixed budget puts many best points near its end): read RQ1 from the threshold costs above, not from this table.\n")?;
    writeln!(md, "| method | seeds | cost regime | final mean return | final success rate | best mean return (selected) | train s to best return (selected) | env steps to best return (selected) |")?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |")?;
    for (m, rs) in groups {
        let br: Vec<_> = rs.iter().filter_map(|r| best_return(&r.evals)).collect();
        writeln!(
            md,
            "| {m} | {} | {} | {} | {} | {} | {} | {} |",
            rs.len(),
            regimes_of(rs.iter().copied()).join(", "),
            iqm_cell(&finals(rs, |e| e.mean_return), 4),
            iqm_cell(&finals(rs, |e| e.success_rate), 2),
            iqm_cell(&br.iter().map(|p| p.value).collect::<Vec<_>>(), 4),
            iqm_cell(&br.iter().map(|p| p.train_s).collect::<Vec<_>>(), 1),
            iqm_cell(
                &br.iter().map(|p| p.env_steps as f64).collect::<Vec<_>>(),
                0
            ),
        )?;
    }
    Ok(())
}

/// P(row > column) of the final return, with bootstrap intervals (two or more methods).
pub(crate) fn improvement_section(
    md: &mut String,
    groups: &[(String, Vec<&RunData>)],
) -> Result<()> {
    if groups.len() > 1 {
        writeln!(md, "\nProbability of improvement P(row > column) of the final mean return on the target task, over pairs of seeds (ties ½), with its 95% bootstrap interval:\n")?;
        let names: Vec<&str> = groups.iter().map(|(m, _)| m.as_str()).collect();
        writeln!(md, "| P(row > column) | {} |", names.join(" | "))?;
        writeln!(md, "| --- |{}", " --- |".repeat(names.len()))?;
        for (m, rs) in groups {
            let x = finals(rs, |e| e.mean_return);
            let cells: Vec<String> = groups
                .iter()
                .map(|(other, os)| {
                    if other == m {
                        return "–".into();
                    }
                    let y = finals(os, |e| e.mean_return);
                    if x.is_empty() || y.is_empty() {
                        return "n/a".into();
                    }
                    probability_of_improvement_ci(&x, &y, BOOTSTRAP_REPS, BOOTSTRAP_SEED).display(2)
                })
                .collect();
            writeln!(md, "| {m} | {} |", cells.join(" | "))?;
        }
    }
    writeln!(
        md,
        "\nThe tables below give mean ± 95% CI (Student t) as a second view.\n"
    )?;
    Ok(())
}

/// Cost to the convergence points (docs/method.md §5), mean ± CI; selected and length-dependent.
pub(crate) fn convergence_section(
    md: &mut String,
    groups: &[(String, Vec<&RunData>)],
) -> Result<()> {
    writeln!(
        md,
        "\n## RQ1, secondary: cost to the convergence points (selected)\n"
    )?;
    writeln!(md, "Convergence points (docs/method.md §5): the evaluation with the highest mean return and the one with the lowest mean fraction of Tmax, on the target task — both **selected** as the best of a run's evaluations on the same episodes, and their cost grows with the run's length. Cost = cumulative training seconds (sampling + updates, evaluation excluded; in the run's cost regime, so compare seconds only within one regime) and environment steps until then.\n")?;
    writeln!(md, "| method | seeds | cost regime | train s to best return (selected) | env steps to best return (selected) | train s to min frac Tmax (selected) | env steps to min frac Tmax (selected) | total train s |")?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |")?;
    for (m, rs) in groups {
        let br: Vec<_> = rs.iter().filter_map(|r| best_return(&r.evals)).collect();
        let bf: Vec<_> = rs.iter().filter_map(|r| best_frac_tmax(&r.evals)).collect();
        let total: Vec<f64> = rs
            .iter()
            .filter_map(|r| r.iterations.last().map(|l| l.cum_train_s))
            .collect();
        writeln!(
            md,
            "| {m} | {} | {} | {} | {} | {} | {} | {} |",
            rs.len(),
            regimes_of(rs.iter().copied()).join(", "),
            ci_cell(&br.iter().map(|p| p.train_s).collect::<Vec<_>>(), 1),
            ci_cell(
                &br.iter().map(|p| p.env_steps as f64).collect::<Vec<_>>(),
                0
            ),
            ci_cell(&bf.iter().map(|p| p.train_s).collect::<Vec<_>>(), 1),
            ci_cell(
                &bf.iter().map(|p| p.env_steps as f64).collect::<Vec<_>>(),
                0
            ),
            ci_cell(&total, 1),
        )?;
    }
    Ok(())
}

/// RQ2: converged quality on the target task, mean ± CI.
pub(crate) fn quality_section(md: &mut String, groups: &[(String, Vec<&RunData>)]) -> Result<()> {
    writeln!(md, "\n## RQ2: converged quality on the target task\n")?;
    writeln!(md, "| method | seeds | best mean return (selected) | frac Tmax at best return (selected) | min mean frac Tmax (selected) | final mean return | final frac Tmax | final success rate |")?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |")?;
    for (m, rs) in groups {
        let br: Vec<_> = rs.iter().filter_map(|r| best_return(&r.evals)).collect();
        let bf: Vec<_> = rs.iter().filter_map(|r| best_frac_tmax(&r.evals)).collect();
        let last: Vec<&EvalRow> = rs.iter().filter_map(|r| r.evals.last()).collect();
        writeln!(
            md,
            "| {m} | {} | {} | {} | {} | {} | {} | {} |",
            rs.len(),
            ci_cell(&br.iter().map(|p| p.value).collect::<Vec<_>>(), 4),
            ci_cell(&br.iter().map(|p| p.other).collect::<Vec<_>>(), 3),
            ci_cell(&bf.iter().map(|p| p.value).collect::<Vec<_>>(), 3),
            ci_cell(&last.iter().map(|e| e.mean_return).collect::<Vec<_>>(), 4),
            ci_cell(
                &last.iter().map(|e| e.mean_frac_tmax).collect::<Vec<_>>(),
                3
            ),
            ci_cell(&last.iter().map(|e| e.success_rate).collect::<Vec<_>>(), 2),
        )?;
    }

    Ok(())
}

/// One row per run, paths relative to the comparison folder `dir`.
pub(crate) fn runs_section(
    md: &mut String,
    groups: &[(String, Vec<&RunData>)],
    dir: &Path,
) -> Result<()> {
    writeln!(md, "\n## Runs\n")?;
    writeln!(md, "| run | method | seed | iterations | env steps | train s | eval s | best return (iteration), selected | min frac Tmax (iteration), selected |")?;
    writeln!(
        md,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    for (m, rs) in groups {
        for r in rs {
            let name = r
                .dir
                .strip_prefix(dir)
                .unwrap_or(&r.dir)
                .display()
                .to_string();
            let last = r.iterations.last();
            let br = best_return(&r.evals);
            let bf = best_frac_tmax(&r.evals);
            writeln!(
                md,
                "| {name} | {m} | {} | {} | {} | {:.1} | {:.1} | {} | {} |",
                r.seed,
                last.map_or(0, |l| l.iteration),
                last.map_or(0, |l| l.cum_steps),
                last.map_or(0.0, |l| l.cum_train_s),
                r.evals.iter().map(|e| e.eval_s).sum::<f64>(),
                br.map_or("n/a".into(), |p| format!(
                    "{:.4} ({})",
                    p.value, p.iteration
                )),
                bf.map_or("n/a".into(), |p| format!(
                    "{:.3} ({})",
                    p.value, p.iteration
                )),
            )?;
        }
    }

    Ok(())
}

/// Measured rollout seconds per step by task, as the teacher saw them.
pub(crate) fn cost_per_step_section(
    md: &mut String,
    groups: &[(String, Vec<&RunData>)],
) -> Result<()> {
    writeln!(md, "\n## Measured sampling cost per step\n")?;
    writeln!(md, "Rollout seconds (simulation, rendering, policy inference) per environment step, as the teacher saw them: mean over its observations of the task, all seeds.\n")?;
    writeln!(md, "| method | task | observations | ms per step |")?;
    writeln!(md, "| --- | --- | --- | --- |")?;
    for (m, rs) in groups {
        let mut per: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
        for r in rs {
            for t in &r.teacher {
                per.entry(t.task).or_default().push(t.cost_per_step * 1e3);
            }
        }
        for (task, v) in per {
            let label = rs[0].task_label(task);
            writeln!(md, "| {m} | {label} | {} | {} |", v.len(), ci_cell(&v, 4))?;
        }
    }

    Ok(())
}
