//! The collect phase of an outer iteration, one function per schedule, and evaluation episodes.
//!
//! - [`collect_whole_episodes`] (the thesis schedule, `run.schedule = "iteration"`): every
//!   environment starts an episode of the one task the teacher picked; they run, auto-resetting,
//!   until `min_steps` steps are collected, then no new episode starts and the rollout ends when
//!   the last running one does, so it holds only whole episodes, at least one per environment.
//! - [`collect_steps`] (`run.schedule = "episode"`, docs/method.md §8.1): every environment takes `steps`
//!   steps; whenever an episode ends the teacher draws the environment's next task (on this
//!   thread, in environment order, so the draws do not depend on the thread count) and the
//!   environment starts it. Episodes run on across rollouts; each rollout ends with a cut that
//!   bootstraps from the current observation.
//!
//! Both hand every step to the student and return a [`Collected`]: the finished episodes and, per
//! task, the steps and environment seconds spent on it, from which [`Collected::task_costs`] gives
//! each task its own sampling cost. [`evaluate`] runs deterministic episodes of one task on fresh
//! environments. Each returns `None` when the stop flag is raised.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use ficl_core::env::Env;
use ficl_core::teacher::Teacher;
use ficl_core::vec_env::{AutoReset, EpisodeStats, VecEnv};
use ficl_core::TaskId;
use rand::RngCore;

use crate::run::clock::Clock;
use crate::run::student::{StepRecord, Student};

/// What one collect phase gathered.
#[derive(Clone, Debug, Default)]
pub struct Collected {
    /// Environment steps collected (= samples stored by the student).
    pub steps: u64,
    /// Episodes that finished, in the order they ended (step, then environment index).
    pub episodes: Vec<EpisodeStats>,
    /// By task id: steps collected on it.
    pub task_steps: Vec<u64>,
    /// By task id: seconds its environments spent simulating and rendering (0 with the
    /// iteration schedule, which does not time environments separately).
    pub task_env_s: Vec<f64>,
    /// Wall seconds of the whole collect phase, and of the part inside the `VecEnv`.
    pub wall_s: f64,
    pub env_wall_s: f64,
}

impl Collected {
    fn new(n_tasks: usize) -> Collected {
        Collected {
            task_steps: vec![0; n_tasks],
            task_env_s: vec![0.0; n_tasks],
            ..Collected::default()
        }
    }

    /// By task id, the sampling cost per step of every task that was stepped (else `None`).
    ///
    /// Modelled: the clock's figure. Measured: the rollout's wall time split so that the tasks'
    /// shares add up to it — the time inside the `VecEnv` in proportion to each task's own
    /// environment seconds, the rest (policy inference, storing steps) in proportion to its
    /// steps — then divided by the task's steps.
    pub fn task_costs(&self, clock: &Clock) -> Vec<Option<f64>> {
        let busy: f64 = self.task_env_s.iter().sum();
        let other_s = (self.wall_s - self.env_wall_s).max(0.0);
        let steps = self.steps.max(1) as f64;
        (0..self.task_steps.len())
            .map(|a| {
                let n = self.task_steps[a];
                if n == 0 {
                    return None;
                }
                if let Some(c) = clock.fixed_step_s(TaskId(a)) {
                    return Some(c);
                }
                let env_share = if busy > 0.0 {
                    self.task_env_s[a] / busy
                } else {
                    n as f64 / steps
                };
                let seconds = env_share * self.env_wall_s + other_s * n as f64 / steps;
                Some(seconds / n as f64)
            })
            .collect()
    }

    /// The sampling seconds of the whole rollout on `clock`.
    pub fn sample_s(&self, clock: &Clock) -> f64 {
        clock.mixed_sample_s(self.wall_s, &self.task_steps)
    }
}

/// The thesis schedule's rollout: whole episodes of `task` (see the module docs). The
/// environments are re-seeded with `env_seed` first.
pub fn collect_whole_episodes<E: Env>(
    vec: &mut VecEnv<E>,
    student: &mut dyn Student,
    task: TaskId,
    min_steps: u64,
    env_seed: u64,
    n_tasks: usize,
    stop: &AtomicBool,
) -> Result<Option<Collected>> {
    let t0 = Instant::now();
    let mut inputs = PolicyInputs::new(vec);
    let mut rollout = Collected::new(n_tasks);
    vec.set_auto_reset(AutoReset::On);
    vec.reseed(env_seed);
    vec.reset_all(task)?;
    while inputs.gather(vec) {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let k = inputs.idx.len() as u64;
        if rollout.steps + k >= min_steps {
            vec.set_auto_reset(AutoReset::Off);
        }
        let act = student.act(&inputs.vectors, &inputs.images, inputs.idx.len(), false)?;
        inputs.scatter(&act.actions, vec.action_len());
        vec.step(&inputs.actions)?;
        inputs.record(vec, &act, student)?;
        rollout.steps += k;
    }
    cut_all(vec, student)?;
    rollout.task_steps[task.0] = rollout.steps;
    rollout.episodes = vec.take_episodes();
    rollout.wall_s = t0.elapsed().as_secs_f64();
    Ok(Some(rollout))
}

/// The episode schedule's rollout: `steps` steps of every environment, a task drawn from
/// `teacher` with `rng` for every episode that starts (see the module docs). `running` says
/// whether the environments hold episodes in progress (from the last rollout or a checkpoint);
/// if not, every environment first starts one. The environments are re-seeded with `env_seed`
/// first, so the episodes this rollout starts depend only on it and the teacher's draws.
#[allow(clippy::too_many_arguments)]
pub fn collect_steps<E: Env>(
    vec: &mut VecEnv<E>,
    student: &mut dyn Student,
    teacher: &mut dyn Teacher,
    rng: &mut dyn RngCore,
    running: bool,
    steps: u64,
    env_seed: u64,
    stop: &AtomicBool,
) -> Result<Option<Collected>> {
    let t0 = Instant::now();
    let mut inputs = PolicyInputs::new(vec);
    let mut rollout = Collected::new(teacher.n_tasks());
    vec.set_auto_reset(AutoReset::Off);
    vec.set_timing(true);
    vec.reseed(env_seed);
    if !running {
        let starts: Vec<(usize, TaskId)> =
            (0..vec.len()).map(|e| (e, teacher.sample(rng))).collect();
        reset_timed(vec, &starts, &mut rollout)?;
    }
    let mut starts: Vec<(usize, TaskId)> = Vec::with_capacity(vec.len());
    for _ in 0..steps {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        inputs.gather(vec);
        let act = student.act(&inputs.vectors, &inputs.images, inputs.idx.len(), false)?;
        inputs.scatter(&act.actions, vec.action_len());
        let t = Instant::now();
        vec.step(&inputs.actions)?;
        rollout.env_wall_s += t.elapsed().as_secs_f64();
        for e in 0..vec.len() {
            let task = vec.env_task(e).0;
            rollout.task_steps[task] += 1;
            rollout.task_env_s[task] += vec.env_seconds()[e];
        }
        inputs.record(vec, &act, student)?;
        rollout.steps += vec.len() as u64;
        // Phase two: the finished environments start their next episodes.
        starts.clear();
        for e in 0..vec.len() {
            if vec.terminated()[e] || vec.truncated()[e] {
                starts.push((e, teacher.sample(rng)));
            }
        }
        reset_timed(vec, &starts, &mut rollout)?;
    }
    cut_all(vec, student)?;
    rollout.episodes = vec.take_episodes();
    rollout.wall_s = t0.elapsed().as_secs_f64();
    Ok(Some(rollout))
}

/// Starts the listed environments' episodes, charging each reset to its new task.
fn reset_timed<E: Env>(
    vec: &mut VecEnv<E>,
    starts: &[(usize, TaskId)],
    rollout: &mut Collected,
) -> Result<()> {
    if starts.is_empty() {
        return Ok(());
    }
    let t = Instant::now();
    vec.reset_envs(starts)?;
    rollout.env_wall_s += t.elapsed().as_secs_f64();
    for &(e, task) in starts {
        rollout.task_env_s[task.0] += vec.env_seconds()[e];
    }
    Ok(())
}

/// Closes every environment's run of steps, bootstrapping from its current observation.
fn cut_all<E: Env>(vec: &VecEnv<E>, student: &mut dyn Student) -> Result<()> {
    let spec = vec.obs_spec();
    let (vl, il) = (spec.vector_len, spec.image_len());
    for e in 0..vec.len() {
        student.cut(
            e,
            &vec.vectors()[e * vl..(e + 1) * vl],
            &vec.images()[e * il..(e + 1) * il],
        )?;
    }
    Ok(())
}

/// Result of one evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalStats {
    pub episodes: u64,
    pub mean_return: f64,
    pub std_return: f64,
    pub mean_frac_tmax: f64,
    pub success_rate: f64,
    pub mean_length: f64,
    pub steps: u64,
}

impl EvalStats {
    /// Aggregates finished episodes (docs/method.md §5: mean return, mean `T/Tmax`); zeros for none.
    pub fn of(episodes: &[EpisodeStats]) -> EvalStats {
        let n = episodes.len().max(1) as f64;
        let mean_return = episodes.iter().map(|e| e.episode_return).sum::<f64>() / n;
        let var = episodes
            .iter()
            .map(|e| (e.episode_return - mean_return).powi(2))
            .sum::<f64>()
            / n;
        EvalStats {
            episodes: episodes.len() as u64,
            mean_return,
            std_return: var.sqrt(),
            mean_frac_tmax: episodes.iter().map(|e| e.frac_time_limit()).sum::<f64>() / n,
            success_rate: episodes.iter().filter(|e| e.goal_reached).count() as f64 / n,
            mean_length: episodes.iter().map(|e| e.length as f64).sum::<f64>() / n,
            steps: episodes.iter().map(|e| e.length as u64).sum(),
        }
    }
}

/// What one evaluation runs: `episodes` deterministic episodes of `task`, at most `num_envs`
/// environments at a time on `threads` threads, environments seeded with `seed`; with
/// `blank_camera`, the policy sees every image as this one RGB colour (docs/method.md §8.5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvalPlan {
    pub task: TaskId,
    pub episodes: usize,
    pub num_envs: usize,
    pub threads: usize,
    pub seed: u64,
    pub blank_camera: Option<[u8; 3]>,
}

/// Runs `plan` with `student` on fresh environments and aggregates the episodes; `None` when
/// `stop` is raised. Episodes are taken in environment order within each round, never by
/// finishing time (that would favour short ones). Used by the outer loop (target task) and by
/// `ficl eval` (every task).
pub fn evaluate<E: Env>(
    student: &mut dyn Student,
    make_envs: &dyn Fn(usize) -> Result<Vec<E>>,
    plan: &EvalPlan,
    stop: &AtomicBool,
) -> Result<Option<EvalStats>> {
    evaluate_watched(student, make_envs, plan, stop, &mut |_, _, _| {})
}

/// What [`evaluate_watched`] calls after every reset and step: `(round, envs, moved)`.
pub type EvalWatcher<'a, E> = dyn FnMut(usize, &VecEnv<E>, &[bool]) + 'a;

/// [`evaluate`], calling `watch(round, envs, moved)` after every reset (all `true`) and every
/// step (`moved[i]`: environment `i` was running before the step), so a caller can read the
/// environments' states, e.g. trajectories. Round `r`'s environment `i` plays episode
/// `r · envs + i` of the evaluation.
pub fn evaluate_watched<E: Env>(
    student: &mut dyn Student,
    make_envs: &dyn Fn(usize) -> Result<Vec<E>>,
    plan: &EvalPlan,
    stop: &AtomicBool,
    watch: &mut EvalWatcher<'_, E>,
) -> Result<Option<EvalStats>> {
    let EvalPlan {
        task,
        episodes,
        num_envs,
        threads,
        seed,
        blank_camera,
    } = *plan;
    let n = num_envs.min(episodes).max(1);
    let mut vec = VecEnv::new(make_envs(n)?, threads, seed)?;
    vec.set_auto_reset(AutoReset::Off);
    let mut collected: Vec<EpisodeStats> = Vec::with_capacity(episodes);
    let mut inputs = PolicyInputs::new(&vec);
    let mut moved = vec![true; vec.len()];
    let mut round = 0;
    while collected.len() < episodes {
        vec.reset_all(task).context("evaluation")?;
        moved.fill(true);
        watch(round, &vec, &moved);
        while inputs.gather(&vec) {
            if stop.load(Ordering::Relaxed) {
                return Ok(None);
            }
            if let Some(rgb) = blank_camera {
                for px in inputs.images.chunks_exact_mut(3) {
                    px.copy_from_slice(&rgb);
                }
            }
            let act = student.act(&inputs.vectors, &inputs.images, inputs.idx.len(), true)?;
            inputs.scatter(&act.actions, vec.action_len());
            moved.copy_from_slice(vec.active());
            vec.step(&inputs.actions).context("evaluation")?;
            watch(round, &vec, &moved);
        }
        round += 1;
        let mut eps = vec.take_episodes();
        eps.sort_by_key(|e| e.env);
        let need = episodes - collected.len();
        collected.extend(eps.into_iter().take(need));
    }
    Ok(Some(EvalStats::of(&collected)))
}

/// The observations of the environments still running, packed for the policy.
struct PolicyInputs {
    idx: Vec<usize>,
    vectors: Vec<f32>,
    images: Vec<u8>,
    /// Full `n · action_len` action buffer (zeros for inactive environments).
    actions: Vec<f32>,
    vl: usize,
    il: usize,
}

impl PolicyInputs {
    fn new<E: Env>(vec: &VecEnv<E>) -> PolicyInputs {
        let spec = vec.obs_spec();
        PolicyInputs {
            idx: Vec::with_capacity(vec.len()),
            vectors: Vec::new(),
            images: Vec::new(),
            actions: vec![0.0; vec.len() * vec.action_len()],
            vl: spec.vector_len,
            il: spec.image_len(),
        }
    }

    /// Packs the active environments' observations; false when none is active.
    fn gather<E: Env>(&mut self, vec: &VecEnv<E>) -> bool {
        self.idx.clear();
        self.idx.extend(
            vec.active()
                .iter()
                .enumerate()
                .filter(|(_, a)| **a)
                .map(|(i, _)| i),
        );
        self.vectors.clear();
        self.images.clear();
        let (v, im) = (vec.vectors(), vec.images());
        for &i in &self.idx {
            self.vectors
                .extend_from_slice(&v[i * self.vl..(i + 1) * self.vl]);
            self.images
                .extend_from_slice(&im[i * self.il..(i + 1) * self.il]);
        }
        !self.idx.is_empty()
    }

    fn scatter(&mut self, packed: &[f32], al: usize) {
        self.actions.fill(0.0);
        for (k, &i) in self.idx.iter().enumerate() {
            self.actions[i * al..(i + 1) * al].copy_from_slice(&packed[k * al..(k + 1) * al]);
        }
    }

    /// Hands the step just taken by every packed environment to the student.
    fn record<E: Env>(
        &self,
        vec: &VecEnv<E>,
        act: &crate::run::student::Act,
        student: &mut dyn Student,
    ) -> Result<()> {
        let (vl, il, al) = (self.vl, self.il, vec.action_len());
        for (j, &e) in self.idx.iter().enumerate() {
            student
                .record(
                    e,
                    &StepRecord {
                        vector: &self.vectors[j * vl..(j + 1) * vl],
                        image: &self.images[j * il..(j + 1) * il],
                        sample: &act.samples[j * al..(j + 1) * al],
                        log_prob: act.log_probs[j],
                        value: act.values[j],
                        reward: vec.rewards()[e],
                        terminated: vec.terminated()[e],
                        truncated: vec.truncated()[e],
                        final_vector: vec.final_vector(e),
                        final_image: vec.final_image(e),
                    },
                )
                .with_context(|| format!("storing the step of environment {e}"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ficl_core::vec_env::EpisodeStats;

    #[test]
    fn eval_stats_by_hand() {
        let ep = |ret: f64, len: u32, tmax: u32, reached: bool| EpisodeStats {
            env: 0,
            task: TaskId(0),
            episode_return: ret,
            length: len,
            time_limit: tmax,
            goal_reached: reached,
            terminated: reached,
        };
        let s = EvalStats::of(&[ep(1.0, 50, 100, true), ep(3.0, 100, 100, false)]);
        assert_eq!(
            (
                s.mean_return,
                s.std_return,
                s.mean_frac_tmax,
                s.success_rate
            ),
            (2.0, 1.0, 0.75, 0.5)
        );
        assert_eq!((s.mean_length, s.steps, s.episodes), (75.0, 150, 2));
    }

    #[test]
    fn measured_task_costs_add_up_to_the_wall_time() {
        // 300 steps: task 0 took 100 steps and 0.3 env-seconds, task 2 200 steps and 0.1.
        // Inside the VecEnv 0.8 s of wall time, 0.4 s outside (inference), 1.2 s in all.
        let r = Collected {
            steps: 300,
            episodes: Vec::new(),
            task_steps: vec![100, 0, 200],
            task_env_s: vec![0.3, 0.0, 0.1],
            wall_s: 1.2,
            env_wall_s: 0.8,
        };
        let clock = Clock::measured();
        let c = r.task_costs(&clock);
        // task 0: (0.75 · 0.8 + 0.4 · 1/3) / 100; task 2: (0.25 · 0.8 + 0.4 · 2/3) / 200.
        assert!((c[0].unwrap() - (0.6 + 0.4 / 3.0) / 100.0).abs() < 1e-15);
        assert_eq!(c[1], None);
        assert!((c[2].unwrap() - (0.2 + 0.8 / 3.0) / 200.0).abs() < 1e-15);
        let total = c[0].unwrap() * 100.0 + c[2].unwrap() * 200.0;
        assert!((total - r.wall_s).abs() < 1e-12);
        assert_eq!(r.sample_s(&clock), 1.2);
    }

    /// A 1-pixel camera that shows how far the goal is (red = 10 per unit); the student steers
    /// by the picture alone, so a blanked camera must change what it does.
    struct PixelEnv {
        x: f32,
        t: u32,
    }

    impl Env for PixelEnv {
        fn obs_spec(&self) -> ficl_core::env::ObsSpec {
            ficl_core::env::ObsSpec {
                vector_len: 1,
                image: Some((1, 1)),
                planes: Default::default(),
            }
        }
        fn action_len(&self) -> usize {
            1
        }
        fn reset(
            &mut self,
            _: TaskId,
            _: &mut dyn rand::RngCore,
            v: &mut [f32],
            im: &mut [u8],
        ) -> Result<(), ficl_core::env::EnvError> {
            (self.x, self.t) = (0.0, 0);
            self.observe(v, im);
            Ok(())
        }
        fn step(
            &mut self,
            a: &[f32],
            v: &mut [f32],
            im: &mut [u8],
        ) -> Result<ficl_core::env::Step, ficl_core::env::EnvError> {
            self.x += a[0];
            self.t += 1;
            self.observe(v, im);
            Ok(ficl_core::env::Step {
                reward: a[0],
                terminated: false,
                truncated: self.t >= 5,
            })
        }
        fn time_limit(&self) -> u32 {
            5
        }
        fn goal_reached(&self) -> bool {
            false
        }
    }

    impl PixelEnv {
        fn observe(&self, v: &mut [f32], im: &mut [u8]) {
            v[0] = 0.0;
            im.copy_from_slice(&[(10.0 * (10.0 - self.x)) as u8, 0, 0]);
        }
    }

    /// Acts `red / 100`: forward while the picture shows the goal far away.
    struct LookingStudent;

    impl Student for LookingStudent {
        fn act(
            &mut self,
            _: &[f32],
            images: &[u8],
            n: usize,
            _: bool,
        ) -> Result<crate::run::student::Act> {
            let actions: Vec<f32> = images
                .chunks(3)
                .take(n)
                .map(|p| p[0] as f32 / 100.0)
                .collect();
            Ok(crate::run::student::Act {
                samples: actions.clone(),
                log_probs: vec![0.0; n],
                values: vec![0.0; n],
                actions,
            })
        }
        fn record(&mut self, _: usize, _: &StepRecord) -> Result<()> {
            Ok(())
        }
        fn cut(&mut self, _: usize, _: &[f32], _: &[u8]) -> Result<()> {
            Ok(())
        }
        fn update(&mut self, _: f64) -> Result<ficl_run_dir::metrics::UpdateMetrics> {
            Ok(Default::default())
        }
        fn to_bytes(&self) -> Result<Vec<u8>> {
            Ok(Vec::new())
        }
        fn load_bytes(&mut self, _: &[u8]) -> Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_blank_camera_shows_the_policy_one_colour() {
        let make = |n: usize| -> Result<Vec<PixelEnv>> {
            Ok((0..n).map(|_| PixelEnv { x: 0.0, t: 0 }).collect())
        };
        let plan = EvalPlan {
            task: TaskId(0),
            episodes: 2,
            num_envs: 2,
            threads: 1,
            seed: 0,
            blank_camera: None,
        };
        let stop = AtomicBool::new(false);
        let seen = evaluate(&mut LookingStudent, &make, &plan, &stop)
            .unwrap()
            .unwrap();
        // Red 100, 90, 81, 72, 65 (10 × (10 − x), truncated to a byte) as x = 0, 1, 1.9, 2.71,
        // 3.43: actions 1.0 + 0.9 + 0.81 + 0.72 + 0.65.
        assert!(
            (seen.mean_return - 4.08).abs() < 1e-5,
            "{}",
            seen.mean_return
        );
        let blank = EvalPlan {
            blank_camera: Some([50, 200, 200]),
            ..plan
        };
        let blind = evaluate(&mut LookingStudent, &make, &blank, &stop)
            .unwrap()
            .unwrap();
        assert!(
            (blind.mean_return - 2.5).abs() < 1e-6,
            "5 × 0.5: {}",
            blind.mean_return
        );
    }
}
