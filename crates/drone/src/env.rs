//! `DroneEnv`: the drone scenario as a [`ficl_core::env::Env`] (docs/method.md §7).
//!
//! Glues the parts together: a task table (TaskId → difficulty, fidelity), episode sampling
//! (`episode`), the dynamics (`dynamics`), the reward r_t = γ_d·(d_{t−1} − d_t) + γ_g·[d_t ≤ ε_g]
//! (eq. 4.13), goal termination at d_t ≤ ε_g and truncation at Tmax (eq. 4.14), the 8-value
//! observation vector of eq. 4.1 (raw, unnormalised: normalisation is the agent's) and, when the
//! environment has a [`Camera`], the image. Without a camera the observation is vector-only and
//! the step does no rendering work at all. A step that reaches the goal at t = Tmax counts as
//! terminated, not truncated.
//!
//! One [`Env::step`] is one policy decision: `drone.decision_interval` = k physics steps with the
//! same action, their rewards summed, the camera rendered once after them. The episode ends at
//! the physics step that reaches the goal or `Tmax`, even mid-decision. [`Env::time_limit`] is
//! in decisions (`ceil(Tmax / k)`), so the vectorised runner's counts, budgets and reports are
//! all in decisions; [`DroneEnv::elapsed`] and [`DroneEnv::physics_time_limit`] are in physics
//! steps.

use ficl_core::env::{check_action, Env, EnvError, ImagePlanes, ObsSpec, Step};
use ficl_core::{Task, TaskId};
use rand::RngCore;

use crate::camera::{Camera, CameraFactory};
use crate::config::{ConfigError, DroneConfig};
use crate::dynamics::{DroneState, Dynamics};
use crate::episode::{norm, time_limit, EpisodeParams};

/// Length of the observation vector (eq. 4.1 without V̄): relative position (3), velocity (3),
/// pitch, yaw.
pub const OBS_LEN: usize = 8;
/// Length of the action (eq. 4.2): x, y, z thrust, pitch rate, yaw rate.
pub const ACTION_LEN: usize = 5;

/// One drone environment.
pub struct DroneEnv {
    config: DroneConfig,
    dynamics: Dynamics,
    /// Indexed by `TaskId.0`: (difficulty index, fidelity index), `None` for ids not in the table.
    tasks: Vec<Option<(usize, usize)>>,
    camera: Option<Box<dyn Camera>>,
    state: DroneState,
    yaw_cs: (f64, f64),
    params: EpisodeParams,
    task: TaskId,
    /// goal + offset: what the observation is relative to.
    observed_target: [f64; 3],
    distance: f64,
    t: u32,
    time_limit: u32,
    reached: bool,
    in_progress: bool,
}

impl DroneEnv {
    /// A physics-only environment: vector observation, no image.
    pub fn new(config: &DroneConfig, tasks: &[Task]) -> Result<Self, ConfigError> {
        config.validate()?;
        let mut table = Vec::new();
        for task in tasks {
            if task.difficulty >= config.difficulties.len() {
                return Err(ConfigError::new(
                    format!("task {}", task.id),
                    format!(
                        "has difficulty index {}, but drone.difficulties has {} levels",
                        task.difficulty,
                        config.difficulties.len()
                    ),
                ));
            }
            if table.len() <= task.id.0 {
                table.resize(task.id.0 + 1, None);
            }
            if table[task.id.0].is_some() {
                return Err(ConfigError::new(
                    format!("task {}", task.id),
                    "is listed twice",
                ));
            }
            table[task.id.0] = Some((task.difficulty, task.fidelity));
        }
        Ok(Self {
            config: config.clone(),
            dynamics: Dynamics::new(&config.dynamics),
            tasks: table,
            camera: None,
            state: DroneState::START,
            yaw_cs: (1.0, 0.0),
            params: EpisodeParams {
                difficulty: 0,
                fidelity: 0,
                goal: [0.0; 3],
                offset: [0.0; 3],
                scene_seed: 0,
            },
            task: TaskId(0),
            observed_target: [0.0; 3],
            distance: 0.0,
            t: 0,
            time_limit: 1,
            reached: false,
            in_progress: false,
        })
    }

    /// An environment whose observation includes the image drawn by `camera`.
    pub fn with_camera(
        config: &DroneConfig,
        tasks: &[Task],
        camera: Box<dyn Camera>,
    ) -> Result<Self, ConfigError> {
        let mut env = Self::new(config, tasks)?;
        let (h, w) = camera.size();
        if h == 0 || w == 0 {
            return Err(ConfigError::new(
                "drone.image",
                format!("the camera's image size must be ≥ 1×1 (got {h}×{w})"),
            ));
        }
        env.camera = Some(camera);
        Ok(env)
    }

    /// `n` environments for a `VecEnv`; environment `i` gets camera `cameras(i)`, or none at all
    /// when `cameras` is `None` (physics only).
    pub fn many(
        config: &DroneConfig,
        tasks: &[Task],
        n: usize,
        cameras: Option<&CameraFactory<'_>>,
    ) -> Result<Vec<Self>, ConfigError> {
        (0..n)
            .map(|i| match cameras {
                Some(factory) => Self::with_camera(config, tasks, factory(i)),
                None => Self::new(config, tasks),
            })
            .collect()
    }

    pub fn config(&self) -> &DroneConfig {
        &self.config
    }

    /// (difficulty index, fidelity index) of `task`, if it is in the table.
    pub fn task_levels(&self, task: TaskId) -> Option<(usize, usize)> {
        self.tasks.get(task.0).copied().flatten()
    }

    /// Draw the parameters of an episode of `task` from `rng` (what `reset` does first).
    pub fn sample_episode(
        &self,
        task: TaskId,
        rng: &mut dyn RngCore,
    ) -> Result<EpisodeParams, EnvError> {
        let (difficulty, fidelity) = self.task_levels(task).ok_or(EnvError::UnknownTask(task))?;
        Ok(EpisodeParams::sample(
            &self.config,
            difficulty,
            fidelity,
            rng,
        ))
    }

    /// Start an episode with the given parameters (possibly edited after `sample_episode`).
    /// `task` is only recorded; the levels come from `params`. The difficulty index must be valid;
    /// a fidelity index the camera lacks is [`EnvError::UnknownFidelity`], with nothing changed.
    pub fn reset_with(
        &mut self,
        task: TaskId,
        params: EpisodeParams,
        vector: &mut [f32],
        image: &mut [u8],
    ) -> Result<(), EnvError> {
        if let Some(camera) = self.camera.as_mut() {
            camera.reset(
                params.scene_seed,
                params.goal.map(|g| g as f32),
                params.fidelity,
            )?;
        }
        self.task = task;
        self.params = params;
        self.state = DroneState::START;
        self.yaw_cs = self.state.yaw_cos_sin();
        self.observed_target = std::array::from_fn(|i| params.goal[i] + params.offset[i]);
        self.distance = params.start_distance();
        self.t = 0;
        self.time_limit = time_limit(self.config.episode.time_limit_factor, self.distance);
        self.reached = false;
        self.in_progress = true;
        self.write_obs(vector, image);
        Ok(())
    }

    /// The drone's state after the last step.
    pub fn state(&self) -> &DroneState {
        &self.state
    }

    /// The current episode's parameters (goal, offsets, levels, scene seed).
    pub fn episode(&self) -> &EpisodeParams {
        &self.params
    }

    /// Task of the current episode.
    pub fn task(&self) -> TaskId {
        self.task
    }

    /// True drone–goal distance d_t after the last step, m.
    pub fn distance(&self) -> f64 {
        self.distance
    }

    /// Physics steps taken in the current episode (k per decision, fewer in the last).
    pub fn elapsed(&self) -> u32 {
        self.t
    }

    /// `Tmax` of the current episode in physics steps (eq. 4.14); [`Env::time_limit`] is the
    /// same limit in decisions.
    pub fn physics_time_limit(&self) -> u32 {
        self.time_limit
    }

    fn write_obs(&mut self, vector: &mut [f32], image: &mut [u8]) {
        let s = &self.state;
        let o = [
            s.position[0] - self.observed_target[0],
            s.position[1] - self.observed_target[1],
            s.position[2] - self.observed_target[2],
            s.velocity[0],
            s.velocity[1],
            s.velocity[2],
            s.pitch,
            s.yaw,
        ];
        for (dst, src) in vector[..OBS_LEN].iter_mut().zip(o) {
            *dst = src as f32;
        }
        if let Some(camera) = self.camera.as_mut() {
            camera.render(
                s.position.map(|p| p as f32),
                s.pitch as f32,
                s.yaw as f32,
                image,
            );
        }
    }
}

impl Env for DroneEnv {
    fn obs_spec(&self) -> ObsSpec {
        ObsSpec {
            vector_len: OBS_LEN,
            image: self.camera.as_ref().map(|c| c.size()),
            planes: self
                .camera
                .as_ref()
                .map_or(ImagePlanes::RGB, |c| c.planes()),
        }
    }

    fn action_len(&self) -> usize {
        ACTION_LEN
    }

    fn reset(
        &mut self,
        task: TaskId,
        rng: &mut dyn RngCore,
        vector: &mut [f32],
        image: &mut [u8],
    ) -> Result<(), EnvError> {
        let params = self.sample_episode(task, rng)?;
        self.reset_with(task, params, vector, image)
    }

    #[inline]
    fn step(
        &mut self,
        action: &[f32],
        vector: &mut [f32],
        image: &mut [u8],
    ) -> Result<Step, EnvError> {
        if !self.in_progress {
            return Err(EnvError::NotReset);
        }
        check_action(action, ACTION_LEN)?;
        // eq. 4.2: each component clipped to [−1, 1].
        let a: [f64; ACTION_LEN] = std::array::from_fn(|i| action[i].clamp(-1.0, 1.0) as f64);
        let r = &self.config.reward;
        // −0.0 is the additive identity (0.0 + −0.0 would be +0.0), so k = 1 gives exactly the
        // one physics step's reward.
        let mut reward = -0.0f64;
        let (mut terminated, mut truncated) = (false, false);
        for _ in 0..self.config.decision_interval {
            self.dynamics.step(&mut self.state, &mut self.yaw_cs, &a);
            self.t += 1;
            let p = self.state.position;
            let g = self.params.goal;
            let d = norm([p[0] - g[0], p[1] - g[1], p[2] - g[2]]);
            // eq. 4.13–4.14.
            terminated = d <= r.goal_radius;
            let mut step_reward = r.distance_weight * (self.distance - d);
            if terminated {
                step_reward += r.goal_bonus;
            }
            reward += step_reward;
            self.distance = d;
            truncated = !terminated && self.t >= self.time_limit;
            if terminated || truncated {
                break;
            }
        }
        self.reached = terminated;
        self.in_progress = !(terminated || truncated);
        self.write_obs(vector, image);
        Ok(Step {
            reward: reward as f32,
            terminated,
            truncated,
        })
    }

    fn time_limit(&self) -> u32 {
        self.time_limit.div_ceil(self.config.decision_interval)
    }

    fn goal_reached(&self) -> bool {
        self.reached
    }

    fn save_episode(&self) -> Result<Vec<u8>, EnvError> {
        if !self.in_progress {
            return Err(EnvError::NotReset);
        }
        let mut b = Vec::with_capacity(SNAPSHOT_LEN);
        let p = &self.params;
        for v in [p.difficulty as u64, p.fidelity as u64, p.scene_seed] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        let s = &self.state;
        let floats = p
            .goal
            .iter()
            .chain(&p.offset)
            .chain(&s.position)
            .chain(&s.velocity);
        for v in floats.chain([&s.pitch, &s.yaw, &self.distance]) {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&(self.task.0 as u64).to_le_bytes());
        b.extend_from_slice(&self.t.to_le_bytes());
        debug_assert_eq!(b.len(), SNAPSHOT_LEN);
        Ok(b)
    }

    fn restore_episode(
        &mut self,
        bytes: &[u8],
        vector: &mut [f32],
        image: &mut [u8],
    ) -> Result<(), EnvError> {
        if bytes.len() != SNAPSHOT_LEN {
            return Err(EnvError::BadSnapshot {
                expected: SNAPSHOT_LEN,
                got: bytes.len(),
            });
        }
        let word = |k: usize| u64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().unwrap());
        let float = |k: usize| f64::from_bits(word(k));
        let task = TaskId(word(18) as usize);
        let params = EpisodeParams {
            difficulty: word(0) as usize,
            fidelity: word(1) as usize,
            scene_seed: word(2),
            goal: [float(3), float(4), float(5)],
            offset: [float(6), float(7), float(8)],
        };
        if self.task_levels(task) != Some((params.difficulty, params.fidelity)) {
            return Err(EnvError::UnknownTask(task));
        }
        // Rebuild the episode (and its scene, from the seed), then move to the saved point.
        self.reset_with(task, params, vector, image)?;
        self.state = DroneState {
            position: [float(9), float(10), float(11)],
            velocity: [float(12), float(13), float(14)],
            pitch: float(15),
            yaw: float(16),
        };
        self.yaw_cs = self.state.yaw_cos_sin();
        self.distance = float(17);
        self.t = u32::from_le_bytes(bytes[8 * 19..8 * 19 + 4].try_into().unwrap());
        self.write_obs(vector, image);
        Ok(())
    }
}

/// Bytes of a [`DroneEnv`] episode snapshot: 3 words of episode ids and seed, 15 floats
/// (goal, offset, position, velocity, pitch, yaw, distance), the task id and the step count.
const SNAPSHOT_LEN: usize = 8 * 19 + 4;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::BlackCamera;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn tasks() -> Vec<Task> {
        (0..3)
            .map(|d| Task {
                id: TaskId(d),
                difficulty: d,
                fidelity: 0,
            })
            .collect()
    }

    fn env() -> DroneEnv {
        DroneEnv::new(&DroneConfig::default(), &tasks()).unwrap()
    }

    fn fixed(goal: [f64; 3], offset: [f64; 3]) -> EpisodeParams {
        EpisodeParams {
            difficulty: 0,
            fidelity: 0,
            goal,
            offset,
            scene_seed: 0,
        }
    }

    #[test]
    fn reset_starts_at_origin_at_rest() {
        let mut e = env();
        let mut v = [9.0f32; OBS_LEN];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        e.reset(TaskId(1), &mut rng, &mut v, &mut []).unwrap();
        assert_eq!(*e.state(), DroneState::START);
        assert_eq!(e.obs_spec().image, None);
        let t = e.episode();
        assert_eq!(t.difficulty, 1);
        for (i, vi) in v[..3].iter().enumerate() {
            assert_eq!(*vi, (-(t.goal[i] + t.offset[i])) as f32);
        }
        assert_eq!(&v[3..], &[0.0; 5]);
        assert_eq!(
            e.time_limit(),
            time_limit(6.4, norm(t.goal)),
            "Tmax from d0"
        );
        assert_eq!(
            e.reset(TaskId(7), &mut rng, &mut v, &mut []),
            Err(EnvError::UnknownTask(TaskId(7)))
        );
    }

    #[test]
    fn first_step_is_hand_computable() {
        let mut e = env();
        let mut v = [0.0f32; OBS_LEN];
        e.reset_with(
            TaskId(0),
            fixed([45.0, 0.0, 0.0], [1.0, 2.0, 3.0]),
            &mut v,
            &mut [],
        )
        .unwrap();
        assert_eq!(e.time_limit(), 288);
        // Out-of-range thrust is clipped to 1: v = 1, x = 1/30, d = 45 − 1/30.
        let s = e.step(&[2.0, 0.0, 0.0, 0.0, 0.0], &mut v, &mut []).unwrap();
        let x = 1.0 / 30.0;
        assert!((e.distance() - (45.0 - x)).abs() < 1e-12);
        assert!((s.reward as f64 - 0.0001 * x).abs() < 1e-10);
        assert!(!s.terminated && !s.truncated);
        let expect = [x - 46.0, -2.0, -3.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        for i in 0..OBS_LEN {
            assert!((v[i] as f64 - expect[i]).abs() < 1e-6, "{i}: {v:?}");
        }
    }

    #[test]
    fn observation_never_contains_the_true_goal() {
        let mut e = env();
        let mut v = [0.0f32; OBS_LEN];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..50 {
            e.reset(TaskId(2), &mut rng, &mut v, &mut []).unwrap();
            let p = *e.episode();
            for _ in 0..5 {
                e.step(&[0.4, -0.3, 0.2, 0.1, 0.5], &mut v, &mut [])
                    .unwrap();
            }
            let pos = e.state().position;
            for i in 0..3 {
                // The observation is relative to goal + offset …
                assert!((v[i] as f64 - (pos[i] - p.goal[i] - p.offset[i])).abs() < 1e-4);
            }
            // … and offsets are non-zero, so it is never relative to the true goal.
            assert!(p.offset.iter().any(|o| o.abs() > 1e-3));
            assert!((0..3).any(|i| (v[i] as f64 - (pos[i] - p.goal[i])).abs() > 1e-3));
        }
    }

    /// Fly straight at the goal with full thrust along the goal direction (yaw 0).
    fn fly_to_goal(e: &mut DroneEnv, goal: [f64; 3]) -> (f64, Step, u32) {
        let mut v = [0.0f32; OBS_LEN];
        e.reset_with(TaskId(0), fixed(goal, [0.0; 3]), &mut v, &mut [])
            .unwrap();
        let n = norm(goal);
        let a = [
            (goal[0] / n) as f32,
            (goal[1] / n) as f32,
            (goal[2] / n) as f32,
            0.3,
            0.0,
        ];
        let mut total = 0.0f64;
        loop {
            let s = e.step(&a, &mut v, &mut []).unwrap();
            total += s.reward as f64;
            if s.done() {
                return (total, s, e.elapsed());
            }
        }
    }

    #[test]
    fn episode_return_is_distance_gain_plus_goal_bonus() {
        let mut e = env();
        let goal = [45.0, 10.0, 0.0];
        let (total, last, _) = fly_to_goal(&mut e, goal);
        assert!(last.terminated && !last.truncated && e.goal_reached());
        // Goal termination at distance ≤ 8, and not before (the previous step was farther).
        assert!(e.distance() <= 8.0 && e.distance() > 8.0 - 40.0 / 30.0);
        let expected = 0.0001 * (norm(goal) - e.distance()) + 0.1;
        assert!((total - expected).abs() < 1e-7, "{total} vs {expected}");
        // After the episode ends, step is refused until reset.
        let mut v = [0.0f32; OBS_LEN];
        assert_eq!(e.step(&[0.0; 5], &mut v, &mut []), Err(EnvError::NotReset));
    }

    /// Resets `e` to an episode whose goal is 45 m ahead on +x (Tmax = 288), no offsets.
    fn start_45_m_from_the_goal(e: &mut DroneEnv) -> [f32; OBS_LEN] {
        let mut v = [0.0f32; OBS_LEN];
        e.reset_with(
            TaskId(0),
            fixed([45.0, 0.0, 0.0], [0.0; 3]),
            &mut v,
            &mut [],
        )
        .unwrap();
        v
    }

    #[test]
    fn truncation_at_tmax_and_return_without_goal() {
        let mut e = env();
        let mut v = start_45_m_from_the_goal(&mut e);
        let d0 = e.distance();
        let mut total = 0.0f64;
        for t in 1..=288 {
            // Fly away from the goal: never reaches it.
            let s = e
                .step(&[-1.0, 0.3, 0.0, 0.0, 0.2], &mut v, &mut [])
                .unwrap();
            total += s.reward as f64;
            assert!(!s.terminated);
            assert_eq!(s.truncated, t == 288, "t = {t}");
        }
        assert!(!e.goal_reached());
        let expected = 0.0001 * (d0 - e.distance());
        assert!((total - expected).abs() < 1e-7, "{total} vs {expected}");
        assert!(total < 0.0);
    }

    #[test]
    fn non_finite_actions_are_errors_and_leave_state_unchanged() {
        let mut e = env();
        let mut v = [0.0f32; OBS_LEN];
        e.reset_with(
            TaskId(0),
            fixed([45.0, 0.0, 0.0], [0.0; 3]),
            &mut v,
            &mut [],
        )
        .unwrap();
        e.step(&[1.0, 0.0, 0.0, 0.0, 0.0], &mut v, &mut []).unwrap();
        let before = (*e.state(), e.elapsed(), v);
        for (c, bad) in [(0, f32::NAN), (3, f32::INFINITY), (4, f32::NEG_INFINITY)] {
            let mut a = [0.5f32; 5];
            a[c] = bad;
            match e.step(&a, &mut v, &mut []) {
                Err(EnvError::NonFiniteAction { component, .. }) => assert_eq!(component, c),
                other => panic!("{other:?}"),
            }
            assert_eq!((*e.state(), e.elapsed(), v), before);
        }
    }

    #[test]
    fn camera_env_has_an_image_and_renders_it() {
        let tasks = tasks();
        let factory = |i: usize| Box::new(BlackCamera::new(4 + i, 6)) as Box<dyn Camera>;
        let envs = DroneEnv::many(&DroneConfig::default(), &tasks, 2, Some(&factory)).unwrap();
        assert_eq!(envs[1].obs_spec().image, Some((5, 6)));
        let mut e = envs.into_iter().next().unwrap();
        let mut v = [0.0f32; OBS_LEN];
        let mut img = vec![1u8; 4 * 6 * 3];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        e.reset(TaskId(0), &mut rng, &mut v, &mut img).unwrap();
        assert!(img.iter().all(|&b| b == 0));
        img.fill(1);
        e.step(&[0.0; 5], &mut v, &mut img).unwrap();
        assert!(img.iter().all(|&b| b == 0));
    }

    #[test]
    fn a_restored_episode_continues_bit_for_bit() {
        let tasks = tasks();
        let factory = |_: usize| {
            let cam = crate::ForestCamera::new(&crate::RenderConfig::default(), 8, 8, &["LF1"]);
            Box::new(cam.unwrap()) as Box<dyn Camera>
        };
        let mut envs = DroneEnv::many(&DroneConfig::default(), &tasks, 2, Some(&factory)).unwrap();
        let (mut v, mut img) = ([0.0f32; OBS_LEN], vec![0u8; 8 * 8 * 3]);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        envs[0]
            .reset(TaskId(1), &mut rng, &mut v, &mut img)
            .unwrap();
        let action = |t: usize| [0.8, (t as f32 * 0.3).sin(), 0.1, 0.2, -0.4];
        for t in 0..40 {
            envs[0].step(&action(t), &mut v, &mut img).unwrap();
        }
        let bytes = envs[0].save_episode().unwrap();
        let (mut v2, mut img2) = ([0.0f32; OBS_LEN], vec![0u8; 8 * 8 * 3]);
        envs[1].restore_episode(&bytes, &mut v2, &mut img2).unwrap();
        assert_eq!((v, &img), (v2, &img2), "the restored observation");
        assert_eq!(envs[1].elapsed(), 40);
        for t in 40..80 {
            let a = envs[0].step(&action(t), &mut v, &mut img).unwrap();
            let b = envs[1].step(&action(t), &mut v2, &mut img2).unwrap();
            assert_eq!((a, v, &img), (b, v2, &img2), "step {t}");
        }
        assert_eq!(envs[0].time_limit(), envs[1].time_limit());
        let err = envs[1].restore_episode(&bytes[1..], &mut v2, &mut img2);
        assert_eq!(
            err,
            Err(EnvError::BadSnapshot {
                expected: SNAPSHOT_LEN,
                got: SNAPSHOT_LEN - 1
            })
        );
    }

    fn env_with_interval(k: u32) -> DroneEnv {
        let c = DroneConfig {
            decision_interval: k,
            ..DroneConfig::default()
        };
        DroneEnv::new(&c, &tasks()).unwrap()
    }

    fn wobble(t: usize) -> [f32; ACTION_LEN] {
        let t = t as f32;
        [
            1.0,
            0.2 * (0.1 * t).sin(),
            0.05 * (0.05 * t).cos(),
            0.3,
            0.0,
        ]
    }

    /// The step as it was before the decision interval existed: one physics step per call.
    fn one_physics_step(e: &mut DroneEnv, action: &[f32]) -> (f32, bool, bool) {
        let a: [f64; ACTION_LEN] = std::array::from_fn(|i| action[i].clamp(-1.0, 1.0) as f64);
        e.dynamics.step(&mut e.state, &mut e.yaw_cs, &a);
        e.t += 1;
        let (p, g) = (e.state.position, e.params.goal);
        let d = norm([p[0] - g[0], p[1] - g[1], p[2] - g[2]]);
        let r = &e.config.reward;
        let terminated = d <= r.goal_radius;
        let mut reward = r.distance_weight * (e.distance - d);
        if terminated {
            reward += r.goal_bonus;
        }
        e.distance = d;
        let truncated = !terminated && e.t >= e.time_limit;
        (reward as f32, terminated, truncated)
    }

    #[test]
    fn decision_interval_1_is_the_physics_step_bit_for_bit() {
        let (mut a, mut b) = (env_with_interval(1), env_with_interval(1));
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut va, mut vb) = ([0.0f32; OBS_LEN], [0.0f32; OBS_LEN]);
        for _ in 0..3 {
            let p = a.sample_episode(TaskId(2), &mut rng).unwrap();
            a.reset_with(TaskId(2), p, &mut va, &mut []).unwrap();
            b.reset_with(TaskId(2), p, &mut vb, &mut []).unwrap();
            for t in 0.. {
                let s = a.step(&wobble(t), &mut va, &mut []).unwrap();
                let (reward, terminated, truncated) = one_physics_step(&mut b, &wobble(t));
                b.write_obs(&mut vb, &mut []);
                assert_eq!(s.reward.to_bits(), reward.to_bits(), "step {t}");
                assert_eq!((s.terminated, s.truncated), (terminated, truncated));
                assert_eq!(va.map(f32::to_bits), vb.map(f32::to_bits));
                if s.done() {
                    break;
                }
            }
            assert_eq!(a.time_limit(), a.physics_time_limit());
        }
    }

    /// Counts the frames it is asked to draw.
    struct CountingCamera(std::sync::Arc<std::sync::atomic::AtomicUsize>);

    impl Camera for CountingCamera {
        fn size(&self) -> (usize, usize) {
            (2, 2)
        }
        fn reset(&mut self, _: u64, _: [f32; 3], _: usize) -> Result<(), EnvError> {
            Ok(())
        }
        fn render(&mut self, _: [f32; 3], _: f32, _: f32, out: &mut [u8]) {
            self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            out.fill(7);
        }
    }

    #[test]
    fn a_decision_of_k_steps_sums_their_rewards_and_renders_once() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let frames = std::sync::Arc::new(AtomicUsize::new(0));
        let c = DroneConfig {
            decision_interval: 3,
            ..DroneConfig::default()
        };
        let camera = Box::new(CountingCamera(frames.clone()));
        let mut coarse = DroneEnv::with_camera(&c, &tasks(), camera).unwrap();
        let mut fine = env_with_interval(1);
        let params = fixed([45.0, 0.0, 0.0], [2.0, -1.0, 0.5]);
        let (mut vc, mut vf, mut img) = ([0.0f32; OBS_LEN], [0.0f32; OBS_LEN], [0u8; 12]);
        coarse
            .reset_with(TaskId(0), params, &mut vc, &mut img)
            .unwrap();
        fine.reset_with(TaskId(0), params, &mut vf, &mut [])
            .unwrap();
        assert_eq!(
            frames.load(Ordering::Relaxed),
            1,
            "reset renders the first frame"
        );
        // Tmax = 288 physics steps = 96 decisions of 3.
        assert_eq!(coarse.physics_time_limit(), 288);
        assert_eq!(coarse.time_limit(), 96);
        let mut decisions = 0;
        loop {
            let action = wobble(decisions);
            let s = coarse.step(&action, &mut vc, &mut img).unwrap();
            decisions += 1;
            let mut sum = 0.0f64;
            let mut last = Step {
                reward: 0.0,
                terminated: false,
                truncated: false,
            };
            for _ in 0..3 {
                last = fine.step(&action, &mut vf, &mut []).unwrap();
                sum += last.reward as f64;
                if last.done() {
                    break;
                }
            }
            assert!(
                (s.reward as f64 - sum).abs() < 1e-7,
                "{} vs {sum}",
                s.reward
            );
            assert_eq!(
                (s.terminated, s.truncated),
                (last.terminated, last.truncated)
            );
            assert_eq!(
                vc, vf,
                "decision {decisions}: the same state as 3 physics steps"
            );
            assert_eq!(coarse.elapsed(), fine.elapsed());
            assert_eq!(frames.load(Ordering::Relaxed), 1 + decisions);
            if s.done() {
                break;
            }
        }
        // Thrust mostly toward +x reaches a goal 45 m ahead well within Tmax.
        assert!(coarse.goal_reached());
        assert!(coarse.elapsed() <= 3 * decisions as u32);
        assert!(coarse.elapsed() > 3 * (decisions as u32 - 1));
    }

    #[test]
    fn the_time_limit_stays_in_physics_steps_whatever_the_interval() {
        // Fly away from the goal: the episode is truncated at exactly Tmax = 288 physics steps,
        // which is ceil(288 / k) decisions, the last one short when k does not divide 288.
        for k in [1u32, 4, 5, 7, 288, 1000] {
            let mut e = env_with_interval(k);
            let mut v = start_45_m_from_the_goal(&mut e);
            assert_eq!(e.time_limit(), 288u32.div_ceil(k), "k = {k}");
            let mut decisions = 0;
            loop {
                let s = e
                    .step(&[-1.0, 0.2, 0.0, 0.0, 0.1], &mut v, &mut [])
                    .unwrap();
                decisions += 1;
                assert!(!s.terminated);
                if s.truncated {
                    break;
                }
            }
            assert_eq!((e.elapsed(), decisions), (288, e.time_limit()), "k = {k}");
        }
    }

    #[test]
    fn task_table_is_validated() {
        let c = DroneConfig::default();
        let bad = [Task {
            id: TaskId(0),
            difficulty: 3,
            fidelity: 0,
        }];
        assert!(DroneEnv::new(&c, &bad).is_err());
        let dup = [tasks()[0], tasks()[0]];
        assert!(DroneEnv::new(&c, &dup).is_err());
    }
}
