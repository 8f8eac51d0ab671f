//! The drone scenario assembled from a run config: the teacher, the PPO student, and the
//! environments of `ficl_drone::Scenario` (curriculum → drone tasks → environments with forest
//! cameras, which lives in ficl-drone so it can be built without the learner).
//!
//! This file adapts that to the runner's types (`EnvFactory`, `RunSetup`, `anyhow` errors): the
//! runner, rollout, compare and report code stay generic over `Env`. The other drone-specific
//! files are the ones that read a drone's state or camera: `eval` (checkpoints of drone runs),
//! `trajectory` and `video`.

use anyhow::{Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::env::ObsSpec;
use ficl_core::teacher::build_teacher;
use ficl_drone::{DroneConfig, DroneEnv, RenderConfig, Scenario, Worker, ACTION_LEN};

use crate::config::ExperimentConfig;
use crate::run::ppo_student::PpoStudent;
use crate::run::runner::{EnvFactory, RunSetup};

/// A factory of `n` drone environments with forest cameras for `curriculum`'s tasks.
pub fn env_factory(
    config: &ExperimentConfig,
    curriculum: &Curriculum,
) -> Result<EnvFactory<DroneEnv>> {
    env_factory_with(config, curriculum, Worker::Drawn)
}

/// [`env_factory`] whose cameras draw the worker or not (`Worker::Removed`: the held-out
/// evaluation's worker-removed condition, the same episodes and forests).
pub fn env_factory_with(
    config: &ExperimentConfig,
    curriculum: &Curriculum,
    worker: Worker,
) -> Result<EnvFactory<DroneEnv>> {
    let scenario = Scenario::new(&config.drone, &config.render, curriculum)
        .context("while building the drone scenario")?
        .with_worker(worker);
    Ok(factory_of(scenario))
}

/// [`env_factory`] whose every image is the sky's colour (`run.blind_training`).
pub fn blind_env_factory(
    config: &ExperimentConfig,
    curriculum: &Curriculum,
) -> Result<EnvFactory<DroneEnv>> {
    let scenario = Scenario::new(&config.drone, &config.render, curriculum)
        .context("while building the drone scenario")?
        .blanked();
    Ok(factory_of(scenario))
}

fn factory_of(scenario: Scenario) -> EnvFactory<DroneEnv> {
    Box::new(move |n| {
        scenario
            .envs(n)
            .with_context(|| format!("while building {n} drone environments"))
    })
}

/// The observation every drone environment of `config` produces.
pub fn obs_spec(drone: &DroneConfig) -> ObsSpec {
    ficl_drone::scenario::obs_spec(drone)
}

/// Everything a drone run is made of.
pub fn build_run(config: ExperimentConfig, config_name: &str) -> Result<RunSetup<DroneEnv>> {
    config.validate()?;
    let curriculum = Curriculum::from_config(&config.curriculum)?;
    let teacher = build_teacher(&config.teacher, &curriculum)?;
    let student = PpoStudent::from_config(&config, obs_spec(&config.drone), ACTION_LEN)?;
    let make_envs = if config.run.blind_training {
        blind_env_factory(&config, &curriculum)?
    } else {
        env_factory(&config, &curriculum)?
    };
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
pub fn full_curriculum(drone: &DroneConfig, render: &RenderConfig) -> Result<Curriculum> {
    Ok(ficl_drone::scenario::full_curriculum(drone, render)?)
}
