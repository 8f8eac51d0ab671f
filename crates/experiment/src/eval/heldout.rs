//! The held-out evaluation (docs/method.md §9.3): a run's checkpoints measured again on
//! episodes that selected nothing, written to the run's `heldout.csv`.
//!
//! `best_return` is the checkpoint of the periodic evaluation with the highest mean return, so
//! its periodic figure is *selected*: the maximum of many noisy evaluations. Here each checkpoint
//! (by default `best_return` and `last`) plays `episodes` deterministic episodes of the target
//! task drawn from the run's held-out seed stream (`runner::heldout_seed`, disjoint from the
//! training and periodic streams), in three conditions, on the same episodes:
//!
//! - `camera_on`: the scenario as trained;
//! - `camera_blank`: every image one sky colour (docs/method.md §8.5);
//! - `no_worker`: the worker is removed from the render (`ficl_drone::Worker::Removed`), so no
//!   frame shows the vest while the rest of the forest is unchanged: what the policy does with
//!   a camera but nothing to find.
//!
//! Per row: success count and rate with its Wilson 95% interval, mean return with its standard
//! error, mean fraction of Tmax and mean length. Rows of checkpoints evaluated again replace
//! their old rows; others stay.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use anyhow::{bail, Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_drone::Worker;
use ficl_report::stats::{wilson, Z_95};
use ficl_run_dir::heldout::{
    read_heldout, write_heldout, Condition, HeldoutRow, HELDOUT_CHECKPOINTS,
};
use ficl_run_dir::layout::{RunDir, HELDOUT_FILE};

use crate::config::load::load_resolved;
use crate::eval::load_checkpoint;
use crate::run::rollout::{evaluate, EvalPlan};
use crate::run::runner::heldout_seed;
use crate::run::scenario::env_factory_with;

/// Evaluates `checkpoints` of the drone run in `dir` on `episodes` held-out episodes in every
/// [`Condition`], merges the rows into its `heldout.csv` and returns the new rows.
pub fn heldout(
    dir: &Path,
    checkpoints: &[&str],
    episodes: usize,
    stop: &AtomicBool,
) -> Result<Vec<HeldoutRow>> {
    if episodes == 0 {
        bail!("the held-out evaluation needs at least one episode (got 0)");
    }
    let mut rows = Vec::new();
    for &name in checkpoints {
        let (_, config, mut student) = load_checkpoint(dir, name)?;
        let curriculum = Curriculum::from_config(&config.curriculum)?;
        let seed = heldout_seed(config.run.seed);
        for condition in Condition::ALL {
            let worker = match condition {
                Condition::NoWorker => Worker::Removed,
                _ => Worker::Drawn,
            };
            let make_envs = env_factory_with(&config, &curriculum, worker)?;
            let plan = EvalPlan {
                task: curriculum.target(),
                episodes,
                num_envs: config.run.num_envs as usize,
                threads: config.run.threads as usize,
                seed,
                blank_camera: (condition == Condition::CameraBlank).then(ficl_drone::blank_sky_rgb),
            };
            let Some(s) = evaluate(&mut student, &*make_envs, &plan, stop)? else {
                bail!("interrupted");
            };
            let successes = (s.success_rate * s.episodes as f64).round() as u64;
            let (lo, hi) = wilson(successes, s.episodes, Z_95);
            let n = s.episodes as f64;
            rows.push(HeldoutRow {
                checkpoint: name.to_string(),
                condition: condition.name().to_string(),
                episodes: s.episodes,
                successes,
                success_rate: s.success_rate,
                success_lo: lo,
                success_hi: hi,
                mean_return: s.mean_return,
                // EvalStats' std is the population one (÷ n): ÷ (n − 1) for the sample sd.
                se_return: if n > 1.0 {
                    s.std_return / (n - 1.0).sqrt()
                } else {
                    0.0
                },
                mean_frac_tmax: s.mean_frac_tmax,
                mean_length: s.mean_length,
                seed,
            });
        }
    }
    let path = dir.join(HELDOUT_FILE);
    let mut all: Vec<HeldoutRow> = if path.is_file() {
        read_heldout(&path)?
            .into_iter()
            .filter(|r| !checkpoints.contains(&r.checkpoint.as_str()))
            .collect()
    } else {
        Vec::new()
    };
    all.extend(rows.iter().cloned());
    write_heldout(&path, &all)?;
    Ok(rows)
}

/// After training: the held-out evaluation of `best_return` and `last` of the run in `dir`
/// with its config's `run.heldout_episodes` (no rows when that is 0).
pub fn after_training(dir: &Path, stop: &AtomicBool) -> Result<Vec<HeldoutRow>> {
    let rd = RunDir::open(dir)?;
    let config = load_resolved(&rd.config(), &[]).context("the run's config.toml")?;
    let episodes = config.run.heldout_episodes;
    if episodes <= 0 {
        return Ok(Vec::new());
    }
    heldout(dir, &HELDOUT_CHECKPOINTS, episodes as usize, stop)
}
