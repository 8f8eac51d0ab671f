//! What each arm trained on (opt-in, `[report] task_shares`): the share of its training
//! decisions spent on each task, over the whole run (a table) and over the run's training
//! seconds (a figure, one panel per arm) — what a teacher chose, read from the decisions it
//! bought rather than from its probabilities.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use crate::plots::{self, Stack};
use crate::runs::RunData;

/// Windows of equal training seconds the figure divides each arm's runs into.
pub const SHARE_WINDOWS: usize = 20;

/// Decisions per task as shares of their sum; `None` when there are none.
fn as_shares(decisions: &[u64]) -> Option<Vec<f64>> {
    let total: u64 = decisions.iter().sum();
    (total > 0).then(|| decisions.iter().map(|&n| n as f64 / total as f64).collect())
}

/// Per task id, the share of `run`'s decisions spent on it; `None` without any decision.
fn whole_run_shares(run: &RunData) -> Option<Vec<f64>> {
    let n_tasks = run.decisions.iter().map(|d| d.per_task.len()).max()?;
    let mut sums = vec![0u64; n_tasks];
    for d in &run.decisions {
        for (s, &n) in sums.iter_mut().zip(&d.per_task) {
            *s += n;
        }
    }
    as_shares(&sums)
}

/// Per window of `[0, end)` in training seconds, the share of `run`'s decisions of that window
/// spent on each task (`None` for a window it spent none in); an iteration counts in the
/// window its last second falls in.
pub(crate) fn windowed_shares(run: &RunData, n_tasks: usize, end: f64) -> Vec<Option<Vec<f64>>> {
    let mut sums = vec![vec![0u64; n_tasks]; SHARE_WINDOWS];
    for d in &run.decisions {
        let w = ((d.cum_train_s / end * SHARE_WINDOWS as f64) as usize).min(SHARE_WINDOWS - 1);
        for (s, &n) in sums[w].iter_mut().zip(&d.per_task) {
            *s += n;
        }
    }
    sums.iter().map(|w| as_shares(w)).collect()
}

/// The mean over `values` (one per seed) of each component; `None` when there are none.
fn mean_of(values: &[Vec<f64>]) -> Option<Vec<f64>> {
    let first = values.first()?;
    let mut mean = vec![0.0; first.len()];
    for v in values {
        for (m, x) in mean.iter_mut().zip(v) {
            *m += x / values.len() as f64;
        }
    }
    Some(mean)
}

/// The figure's panel of one arm: windows of its longest run's training seconds (x in
/// thousands), each window's shares averaged over the seeds that spent decisions in it.
fn share_stack(method: &str, runs: &[&RunData], n_tasks: usize) -> Option<Stack> {
    let end = runs
        .iter()
        .flat_map(|r| r.decisions.last().map(|d| d.cum_train_s))
        .fold(0.0, f64::max);
    if end <= 0.0 {
        return None;
    }
    let per_run: Vec<Vec<Option<Vec<f64>>>> = runs
        .iter()
        .map(|r| windowed_shares(r, n_tasks, end))
        .collect();
    let mut x = Vec::new();
    let mut windows: Vec<Vec<f64>> = Vec::new();
    for w in 0..SHARE_WINDOWS {
        let seeds: Vec<Vec<f64>> = per_run.iter().filter_map(|r| r[w].clone()).collect();
        if let Some(mean) = mean_of(&seeds) {
            // In thousands of seconds: short tick labels.
            x.push((w as f64 + 0.5) * end / SHARE_WINDOWS as f64 / 1000.0);
            windows.push(mean);
        }
    }
    let layers = (0..n_tasks)
        .filter(|&k| windows.iter().any(|w| w[k] > 0.0))
        .map(|k| {
            (
                runs[0].task_label(k),
                windows.iter().map(|w| w[k]).collect(),
            )
        })
        .collect();
    Some(Stack {
        label: format!("{method} (n={})", runs.len()),
        x,
        layers,
    })
}

/// An arm's row of the table: its label, its seeds with decisions, and its whole-run share of
/// each task by label.
type ArmShares = (String, usize, Vec<(String, f64)>);

/// The section: a table of whole-run shares per arm and `task_shares.png`.
pub(crate) fn task_shares_section(
    md: &mut String,
    dir: &Path,
    groups: &[(String, Vec<&RunData>)],
    footer: &[String],
) -> Result<()> {
    // Columns: the tasks of the arm with the largest curriculum, in its task-id order, then any
    // task another arm names that it lacks.
    let mut arms: Vec<(&String, &Vec<&RunData>)> = groups.iter().map(|(m, rs)| (m, rs)).collect();
    arms.sort_by_key(|(_, rs)| {
        std::cmp::Reverse(
            rs.first()
                .map_or(0, |r| r.difficulties.len() * r.fidelities.len()),
        )
    });
    let mut labels: Vec<String> = Vec::new();
    for (_, rs) in &arms {
        if let Some(r) = rs.first() {
            for k in 0..r.difficulties.len() * r.fidelities.len() {
                let label = r.task_label(k);
                if !labels.contains(&label) {
                    labels.push(label);
                }
            }
        }
    }
    let mut rows: Vec<ArmShares> = Vec::new();
    for (m, rs) in groups {
        let shares: Vec<Vec<f64>> = rs.iter().filter_map(|r| whole_run_shares(r)).collect();
        let Some(mean) = mean_of(&shares) else {
            continue;
        };
        let named: Vec<(String, f64)> = mean
            .iter()
            .enumerate()
            .map(|(k, &s)| (rs[0].task_label(k), s))
            .collect();
        rows.push((m.clone(), shares.len(), named));
    }
    if rows.is_empty() {
        return Ok(());
    }
    writeln!(md, "## The teachers' task shares\n")?;
    writeln!(md, "The share of each arm's training decisions spent on each task, over the whole run (mean over the seeds in *n*); `task_shares.png` shows it over the run, in {SHARE_WINDOWS} windows of equal training seconds (each panel on its own arm's seconds; a window's shares are the mean over the seeds that trained in it). What a teacher chose, counted in the decisions it bought, not in its probabilities.\n")?;
    writeln!(md, "| arm | n | {} |", labels.join(" | "))?;
    writeln!(md, "| --- | --- |{}", " --- |".repeat(labels.len()))?;
    for (m, n, named) in &rows {
        let cells: Vec<String> = labels
            .iter()
            .map(|l| {
                named
                    .iter()
                    .find(|(name, _)| name == l)
                    .map_or("–".into(), |(_, s)| format!("{s:.2}"))
            })
            .collect();
        writeln!(md, "| {m} | {n} | {} |", cells.join(" | "))?;
    }
    let stacks: Vec<Stack> = groups
        .iter()
        .filter_map(|(m, rs)| {
            let n_tasks = rs
                .iter()
                .flat_map(|r| r.decisions.first())
                .map(|d| d.per_task.len())
                .max()?;
            share_stack(m, rs, n_tasks)
        })
        .collect();
    plots::stacked_areas(
        &dir.join("task_shares.png"),
        "Share of training decisions per task over the run",
        "thousands of training seconds (the arm's cost regime)",
        "share of decisions",
        footer,
        &stacks,
    )?;
    writeln!(md, "\n![task shares](task_shares.png)\n")?;
    Ok(())
}
