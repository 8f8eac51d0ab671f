//! The report's sections on evaluation that does not flatter: the held-out table of
//! every method (its runs' `heldout.csv`) and the scripted references' table (a comparison
//! folder's `references.csv`). Each is left out when no such file exists, so reports of
//! comparisons made before these files existed rebuild unchanged.
//!
//! `sections` returns markdown that `build_report` appends after the vision section.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use ficl_run_dir::heldout::{read_heldout, Condition, HeldoutRow, HELDOUT_CHECKPOINTS};
use ficl_run_dir::layout::{EVAL_FILE, HELDOUT_FILE};
use ficl_run_dir::metrics::read_evals;
use ficl_run_dir::references::{read_references, ReferenceRow, REFERENCES_FILE};
use ficl_run_dir::summary::best_return;

use crate::curves::iqm_cell;

/// The held-out and references sections for the comparison in `dir`, whose runs are grouped
/// by method as `(method, run directories)`. Empty when neither file exists.
pub(crate) fn sections(dir: &Path, groups: &[(String, Vec<&Path>)]) -> Result<String> {
    let mut md = String::new();
    heldout_section(&mut md, groups)?;
    let refs = dir.join(REFERENCES_FILE);
    if refs.is_file() {
        let rows = read_references(&refs)?;
        writeln!(
            md,
            "\n## Scripted references: what a blind and a seeing agent can do\n"
        )?;
        writeln!(md, "No learning (`ficl reference`, docs/method.md §9.1, `{REFERENCES_FILE}`). *blind*: fly to the told target (goal + offset) at the start altitude, then a square spiral around it, its spacing, extent and speed tuned per difficulty on tuning episodes of their own; it never reads the image. *oracle*: the same search with the camera along its path, turning to the true goal from the first frame with at least `min_pixels` vest-coloured pixels at that fidelity (trees, fog and draw distance count). Success with its Wilson 95% interval; every task of a difficulty plays the same episodes.\n")?;
        md.push_str(&references_table(&rows));
    }
    Ok(md)
}

/// One run's held-out rows and its selected (highest periodic) evaluation return.
struct RunHeldout {
    rows: Vec<HeldoutRow>,
    selected: Option<f64>,
}

/// Per method, checkpoint and condition: held-out success and return, IQM over seeds; beside
/// `best_return`, the periodic evaluation it was selected on.
fn heldout_section(md: &mut String, groups: &[(String, Vec<&Path>)]) -> Result<()> {
    let mut loaded: Vec<(&str, Vec<RunHeldout>)> = Vec::new();
    for (method, dirs) in groups {
        let mut runs = Vec::new();
        for d in dirs {
            let path = d.join(HELDOUT_FILE);
            if !path.is_file() {
                continue;
            }
            let selected = read_evals(&d.join(EVAL_FILE))
                .ok()
                .and_then(|e| best_return(&e))
                .map(|p| p.value);
            runs.push(RunHeldout {
                rows: read_heldout(&path)?,
                selected,
            });
        }
        if !runs.is_empty() {
            loaded.push((method, runs));
        }
    }
    if loaded.is_empty() {
        return Ok(());
    }
    let episodes: Vec<u64> = loaded
        .iter()
        .flat_map(|(_, rs)| {
            rs.iter()
                .flat_map(|run| run.rows.iter().map(|r| r.episodes))
        })
        .collect();
    let (lo, hi) = (
        episodes.iter().min().copied().unwrap_or(0),
        episodes.iter().max().copied().unwrap_or(0),
    );
    let n_eps = if lo == hi {
        lo.to_string()
    } else {
        format!("{lo}–{hi}")
    };
    writeln!(md, "\n## Held-out evaluation\n")?;
    writeln!(md, "Each run's `best_return` and final (`last`) policies on {n_eps} held-out episodes of the target task per condition, drawn from a seed stream of their own (disjoint from the training and periodic-evaluation streams; `heldout.csv`): *camera_on* as trained, *camera_blank* every image one sky colour, *no_worker* the worker removed from the render (the forest unchanged, the vest never drawn). The three conditions play the same episodes. IQM over seeds with 95% bootstrap intervals. *periodic best (selected)* is the highest periodic evaluation of the run, the one `best_return` was chosen on: the maximum of many noisy evaluations, so it overstates that policy; the held-out camera_on figure beside it does not.\n")?;
    writeln!(md, "| method | checkpoint | condition | seeds | success rate | mean return | periodic best mean return (selected) |")?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- |")?;
    for (method, runs) in &loaded {
        for checkpoint in HELDOUT_CHECKPOINTS {
            for condition in Condition::ALL {
                let rows: Vec<(&HeldoutRow, Option<f64>)> = runs
                    .iter()
                    .filter_map(|run| {
                        run.rows
                            .iter()
                            .find(|r| r.checkpoint == checkpoint && r.condition == condition.name())
                            .map(|r| (r, run.selected))
                    })
                    .collect();
                if rows.is_empty() {
                    continue;
                }
                let success: Vec<f64> = rows.iter().map(|(r, _)| r.success_rate).collect();
                let ret: Vec<f64> = rows.iter().map(|(r, _)| r.mean_return).collect();
                let selected = if checkpoint == "best_return" && condition == Condition::CameraOn {
                    let s: Vec<f64> = rows.iter().filter_map(|(_, s)| *s).collect();
                    iqm_cell(&s, 4)
                } else {
                    "–".into()
                };
                writeln!(
                    md,
                    "| {method} | {checkpoint} | {} | {} | {} | {} | {selected} |",
                    condition.name(),
                    rows.len(),
                    iqm_cell(&success, 2),
                    iqm_cell(&ret, 4),
                )?;
            }
        }
    }
    Ok(())
}

/// The rows as a markdown table, one line per checkpoint × condition.
pub fn heldout_table(rows: &[HeldoutRow]) -> String {
    let mut out = String::from(
        "| checkpoint | condition | episodes | success [Wilson 95%] | mean return ± se | frac Tmax |\n\
         | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {:.2} [{:.2}, {:.2}] | {:.4} ± {:.4} | {:.3} |\n",
            r.checkpoint,
            r.condition,
            r.episodes,
            r.success_rate,
            r.success_lo,
            r.success_hi,
            r.mean_return,
            r.se_return,
            r.mean_frac_tmax
        ));
    }
    out
}

/// The rows as a markdown table: one line per policy × task.
pub fn references_table(rows: &[ReferenceRow]) -> String {
    let mut out = String::from(
        "| policy | task | episodes | success [Wilson 95%] | mean return ± se | mean length (Tmax) | detections | search: pattern, spacing, extent, speed |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {}/{} | {} | {}/{} = {:.2} [{:.2}, {:.2}] | {:.4} ± {:.4} | {:.0} ({:.0}) | {} | {}, {} m, ±{} m, {} m/s{} |\n",
            r.policy,
            r.difficulty,
            r.fidelity,
            r.episodes,
            r.successes,
            r.episodes,
            r.success_rate,
            r.success_lo,
            r.success_hi,
            r.mean_return,
            r.se_return,
            r.mean_length,
            r.mean_time_limit,
            if r.policy == "oracle" {
                r.detections.to_string()
            } else {
                "–".into()
            },
            r.pattern,
            r.spacing,
            r.extent,
            r.speed,
            if r.camera_pitch_deg != 0.0 {
                format!(", camera {:+.0}°", r.camera_pitch_deg)
            } else {
                String::new()
            }
        ));
    }
    out
}
