//! ficl-drone: the drone scenario of the thesis (docs/method.md §7) as a `ficl_core::env::Env`.
//!
//! A cargo quadcopter starts at the origin and must fly within `ε_g` of a goal it only knows
//! approximately (the observation is relative to goal + a random offset). This crate is the only
//! place that knows the scenario: constants ([`DroneConfig`], thesis defaults), dynamics, reward,
//! termination, difficulty levels, and the [`Camera`] seam through which the renderer supplies
//! images. It does no IO.
//!
//! ```
//! use ficl_core::{env::Env, Task, TaskId};
//! use ficl_drone::{DroneConfig, DroneEnv};
//! use rand::SeedableRng;
//!
//! let tasks = [Task { id: TaskId(0), difficulty: 0, fidelity: 0 }];
//! let mut env = DroneEnv::new(&DroneConfig::default(), &tasks).unwrap();
//! let mut obs = [0.0f32; ficl_drone::OBS_LEN];
//! let mut rng = rand::rngs::StdRng::seed_from_u64(7);
//! env.reset(TaskId(0), &mut rng, &mut obs, &mut []).unwrap();
//! let step = env.step(&[1.0, 0.0, 0.0, 0.0, 0.0], &mut obs, &mut []).unwrap();
//! assert!(step.reward > 0.0 && !step.terminated);
//! ```
//!
//! Modules (an episode uses them in this order): [`config`] (constants), [`episode`] (goal,
//! offsets, Tmax per episode), [`dynamics`] (eq. 4.3–4.11), [`camera`] (the image seam), [`env`]
//! (reward, termination, observation: the `Env` impl); then [`forest_camera`], [`levels`] and [`scene`]
//! (the camera ficl-render draws, its fidelity levels as data), [`scenario`] (a curriculum's environments with those cameras), [`presets`] (the studied environments by name); [`vest`] (which pixels show the worker's vest) and [`reference`]
//! (the scripted blind-search and oracle-detector policies of docs/method.md §9.1).

pub mod camera;
pub mod config;
pub mod dynamics;
pub mod env;
pub mod episode;
pub mod forest_camera;
pub mod levels;
pub mod presets;
pub mod reference;
pub mod scenario;
pub mod scene;
pub mod vest;

pub use camera::{BlackCamera, Camera, CameraFactory};
pub use config::{ConfigError, DifficultyLevel, DroneConfig, Observation};
pub use dynamics::{DroneState, Dynamics};
pub use env::{DroneEnv, ACTION_LEN, OBS_LEN};
pub use episode::{time_limit, EpisodeParams};
/// The depth plane's value where a pixel's ray meets nothing within the level's draw distance.
pub use ficl_render::DEPTH_FAR;
pub use forest_camera::{blank_sky_rgb, ForestCamera, RenderConfig};
pub use levels::FidelityLevels;
pub use scenario::Scenario;
pub use scene::{build_forest, build_forest_with, ForestConfig, Worker, SEGMENTATION_CLASSES};
