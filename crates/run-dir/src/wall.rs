//! `wall.csv`, in a comparison's folder: the wall time of every run segment its driver ran
//! (training, its evaluations and the post-run evaluations), appended as each finishes — what a
//! comparison's machine-hour cap counts and what the report gives as hours per run.

use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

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

/// Hours of wall time the runs of the comparison in `dir` have taken so far.
pub fn machine_hours(dir: &Path) -> Result<f64> {
    Ok(read_wall(dir)?.iter().map(|r| r.wall_s).sum::<f64>() / 3600.0)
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
}
