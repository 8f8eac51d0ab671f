//! `VecEnvCore`: N drone environments with forest cameras on ficl-core's `VecEnv`, for Python.
//!
//! The environments come from `ficl_drone::Scenario` over a curriculum (by default every drone
//! difficulty × every fidelity level, the FICL curriculum's ids), so any task can be given to
//! any environment at any time: `set_task` decides what environment `i`'s next (auto-)reset
//! starts. With `autoreset=True` (gymnasium's `SAME_STEP` mode) a finished environment starts its
//! next episode inside the same `step`, its final observation returned beside the new one; with
//! `autoreset=False` (the single `Env`) it waits for `reset`.
//!
//! Every call checks its input before touching the environments (a bad action leaves nothing
//! stepped), copies the observations once into new numpy arrays (never views of the `VecEnv`'s
//! buffers, which the next step overwrites), and steps with the GIL released. An instance is
//! for one thread at a time: a second thread calling in while it steps gets a `RuntimeError`
//! (blocking instead could deadlock on the GIL).

use std::sync::{Mutex, MutexGuard};

use ficl_core::env::ObsSpec;
use ficl_core::vec_env::{AutoReset, VecEnv};
use ficl_core::{Curriculum, TaskId};
use ficl_drone::{DroneConfig, DroneEnv, RenderConfig, Scenario, ACTION_LEN, OBS_LEN};
use numpy::{PyArray, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use serde::Deserialize;

use crate::config::{document, parse};
use crate::teacher::task_table;

/// Largest image side (ForestCamera's limit).
pub const MAX_IMAGE_SIZE: usize = 4096;
/// Most environments in one vector (a guard against a typo allocating gigabytes).
pub const MAX_ENVS: usize = 4096;
/// Most bytes in one batch of images (`num_envs · h · w ·` bytes per pixel: 3 of RGB, 4 of
/// depth, 1 of segmentation): the `VecEnv` holds two such buffers and every step copies one
/// out, and a failed allocation would abort the interpreter.
pub const MAX_BATCH_BYTES: usize = 1 << 31;

/// The tables an environment is built from; all optional.
#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioTables {
    #[serde(default)]
    drone: DroneConfig,
    #[serde(default)]
    render: RenderConfig,
    curriculum: Option<ficl_core::CurriculumConfig>,
}

struct State {
    vec: VecEnv<DroneEnv>,
    /// Task of each environment's next (auto-)reset.
    next: Vec<TaskId>,
    started: bool,
}

/// N drone environments stepped together (see the module docs).
#[pyclass(frozen, module = "ficl._ficl")]
pub struct VecEnvCore {
    state: Mutex<State>,
    curriculum: Curriculum,
    n: usize,
    height: usize,
    width: usize,
    /// One environment's observation (the image's planes after RGB).
    spec: ObsSpec,
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A fresh numpy array of `shape` holding `data` (one copy).
fn array<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    shape: &[usize],
    data: &[T],
) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray::<T, _>::from_slice(py, data);
    Ok(a.reshape(shape.to_vec())?.into_any())
}

impl VecEnvCore {
    fn state(&self) -> PyResult<MutexGuard<'_, State>> {
        self.state.try_lock().map_err(|e| match e {
            std::sync::TryLockError::WouldBlock => {
                PyRuntimeError::new_err("this environment is in use by another thread")
            }
            std::sync::TryLockError::Poisoned(_) => PyRuntimeError::new_err(
                "this environment failed in an earlier call and cannot be used any more",
            ),
        })
    }

    fn check_task(&self, task: usize) -> PyResult<TaskId> {
        if task >= self.curriculum.len() {
            return Err(PyValueError::new_err(format!(
                "task id {task} is out of range (this environment has tasks 0..={})",
                self.curriculum.len() - 1
            )));
        }
        Ok(TaskId(task))
    }

    fn check_env(&self, env: usize) -> PyResult<()> {
        if env >= self.n {
            return Err(PyValueError::new_err(format!(
                "env_index {env} is out of range (num_envs is {})",
                self.n
            )));
        }
        Ok(())
    }

    /// (state, camera, tasks) of every environment now.
    fn observation<'py>(&self, py: Python<'py>, s: &State) -> PyResult<Bound<'py, PyTuple>> {
        let tasks: Vec<i64> = (0..self.n).map(|i| s.vec.env_task(i).0 as i64).collect();
        PyTuple::new(
            py,
            [
                array(py, &[self.n, OBS_LEN], s.vec.vectors())?,
                self.camera(py, self.n, s.vec.images())?.into_any(),
                array(py, &[self.n], &tasks)?,
            ],
        )
    }

    /// `{"image": (k, h, w, 3) uint8}` of `k` environments' image buffers (one after the
    /// other), with `"depth"` `(k, h, w)` float32 and `"segmentation"` `(k, h, w)` uint8 when
    /// the environments write those planes.
    fn camera<'py>(
        &self,
        py: Python<'py>,
        k: usize,
        images: &[u8],
    ) -> PyResult<Bound<'py, PyDict>> {
        let (h, w) = (self.height, self.width);
        let camera = PyDict::new(py);
        let per_env = self.spec.image_len();
        if per_env == self.spec.rgb_len() {
            camera.set_item("image", array(py, &[k, h, w, 3], images)?)?;
            return Ok(camera);
        }
        let envs = || images.chunks_exact(per_env);
        let rgb: Vec<u8> = envs()
            .flat_map(|e| &e[..self.spec.rgb_len()])
            .copied()
            .collect();
        camera.set_item("image", array(py, &[k, h, w, 3], &rgb)?)?;
        if let Some(r) = self.spec.depth_bytes() {
            let depth: Vec<f32> = envs()
                .flat_map(|e| e[r.clone()].chunks_exact(4))
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            camera.set_item("depth", array(py, &[k, h, w], &depth)?)?;
        }
        if let Some(r) = self.spec.segmentation_bytes() {
            let labels: Vec<u8> = envs().flat_map(|e| &e[r.clone()]).copied().collect();
            camera.set_item("segmentation", array(py, &[k, h, w], &labels)?)?;
        }
        Ok(camera)
    }
}

#[pymethods]
impl VecEnvCore {
    /// `num_envs` environments rendering `height × width` images, seeded by `seed` (environment
    /// `i` draws from ChaCha8 stream `i`), stepped on `threads` threads (0: one per core). Every
    /// environment starts with task `task`. `toml`/`json`: optional `[drone]`, `[render]` and
    /// `[curriculum]` tables (the image size given here overrides `drone.image`), merged over
    /// the tables of the scenario preset `scenario` when one is named (`ficl_drone::presets`).
    #[new]
    #[pyo3(signature = (*, num_envs, height, width, task, seed=0, threads=0, autoreset=true, toml=None, json=None, scenario=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        height: usize,
        width: usize,
        task: usize,
        seed: u64,
        threads: usize,
        autoreset: bool,
        toml: Option<&str>,
        json: Option<&str>,
        scenario: Option<&str>,
    ) -> PyResult<Self> {
        if !(1..=MAX_ENVS).contains(&num_envs) {
            return Err(PyValueError::new_err(format!(
                "num_envs must be in 1..={MAX_ENVS} (got {num_envs})"
            )));
        }
        for (name, v) in [("height", height), ("width", width)] {
            if !(1..=MAX_IMAGE_SIZE).contains(&v) {
                return Err(PyValueError::new_err(format!(
                    "image_size must be in 1..={MAX_IMAGE_SIZE} pixels per side (got {name} {v})"
                )));
            }
        }
        let mut tables: ScenarioTables = match (scenario, document(toml, json)?) {
            (None, Some(doc)) => parse(doc, "environment config")?,
            (None, None) => ScenarioTables::default(),
            (Some(name), doc) => {
                let preset = ficl_drone::presets::preset(name).map_err(value_error)?;
                let mut tree = preset.tables();
                if let Some(doc) = doc {
                    ficl_drone::presets::merge(&mut tree, parse(doc, "environment config")?);
                }
                toml::Value::Table(tree)
                    .try_into()
                    .map_err(|e: toml::de::Error| {
                        value_error(format!(
                            "invalid environment config: {}",
                            e.to_string().trim_end()
                        ))
                    })?
            }
        };
        let bytes = num_envs * height * width * tables.drone.planes().bytes_per_pixel();
        if bytes > MAX_BATCH_BYTES {
            return Err(PyValueError::new_err(format!(
                "num_envs × image size is too large: {num_envs} images of {height}×{width} take {:.1} GiB per batch (at most 2 GiB)",
                bytes as f64 / (1u64 << 30) as f64
            )));
        }
        (tables.drone.image.height, tables.drone.image.width) = (height, width);
        let curriculum = match &tables.curriculum {
            Some(cc) => Curriculum::from_config(cc).map_err(value_error)?,
            None => ficl_drone::scenario::full_curriculum(&tables.drone, &tables.render)
                .map_err(value_error)?,
        };
        let scenario =
            Scenario::new(&tables.drone, &tables.render, &curriculum).map_err(value_error)?;
        let envs = scenario.envs(num_envs).map_err(value_error)?;
        let mut vec = VecEnv::new(envs, threads, seed).map_err(value_error)?;
        vec.set_auto_reset(if autoreset {
            AutoReset::On
        } else {
            AutoReset::Off
        });
        let me = Self {
            state: Mutex::new(State {
                vec,
                next: Vec::new(),
                started: false,
            }),
            curriculum,
            n: num_envs,
            height,
            width,
            spec: scenario.obs_spec(),
        };
        let task = me.check_task(task)?;
        {
            let mut s = me.state()?;
            s.next = vec![task; num_envs];
            s.vec.set_task(task);
        }
        Ok(me)
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.n
    }

    /// `(height, width)` of the images.
    #[getter]
    fn image_shape(&self) -> (usize, usize) {
        (self.height, self.width)
    }

    /// The camera outputs each observation carries: `"image"` (RGB), then `"depth"` and
    /// `"segmentation"` when `drone.observations` names them.
    #[getter]
    fn camera_outputs(&self) -> Vec<&'static str> {
        let p = self.spec.planes;
        [
            ("image", true),
            ("depth", p.depth),
            ("segmentation", p.segmentation),
        ]
        .into_iter()
        .filter_map(|(name, on)| on.then_some(name))
        .collect()
    }

    /// The curriculum's target task id.
    #[getter]
    fn target(&self) -> usize {
        self.curriculum.target().0
    }

    /// `(id, difficulty, fidelity)` of every task, by id.
    fn tasks(&self) -> Vec<(usize, String, String)> {
        task_table(&self.curriculum)
    }

    /// Task of each environment's next (auto-)reset.
    fn next_tasks(&self) -> PyResult<Vec<usize>> {
        Ok(self.state()?.next.iter().map(|t| t.0).collect())
    }

    /// Environment `env`'s next (auto-)reset starts an episode of `task`; the episode in
    /// progress continues.
    fn set_task(&self, env: usize, task: usize) -> PyResult<()> {
        self.check_env(env)?;
        let task = self.check_task(task)?;
        let mut s = self.state()?;
        s.next[env] = task;
        s.vec.set_env_task(env, task).map_err(value_error)
    }

    /// Starts a new episode in the environments `envs` (all when `None`), each of its next
    /// task; `seed` first re-seeds every environment's RNG (as the constructor does). Returns
    /// `(state (n, 8) float32, camera, task (n,) int64)` of all environments, `camera` a dict
    /// of `"image"` (n, h, w, 3) uint8 and the planes of [`VecEnvCore::camera_outputs`].
    #[pyo3(signature = (envs=None, seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        envs: Option<Vec<usize>>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let envs = match envs {
            Some(list) => {
                for &i in &list {
                    self.check_env(i)?;
                }
                let mut sorted = list.clone();
                sorted.sort_unstable();
                sorted.dedup();
                if sorted.len() != list.len() {
                    return Err(PyValueError::new_err("reset lists an environment twice"));
                }
                list
            }
            None => (0..self.n).collect(),
        };
        let mut guard = self.state()?;
        if !guard.started && envs.len() != self.n {
            return Err(PyValueError::new_err(
                "the first reset must reset every environment",
            ));
        }
        let s = &mut *guard;
        if let Some(seed) = seed {
            s.vec.reseed(seed);
        }
        let pairs: Vec<(usize, TaskId)> = envs.iter().map(|&i| (i, s.next[i])).collect();
        let vec = &mut s.vec;
        py.detach(|| vec.reset_envs(&pairs)).map_err(value_error)?;
        s.started = true;
        s.vec.take_episodes();
        self.observation(py, s)
    }

    /// Steps every environment with its row of `actions` (float32, shape `(n, 5)`, finite).
    /// Returns `(state, camera, reward, terminated, truncated, task, finished)`: the observation
    /// after the step (the first of a new episode where one auto-reset; `camera` as `reset`'s),
    /// the step's rewards (float32) and flags, each environment's current task, and for the `k`
    /// episodes that ended, `finished = (env (k,), final_state (k, 8), final_camera (a dict
    /// of (k, …) arrays), return (k,) float64, length (k,), time_limit (k,), goal_reached (k,),
    /// task (k,))`.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let shape = actions.shape();
        if shape != [self.n, ACTION_LEN] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({}, {ACTION_LEN}) (got {shape:?})",
                self.n
            )));
        }
        // Owned, so that no Python object is touched while the GIL is released.
        let acts: Vec<f32> = actions.as_array().iter().copied().collect();
        drop(actions);
        if let Some(k) = acts.iter().position(|a| !a.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "actions[{}, {}] is not finite (got {}); nothing was stepped",
                k / ACTION_LEN,
                k % ACTION_LEN,
                acts[k]
            )));
        }
        let mut guard = self.state()?;
        if !guard.started {
            return Err(PyValueError::new_err("call reset() before step()"));
        }
        let s = &mut *guard;
        let vec = &mut s.vec;
        py.detach(|| vec.step(&acts)).map_err(value_error)?;
        let episodes = s.vec.take_episodes();
        let k = episodes.len();
        let mut fv = Vec::with_capacity(k * OBS_LEN);
        let mut fi = Vec::with_capacity(k * self.spec.image_len());
        for e in &episodes {
            fv.extend_from_slice(s.vec.final_vector(e.env));
            fi.extend_from_slice(s.vec.final_image(e.env));
        }
        let col = |f: &dyn Fn(&ficl_core::vec_env::EpisodeStats) -> i64| -> Vec<i64> {
            episodes.iter().map(f).collect()
        };
        let returns: Vec<f64> = episodes.iter().map(|e| e.episode_return).collect();
        let reached: Vec<bool> = episodes.iter().map(|e| e.goal_reached).collect();
        let finished = PyTuple::new(
            py,
            [
                array(py, &[k], &col(&|e| e.env as i64))?,
                array(py, &[k, OBS_LEN], &fv)?,
                self.camera(py, k, &fi)?.into_any(),
                array(py, &[k], &returns)?,
                array(py, &[k], &col(&|e| e.length as i64))?,
                array(py, &[k], &col(&|e| e.time_limit as i64))?,
                array(py, &[k], &reached)?,
                array(py, &[k], &col(&|e| e.task.0 as i64))?,
            ],
        )?;
        let obs = self.observation(py, s)?;
        PyTuple::new(
            py,
            [
                obs.get_item(0)?,
                obs.get_item(1)?,
                array(py, &[self.n], s.vec.rewards())?,
                array(py, &[self.n], s.vec.terminated())?,
                array(py, &[self.n], s.vec.truncated())?,
                obs.get_item(2)?,
                finished.into_any(),
            ],
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "VecEnvCore(num_envs={}, image={}x{}, tasks={})",
            self.n,
            self.height,
            self.width,
            self.curriculum.len()
        )
    }
}
