//! Run checkpoints: the runner's own state plus the student's bytes, in one atomically written
//! file with a whole-file checksum.
//!
//! Format 2 (written): `b"FICLCKPT"`, a little-endian `u32` format version (2), a `u64` byte
//! length of a JSON document ([`RunnerState`]), a `u64` byte length of the student's bytes, the
//! document, the student's bytes, and a `u32` CRC-32C (Castagnoli) of every byte before it.
//! Format 1 (still read, never written) had no student length and no checksum: the student's
//! bytes ran to the end of the file.
//!
//! One file (not two) so that the runner state and the parameters can never disagree after a
//! crash; the checksum so that a truncated or bit-flipped file is an error naming the file, not
//! a run that goes on from corrupt parameters (CRC-32C detects every burst of up to 32 flipped
//! bits). The teacher is not stored: on resume it is rebuilt by replaying `teacher.csv`, which
//! holds every outcome it ever observed (teachers are deterministic given their outcomes).
//!
//! A later format (a new optimiser state in the student's bytes, say) bumps [`VERSION`], keeps
//! [`decode`] reading the older ones, and adds a fixture of the old format to the tests.

use anyhow::{bail, Context, Result};
use ficl_core::vec_env::EpisodeSnapshot;
use serde::{Deserialize, Serialize};

const MAGIC: &[u8; 8] = b"FICLCKPT";
/// The format this build writes.
pub const VERSION: u32 = 2;
/// Magic, version, state length, student length.
const HEADER_V2: usize = 8 + 4 + 8 + 8;
const HEADER_V1: usize = 8 + 4 + 8;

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

/// Serialises a checkpoint (format [`VERSION`]).
pub fn encode(state: &RunnerState, student: &[u8]) -> Vec<u8> {
    let json = serde_json::to_vec(state).unwrap_or_default();
    let mut out = Vec::with_capacity(HEADER_V2 + json.len() + student.len() + 4);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(&(student.len() as u64).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(student);
    let crc = crc32c::crc32c(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(bytes: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?))
}

/// Parses a checkpoint (format 1 or 2) into the runner state and the student's bytes. A file
/// cut short, with bytes past its end, or whose checksum does not match is an error that says
/// which; nothing here panics on any input.
pub fn decode(bytes: &[u8]) -> Result<(RunnerState, &[u8])> {
    if bytes.get(..8) != Some(MAGIC.as_slice()) {
        bail!("not a FICL run checkpoint (bad magic)");
    }
    let Some(version) = u32_at(bytes, 8) else {
        bail!(
            "checkpoint truncated: {} bytes, shorter than its header",
            bytes.len()
        )
    };
    let (json, student) = match version {
        1 => {
            let Some(len) = u64_at(bytes, 12) else {
                bail!(
                    "checkpoint truncated: {} bytes, shorter than its header",
                    bytes.len()
                )
            };
            let end = usize::try_from(len)
                .ok()
                .and_then(|l| HEADER_V1.checked_add(l))
                .filter(|&e| e <= bytes.len());
            let Some(end) = end else {
                bail!(
                    "checkpoint truncated: {} bytes, its state alone announces {len}",
                    bytes.len()
                )
            };
            (&bytes[HEADER_V1..end], &bytes[end..])
        }
        2 => {
            let (Some(json_len), Some(student_len)) = (u64_at(bytes, 12), u64_at(bytes, 20)) else {
                bail!(
                    "checkpoint truncated: {} bytes, shorter than its header",
                    bytes.len()
                )
            };
            let total = [json_len, student_len, (HEADER_V2 + 4) as u64]
                .iter()
                .try_fold(0u64, |acc, &x| acc.checked_add(x));
            let Some(total) = total.and_then(|t| usize::try_from(t).ok()) else {
                bail!(
                    "checkpoint header is corrupt (lengths {json_len} and {student_len} overflow)"
                )
            };
            if bytes.len() < total {
                bail!(
                    "checkpoint truncated: {} of the {total} bytes its header announces",
                    bytes.len()
                );
            }
            if bytes.len() > total {
                bail!(
                    "checkpoint has {} bytes past the {total} its header announces: corrupt",
                    bytes.len() - total
                );
            }
            let body = &bytes[..total - 4];
            let stored = u32_at(bytes, total - 4).unwrap_or_default();
            let computed = crc32c::crc32c(body);
            if stored != computed {
                bail!(
                    "checkpoint is corrupt: its checksum does not match (stored {stored:#010x}, computed {computed:#010x}); resume from another copy or start again"
                );
            }
            let json_end = HEADER_V2 + json_len as usize;
            (&body[HEADER_V2..json_end], &body[json_end..])
        }
        v => bail!("checkpoint format version {v}; this build reads 1 and {VERSION}"),
    };
    let state: RunnerState = serde_json::from_slice(json).context("checkpoint state")?;
    Ok((state, student))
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

    #[test]
    fn every_truncation_and_every_bit_flip_is_an_error_that_says_so() {
        let s = RunnerState {
            iteration: 4,
            rng_word_pos: "7".into(),
            ..RunnerState::default()
        };
        let bytes = encode(&s, b"parameters and optimiser state");
        for n in 0..bytes.len() {
            let e = format!("{:#}", decode(&bytes[..n]).unwrap_err());
            assert!(
                e.contains("truncated") || e.contains("bad magic"),
                "cut at {n}: {e}"
            );
        }
        for bit in 0..bytes.len() * 8 {
            let mut flipped = bytes.clone();
            flipped[bit / 8] ^= 1 << (bit % 8);
            let e = format!("{:#}", decode(&flipped).unwrap_err());
            assert!(
                [
                    "checksum",
                    "truncated",
                    "past the",
                    "bad magic",
                    "version",
                    "overflow"
                ]
                .iter()
                .any(|w| e.contains(w)),
                "bit {bit}: {e}"
            );
        }
        let e = format!(
            "{:#}",
            decode(&[bytes.as_slice(), b"x"].concat()).unwrap_err()
        );
        assert!(e.contains("1 bytes past the"), "{e}");
    }
}

#[cfg(test)]
mod format_1 {
    //! `tests/fixtures/v1-run/` is a run directory written by the format-1 code (the commit
    //! before format 2): the iteration schedule of the test environment, fixed costs, stopped
    //! after 3 of 7 iterations.
    use std::path::Path;

    use crate::config::Budget;
    use crate::run::runner::{run, RunOptions, Start};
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
        let (state, _) = super::read(&dir.join("checkpoints/last.ckpt")).unwrap();
        let cut = state.iteration;
        // The same student seed: its checkpoint holds its RNG's position, not its seed.
        let resumed = run(
            setup(config(seven(), true), NudgeStudent::new(1)),
            Start::Resume(dir.clone()),
            RunOptions::default(),
        )
        .unwrap();
        for f in ["iterations.csv", "teacher.csv"] {
            let mut a = std::fs::read_to_string(full.dir.join(f)).unwrap();
            let b = std::fs::read_to_string(resumed.dir.join(f)).unwrap();
            if f == "iterations.csv" {
                // The fixture predates the last PPO-metric columns and resumes in its own layout.
                a = ficl_run_dir::metrics::without_later_columns(&a);
            }
            assert_eq!(a, b, "{f}");
        }
        // The fixture's periodic evaluations up to its checkpoint were written by the binary
        // that captured it, when every evaluation replayed one set of episodes; from the
        // checkpoint on (fresh episodes per evaluation) the resumed rows equal today's.
        let after = |text: String| -> Vec<String> {
            text.lines()
                .skip(1)
                .filter(|l| l.split(',').next().unwrap().parse::<u64>().unwrap() > cut)
                .map(str::to_string)
                .collect()
        };
        let a = after(std::fs::read_to_string(full.dir.join("eval.csv")).unwrap());
        let b = after(std::fs::read_to_string(resumed.dir.join("eval.csv")).unwrap());
        assert!(!a.is_empty());
        assert_eq!(a, b, "eval.csv after the checkpoint (iteration {cut})");
        // What it writes from now on is format 2.
        let bytes = std::fs::read(dir.join("checkpoints/last.ckpt")).unwrap();
        assert_eq!(&bytes[8..12], &super::VERSION.to_le_bytes());
    }
}
