//! The report's sweep section: variants ranked by the held-out success of their final
//! checkpoints (`crate::sweep::rank`), written beside the report as `ranking.csv`. Present only
//! in a sweep's comparison folder (`compare.json` says `sweep`).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use crate::sweep_results::{rank, ranking_csv, RANKED_CHECKPOINT, RANKING_FILE};

use super::runs::RunData;

/// Appends the ranking table to `md` and writes `dir/ranking.csv`.
pub(crate) fn ranking_section(
    md: &mut String,
    dir: &Path,
    groups: &[(String, Vec<&RunData>)],
) -> Result<()> {
    let runs: Vec<(String, Vec<(u64, &Path)>)> = groups
        .iter()
        .map(|(m, rs)| {
            (
                m.clone(),
                rs.iter().map(|r| (r.seed, r.dir.as_path())).collect(),
            )
        })
        .collect();
    let ranked = rank(dir, &runs)?;
    crate::run_dir::write_atomic(&dir.join(RANKING_FILE), ranking_csv(&ranked).as_bytes())?;
    writeln!(md, "\n## Sweep ranking\n")?;
    if ranked.is_empty() {
        writeln!(md, "No variant has held-out results yet.")?;
        return Ok(());
    }
    writeln!(
        md,
        "Variants ordered by the held-out success of the **{RANKED_CHECKPOINT}** checkpoint with the camera on (IQM over seeds, 95% bootstrap interval), then by its held-out return; the same checkpoint with the camera blanked and with the worker removed beside it. Wall time: training, evaluations and post-run evaluations per run (`wall.csv`). `{RANKING_FILE}` holds the table.\n"
    )?;
    writeln!(
        md,
        "| rank | variant | seeds | held-out success | held-out return | blanked | no worker | wall min/run |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|---|")?;
    for (i, r) in ranked.iter().enumerate() {
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.2} | {:.2} | {} |",
            i + 1,
            r.method,
            r.seeds.len(),
            r.success.display(2),
            r.episode_return.display(4),
            r.success_blank,
            r.success_no_worker,
            r.wall_s_per_run
                .map_or("—".to_string(), |w| format!("{:.1}", w / 60.0)),
        )?;
    }
    Ok(())
}
