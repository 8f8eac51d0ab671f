//! `ficl eval`: a checkpoint evaluated on many tasks — the generalisation matrix.
//!
//! FICL's claim rests on *fidelity invariance*: a policy trained mostly at low fidelity must
//! work at high fidelity. This measures it instead of assuming it: the chosen checkpoint
//! (`best_return` by default) runs `episodes` deterministic episodes of every task of the full
//! drone curriculum (every difficulty level × LF1, LF2, HF), or of the run's own tasks, or of its
//! target only, and the rows go to the run's `generalisation.csv`. Each task's episodes are
//! seeded from the run's evaluation seed and the task id, so repeated calls agree.
//!
//! The folder holds every evaluation made outside the training loop: this matrix and vision
//! reliance (camera blanked), [`heldout`] (best and last checkpoints on held-out episodes in
//! three camera conditions, `heldout.csv`), [`references`] (the scripted blind and oracle
//! policies on every task, `ficl reference`), [`trajectory`] (the episodes' paths the report
//! draws) and [`video`] (`ficl eval --video`, episodes as an animated GIF).
pub mod heldout;
pub mod references;
pub mod trajectory;
pub mod video;

use std::path::Path;
use std::sync::atomic::AtomicBool;

use anyhow::{anyhow, bail, Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::env::Env;
use ficl_core::vec_env::VecEnv;
use ficl_core::TaskId;
use ficl_drone::{DroneEnv, ACTION_LEN};
use ficl_run_dir::layout::RunDir;
use ficl_run_dir::metrics::{write_generalisation, write_vision, GenRow, VisionRow};
use ficl_run_dir::trajectories::{write_trajectories, TRAJECTORY_EPISODES};

use crate::config::load::load_resolved;
use crate::config::ExperimentConfig;
use crate::eval::trajectory::TrajectoryRecorder;
use crate::run::checkpoint;
use crate::run::ppo_student::PpoStudent;
use crate::run::rollout::{evaluate, evaluate_watched, EvalPlan};
use crate::run::runner::eval_seed;
use crate::run::scenario::{env_factory, full_curriculum, obs_spec};
use crate::run::student::Student;

/// Which tasks to evaluate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TaskSelection {
    /// Every drone difficulty × every fidelity level.
    All,
    /// The tasks of the run's own curriculum.
    Run,
    /// The run's target task only.
    Target,
}

impl std::str::FromStr for TaskSelection {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "all" => Ok(TaskSelection::All),
            "run" => Ok(TaskSelection::Run),
            "target" => Ok(TaskSelection::Target),
            other => bail!("--tasks must be all, run or target (got {other:?})"),
        }
    }
}

/// Evaluates `student` on `tasks` of `curriculum`; one row per task. `plan` gives episodes,
/// environments, threads and the base seed (its `task` is ignored; task `k`'s environments are
/// seeded with `plan.seed ^ (k + 1)`).
pub fn evaluate_tasks<E: Env>(
    student: &mut dyn Student,
    make_envs: &dyn Fn(usize) -> Result<Vec<E>>,
    curriculum: &Curriculum,
    tasks: &[TaskId],
    checkpoint: &str,
    plan: &EvalPlan,
    stop: &AtomicBool,
) -> Result<Vec<GenRow>> {
    let mut rows = Vec::with_capacity(tasks.len());
    for &id in tasks {
        let t = curriculum
            .task(id)
            .ok_or_else(|| anyhow!("task {id} is not in the curriculum"))?;
        let task_plan = EvalPlan {
            task: id,
            seed: plan.seed ^ (id.0 as u64 + 1),
            ..*plan
        };
        let Some(s) = evaluate(student, make_envs, &task_plan, stop)? else {
            bail!("interrupted");
        };
        rows.push(GenRow {
            checkpoint: checkpoint.to_string(),
            task: id.0,
            difficulty: curriculum.difficulties()[t.difficulty].clone(),
            fidelity: curriculum.fidelities()[t.fidelity].clone(),
            episodes: s.episodes,
            mean_return: s.mean_return,
            std_return: s.std_return,
            mean_frac_tmax: s.mean_frac_tmax,
            success_rate: s.success_rate,
        });
    }
    Ok(rows)
}

/// Evaluates checkpoint `name` of the drone run in `dir` and writes `generalisation.csv`.
pub fn generalisation(
    dir: &Path,
    name: &str,
    selection: &TaskSelection,
    episodes: usize,
    stop: &AtomicBool,
) -> Result<Vec<GenRow>> {
    let (rd, config, mut student) = load_checkpoint(dir, name)?;
    let run_curriculum = Curriculum::from_config(&config.curriculum)?;
    let curriculum = match selection {
        TaskSelection::All => full_curriculum(&config.drone, &config.render)?,
        _ => run_curriculum.clone(),
    };
    let tasks: Vec<TaskId> = match selection {
        TaskSelection::Target => vec![run_curriculum.target()],
        _ => curriculum.tasks().map(|t| t.id).collect(),
    };
    let make_envs = env_factory(&config, &curriculum)?;
    let rows = evaluate_tasks(
        &mut student,
        &*make_envs,
        &curriculum,
        &tasks,
        name,
        &target_plan(&config, run_curriculum.target(), episodes, None),
        stop,
    )?;
    write_generalisation(&rd.generalisation(), &rows)?;
    Ok(rows)
}

/// The run's own evaluation of `target` (its environments, threads and evaluation seed).
fn target_plan(
    config: &ExperimentConfig,
    target: TaskId,
    episodes: usize,
    blank_camera: Option<[u8; 3]>,
) -> EvalPlan {
    EvalPlan {
        task: target,
        episodes,
        num_envs: config.run.num_envs as usize,
        threads: config.run.threads as usize,
        seed: eval_seed(config.run.seed),
        blank_camera,
    }
}

/// The run in `dir` with its checkpoint `name` loaded into a fresh student.
pub(crate) fn load_checkpoint(
    dir: &Path,
    name: &str,
) -> Result<(RunDir, ExperimentConfig, PpoStudent)> {
    let rd = RunDir::open(dir)?;
    let config = load_resolved(&rd.config(), &[]).context("the run's config.toml")?;
    let path = rd.checkpoint(name);
    if !path.is_file() {
        bail!(
            "{} has no checkpoint {name:?} (expected {}; the run keeps best_return, best_frac_tmax, last)",
            dir.display(),
            path.display()
        );
    }
    let (_, bytes) = checkpoint::read(&path)?;
    let mut student = PpoStudent::from_config(&config, obs_spec(&config.drone), ACTION_LEN)?;
    student
        .load_bytes(&bytes)
        .with_context(|| format!("while loading {}", path.display()))?;
    Ok((rd, config, student))
}

/// Vision reliance (docs/method.md §8.5) of the run in `dir`: its `best_return` and final (`last`)
/// policies on the target task, `episodes` deterministic episodes with the camera and as many
/// with it blanked (every image one sky colour, [`ficl_drone::blank_sky_rgb`]), on the same
/// episodes (the same seed). Writes `vision.csv`, rows in that order, and the trajectories of
/// the first [`TRAJECTORY_EPISODES`] episodes of `best_return` with the camera to
/// `trajectories.csv`.
pub fn vision_reliance(dir: &Path, episodes: usize, stop: &AtomicBool) -> Result<Vec<VisionRow>> {
    let mut rows = Vec::new();
    for name in ["best_return", "last"] {
        let (rd, config, mut student) = load_checkpoint(dir, name)?;
        let curriculum = Curriculum::from_config(&config.curriculum)?;
        let make_envs = env_factory(&config, &curriculum)?;
        for blank in [None, Some(ficl_drone::blank_sky_rgb())] {
            let plan = target_plan(&config, curriculum.target(), episodes, blank);
            let stats = if name == "best_return" && blank.is_none() {
                let mut recorder = TrajectoryRecorder::new(TRAJECTORY_EPISODES);
                let watch = &mut |round: usize, vec: &VecEnv<DroneEnv>, moved: &[bool]| {
                    recorder.watch(round, vec, moved)
                };
                let stats = evaluate_watched(&mut student, &*make_envs, &plan, stop, watch)?;
                write_trajectories(&rd.trajectories(), &recorder.rows)?;
                stats
            } else {
                evaluate(&mut student, &*make_envs, &plan, stop)?
            };
            let Some(s) = stats else {
                bail!("interrupted");
            };
            rows.push(VisionRow {
                checkpoint: name.to_string(),
                camera: if blank.is_some() { "blank" } else { "on" }.to_string(),
                episodes: s.episodes,
                mean_return: s.mean_return,
                std_return: s.std_return,
                mean_frac_tmax: s.mean_frac_tmax,
                success_rate: s.success_rate,
            });
        }
        write_vision(&rd.vision(), &rows)?;
    }
    Ok(rows)
}

/// The matrix as a markdown table: difficulty rows × fidelity columns of `mean return (frac)`.
pub fn table(rows: &[GenRow]) -> String {
    let mut diffs: Vec<&str> = Vec::new();
    let mut fids: Vec<&str> = Vec::new();
    for r in rows {
        if !diffs.contains(&r.difficulty.as_str()) {
            diffs.push(&r.difficulty);
        }
        if !fids.contains(&r.fidelity.as_str()) {
            fids.push(&r.fidelity);
        }
    }
    let mut out = format!(
        "| difficulty | {} |\n| --- |{}\n",
        fids.join(" | "),
        " --- |".repeat(fids.len())
    );
    for d in &diffs {
        out.push_str(&format!("| {d} |"));
        for f in &fids {
            match rows.iter().find(|r| r.difficulty == *d && r.fidelity == *f) {
                Some(r) => out.push_str(&format!(
                    " {:.4} ({:.3}, {:.0}%) |",
                    r.mean_return,
                    r.mean_frac_tmax,
                    100.0 * r.success_rate
                )),
                None => out.push_str(" n/a |"),
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{LineEnv, NudgeStudent};
    use ficl_core::curriculum::CurriculumConfig;
    use ficl_core::Task;

    #[test]
    fn every_task_gets_a_row_and_the_table_lays_them_out() {
        let cc = CurriculumConfig {
            difficulties: vec!["near".into(), "far".into()],
            fidelities: vec!["LF1".into(), "HF".into()],
            target: None,
        };
        let c = Curriculum::from_config(&cc).unwrap();
        let tasks: Vec<Task> = c.tasks().collect();
        let make = move |n: usize| -> Result<Vec<LineEnv>> {
            Ok((0..n).map(|_| LineEnv::new(tasks.clone())).collect())
        };
        let mut s = NudgeStudent::new(1);
        let ids: Vec<TaskId> = c.tasks().map(|t| t.id).collect();
        let rows = evaluate_tasks(
            &mut s,
            &make,
            &c,
            &ids,
            "last",
            &EvalPlan {
                task: TaskId(0),
                episodes: 3,
                num_envs: 2,
                threads: 1,
                seed: 5,
                blank_camera: None,
            },
            &AtomicBool::new(false),
        )
        .unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!(
            (rows[3].difficulty.as_str(), rows[3].fidelity.as_str()),
            ("far", "HF")
        );
        // w = 0: the untrained student never moves, so it always times out.
        assert!(rows
            .iter()
            .all(|r| r.mean_return == 0.0 && r.mean_frac_tmax == 1.0 && r.episodes == 3));
        let t = table(&rows);
        assert!(
            t.starts_with("| difficulty | LF1 | HF |\n| --- | --- | --- |\n| near |"),
            "{t}"
        );
        assert!(
            t.contains("| far | 0.0000 (1.000, 0%) | 0.0000 (1.000, 0%) |"),
            "{t}"
        );
        assert!("everything".parse::<TaskSelection>().is_err());
    }
}
