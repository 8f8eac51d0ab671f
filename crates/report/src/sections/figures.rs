//! The report's figures (PNG, linked from `report.md`): sample-efficiency curves per cost
//! regime and on the env-steps axis, the teacher's probabilities, measured costs per step, the
//! generalisation matrix and the best runs' paths from above.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use ficl_run_dir::metrics::GenRow;
use ficl_run_dir::summary::best_return;
use ficl_run_dir::trajectories::{episode_paths, TRAJECTORY_EPISODES};

use crate::curves::{band, iqm_band, same_on_the_steps_axis, ENV_STEPS, TRAIN_SECONDS};
use crate::plots::{self, Curve, Heat, Scatter, Stack};
use crate::runs::{in_regime, regimes_of, RunData};
use crate::stats::MeanCi;
use crate::top_down::{map_panels, MapEpisode, MapPanel};

/// The figures of the comparison, written into `dir` and linked under "## Figures" in `md`.
pub(crate) fn figures_section(
    md: &mut String,
    dir: &Path,
    groups: &[(String, Vec<&RunData>)],
    footer: &[String],
) -> Result<()> {
    // Figures. Seconds of two cost regimes do not share an axis: one set per regime.
    let regimes = regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied()));
    let mut figures_md = String::new();
    for regime in &regimes {
        let suffix = if regimes.len() > 1 {
            format!("_{regime}")
        } else {
            String::new()
        };
        let in_regime = in_regime(groups, regime);
        seconds_figures(dir, &in_regime, regime, &suffix, footer, &mut figures_md)?;
    }
    let curves: Vec<Curve> = same_on_the_steps_axis(groups)
        .iter()
        .map(|(label, rs)| iqm_band(label, rs, ENV_STEPS, |e| e.mean_return))
        .collect();
    plots::line_with_bands(
        &dir.join("eval_return_iqm_steps.png"),
        "Target task: IQM of the evaluation mean return vs env steps (95% bootstrap band)",
        "cumulative environment steps (every cost regime)",
        "mean episodic return (IQM over seeds)",
        footer,
        &curves,
    )?;
    let stacks: Vec<Stack> = groups.iter().map(|(m, rs)| teacher_stack(m, rs)).collect();
    plots::stacked_areas(
        &dir.join("teacher_probs.png"),
        "Teacher task probabilities per iteration",
        "outer iteration",
        "P(task)",
        footer,
        &stacks,
    )?;
    let scatters: Vec<Scatter> = groups.iter().map(|(m, rs)| cost_scatter(m, rs)).collect();
    plots::scatter_panels(
        &dir.join("cost_per_step.png"),
        "Measured sampling cost per step by task",
        "outer iteration",
        "seconds per env step",
        footer,
        &scatters,
    )?;
    writeln!(md, "\n## Figures\n")?;
    md.push_str(&figures_md);
    writeln!(
        md,
        "![sample efficiency on the env-steps axis](eval_return_iqm_steps.png)\n"
    )?;
    writeln!(md, "![teacher probabilities](teacher_probs.png)\n")?;
    writeln!(md, "![cost per step](cost_per_step.png)\n")?;

    Ok(())
}

/// The generalisation matrix (`ficl eval`'s `generalisation.csv`): a table per method and one
/// heat map; nothing when no run has one.
pub(crate) fn generalisation_section(
    md: &mut String,
    dir: &Path,
    groups: &[(String, Vec<&RunData>)],
    footer: &[String],
) -> Result<()> {
    let mut gen_md = String::new();
    let heats: Vec<Heat> = groups
        .iter()
        .filter_map(|(m, rs)| generalisation_heat(m, rs, &mut gen_md))
        .collect();
    if !heats.is_empty() {
        plots::heatmaps(
            &dir.join("generalisation.png"),
            "Generalisation: checkpoint evaluated on every task, mean return",
            footer,
            &heats,
        )?;
        writeln!(md, "## Generalisation matrix\n")?;
        writeln!(md, "Written by `ficl eval` into each run's `generalisation.csv`: the checkpoint's deterministic policy on every difficulty × fidelity, mean over seeds.")?;
        md.push_str(&gen_md);
        writeln!(md, "\n![generalisation](generalisation.png)\n")?;
    }
    Ok(())
}

/// The figures on the training-seconds axis for the methods of one cost `regime`
/// (`groups` holds only its runs), written as `<figure><suffix>.png` and linked in `md`.
fn seconds_figures(
    dir: &Path,
    groups: &[(String, Vec<&RunData>)],
    regime: &str,
    suffix: &str,
    footer: &[String],
    md: &mut String,
) -> Result<()> {
    let axis = format!("cumulative training seconds (sampling + updates, {regime} costs)");
    let iqm_curves: Vec<Curve> = groups
        .iter()
        .map(|(m, rs)| iqm_band(m, rs, TRAIN_SECONDS, |e| e.mean_return))
        .collect();
    let mean_curves: Vec<Curve> = groups
        .iter()
        .map(|(m, rs)| band(m, rs, |e| e.mean_return))
        .collect();
    let frac_curves: Vec<Curve> = groups
        .iter()
        .map(|(m, rs)| band(m, rs, |e| e.mean_frac_tmax))
        .collect();
    let figures = [
        (
            "eval_return_iqm",
            format!("Target task, {regime} costs: IQM of the evaluation mean return (95% bootstrap band)"),
            "mean episodic return (IQM over seeds)",
            iqm_curves,
            "sample efficiency: IQM of the evaluation return",
        ),
        (
            "eval_return",
            format!("Target task, {regime} costs: evaluation mean return (mean, 95% CI; dots: runs)"),
            "mean episodic return",
            mean_curves,
            "evaluation return",
        ),
        (
            "frac_tmax",
            format!("Target task, {regime} costs: mean fraction of Tmax (lower is better)"),
            "mean fraction of Tmax",
            frac_curves,
            "fraction of Tmax",
        ),
    ];
    for (stem, title, y_label, curves, alt) in figures {
        let file = format!("{stem}{suffix}.png");
        plots::line_with_bands(&dir.join(&file), &title, &axis, y_label, footer, &curves)?;
        writeln!(md, "![{alt}, {regime} costs]({file})\n")?;
    }
    Ok(())
}

/// The teacher's probabilities after each iteration (after its last observation), as
/// (iteration, p).
fn probabilities_by_iteration(run: &RunData) -> Vec<(u64, &[f64])> {
    let mut out: Vec<(u64, &[f64])> = Vec::new();
    for t in &run.teacher {
        match out.last_mut() {
            Some(last) if last.0 == t.iteration => last.1 = &t.p,
            _ => out.push((t.iteration, &t.p)),
        }
    }
    out
}

/// "Where do the best runs fly?": a top-down map of each method's best run (highest best
/// evaluation return among its seeds) on its `trajectories.csv` episodes, as
/// `trajectories.png`. Nothing when no run has trajectories.
pub(crate) fn behaviour_section(
    md: &mut String,
    dir: &Path,
    groups: &[(String, Vec<&RunData>)],
    footer: &[String],
) -> Result<()> {
    let mut panels = Vec::new();
    for (m, rs) in groups {
        let best = rs
            .iter()
            .filter(|r| !r.trajectories.is_empty())
            .filter_map(|r| Some((r, best_return(&r.evals)?.value)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((run, value)) = best else { continue };
        let episodes = episode_paths(&run.trajectories)
            .into_iter()
            .map(|p| MapEpisode {
                points: p.points.iter().map(|q| (q[0], q[1])).collect(),
                goal: (p.goal[0], p.goal[1]),
                target: (p.target[0], p.target[1]),
            })
            .collect();
        panels.push(MapPanel {
            label: format!("{m}, seed {} (best return {value:.3})", run.seed),
            episodes,
            goal_radius: run.goal_radius,
        });
    }
    if panels.is_empty() {
        return Ok(());
    }
    map_panels(
        &dir.join("trajectories.png"),
        "Target task from above: evaluation episodes of each method's best run",
        footer,
        &panels,
    )?;
    writeln!(md, "\n## Behaviour: where the best runs fly\n")?;
    writeln!(md, "Each method's run with the highest best evaluation return, its `best_return` policy on the first {} episodes of the vision-reliance evaluation (camera on, `trajectories.csv`): the path of each episode from the start (triangle), the true goal with its {} m radius (red) and the target the agent is told, goal + offset (cross). The agent sees the offset target and its camera; a path that bends from the cross to the circle is the camera at work.\n", TRAJECTORY_EPISODES, panels[0].goal_radius)?;
    writeln!(md, "![trajectories](trajectories.png)\n")?;
    Ok(())
}

/// Mean teacher probabilities per iteration index over a method's seeds (`teacher.csv`).
fn teacher_stack(method: &str, runs: &[&RunData]) -> Stack {
    let per_run: Vec<Vec<(u64, &[f64])>> =
        runs.iter().map(|r| probabilities_by_iteration(r)).collect();
    let n_iter = per_run.iter().map(Vec::len).min().unwrap_or(0);
    let n_tasks = per_run
        .first()
        .and_then(|r| r.first())
        .map_or(0, |(_, p)| p.len());
    let mut stack = Stack {
        label: method.to_string(),
        ..Stack::default()
    };
    for k in 0..n_tasks {
        let label = runs[0].task_label(k);
        let heights = (0..n_iter)
            .map(|j| {
                per_run
                    .iter()
                    .map(|r| r[j].1.get(k).copied().unwrap_or(0.0))
                    .sum::<f64>()
                    / runs.len() as f64
            })
            .collect();
        stack.layers.push((label, heights));
    }
    stack.x = (0..n_iter).map(|j| per_run[0][j].0 as f64).collect();
    stack
}

fn cost_scatter(method: &str, runs: &[&RunData]) -> Scatter {
    let mut per: BTreeMap<usize, Vec<(f64, f64)>> = BTreeMap::new();
    for r in runs {
        for t in &r.teacher {
            per.entry(t.task)
                .or_default()
                .push((t.iteration as f64, t.cost_per_step));
        }
    }
    Scatter {
        label: method.to_string(),
        series: per
            .into_iter()
            .map(|(t, pts)| (runs[0].task_label(t), pts))
            .collect(),
    }
}

/// The generalisation matrix of a method (mean over seeds), also as a markdown table.
fn generalisation_heat(method: &str, runs: &[&RunData], md: &mut String) -> Option<Heat> {
    let rows: Vec<&GenRow> = runs.iter().flat_map(|r| r.generalisation.iter()).collect();
    if rows.is_empty() {
        return None;
    }
    let mut diffs: Vec<String> = Vec::new();
    let mut fids: Vec<String> = Vec::new();
    for r in &rows {
        if !diffs.contains(&r.difficulty) {
            diffs.push(r.difficulty.clone());
        }
        if !fids.contains(&r.fidelity) {
            fids.push(r.fidelity.clone());
        }
    }
    let cell = |d: &str, f: &str, get: fn(&GenRow) -> f64| -> Vec<f64> {
        rows.iter()
            .filter(|r| r.difficulty == d && r.fidelity == f)
            .map(|r| get(r))
            .collect()
    };
    let _ = writeln!(
        md,
        "\n### {method} (checkpoint {}, n={})\n",
        rows[0].checkpoint,
        runs.len()
    );
    let _ = writeln!(
        md,
        "Mean return (mean fraction of Tmax) per difficulty × fidelity.\n"
    );
    let _ = writeln!(md, "| difficulty | {} |", fids.join(" | "));
    let _ = writeln!(md, "| --- |{}", " --- |".repeat(fids.len()));
    let mut values = Vec::new();
    for d in &diffs {
        let mut line = format!("| {d} |");
        let mut vrow = Vec::new();
        for f in &fids {
            let ret = MeanCi::of(&cell(d, f, |r| r.mean_return));
            let frac = MeanCi::of(&cell(d, f, |r| r.mean_frac_tmax));
            vrow.push(ret.map(|m| m.mean));
            let _ = write!(
                line,
                " {} ({}) |",
                ret.map_or("n/a".into(), |m| m.display(4)),
                frac.map_or("n/a".into(), |m| format!("{:.3}", m.mean))
            );
        }
        let _ = writeln!(md, "{line}");
        values.push(vrow);
    }
    Some(Heat {
        label: method.to_string(),
        rows: diffs,
        cols: fids,
        values,
    })
}
