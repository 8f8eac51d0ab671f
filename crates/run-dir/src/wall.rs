//! `wall.csv`, in a comparison's folder: the wall time of every run segment its driver ran
//! (training, its evaluations and the post-run evaluations), appended as each finishes — what a
//! comparison's machine-hour cap counts (each segment weighted by the share of the cores its run
//! used, from the run's `legs.csv`) and what the report gives as hours per run.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::legs::read_legs;

/// Wall time of each run segment a comparison's driver ran, appended as it finishes.
pub const WALL_FILE: &str = "wall.csv";
/// One row of `wall.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallRow {
    pub method: String,
    pub seed: u64,
    /// Seconds of wall time of this segment: training, its evaluations, post-run evaluations.
    pub wall_s: f64,
}

/// Appends a row to `dir/wall.csv` (writing the header first when the file is new).
pub fn append_wall(dir: &Path, row: &WallRow) -> Result<()> {
    let path = dir.join(WALL_FILE);
    let fresh = !path.is_file();
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .with_context(|| format!("while opening {}", path.display()))?;
    let mut w = csv::WriterBuilder::new()
        .has_headers(fresh)
        .from_writer(file);
    w.serialize(row)?;
    w.flush()?;
    w.into_inner()
        .map_err(|e| anyhow::anyhow!("while writing {}: {e}", path.display()))?
        .sync_data()?;
    Ok(())
}

/// The rows of `dir/wall.csv` (none when it does not exist; a half-written last row skipped).
pub fn read_wall(dir: &Path) -> Result<Vec<WallRow>> {
    let path = dir.join(WALL_FILE);
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let mut r = csv::Reader::from_path(&path)?;
    Ok(r.deserialize().filter_map(|row| row.ok()).collect())
}

/// Hours of the machine the runs of the comparison in `dir` have taken so far: each segment's
/// wall time × the share of the machine's cores its run used (`run.threads` ÷ cores of the
/// run's last leg in `legs.csv`; the whole machine where no leg says). Two one-thread runs side
/// by side on a 2-core machine take one machine-hour an hour, as one two-thread run does.
pub fn machine_hours(dir: &Path) -> Result<f64> {
    let shares = core_shares(&dir.join("runs"));
    Ok(read_wall(dir)?
        .iter()
        .map(|r| {
            let share = shares.get(&(r.method.clone(), r.seed)).copied();
            r.wall_s * share.unwrap_or(1.0)
        })
        .sum::<f64>()
        / 3600.0)
}

/// Per (method, seed) of the run directories in `runs_dir` (`<method>__<config>__seed<k>__…`),
/// the share of its machine's cores its last leg ran on (`threads` 0 = every core).
fn core_shares(runs_dir: &Path) -> HashMap<(String, u64), f64> {
    let mut shares = HashMap::new();
    let Ok(entries) = std::fs::read_dir(runs_dir) else {
        return shares;
    };
    for path in entries.filter_map(|e| e.ok().map(|e| e.path())) {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let parts: Vec<&str> = name.split("__").collect();
        let [method, _config, seed, _stamp, ..] = parts[..] else {
            continue;
        };
        let Some(seed) = seed
            .strip_prefix("seed")
            .and_then(|k| k.parse::<u64>().ok())
        else {
            continue;
        };
        if let Some(leg) = read_legs(&path).ok().and_then(|legs| legs.last().cloned()) {
            let cores = leg.cores.max(1) as f64;
            let threads = if leg.threads <= 0 {
                cores
            } else {
                (leg.threads as f64).min(cores)
            };
            shares.insert((method.to_string(), seed), threads / cores);
        }
    }
    shares
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_append_read_back_and_sum_to_machine_hours_past_a_torn_last_row() {
        let dir = tempfile::tempdir().unwrap();
        assert!(read_wall(dir.path()).unwrap().is_empty());
        for (seed, wall_s) in [(1, 1800.0), (2, 5400.0)] {
            let row = WallRow {
                method: "hf-noncl".into(),
                seed,
                wall_s,
            };
            append_wall(dir.path(), &row).unwrap();
        }
        let path = dir.path().join(WALL_FILE);
        let mut text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().next(), Some("method,seed,wall_s"));
        text.push_str("hf-noncl,3,");
        std::fs::write(&path, text).unwrap();
        let rows = read_wall(dir.path()).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].seed, 2);
        assert!((machine_hours(dir.path()).unwrap() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_run_on_part_of_the_machine_takes_that_share_of_its_hours() {
        let dir = tempfile::tempdir().unwrap();
        let runs = dir.path().join("runs");
        // hf-noncl seed 1: a one-thread leg on this machine, then a resumed one-thread leg;
        // seed 2: run.threads = 0 (every core); ficl seed 1: no leg recorded.
        let leg = |run: &str, threads: i64| {
            let d = runs.join(run);
            std::fs::create_dir_all(&d).unwrap();
            crate::legs::Leg::begin(1.0)
                .end(&d, "budget", threads)
                .unwrap();
        };
        leg("hf-noncl__cmp__seed1__20260101T000000Z", 1);
        leg("hf-noncl__cmp__seed1__20260101T000000Z", 1);
        leg("hf-noncl__cmp__seed2__20260101T000000Z", 0);
        std::fs::create_dir_all(runs.join("ficl__cmp__seed1__20260101T000000Z")).unwrap();
        for (method, seed, wall_s) in [
            ("hf-noncl", 1, 3600.0),
            ("hf-noncl", 2, 3600.0),
            ("ficl", 1, 3600.0),
        ] {
            let row = WallRow {
                method: method.into(),
                seed,
                wall_s,
            };
            append_wall(dir.path(), &row).unwrap();
        }
        let cores = crate::machine::Machine::current().cores.max(1) as f64;
        let expected = 1.0 / cores + 1.0 + 1.0;
        assert!(
            (machine_hours(dir.path()).unwrap() - expected).abs() < 1e-12,
            "{cores} cores"
        );
    }
}
