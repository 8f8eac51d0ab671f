//! A sweep's variants ranked, and the report's sweep section (present only in a sweep's
//! comparison folder: `compare.json` says `sweep`), written beside the report as `ranking.csv`.
//! The confirmation round of a sweep picks its variants from the same ranking.
//!
//! The ranking orders variants by the IQM over seeds of the **final** checkpoint's held-out
//! success with the camera on (`heldout.csv`, never a periodic evaluation chosen as the best),
//! then by its held-out return.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Result};
use ficl_run_dir::heldout::{read_heldout, Condition};
use ficl_run_dir::layout::{write_atomic, HELDOUT_FILE};
use ficl_run_dir::wall::read_wall;

use crate::runs::RunData;
use crate::stats::{bootstrap_ci, iqm, Estimate, BOOTSTRAP_REPS, BOOTSTRAP_SEED};

/// The sweep's ranking, rebuilt with the report.
pub const RANKING_FILE: &str = "ranking.csv";
/// The checkpoint the ranking reads: the run's last, not one selected by evaluation.
pub const RANKED_CHECKPOINT: &str = "last";

/// One variant's place in the ranking.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranked {
    /// The run label (`<method>+<variant>`).
    pub method: String,
    /// Seeds with a held-out result, in order.
    pub seeds: Vec<u64>,
    /// Held-out success of the final checkpoint, camera on: IQM over seeds, 95% interval.
    pub success: Estimate,
    /// Held-out mean return of the same episodes: IQM over seeds, 95% interval.
    pub episode_return: Estimate,
    /// The same checkpoint with the camera blanked and with the worker removed (IQM success).
    pub success_blank: f64,
    pub success_no_worker: f64,
    /// Mean wall hours per seed (`wall.csv`), when recorded.
    pub wall_s_per_run: Option<f64>,
}

/// Ranks `methods` (run labels) of the comparison folder `dir` by held-out success of their
/// final checkpoints (see the module doc); methods with no held-out result yet are left out.
/// `runs` gives each method's run directories with their seeds.
pub fn rank(dir: &Path, runs: &[(String, Vec<(u64, &Path)>)]) -> Result<Vec<Ranked>> {
    let wall = read_wall(dir)?;
    let mut ranked = Vec::new();
    for (method, dirs) in runs {
        let mut seeds = Vec::new();
        let (mut on, mut ret, mut blank, mut none) = (vec![], vec![], vec![], vec![]);
        for (seed, d) in dirs {
            let path = d.join(HELDOUT_FILE);
            if !path.is_file() {
                continue;
            }
            let rows = read_heldout(&path)?;
            let of = |c: Condition| {
                rows.iter()
                    .find(|r| r.checkpoint == RANKED_CHECKPOINT && r.condition == c.name())
            };
            let (Some(a), Some(b), Some(c)) = (
                of(Condition::CameraOn),
                of(Condition::CameraBlank),
                of(Condition::NoWorker),
            ) else {
                bail!(
                    "{} lacks the {RANKED_CHECKPOINT} checkpoint's rows",
                    path.display()
                );
            };
            seeds.push(*seed);
            on.push(a.success_rate);
            ret.push(a.mean_return);
            blank.push(b.success_rate);
            none.push(c.success_rate);
        }
        if seeds.is_empty() {
            continue;
        }
        let walls: Vec<f64> = seeds
            .iter()
            .map(|s| {
                wall.iter()
                    .filter(|w| &w.method == method && w.seed == *s)
                    .map(|w| w.wall_s)
                    .sum::<f64>()
            })
            .filter(|w| *w > 0.0)
            .collect();
        let ci = |v: &[f64]| bootstrap_ci(&[v.to_vec()], iqm, BOOTSTRAP_REPS, BOOTSTRAP_SEED);
        ranked.push(Ranked {
            method: method.clone(),
            success: ci(&on),
            episode_return: ci(&ret),
            success_blank: iqm(&blank),
            success_no_worker: iqm(&none),
            wall_s_per_run: (walls.len() == seeds.len())
                .then(|| walls.iter().sum::<f64>() / walls.len() as f64),
            seeds,
        });
    }
    ranked.sort_by(|a, b| {
        b.success
            .value
            .total_cmp(&a.success.value)
            .then(b.episode_return.value.total_cmp(&a.episode_return.value))
    });
    Ok(ranked)
}

/// `ranking.csv`: one row per ranked variant, best first.
pub fn ranking_csv(ranked: &[Ranked]) -> String {
    let mut s = String::from(
        "rank,method,seeds,success_iqm,success_lo,success_hi,return_iqm,return_lo,return_hi,success_blank_iqm,success_no_worker_iqm,wall_s_per_run\n",
    );
    for (i, r) in ranked.iter().enumerate() {
        let seeds: Vec<String> = r.seeds.iter().map(u64::to_string).collect();
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            i + 1,
            r.method,
            seeds.join(" "),
            r.success.value,
            r.success.lo,
            r.success.hi,
            r.episode_return.value,
            r.episode_return.lo,
            r.episode_return.hi,
            r.success_blank,
            r.success_no_worker,
            r.wall_s_per_run.map_or(String::new(), |w| w.to_string()),
        );
    }
    s
}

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
    write_atomic(&dir.join(RANKING_FILE), ranking_csv(&ranked).as_bytes())?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use ficl_run_dir::wall::{append_wall, machine_hours, WallRow};

    fn heldout_csv(dir: &Path, on: f64, ret: f64) {
        use ficl_run_dir::heldout::HeldoutRow;
        let rows: Vec<HeldoutRow> = ["best_return", "last"]
            .iter()
            .flat_map(|ck| {
                Condition::ALL.iter().map(move |c| HeldoutRow {
                    checkpoint: ck.to_string(),
                    condition: c.name().to_string(),
                    episodes: 10,
                    successes: 0,
                    // The best_return checkpoint is better: the ranking must not read it.
                    success_rate: if *ck == "last" { on } else { 1.0 },
                    success_lo: 0.0,
                    success_hi: 1.0,
                    mean_return: ret,
                    se_return: 0.0,
                    mean_frac_tmax: 1.0,
                    mean_length: 1.0,
                    seed: 1,
                })
            })
            .collect();
        ficl_run_dir::heldout::write_heldout(&dir.join(HELDOUT_FILE), &rows).unwrap();
    }

    #[test]
    fn the_ranking_reads_the_final_checkpoint_and_orders_by_success_then_return() {
        let tmp = tempfile::tempdir().unwrap();
        let mk = |name: &str, on: f64, ret: f64| {
            let d = tmp.path().join(name);
            std::fs::create_dir_all(&d).unwrap();
            heldout_csv(&d, on, ret);
            d
        };
        let a = [mk("a1", 0.5, 0.02), mk("a2", 0.7, 0.04)];
        let b = [mk("b1", 0.6, 0.01), mk("b2", 0.6, 0.01)];
        let c = [mk("c1", 0.6, 0.05), mk("c2", 0.6, 0.05)];
        let none = tmp.path().join("none");
        std::fs::create_dir_all(&none).unwrap();
        append_wall(
            tmp.path(),
            &WallRow {
                method: "b".into(),
                seed: 1,
                wall_s: 100.0,
            },
        )
        .unwrap();
        append_wall(
            tmp.path(),
            &WallRow {
                method: "b".into(),
                seed: 1,
                wall_s: 20.0,
            },
        )
        .unwrap();
        append_wall(
            tmp.path(),
            &WallRow {
                method: "b".into(),
                seed: 2,
                wall_s: 60.0,
            },
        )
        .unwrap();
        let runs = vec![
            (
                "a".to_string(),
                vec![(1, a[0].as_path()), (2, a[1].as_path())],
            ),
            (
                "b".to_string(),
                vec![(1, b[0].as_path()), (2, b[1].as_path())],
            ),
            (
                "c".to_string(),
                vec![(1, c[0].as_path()), (2, c[1].as_path())],
            ),
            ("untrained".to_string(), vec![(1, none.as_path())]),
        ];
        let r = rank(tmp.path(), &runs).unwrap();
        let order: Vec<&str> = r.iter().map(|r| r.method.as_str()).collect();
        // IQM of two values is their mean: a = 0.6 ties b and c on success; c has the higher
        // return, then a (0.03), then b (0.01).
        assert_eq!(order, ["c", "a", "b"]);
        assert!((r[1].success.value - 0.6).abs() < 1e-12);
        assert_eq!(r[2].wall_s_per_run, Some(90.0));
        assert_eq!(r[0].wall_s_per_run, None);
        assert!((machine_hours(tmp.path()).unwrap() - 180.0 / 3600.0).abs() < 1e-12);
        let csv = ranking_csv(&r);
        assert!(
            csv.lines().nth(1).unwrap().starts_with("1,c,1 2,0.6,"),
            "{csv}"
        );
    }
}
