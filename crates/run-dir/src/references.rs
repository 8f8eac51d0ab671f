//! `references.csv`: the scripted blind and oracle policies on every task of a scenario (`ficl
//! reference`), one row per policy × task. The engine's `references` module flies them; the
//! report reads the rows.

use std::path::Path;

use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::metrics::{read_derived, write_derived};

/// The file `ficl reference` writes into its output folder, and `ficl report` reads from a
/// comparison folder.
pub const REFERENCES_FILE: &str = "references.csv";

/// One row of `references.csv`: a policy on one task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceRow {
    pub policy: String,
    pub difficulty: String,
    pub fidelity: String,
    pub episodes: u64,
    pub successes: u64,
    pub success_rate: f64,
    /// Wilson 95% interval of the success rate.
    pub success_lo: f64,
    pub success_hi: f64,
    pub mean_return: f64,
    pub se_return: f64,
    /// Mean episode length, steps.
    pub mean_length: f64,
    /// Mean Tmax of the episodes, steps.
    pub mean_time_limit: f64,
    /// Episodes in which the oracle saw the vest (0 for the blind search).
    pub detections: u64,
    /// The search flown: pattern (`spiral`, `sweep`), leg spacing, extent, speed (m, m, m/s).
    pub pattern: String,
    pub spacing: f64,
    pub extent: f64,
    pub speed: f64,
    /// The oracle's detection threshold, vest pixels (0 for the blind search).
    pub min_pixels: u64,
    pub seed: u64,
    /// The camera pitch held during the search, degrees (files from before it: level, 0).
    #[serde(default)]
    pub camera_pitch_deg: f64,
}

/// Writes `references.csv` (atomically).
pub fn write_references(path: &Path, rows: &[ReferenceRow]) -> Result<()> {
    write_derived(path, rows)
}

/// Reads `references.csv`.
pub fn read_references(path: &Path) -> Result<Vec<ReferenceRow>> {
    read_derived(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(policy: &str, pitch: f64) -> ReferenceRow {
        ReferenceRow {
            policy: policy.into(),
            difficulty: "far".into(),
            fidelity: "HF".into(),
            episodes: 200,
            successes: 52,
            success_rate: 0.26,
            success_lo: 0.2,
            success_hi: 0.33,
            mean_return: 0.031,
            se_return: 0.004,
            mean_length: 310.0,
            mean_time_limit: 400.0,
            detections: 0,
            pattern: "spiral".into(),
            spacing: 12.0,
            extent: 30.0,
            speed: 30.0,
            min_pixels: 0,
            seed: 7,
            camera_pitch_deg: pitch,
        }
    }

    #[test]
    fn rows_survive_the_file_and_a_file_without_the_pitch_column_reads_as_level() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(REFERENCES_FILE);
        let rows = vec![row("blind", 0.0), row("oracle", -30.0)];
        write_references(&path, &rows).unwrap();
        assert_eq!(read_references(&path).unwrap(), rows);
        // A file written before the column existed: the same rows, the last column cut off.
        let text = std::fs::read_to_string(&path).unwrap();
        let older: String = text
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
            .collect();
        assert!(older.lines().next().unwrap().ends_with(",seed"), "{older}");
        std::fs::write(&path, older).unwrap();
        let back = read_references(&path).unwrap();
        assert_eq!(back[1].camera_pitch_deg, 0.0);
        assert_eq!(back[1].policy, "oracle");
    }
}
