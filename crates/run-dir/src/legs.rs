//! `legs.csv`: one row per leg of a run (its start, or a resume, up to where it stopped): when
//! it started, its wall seconds, how it ended, and a figure of the machine's speed taken as it
//! started — GFLOP/s of a 512³ f32 matrix product on one thread — with the host it ran on.
//! Modelled costs make runs comparable across machines, but the machine-hours a campaign takes
//! and any measured figure depend on the machine, and the VMs these runs share differ 2–3× in
//! speed from one day to the next: this is how a reader tells them apart. A leg killed outright
//! (SIGKILL, a lost host) leaves no row; the comparison's `wall.csv` counts cells, not legs.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::durable::AppendFile;
use crate::layout::utc_timestamp;
use crate::machine::Machine;

/// The file, in the run directory.
pub const LEGS_FILE: &str = "legs.csv";

/// One row of `legs.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LegRow {
    pub started_utc: String,
    /// Wall seconds from the start of the leg to the end of its training (post-run
    /// evaluations, which `wall.csv` counts, excluded).
    pub wall_s: f64,
    pub stop_reason: String,
    /// GFLOP/s of a 512×512 by 512×512 f32 product on one thread as the leg started (NaN when
    /// it could not be measured).
    pub sgemm_gflops_1t: f64,
    /// `run.threads` of the leg.
    pub threads: i64,
    pub hostname: String,
    pub cores: usize,
    pub cpu_model: String,
}

/// A leg in progress.
pub struct Leg {
    started: Instant,
    started_utc: String,
    sgemm_gflops_1t: f64,
}

impl Leg {
    /// Starts the clock; `sgemm_gflops_1t` is the machine's speed figure, taken by the engine
    /// as the leg starts (NaN when it could not be measured).
    pub fn begin(sgemm_gflops_1t: f64) -> Leg {
        Leg {
            started: Instant::now(),
            started_utc: utc_timestamp(std::time::SystemTime::now()),
            sgemm_gflops_1t,
        }
    }

    /// Appends the leg's row to `dir/legs.csv`.
    pub fn end(self, dir: &Path, stop_reason: &str, threads: i64) -> Result<()> {
        let machine = Machine::current();
        let row = LegRow {
            started_utc: self.started_utc,
            wall_s: self.started.elapsed().as_secs_f64(),
            stop_reason: stop_reason.to_string(),
            sgemm_gflops_1t: self.sgemm_gflops_1t,
            threads,
            hostname: machine.hostname,
            cores: machine.cores,
            cpu_model: machine.cpu_model,
        };
        let path = dir.join(LEGS_FILE);
        let fresh = !path.is_file();
        let mut w = csv::WriterBuilder::new()
            .has_headers(fresh)
            .from_writer(Vec::new());
        w.serialize(&row)?;
        let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut file = if fresh {
            AppendFile::create(&path, &[])?
        } else {
            AppendFile::open(&path)?
        };
        file.append(&bytes)?;
        file.sync()
    }
}

/// The rows of `dir/legs.csv` (none when it does not exist; a torn last row skipped).
pub fn read_legs(dir: &Path) -> Result<Vec<LegRow>> {
    let path = dir.join(LEGS_FILE);
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let mut r = csv::Reader::from_path(&path)?;
    Ok(r.deserialize().filter_map(|row| row.ok()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_leg_appends_a_row_with_its_speed_figure() {
        let dir = tempfile::tempdir().unwrap();
        Leg::begin(41.5).end(dir.path(), "interrupted", 1).unwrap();
        Leg::begin(f64::NAN)
            .end(dir.path(), "budget: env_steps", 2)
            .unwrap();
        let rows = read_legs(dir.path()).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].stop_reason, "interrupted");
        assert_eq!(rows[1].threads, 2);
        assert_eq!(rows[0].sgemm_gflops_1t, 41.5);
        assert!(
            rows[1].sgemm_gflops_1t.is_nan(),
            "a figure not measured reads back as NaN"
        );
        for r in &rows {
            assert!(r.wall_s >= 0.0 && r.cores >= 1);
        }
        let text = std::fs::read_to_string(dir.path().join(LEGS_FILE)).unwrap();
        assert_eq!(text.lines().next().unwrap().split(',').count(), 8, "{text}");
        assert_eq!(text.lines().count(), 3, "one header, two rows");
    }
}
