//! The run directory: its layout, its name, and atomic writes.
//!
//! ```text
//! runs/<method>__<config-name>__seed<k>__<timestamp>/
//!   config.toml        fully resolved config, written before training starts
//!   iterations.csv     one row per outer iteration (see `metrics`)
//!   eval.csv           one row per evaluation on the target task
//!   checkpoints/       best_return.ckpt, best_frac_tmax.ckpt, last.ckpt (atomic)
//!   summary.json       convergence points and totals (see `summary`)
//!   generalisation.csv written by `ficl eval`: a checkpoint on every task
//!   heldout.csv        best_return and last on held-out episodes, three camera conditions
//! ```
//! The timestamp is UTC, `YYYYMMDDTHHMMSSZ`; a name already taken gets `-2`, `-3`, … appended.
//! The run loop writes these files through this crate (ARCHITECTURE.md).

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::machine::Machine;

/// Names of the files of a run directory.
pub const CONFIG_FILE: &str = "config.toml";
pub const ITERATIONS_FILE: &str = "iterations.csv";
pub const EVAL_FILE: &str = "eval.csv";
/// A gated teacher's evaluations of its current stage (`metrics::GateRow`).
pub const GATE_FILE: &str = "gate.csv";
/// Each iteration's decisions per task (`metrics::TaskStepsRow`).
pub const TASK_STEPS_FILE: &str = "task_steps.csv";
pub const TEACHER_FILE: &str = "teacher.csv";
pub const SUMMARY_FILE: &str = "summary.json";
pub const GENERALISATION_FILE: &str = "generalisation.csv";
pub const VISION_FILE: &str = "vision.csv";
pub const TRAJECTORIES_FILE: &str = "trajectories.csv";
pub const HELDOUT_FILE: &str = "heldout.csv";
pub const CHECKPOINT_DIR: &str = "checkpoints";
/// The three checkpoints a run keeps.
pub const CHECKPOINTS: [&str; 3] = ["best_return", "best_frac_tmax", "last"];

/// `compare.json`, the manifest of a comparison folder (`<out>/<name>/`, holding `runs/` and
/// the report): what `ficl compare` was asked to run, where, and what the report declares.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompareManifest {
    pub name: String,
    /// Every method label, in the config's order (the report's order).
    pub methods: Vec<String>,
    pub seeds: Vec<u64>,
    /// The compare config it was made from.
    pub source: String,
    pub machine: Machine,
    /// The report's thresholds (`[report]`); manifests written before it take the defaults.
    #[serde(default)]
    pub report: ReportSection,
    /// Whether the methods are a sweep's variants (`[sweep]`): the report then ranks them.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub sweep: bool,
}

/// A run directory on disk.
#[derive(Clone, Debug)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// Creates `out/<method>__<config>__seed<k>__<timestamp>/` and its `checkpoints/`.
    pub fn create(out: &Path, method: &str, config_name: &str, seed: u64) -> Result<RunDir> {
        std::fs::create_dir_all(out)
            .with_context(|| format!("while creating output folder {}", out.display()))?;
        let base = format!(
            "{method}__{config_name}__seed{seed}__{}",
            utc_timestamp(SystemTime::now())
        );
        // `create_dir` fails on a name taken meanwhile, so two runs started in the same second
        // (two Slurm tasks, say) never share a directory.
        let mut root = out.join(&base);
        let mut k = 2;
        loop {
            match std::fs::create_dir(&root) {
                Ok(()) => break,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    root = out.join(format!("{base}-{k}"));
                    k += 1;
                }
                Err(e) => {
                    return Err(e).with_context(|| format!("while creating {}", root.display()))
                }
            }
        }
        std::fs::create_dir(root.join(CHECKPOINT_DIR))?;
        Ok(RunDir { root })
    }

    /// Opens an existing run directory (one with a `config.toml`).
    pub fn open(path: &Path) -> Result<RunDir> {
        if !path.join(CONFIG_FILE).is_file() {
            bail!(
                "{} is not a run directory (no {CONFIG_FILE})",
                path.display()
            );
        }
        std::fs::create_dir_all(path.join(CHECKPOINT_DIR))?;
        Ok(RunDir {
            root: path.to_path_buf(),
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }
    pub fn config(&self) -> PathBuf {
        self.root.join(CONFIG_FILE)
    }
    pub fn iterations(&self) -> PathBuf {
        self.root.join(ITERATIONS_FILE)
    }
    pub fn vision(&self) -> PathBuf {
        self.root.join(VISION_FILE)
    }
    pub fn trajectories(&self) -> PathBuf {
        self.root.join(TRAJECTORIES_FILE)
    }
    pub fn teacher(&self) -> PathBuf {
        self.root.join(TEACHER_FILE)
    }
    pub fn eval(&self) -> PathBuf {
        self.root.join(EVAL_FILE)
    }
    pub fn summary(&self) -> PathBuf {
        self.root.join(SUMMARY_FILE)
    }
    pub fn generalisation(&self) -> PathBuf {
        self.root.join(GENERALISATION_FILE)
    }
    /// `checkpoints/<name>.ckpt`.
    pub fn checkpoint(&self, name: &str) -> PathBuf {
        self.root.join(CHECKPOINT_DIR).join(format!("{name}.ckpt"))
    }
}

/// Writes `bytes` to `path` atomically and durably: a temp file in the same folder, fsync,
/// rename, fsync of the folder (`durable::write_atomic`). A reader (or a crash, or a power
/// loss) sees the old file or the new one, never half of one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::durable::write_atomic(path, bytes)
}

/// `YYYYMMDDTHHMMSSZ` for a system time (UTC, proleptic Gregorian).
pub fn utc_timestamp(t: SystemTime) -> String {
    let secs = t
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Days since 1970-01-01 → (year, month, day); Howard Hinnant's `civil_from_days`.
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

/// `[report]`: the thresholds of the report's headline (docs/method.md §9.5), cost to the first
/// evaluation whose trailing 3-evaluation average reaches each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSection {
    /// Target-task mean return thresholds. Default `[0.03, 0.06]`: 0.25 and 0.5 × the ≈ 0.12
    /// an episode that reaches the goal earns (the 0.1 goal bonus plus ~0.02 of approach).
    pub return_thresholds: Vec<f64>,
    /// Target-task success-rate thresholds. Default `[0.25, 0.5]`.
    pub success_thresholds: Vec<f64>,
    /// Also the probability that each arm reaches each threshold cheaper than each other
    /// (censored seeds never win), with bootstrap intervals. Default false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub p_cheaper: bool,
    /// Also the area under the success-rate curve up to the common budget. Default false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub success_area: bool,
    /// Also the share of each arm's training decisions per task, over the run and as a
    /// figure. Default false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub task_shares: bool,
    /// The analysis declared primary, put first in the report. None by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub primary: Option<PrimaryAnalysis>,
}

/// `[report.primary]`: the comparison's primary analysis (e.g. docs/method.md §10.3) — the cost
/// to some of the declared thresholds in one cost regime, and the probability that one arm
/// reaches each cheaper than every other arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrimaryAnalysis {
    /// The cost regime whose seconds are compared: "measured", "thesis" or "fixed".
    pub regime: String,
    /// The method label whose P(cheaper) against each other arm is reported.
    pub reference: String,
    /// Success-rate thresholds, each one of `report.success_thresholds`.
    #[serde(default)]
    pub success_thresholds: Vec<f64>,
    /// Return thresholds, each one of `report.return_thresholds`.
    #[serde(default)]
    pub return_thresholds: Vec<f64>,
}

/// The cost regimes' names as a run's `config.toml` resolves them.
pub const REGIME_NAMES: [&str; 3] = ["measured", "thesis", "fixed"];

impl ReportSection {
    /// Every threshold finite, success rates within [0, 1].
    pub fn validate(&self) -> Result<()> {
        for (i, &t) in self.return_thresholds.iter().enumerate() {
            if !t.is_finite() {
                bail!("report.return_thresholds[{i}] must be finite (got {t})");
            }
        }
        for (i, &t) in self.success_thresholds.iter().enumerate() {
            if !(0.0..=1.0).contains(&t) {
                bail!("report.success_thresholds[{i}] must be in [0, 1] (got {t})");
            }
        }
        if let Some(p) = &self.primary {
            if !REGIME_NAMES.contains(&p.regime.as_str()) {
                bail!(
                    "report.primary.regime = {:?}: expected one of {REGIME_NAMES:?}",
                    p.regime
                );
            }
            let declared = [
                (
                    "success_thresholds",
                    &p.success_thresholds,
                    &self.success_thresholds,
                ),
                (
                    "return_thresholds",
                    &p.return_thresholds,
                    &self.return_thresholds,
                ),
            ];
            for (key, primary, all) in declared {
                for (i, t) in primary.iter().enumerate() {
                    if !all.contains(t) {
                        bail!("report.primary.{key}[{i}] = {t} is not one of report.{key} {all:?}: the primary analysis picks among the declared thresholds");
                    }
                }
            }
            if p.success_thresholds.is_empty() && p.return_thresholds.is_empty() {
                bail!("report.primary names no threshold: set success_thresholds or return_thresholds");
            }
        }
        Ok(())
    }
}

impl Default for ReportSection {
    fn default() -> Self {
        ReportSection {
            return_thresholds: vec![0.03, 0.06],
            success_thresholds: vec![0.25, 0.5],
            p_cheaper: false,
            success_area: false,
            task_shares: false,
            primary: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_primary_analysis_picks_among_the_declared_thresholds() {
        let with = |primary: PrimaryAnalysis| ReportSection {
            success_thresholds: vec![0.5, 0.8],
            primary: Some(primary),
            ..ReportSection::default()
        };
        let primary = PrimaryAnalysis {
            regime: "thesis".into(),
            reference: "ficl".into(),
            success_thresholds: vec![0.8, 0.5],
            return_thresholds: vec![0.06],
        };
        with(primary.clone()).validate().unwrap();
        let err = |p: PrimaryAnalysis| with(p).validate().unwrap_err().to_string();
        let e = err(PrimaryAnalysis {
            success_thresholds: vec![0.5, 0.7],
            ..primary.clone()
        });
        assert!(
            e.contains("report.primary.success_thresholds[1] = 0.7") && e.contains("[0.5, 0.8]"),
            "{e}"
        );
        let e = err(PrimaryAnalysis {
            return_thresholds: vec![0.1],
            ..primary.clone()
        });
        assert!(
            e.contains("report.primary.return_thresholds[0] = 0.1"),
            "{e}"
        );
        let e = err(PrimaryAnalysis {
            regime: "modelled".into(),
            ..primary.clone()
        });
        assert!(
            e.contains("report.primary.regime = \"modelled\"") && e.contains("\"thesis\""),
            "{e}"
        );
        let e = err(PrimaryAnalysis {
            success_thresholds: vec![],
            return_thresholds: vec![],
            ..primary
        });
        assert!(e.contains("names no threshold"), "{e}");
    }

    #[test]
    fn timestamps_are_utc_calendar_dates() {
        assert_eq!(utc_timestamp(UNIX_EPOCH), "19700101T000000Z");
        // 2000-02-29 12:34:56 UTC = 951827696
        let t = UNIX_EPOCH + Duration::from_secs(951_827_696);
        assert_eq!(utc_timestamp(t), "20000229T123456Z");
        // 2026-12-13 00:00:00 UTC = 1797120000
        let t = UNIX_EPOCH + Duration::from_secs(1_797_120_000);
        assert_eq!(utc_timestamp(t), "20261213T000000Z");
    }

    #[test]
    fn run_dirs_are_unique_and_laid_out() {
        let dir = tempfile::tempdir().unwrap();
        let a = RunDir::create(dir.path(), "ficl", "smoke", 3).unwrap();
        let b = RunDir::create(dir.path(), "ficl", "smoke", 3).unwrap();
        assert_ne!(a.root(), b.root());
        let name = a.root().file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with("ficl__smoke__seed3__"), "{name}");
        assert!(a.root().join("checkpoints").is_dir());
        assert!(a.checkpoint("last").ends_with("checkpoints/last.ckpt"));
        assert!(RunDir::open(a.root()).is_err(), "no config.toml yet");
    }
}
