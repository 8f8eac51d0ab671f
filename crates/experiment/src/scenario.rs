//! The drone scenario assembled from a run config: curriculum → drone tasks → environments with
//! forest cameras, the teacher, and the PPO student.
//!
//! The curriculum speaks in level *names*; the drone knows its difficulty levels by index in
//! `drone.difficulties`, the camera its fidelity profiles by the curriculum's fidelity names.
//! This file is the translation: task `id` of the curriculum becomes a drone `Task` with the
//! drone's difficulty index and the curriculum's fidelity index. It is the experiment crate's
//! only drone-specific file.

use anyhow::{anyhow, Result};
use ficl_core::curriculum::{Curriculum, CurriculumConfig};
use ficl_core::env::ObsSpec;
use ficl_core::teacher::build_teacher;
use ficl_core::Task;
use ficl_drone::{DroneConfig, DroneEnv, ForestCamera, ACTION_LEN, FIDELITY_NAMES, OBS_LEN};

use crate::config::ExperimentConfig;
use crate::ppo_student::PpoStudent;
use crate::runner::{EnvFactory, RunSetup};

/// The drone tasks of `curriculum`: same ids, drone difficulty indices, curriculum fidelity
/// indices (the camera maps those through the curriculum's fidelity names).
pub fn drone_tasks(curriculum: &Curriculum, drone: &DroneConfig) -> Result<Vec<Task>> {
    curriculum
        .tasks()
        .map(|t| {
            let name = &curriculum.difficulties()[t.difficulty];
            let d = drone.difficulty_index(name).ok_or_else(|| {
                anyhow!("curriculum difficulty {name:?} is not in drone.difficulties")
            })?;
            Ok(Task {
                id: t.id,
                difficulty: d,
                fidelity: t.fidelity,
            })
        })
        .collect()
}

/// A factory of `n` drone environments with forest cameras for `curriculum`'s tasks.
pub fn env_factory(
    config: &ExperimentConfig,
    curriculum: &Curriculum,
) -> Result<EnvFactory<DroneEnv>> {
    let tasks = drone_tasks(curriculum, &config.drone)?;
    let drone = config.drone.clone();
    let (h, w) = (drone.image.height, drone.image.width);
    let cameras = ForestCamera::factory(&config.render, h, w, curriculum.fidelities())
        .map_err(|e| anyhow!("{}", e.0))?;
    Ok(Box::new(move |n| {
        DroneEnv::many(&drone, &tasks, n, Some(&cameras)).map_err(|e| anyhow!("{}", e.0))
    }))
}

/// The observation every drone environment of `config` produces.
pub fn obs_spec(drone: &DroneConfig) -> ObsSpec {
    ObsSpec {
        vector_len: OBS_LEN,
        image: Some((drone.image.height, drone.image.width)),
    }
}

/// Everything a drone run is made of.
pub fn build_run(config: ExperimentConfig, config_name: &str) -> Result<RunSetup<DroneEnv>> {
    config.validate()?;
    let curriculum = Curriculum::from_config(&config.curriculum)?;
    let teacher = build_teacher(&config.teacher, &curriculum)?;
    let student = PpoStudent::from_config(&config, obs_spec(&config.drone), ACTION_LEN)?;
    let make_envs = env_factory(&config, &curriculum)?;
    Ok(RunSetup {
        config,
        config_name: config_name.to_string(),
        curriculum,
        teacher,
        student: Box::new(student),
        make_envs,
    })
}

/// The full curriculum for the generalisation matrix: every drone difficulty level × every
/// fidelity level, whatever the run trained on (fidelity invariance is measured, not assumed).
pub fn full_curriculum(drone: &DroneConfig) -> Result<Curriculum> {
    let cc = CurriculumConfig {
        difficulties: drone.difficulties.iter().map(|d| d.name.clone()).collect(),
        fidelities: FIDELITY_NAMES.iter().map(|s| s.to_string()).collect(),
        target: None,
    };
    Ok(Curriculum::from_config(&cc)?)
}
