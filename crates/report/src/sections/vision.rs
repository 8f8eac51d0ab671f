//! "Is the camera used?" (docs/method.md §8.5): each run's policies with the camera and with it blanked
//! (`vision.csv`), and the reliance between them.

use std::fmt::Write as _;

use anyhow::Result;

use crate::curves::iqm_cell;
use crate::runs::RunData;

/// "Is the camera used?" (docs/method.md §8.5): per method and checkpoint, the target-task return with
/// the camera, with it blanked, and their difference per seed, as IQM with bootstrap intervals.
/// Nothing when no run has a `vision.csv`.
pub(crate) fn vision_section(md: &mut String, groups: &[(String, Vec<&RunData>)]) -> Result<()> {
    if groups
        .iter()
        .all(|(_, rs)| rs.iter().all(|r| r.vision.is_empty()))
    {
        return Ok(());
    }
    writeln!(md, "\n## Is the camera used? Vision reliance\n")?;
    writeln!(md, "Each run's best-return and final policies on the target task with the camera and with it blanked (every image one sky colour), on the same episodes (`ficl eval --blank-camera`, `vision.csv`). *Reliance* = return with camera − return blanked, per seed. IQM over seeds with 95% bootstrap intervals. A reliance near 0 means the policy does not use the image, and then fidelity cannot matter to what it learnt. The `best_return` checkpoint is **selected** as the best of the run's evaluations on these same episodes (its camera-on return is its best evaluation), so its camera-on figures are biased upwards; `last` is not selected. *≤ 0.01* counts the seeds whose reliance is at most 0.01 (of them, how many are negative).\n")?;
    writeln!(
        md,
        "| method | checkpoint | seeds | return, camera | return, blank | reliance | ≤ 0.01 (negative) |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- |")?;
    for (m, rs) in groups {
        for checkpoint in ["best_return", "last"] {
            let of = |r: &RunData, camera: &str| {
                r.vision
                    .iter()
                    .find(|v| v.checkpoint == checkpoint && v.camera == camera)
                    .map(|v| v.mean_return)
            };
            let pairs: Vec<(f64, f64)> = rs
                .iter()
                .filter_map(|r| Some((of(r, "on")?, of(r, "blank")?)))
                .collect();
            if pairs.is_empty() {
                continue;
            }
            let on: Vec<f64> = pairs.iter().map(|p| p.0).collect();
            let blank: Vec<f64> = pairs.iter().map(|p| p.1).collect();
            let reliance: Vec<f64> = pairs.iter().map(|p| p.0 - p.1).collect();
            let checkpoint_label = match checkpoint {
                "best_return" => "best_return (selected)",
                other => other,
            };
            writeln!(
                md,
                "| {m} | {checkpoint_label} | {} | {} | {} | {} | {} ({}) |",
                pairs.len(),
                iqm_cell(&on, 4),
                iqm_cell(&blank, 4),
                iqm_cell(&reliance, 4),
                reliance.iter().filter(|&&r| r <= 0.01).count(),
                reliance.iter().filter(|&&r| r < 0.0).count(),
            )?;
        }
    }
    Ok(())
}
