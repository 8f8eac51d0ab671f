//! `heldout.csv`: a run's checkpoints measured again on held-out episodes (docs/method.md §9.3),
//! one row per checkpoint × camera condition. The engine's `heldout` module plays the episodes;
//! the report reads the rows.

use std::path::Path;

use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::metrics::{read_derived, write_derived};

/// The checkpoints a run's held-out evaluation measures by default.
pub const HELDOUT_CHECKPOINTS: [&str; 2] = ["best_return", "last"];

/// What the policy is shown in a held-out evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Condition {
    CameraOn,
    CameraBlank,
    NoWorker,
}

impl Condition {
    pub const ALL: [Condition; 3] = [
        Condition::CameraOn,
        Condition::CameraBlank,
        Condition::NoWorker,
    ];

    /// Its name in `heldout.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Condition::CameraOn => "camera_on",
            Condition::CameraBlank => "camera_blank",
            Condition::NoWorker => "no_worker",
        }
    }
}

/// One row of `heldout.csv`: a checkpoint in one condition. Columns are the field names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldoutRow {
    pub checkpoint: String,
    /// [`Condition::name`].
    pub condition: String,
    pub episodes: u64,
    /// Episodes that reached the goal.
    pub successes: u64,
    pub success_rate: f64,
    /// Wilson 95% interval of the success rate.
    pub success_lo: f64,
    pub success_hi: f64,
    pub mean_return: f64,
    /// Standard error of the mean return (sample sd / √episodes).
    pub se_return: f64,
    pub mean_frac_tmax: f64,
    pub mean_length: f64,
    /// The seed the episodes' environments were drawn with (the same in every row of a run).
    pub seed: u64,
}

/// Writes `heldout.csv` (atomically).
pub fn write_heldout(path: &Path, rows: &[HeldoutRow]) -> Result<()> {
    write_derived(path, rows)
}

/// Reads `heldout.csv`.
pub fn read_heldout(path: &Path) -> Result<Vec<HeldoutRow>> {
    read_derived(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_row_per_checkpoint_and_condition_survives_the_file_under_the_conditions_names() {
        let rows: Vec<HeldoutRow> = HELDOUT_CHECKPOINTS
            .iter()
            .flat_map(|ck| {
                Condition::ALL.iter().map(move |c| HeldoutRow {
                    checkpoint: ck.to_string(),
                    condition: c.name().to_string(),
                    episodes: 100,
                    successes: 13,
                    success_rate: 0.13,
                    success_lo: 0.0776,
                    success_hi: 0.2098,
                    mean_return: 0.0296,
                    se_return: 0.002,
                    mean_frac_tmax: 0.9,
                    mean_length: 355.5,
                    seed: 42,
                })
            })
            .collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("heldout.csv");
        write_heldout(&path, &rows).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("checkpoint,condition,episodes,successes,success_rate,"));
        let conditions: Vec<&str> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap())
            .collect();
        assert_eq!(
            conditions,
            [
                "camera_on",
                "camera_blank",
                "no_worker",
                "camera_on",
                "camera_blank",
                "no_worker"
            ]
        );
        assert_eq!(read_heldout(&path).unwrap(), rows);
    }
}
