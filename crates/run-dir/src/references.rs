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
