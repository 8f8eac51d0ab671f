//! `Scenario`: a curriculum's drone environments with forest cameras, built from the drone and
//! render configs alone.
//!
//! The curriculum speaks in level *names*; the drone knows its difficulty levels by index in
//! `drone.difficulties`, the camera its fidelity profiles by the curriculum's fidelity names.
//! This file is the translation: task `id` of the curriculum becomes a drone `Task` with the
//! drone's difficulty index and the curriculum's fidelity index. It lives here, not in the
//! experiment crate, so that anything that needs the environments (the trainer, the Python
//! package) gets them without the learner's dependencies. It builds environments; it does not
//! step them, and it knows no teacher and no student.
//!
//! ```
//! use ficl_core::{Curriculum, CurriculumConfig};
//! use ficl_drone::{DroneConfig, RenderConfig, Scenario};
//!
//! let mut drone = DroneConfig::default();
//! (drone.image.height, drone.image.width) = (16, 16);
//! let curriculum = Curriculum::from_config(&CurriculumConfig::ficl()).unwrap();
//! let scenario = Scenario::new(&drone, &RenderConfig::default(), &curriculum).unwrap();
//! let envs = scenario.envs(4).unwrap();
//! assert_eq!(envs.len(), 4);
//! ```

use ficl_core::curriculum::{Curriculum, CurriculumConfig};
use ficl_core::env::ObsSpec;
use ficl_core::Task;

use crate::camera::{BlackCamera, Camera};
use crate::config::{ConfigError, DroneConfig};
use crate::env::{DroneEnv, OBS_LEN};
use crate::forest_camera::{blank_sky_rgb, ForestCamera, RenderConfig};
use crate::scene::Worker;

/// Everything needed to build any number of drone environments with cameras for one curriculum.
#[derive(Clone, Debug)]
pub struct Scenario {
    drone: DroneConfig,
    tasks: Vec<Task>,
    /// Every environment gets a clone of this validated camera (each owns its scene).
    camera: ForestCamera,
    /// Environments see one sky-coloured image instead ([`Scenario::blanked`]).
    blank: bool,
}

impl Scenario {
    /// Validates `drone` and `render` against `curriculum`: every curriculum difficulty must be a
    /// drone difficulty level, every fidelity a render profile name (`LF1`, `LF2`, `HF`). Images
    /// are `drone.image.height × drone.image.width`.
    pub fn new(
        drone: &DroneConfig,
        render: &RenderConfig,
        curriculum: &Curriculum,
    ) -> Result<Self, ConfigError> {
        drone.validate()?;
        check_level_names(
            curriculum.difficulties(),
            curriculum.fidelities(),
            drone,
            render,
        )?;
        let tasks = drone_tasks(curriculum, drone)?;
        let (h, w) = (drone.image.height, drone.image.width);
        let camera =
            ForestCamera::new(render, h, w, curriculum.fidelities())?.with_planes(drone.planes());
        Ok(Self {
            drone: drone.clone(),
            tasks,
            camera,
            blank: false,
        })
    }

    /// The same scenario, its cameras drawing the worker or not ([`Worker::Removed`]: the
    /// held-out evaluation's third condition; the episodes and forests are unchanged).
    pub fn with_worker(mut self, worker: Worker) -> Self {
        self.camera = self.camera.with_worker(worker);
        self
    }

    /// The same scenario, every image blanked to the sky's colour ([`blank_sky_rgb`], the
    /// colour of the held-out evaluation's blanked condition) and nothing rendered: what a
    /// blind-trained control learns from.
    pub fn blanked(mut self) -> Self {
        self.blank = true;
        self
    }

    /// `n` environments with cameras, ready for a `VecEnv`.
    pub fn envs(&self, n: usize) -> Result<Vec<DroneEnv>, ConfigError> {
        let (h, w) = (self.drone.image.height, self.drone.image.width);
        (0..n)
            .map(|_| {
                let camera: Box<dyn Camera> = if self.blank {
                    Box::new(
                        BlackCamera::solid(h, w, blank_sky_rgb()).with_planes(self.drone.planes()),
                    )
                } else {
                    Box::new(self.camera.clone())
                };
                DroneEnv::with_camera(&self.drone, &self.tasks, camera)
            })
            .collect()
    }

    /// The drone tasks, indexed like the curriculum's (see [`drone_tasks`]).
    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    /// The drone config the environments are built with.
    pub fn drone(&self) -> &DroneConfig {
        &self.drone
    }

    /// The observation every environment produces.
    pub fn obs_spec(&self) -> ObsSpec {
        obs_spec(&self.drone)
    }
}

/// The one check that a curriculum's level names are the environment's: every difficulty a level
/// of `drone.difficulties`, every fidelity a level of `render.levels` (any case). The trainer's
/// config validation and [`Scenario::new`] both call it.
pub fn check_level_names<S: AsRef<str>>(
    difficulties: &[S],
    fidelities: &[S],
    drone: &DroneConfig,
    render: &RenderConfig,
) -> Result<(), ConfigError> {
    for (i, name) in difficulties.iter().enumerate() {
        if drone.difficulty_index(name.as_ref()).is_none() {
            return Err(not_a_level(
                "curriculum.difficulties",
                i,
                name.as_ref(),
                drone_levels(drone),
            ));
        }
    }
    for (i, name) in fidelities.iter().enumerate() {
        if render.profile(name.as_ref()).is_none() {
            let levels = format!("render.levels has {}", render.level_names().join(", "));
            return Err(not_a_level(
                "curriculum.fidelities",
                i,
                name.as_ref(),
                levels,
            ));
        }
    }
    Ok(())
}

fn drone_levels(drone: &DroneConfig) -> String {
    let names: Vec<&str> = drone.difficulties.iter().map(|d| d.name.as_str()).collect();
    format!("drone.difficulties has {}", names.join(", "))
}

/// `list[i] = name` names no level of `levels`.
fn not_a_level(list: &str, i: usize, name: &str, levels: String) -> ConfigError {
    ConfigError::new(
        format!("{list}[{i}]"),
        format!("must name a level ({levels}), got {name:?}"),
    )
}

/// The drone tasks of `curriculum`: same ids, drone difficulty indices, curriculum fidelity
/// indices (the camera maps those through the curriculum's fidelity names).
pub fn drone_tasks(curriculum: &Curriculum, drone: &DroneConfig) -> Result<Vec<Task>, ConfigError> {
    curriculum
        .tasks()
        .map(|t| {
            let name = &curriculum.difficulties()[t.difficulty];
            let d = drone.difficulty_index(name).ok_or_else(|| {
                not_a_level(
                    "curriculum.difficulties",
                    t.difficulty,
                    name,
                    drone_levels(drone),
                )
            })?;
            Ok(Task {
                id: t.id,
                difficulty: d,
                fidelity: t.fidelity,
            })
        })
        .collect()
}

/// The observation every drone environment of `drone` with a camera produces.
pub fn obs_spec(drone: &DroneConfig) -> ObsSpec {
    ObsSpec {
        vector_len: OBS_LEN,
        image: Some((drone.image.height, drone.image.width)),
        planes: drone.planes(),
    }
}

/// The full curriculum: every drone difficulty level × every fidelity level, in the drone
/// and render configs' order (for the generalisation matrix, or any user who wants every task).
pub fn full_curriculum(
    drone: &DroneConfig,
    render: &RenderConfig,
) -> Result<Curriculum, ficl_core::ConfigError> {
    let cc = CurriculumConfig {
        difficulties: drone.difficulties.iter().map(|d| d.name.clone()).collect(),
        fidelities: render.level_names(),
        target: None,
    };
    Curriculum::from_config(&cc)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ficl_core::env::Env;
    use ficl_core::TaskId;
    use rand::SeedableRng;

    fn small() -> DroneConfig {
        let mut drone = DroneConfig::default();
        (drone.image.height, drone.image.width) = (8, 12);
        drone
    }

    #[test]
    fn tasks_keep_curriculum_ids_with_drone_difficulty_indices() {
        let cc = CurriculumConfig {
            difficulties: vec!["far".into(), "near".into()],
            fidelities: vec!["HF".into()],
            target: None,
        };
        let curriculum = Curriculum::from_config(&cc).unwrap();
        let tasks = drone_tasks(&curriculum, &small()).unwrap();
        assert_eq!(
            tasks,
            vec![
                Task {
                    id: TaskId(0),
                    difficulty: 2,
                    fidelity: 0
                },
                Task {
                    id: TaskId(1),
                    difficulty: 0,
                    fidelity: 0
                },
            ]
        );
    }

    #[test]
    fn unknown_levels_are_errors_naming_them() {
        let cc = CurriculumConfig {
            difficulties: vec!["nearish".into()],
            fidelities: vec!["HF".into()],
            target: None,
        };
        let c = Curriculum::from_config(&cc).unwrap();
        let e = Scenario::new(&small(), &RenderConfig::default(), &c).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config field curriculum.difficulties[0] must name a level (drone.difficulties has \
             near, mid, far), got \"nearish\""
        );
        let cc = CurriculumConfig {
            difficulties: vec!["near".into()],
            fidelities: vec!["MF".into()],
            target: None,
        };
        let c = Curriculum::from_config(&cc).unwrap();
        let e = Scenario::new(&small(), &RenderConfig::default(), &c).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config field curriculum.fidelities[0] must name a level (render.levels has LF1, \
             LF2, HF), got \"MF\""
        );
        // The trainer's config validation is the same check, with the same words.
        let same = check_level_names(&["near"], &["MF"], &small(), &RenderConfig::default());
        assert_eq!(same.unwrap_err(), e);
    }

    #[test]
    fn envs_render_images_of_the_configured_size_for_every_task() {
        let drone = small();
        let curriculum = full_curriculum(&drone, &RenderConfig::default()).unwrap();
        assert_eq!(curriculum.len(), 9);
        let scenario = Scenario::new(&drone, &RenderConfig::default(), &curriculum).unwrap();
        assert_eq!(scenario.obs_spec(), obs_spec(&drone));
        let mut envs = scenario.envs(2).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let mut v = [0.0f32; OBS_LEN];
        let mut im = vec![0u8; 8 * 12 * 3];
        for t in curriculum.tasks() {
            envs[1].reset(t.id, &mut rng, &mut v, &mut im).unwrap();
            assert_eq!(envs[1].obs_spec().image, Some((8, 12)));
            assert!(im.iter().any(|&b| b != 0), "task {} drew nothing", t.id);
        }
    }

    #[test]
    fn a_blanked_scenario_shows_only_the_sky_colour_on_the_same_episodes() {
        let drone = small();
        let curriculum = full_curriculum(&drone, &RenderConfig::default()).unwrap();
        let scenario = Scenario::new(&drone, &RenderConfig::default(), &curriculum).unwrap();
        let mut seen = scenario.envs(1).unwrap().remove(0);
        let mut blind = scenario.clone().blanked().envs(1).unwrap().remove(0);
        let (mut v, mut vb) = ([0.0f32; OBS_LEN], [0.0f32; OBS_LEN]);
        let (mut im, mut imb) = (vec![0u8; 8 * 12 * 3], vec![0u8; 8 * 12 * 3]);
        let task = curriculum.tasks().next().unwrap().id;
        seen.reset(
            task,
            &mut rand::rngs::StdRng::seed_from_u64(3),
            &mut v,
            &mut im,
        )
        .unwrap();
        blind
            .reset(
                task,
                &mut rand::rngs::StdRng::seed_from_u64(3),
                &mut vb,
                &mut imb,
            )
            .unwrap();
        assert_eq!(seen.episode(), blind.episode(), "the same episode");
        assert_eq!(v, vb);
        assert!(imb.chunks_exact(3).all(|px| px == blank_sky_rgb()));
        assert_ne!(im, imb);
    }

    #[test]
    fn observations_add_depth_and_segmentation_planes_after_rgb_and_blanking_empties_them() {
        use crate::config::Observation;
        use crate::scene::class;
        let mut drone = small();
        drone.observations = vec![
            Observation::Rgb,
            Observation::Depth,
            Observation::Segmentation,
        ];
        let curriculum = full_curriculum(&drone, &RenderConfig::default()).unwrap();
        let scenario = Scenario::new(&drone, &RenderConfig::default(), &curriculum).unwrap();
        let spec = scenario.obs_spec();
        assert_eq!(spec.image_len(), 8 * 12 * 8);
        let mut env = scenario.envs(1).unwrap().remove(0);
        let mut blind = scenario.clone().blanked().envs(1).unwrap().remove(0);
        assert_eq!((env.obs_spec(), blind.obs_spec()), (spec, spec));
        let mut v = [0.0f32; OBS_LEN];
        let (mut im, mut imb) = (vec![0u8; spec.image_len()], vec![0u8; spec.image_len()]);
        let task = curriculum.tasks().last().unwrap().id;
        let rng = || rand::rngs::StdRng::seed_from_u64(4);
        env.reset(task, &mut rng(), &mut v, &mut im).unwrap();
        blind.reset(task, &mut rng(), &mut v, &mut imb).unwrap();
        let depth: Vec<f32> = im[spec.depth_bytes().unwrap()]
            .chunks(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        let labels = &im[spec.segmentation_bytes().unwrap()];
        // The drone hovers 1.5 m above the ground looking level: sky above, ground below.
        assert!(labels.contains(&class::SKY) && labels.contains(&class::GROUND));
        for (&d, &l) in depth.iter().zip(labels) {
            assert_eq!(
                d == ficl_render::DEPTH_FAR,
                l == class::SKY,
                "depth {d}, class {l}"
            );
            assert!(d > 0.0);
        }
        assert!(imb[spec.segmentation_bytes().unwrap()]
            .iter()
            .all(|&l| l == class::SKY));
        // The RGB frame is the one an RGB-only scenario draws.
        let rgb_only = Scenario::new(&small(), &RenderConfig::default(), &curriculum).unwrap();
        let mut plain = rgb_only.envs(1).unwrap().remove(0);
        let mut rgb = vec![0u8; 8 * 12 * 3];
        plain.reset(task, &mut rng(), &mut v, &mut rgb).unwrap();
        assert_eq!(rgb[..], im[..8 * 12 * 3]);
    }

    #[test]
    fn observations_must_include_rgb_once_and_name_the_allowed_values() {
        use crate::config::Observation;
        let mut drone = small();
        drone.observations = vec![Observation::Depth];
        let e = drone.validate().unwrap_err().to_string();
        assert!(e.contains("drone.observations must include \"rgb\""), "{e}");
        assert!(e.contains("\"segmentation\""), "{e}");
        drone.observations = vec![Observation::Rgb, Observation::Depth, Observation::Depth];
        let e = drone.validate().unwrap_err().to_string();
        assert!(e.contains("names Depth twice"), "{e}");
        let e = toml::from_str::<DroneConfig>("observations = [\"rgb\", \"normals\"]")
            .unwrap_err()
            .to_string();
        assert!(e.contains("normals") && e.contains("segmentation"), "{e}");
    }
}
