//! Run checkpoints: the runner's own state plus the student's bytes, in one atomically written file.
//!
//! Layout: `b"FICLCKPT"`, a little-endian `u32` format version (1), a `u64` byte length of a JSON
//! document ([`RunnerState`]), that document, then the student's bytes to the end of the file.
//! One file (not two) so that the runner state and the parameters can never disagree after a
//! crash. The teacher is not stored: on resume it is rebuilt by replaying `teacher.csv`, which
//! holds every outcome it ever observed (teachers are deterministic given their outcomes).

use anyhow::{bail, Context, Result};
use ficl_core::vec_env::EpisodeSnapshot;
use serde::{Deserialize, Serialize};

const MAGIC: &[u8; 8] = b"FICLCKPT";
const VERSION: u32 = 1;

/// Where the outer loop stood after an iteration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunnerState {
    /// Outer iterations completed (the next one is `iteration + 1`).
    pub iteration: u64,
    pub cum_steps: u64,
    pub cum_episodes: u64,
    pub cum_sample_s: f64,
    pub cum_update_s: f64,
    /// Word position of the teacher-sampling RNG (ChaCha8, a `u128` as a decimal string).
    pub rng_word_pos: String,
    /// Best evaluation so far: (mean return, iteration) and (mean fraction of Tmax, iteration).
    pub best_return: Option<(f64, u64)>,
    pub best_frac_tmax: Option<(f64, u64)>,
    /// Iteration of the last evaluation written to eval.csv.
    pub last_eval: Option<u64>,
    /// Episode schedule: the training environments' episodes in progress, which continue
    /// across iterations (empty for the iteration schedule, whose iterations end with them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub envs: Vec<EpisodeSnapshot>,
}

/// Serialises a checkpoint.
pub fn encode(state: &RunnerState, student: &[u8]) -> Vec<u8> {
    let json = serde_json::to_vec(state).unwrap_or_default();
    let mut out = Vec::with_capacity(20 + json.len() + student.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(student);
    out
}

/// Parses a checkpoint into the runner state and the student's bytes.
pub fn decode(bytes: &[u8]) -> Result<(RunnerState, &[u8])> {
    if bytes.len() < 20 || &bytes[..8] != MAGIC {
        bail!("not a FICL run checkpoint (bad magic)");
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or_default());
    if version != VERSION {
        bail!("checkpoint format version {version}, this build reads {VERSION}");
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().unwrap_or_default()) as usize;
    let end = 20usize.checked_add(len).filter(|&e| e <= bytes.len());
    let Some(end) = end else {
        bail!("checkpoint truncated")
    };
    let state: RunnerState = serde_json::from_slice(&bytes[20..end]).context("checkpoint state")?;
    Ok((state, &bytes[end..]))
}

/// Reads and decodes a checkpoint file; returns the state and the student's bytes.
pub fn read(path: &std::path::Path) -> Result<(RunnerState, Vec<u8>)> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("while reading checkpoint {}", path.display()))?;
    let (state, student) =
        decode(&bytes).with_context(|| format!("in checkpoint {}", path.display()))?;
    Ok((state, student.to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_corruption() {
        let s = RunnerState {
            iteration: 7,
            cum_steps: 1234,
            rng_word_pos: "99".into(),
            best_return: Some((0.5, 5)),
            ..RunnerState::default()
        };
        let bytes = encode(&s, b"params");
        let (back, student) = decode(&bytes).unwrap();
        assert_eq!(back, s);
        assert_eq!(student, b"params");
        assert!(decode(&bytes[..15]).is_err());
        assert!(decode(b"NOTACKPTxxxxxxxxxxxxxxxx")
            .unwrap_err()
            .to_string()
            .contains("bad magic"));
        let mut cut = bytes.clone();
        cut.truncate(25);
        assert!(decode(&cut).is_err());
    }
}

#[cfg(test)]
mod format_1 {
    //! `tests/fixtures/v1-run/` is a run directory written by the format-1 code (the commit
    //! before format 2): the iteration schedule of the test environment, fixed costs, stopped
    //! after 3 of 7 iterations.
    use std::path::Path;

    use crate::config::Budget;
    use crate::runner::{run, RunOptions, Start};
    use crate::test_support::{config, setup, NudgeStudent};

    fn fixture() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/v1-run")
    }

    fn seven() -> Budget {
        Budget {
            iterations: Some(7),
            ..Budget::default()
        }
    }

    #[test]
    fn a_format_1_checkpoint_still_loads() {
        let bytes = std::fs::read(fixture().join("checkpoints/last.ckpt")).unwrap();
        assert_eq!(
            &bytes[8..12],
            &1u32.to_le_bytes(),
            "the fixture is format 1"
        );
        let (state, student) = super::decode(&bytes).unwrap();
        assert_eq!(state.iteration, 3);
        assert_eq!(state.last_eval, Some(2));
        assert_eq!(
            student.len(),
            28,
            "the test student's w, RNG position and update count"
        );
    }

    #[test]
    fn a_format_1_run_resumes_to_the_uninterrupted_result() {
        let whole = tempfile::tempdir().unwrap();
        let full = run(
            setup(config(seven(), true), NudgeStudent::new(1)),
            Start::Fresh(whole.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let copy = tempfile::tempdir().unwrap();
        let dir = copy.path().join("run");
        std::fs::create_dir_all(dir.join("checkpoints")).unwrap();
        for f in [
            "config.toml",
            "iterations.csv",
            "teacher.csv",
            "eval.csv",
            "summary.json",
        ] {
            std::fs::copy(fixture().join(f), dir.join(f)).unwrap();
        }
        for c in ["last", "best_return", "best_frac_tmax"] {
            let f = format!("checkpoints/{c}.ckpt");
            std::fs::copy(fixture().join(&f), dir.join(&f)).unwrap();
        }
        // The same student seed: its checkpoint holds its RNG's position, not its seed.
        let resumed = run(
            setup(config(seven(), true), NudgeStudent::new(1)),
            Start::Resume(dir.clone()),
            RunOptions::default(),
        )
        .unwrap();
        for f in ["iterations.csv", "teacher.csv", "eval.csv"] {
            let a = std::fs::read_to_string(full.dir.join(f)).unwrap();
            let b = std::fs::read_to_string(resumed.dir.join(f)).unwrap();
            assert_eq!(a, b, "{f}");
        }
        // What it writes from now on is format 2.
        let bytes = std::fs::read(dir.join("checkpoints/last.ckpt")).unwrap();
        assert_eq!(&bytes[8..12], &super::VERSION.to_le_bytes());
    }
}
