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
