//! `VecEnv`: N environments stepped in parallel, with auto-reset and statistics for every
//! finished episode. `step` runs on a [`Crew`](crate::crew::Crew) (the calling thread and
//! spinning workers each take the next environment, the slowest of the last step first: a step
//! can be microseconds of work), the rarer whole-batch calls (resets, snapshots) on a rayon pool.
//!
//! Observations live in flat caller-visible buffers (`n · vector_len` f32s, `n · h · w · 3` bytes)
//! so an agent can batch them without copying. Each environment owns a ChaCha8 RNG seeded from
//! `(seed, env index)` (stream = index), and every cross-environment step (collecting finished
//! episodes, checking actions) runs sequentially in index order, so results are identical whatever
//! the thread count. A typical loop:
//!
//! ```text
//! vec.reset_all(task)?;                      // every env starts a fresh episode of `task`
//! loop {                                     // until the caller's stopping rule
//!     policy(vec.vectors(), vec.images(), &mut actions);
//!     vec.step(&actions)?;                   // rewards(), terminated(), truncated(), active()
//! }
//! let episodes = vec.take_episodes();        // complete episodes only
//! ```
//!
//! Each environment has its own *next task*, the task of its next auto-reset: [`VecEnv::set_task`]
//! sets it for all, [`VecEnv::set_env_task`] for one. With [`AutoReset::On`] (default) a finished
//! environment starts a new episode of its next task in the same `step` call (its final
//! observation is kept in `final_vectors`/`final_images` for bootstrapping); with
//! [`AutoReset::Off`] it idles (inactive) until [`VecEnv::reset_all`] or [`VecEnv::reset_envs`].
//! The second is how a caller picks each new episode's task *after* seeing which episodes ended
//! (a curriculum that draws a task per episode): step, read the flags, then reset the finished
//! ones, all on the calling thread in index order, so the draws do not depend on the thread count.
//! With [`VecEnv::set_timing`] every call also records the seconds each environment took, so a
//! caller can charge each task its own simulation cost. It knows nothing about what the
//! environments simulate.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::crew::Crew;
use crate::env::{check_action, Env, EnvError, ObsSpec};
use crate::task::TaskId;

/// Statistics of one finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeStats {
    /// Which environment ran it.
    pub env: usize,
    pub task: TaskId,
    /// Undiscounted sum of rewards (summed in f64).
    pub episode_return: f64,
    /// Steps taken, `T`.
    pub length: u32,
    /// The episode's time limit `Tmax`, steps.
    pub time_limit: u32,
    pub goal_reached: bool,
    /// Ended by a terminal state (else by truncation).
    pub terminated: bool,
}

impl EpisodeStats {
    /// `T / Tmax`, the thesis' "fraction of Tmax" (lower is better).
    pub fn frac_time_limit(&self) -> f64 {
        self.length as f64 / self.time_limit as f64
    }
}

/// What a finished environment does on the next step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AutoReset {
    /// Start a new episode of the current task immediately (in the same `step` call).
    #[default]
    On,
    /// Stay finished (inactive: its actions are ignored, reward 0) until `reset_all` or
    /// `reset_envs`.
    Off,
}

/// One environment's episode in progress, as [`VecEnv::save_episodes`] writes it: enough to
/// continue it exactly with [`VecEnv::restore_episodes`] (the RNG is not part of it: episodes
/// draw randomness only at reset, and a caller that re-seeds before resetting needs no more).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSnapshot {
    /// Whether an episode is in progress (else the rest is empty and the env stays idle).
    pub active: bool,
    pub task: TaskId,
    pub next_task: TaskId,
    pub episode_return: f64,
    pub length: u32,
    /// [`Env::save_episode`] of the environment.
    pub env: Vec<u8>,
}

/// Errors of a vectorised call, naming the environment.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum VecEnvError {
    #[error("environment {env}: {source}")]
    Env { env: usize, source: EnvError },
    #[error("actions buffer has {got} values, expected {expected} (n_envs × action_len)")]
    ActionsLen { expected: usize, got: usize },
    #[error(
        "all environments must share one observation spec and action length (env {env} differs)"
    )]
    MixedSpecs { env: usize },
    #[error("a VecEnv needs at least one environment")]
    Empty,
    #[error("the observation vector must have at least one value")]
    EmptyVector,
    #[error("could not build the thread pool: {0}")]
    ThreadPool(&'static str),
    #[error("step called before reset_all")]
    NotReset,
    #[error("environment index {env} is out of range (the VecEnv has {n} environments)")]
    EnvIndex { env: usize, n: usize },
    #[error("environment {env} is listed twice in one reset_envs call")]
    DuplicateEnv { env: usize },
    #[error("got {got} episode snapshots for {expected} environments")]
    SnapshotCount { expected: usize, got: usize },
}

/// Per-environment bookkeeping, stepped on a worker thread.
struct Slot<E> {
    env: E,
    rng: ChaCha8Rng,
    active: bool,
    /// Task of the episode in progress.
    task: TaskId,
    /// Task of the next auto-reset.
    next_task: TaskId,
    episode_return: f64,
    length: u32,
    finished_since_reset: u32,
    /// Set by a step that ended an episode; collected in index order afterwards.
    just_finished: Option<EpisodeStats>,
    reward: f32,
    terminated: bool,
    truncated: bool,
    /// Seconds spent in the last call that touched this env (with timing on).
    seconds: f64,
}

impl<E: Env> Slot<E> {
    /// Starts a fresh episode of `task`: the bookkeeping, then the env's own reset.
    fn reset(
        &mut self,
        i: usize,
        task: TaskId,
        vector: &mut [f32],
        image: &mut [u8],
    ) -> Result<(), VecEnvError> {
        self.active = true;
        self.task = task;
        self.next_task = task;
        self.episode_return = 0.0;
        self.length = 0;
        self.just_finished = None;
        self.env
            .reset(task, &mut self.rng, vector, image)
            .map_err(|source| VecEnvError::Env { env: i, source })
    }
}

/// N environments of one type, stepped together.
pub struct VecEnv<E: Env> {
    slots: Vec<Slot<E>>,
    /// Resets, snapshots and other whole-batch calls.
    pool: rayon::ThreadPool,
    /// `step` with more than one thread: the pool's thread count, counting the caller.
    crew: Option<Crew>,
    spec: ObsSpec,
    action_len: usize,
    task: TaskId,
    auto_reset: AutoReset,
    started: bool,
    vectors: Vec<f32>,
    images: Vec<u8>,
    final_vectors: Vec<f32>,
    final_images: Vec<u8>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    active: Vec<bool>,
    seconds: Vec<f64>,
    timing: bool,
    episodes: Vec<EpisodeStats>,
    steps: u64,
    /// The order in which a crew's threads take environments in `step`: the slowest to step
    /// last time first, so that the last ones taken are short and both threads end together.
    step_order: Vec<usize>,
    /// Wall seconds of each environment's last step (for `step_order`), kept while chunks are
    /// single environments.
    step_cost: Vec<f64>,
    /// Environments per take of the crew's threads in the next step (see `chunk_len`).
    chunk: usize,
    /// Per chunk of the current step, how it went (kept between steps: no allocation).
    outcomes: Vec<ChunkOutcome>,
    /// Per crew thread, the next chunk of its share not yet taken (chunks of several
    /// environments: thread `t`'s share is chunks `t·c/T .. (t+1)·c/T` of `c`).
    cursors: Vec<Cursor>,
}

impl<E: Env> VecEnv<E> {
    /// Wrap `envs`, stepping them on a pool of `threads` threads (0: rayon's default, one per
    /// core). Environment `i`'s RNG is ChaCha8 seeded with `seed`, stream `i`. Call
    /// [`VecEnv::reset_all`] before the first step.
    pub fn new(envs: Vec<E>, threads: usize, seed: u64) -> Result<Self, VecEnvError> {
        let first = envs.first().ok_or(VecEnvError::Empty)?;
        let spec = first.obs_spec();
        let action_len = first.action_len();
        if spec.vector_len == 0 {
            return Err(VecEnvError::EmptyVector);
        }
        if let Some(env) = envs
            .iter()
            .position(|e| e.obs_spec() != spec || e.action_len() != action_len)
        {
            return Err(VecEnvError::MixedSpecs { env });
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("ficl-env-{i}"))
            .build()
            .map_err(|_| VecEnvError::ThreadPool("rayon refused the pool"))?;
        let threads = pool.current_num_threads();
        let crew = if threads > 1 {
            Some(
                Crew::new(threads - 1, "ficl-step")
                    .map_err(|_| VecEnvError::ThreadPool("the OS refused the step threads"))?,
            )
        } else {
            None
        };
        let n = envs.len();
        let slots = envs
            .into_iter()
            .enumerate()
            .map(|(i, env)| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(i as u64);
                Slot {
                    env,
                    rng,
                    active: false,
                    task: TaskId(0),
                    next_task: TaskId(0),
                    episode_return: 0.0,
                    length: 0,
                    finished_since_reset: 0,
                    just_finished: None,
                    reward: 0.0,
                    terminated: false,
                    truncated: false,
                    seconds: 0.0,
                }
            })
            .collect();
        let il = spec.image_len();
        Ok(Self {
            slots,
            pool,
            crew,
            spec,
            action_len,
            task: TaskId(0),
            auto_reset: AutoReset::On,
            started: false,
            vectors: vec![0.0; n * spec.vector_len],
            images: vec![0; n * il],
            final_vectors: vec![0.0; n * spec.vector_len],
            final_images: vec![0; n * il],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            active: vec![false; n],
            seconds: vec![0.0; n],
            timing: false,
            episodes: Vec::new(),
            steps: 0,
            step_order: (0..n).collect(),
            step_cost: vec![0.0; n],
            chunk: 1,
            outcomes: Vec::new(),
            cursors: (0..threads).map(|_| Cursor::default()).collect(),
        })
    }

    /// Re-seed every environment's RNG: environment `i` gets ChaCha8 seeded with `seed`, stream
    /// `i`, exactly as [`VecEnv::new`] does. A runner that re-seeds from (run seed, iteration)
    /// before each iteration's [`VecEnv::reset_all`] makes every iteration's episodes a function
    /// of the seed and the iteration alone, so a resumed run replays them bit for bit.
    pub fn reseed(&mut self, seed: u64) {
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            slot.rng = rng;
        }
    }

    pub fn len(&self) -> usize {
        self.slots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    pub fn obs_spec(&self) -> ObsSpec {
        self.spec
    }

    pub fn action_len(&self) -> usize {
        self.action_len
    }

    /// Threads in the pool.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// The task last given to [`VecEnv::set_task`] or [`VecEnv::reset_all`].
    pub fn task(&self) -> TaskId {
        self.task
    }

    /// Future auto-resets of every environment start episodes of `task`; episodes in progress
    /// continue.
    pub fn set_task(&mut self, task: TaskId) {
        self.task = task;
        for slot in &mut self.slots {
            slot.next_task = task;
        }
    }

    /// Future auto-resets of environment `env` start episodes of `task`.
    pub fn set_env_task(&mut self, env: usize, task: TaskId) -> Result<(), VecEnvError> {
        let n = self.slots.len();
        let slot = self
            .slots
            .get_mut(env)
            .ok_or(VecEnvError::EnvIndex { env, n })?;
        slot.next_task = task;
        Ok(())
    }

    /// Task of the episode environment `i` is running (or last ran).
    pub fn env_task(&self, i: usize) -> TaskId {
        self.slots[i].task
    }

    /// Record the seconds every environment spends in each `step`, `reset_all` and
    /// `reset_envs` call ([`VecEnv::env_seconds`]). Off by default: it reads the clock twice
    /// per environment and step.
    pub fn set_timing(&mut self, on: bool) {
        self.timing = on;
        self.seconds.fill(0.0);
    }

    /// With timing on, the seconds each environment spent in the last call that stepped or
    /// reset it (0 for the environments that call left alone).
    pub fn env_seconds(&self) -> &[f64] {
        &self.seconds
    }

    pub fn set_auto_reset(&mut self, mode: AutoReset) {
        self.auto_reset = mode;
    }

    /// Set the task and start a fresh episode of it in every environment (in parallel). Episodes
    /// in progress are abandoned (no statistics); finished ones already recorded are kept until
    /// [`VecEnv::take_episodes`]. Step flags and rewards are cleared.
    pub fn reset_all(&mut self, task: TaskId) -> Result<(), VecEnvError> {
        self.task = task;
        for slot in &mut self.slots {
            slot.finished_since_reset = 0;
            slot.reward = 0.0;
            slot.terminated = false;
            slot.truncated = false;
        }
        let timing = self.timing;
        let result = self.for_each_env(|i, slot, v, im| {
            let (r, seconds) = timed(timing, || slot.reset(i, task, v, im));
            slot.seconds = seconds;
            r
        });
        self.rewards.fill(0.0);
        self.terminated.fill(false);
        self.truncated.fill(false);
        self.active.fill(true);
        self.collect_seconds();
        self.started = result.is_ok();
        result
    }

    /// Start a fresh episode in each listed environment, of the task paired with it (in
    /// parallel), leaving the others as they are. The flags and rewards of the last step are
    /// kept (they describe that step), and so is each env's count of finished episodes. Use with
    /// [`AutoReset::Off`] to choose every new episode's task after the step that ended the last.
    pub fn reset_envs(&mut self, tasks: &[(usize, TaskId)]) -> Result<(), VecEnvError> {
        let n = self.slots.len();
        let mut chosen: Vec<Option<TaskId>> = vec![None; n];
        for &(env, task) in tasks {
            let c = chosen
                .get_mut(env)
                .ok_or(VecEnvError::EnvIndex { env, n })?;
            if c.replace(task).is_some() {
                return Err(VecEnvError::DuplicateEnv { env });
            }
        }
        let timing = self.timing;
        let result = self.for_each_env(|i, slot, v, im| {
            let Some(task) = chosen[i] else {
                slot.seconds = 0.0;
                return Ok(());
            };
            let (r, seconds) = timed(timing, || slot.reset(i, task, v, im));
            slot.seconds = seconds;
            r
        });
        for (i, slot) in self.slots.iter().enumerate() {
            self.active[i] = slot.active;
        }
        self.collect_seconds();
        self.started |= result.is_ok() && !tasks.is_empty();
        result
    }

    /// The episode in progress in every environment, to continue it later (e.g. from a
    /// checkpoint) with [`VecEnv::restore_episodes`].
    pub fn save_episodes(&self) -> Result<Vec<EpisodeSnapshot>, VecEnvError> {
        self.slots
            .iter()
            .enumerate()
            .map(|(i, slot)| {
                let env = match slot.active {
                    true => (slot.env.save_episode())
                        .map_err(|source| VecEnvError::Env { env: i, source })?,
                    false => Vec::new(),
                };
                Ok(EpisodeSnapshot {
                    active: slot.active,
                    task: slot.task,
                    next_task: slot.next_task,
                    episode_return: slot.episode_return,
                    length: slot.length,
                    env,
                })
            })
            .collect()
    }

    /// Continues the episodes of [`VecEnv::save_episodes`] (one snapshot per environment, in
    /// parallel), writing their current observations. Step flags and rewards are cleared.
    pub fn restore_episodes(&mut self, saved: &[EpisodeSnapshot]) -> Result<(), VecEnvError> {
        if saved.len() != self.slots.len() {
            return Err(VecEnvError::SnapshotCount {
                expected: self.slots.len(),
                got: saved.len(),
            });
        }
        let result = self.for_each_env(|i, slot, v, im| {
            let s = &saved[i];
            slot.active = s.active;
            slot.task = s.task;
            slot.next_task = s.next_task;
            slot.episode_return = s.episode_return;
            slot.length = s.length;
            slot.just_finished = None;
            slot.reward = 0.0;
            slot.terminated = false;
            slot.truncated = false;
            if !s.active {
                return Ok(());
            }
            slot.env
                .restore_episode(&s.env, v, im)
                .map_err(|source| VecEnvError::Env { env: i, source })
        });
        for (i, slot) in self.slots.iter().enumerate() {
            self.active[i] = slot.active;
        }
        self.rewards.fill(0.0);
        self.terminated.fill(false);
        self.truncated.fill(false);
        self.started = result.is_ok();
        result
    }

    /// Runs `f(index, slot, vector, image)` for every environment on the pool; the error of the
    /// lowest failing index, whatever the thread count.
    fn for_each_env(
        &mut self,
        f: impl Fn(usize, &mut Slot<E>, &mut [f32], &mut [u8]) -> Result<(), VecEnvError> + Sync,
    ) -> Result<(), VecEnvError> {
        let (vl, il) = (self.spec.vector_len, self.spec.image_len());
        let (slots, vectors, images) = (&mut self.slots, &mut self.vectors, &mut self.images);
        self.pool.install(|| {
            let results: Vec<Result<(), VecEnvError>> = if il == 0 {
                slots
                    .par_iter_mut()
                    .zip(vectors.par_chunks_mut(vl))
                    .enumerate()
                    .map(|(i, (s, v))| f(i, s, v, &mut []))
                    .collect()
            } else {
                slots
                    .par_iter_mut()
                    .zip(vectors.par_chunks_mut(vl))
                    .zip(images.par_chunks_mut(il))
                    .enumerate()
                    .map(|(i, ((s, v), im))| f(i, s, v, im))
                    .collect()
            };
            results.into_iter().collect()
        })
    }

    /// Copies every slot's seconds into `env_seconds` (zeros with timing off).
    fn collect_seconds(&mut self) {
        for (dst, slot) in self.seconds.iter_mut().zip(&self.slots) {
            *dst = if self.timing { slot.seconds } else { 0.0 };
        }
    }

    /// Step every active environment with its slice of `actions` (`n · action_len`, row-major).
    /// Actions are checked first, in index order: on error nothing has been stepped. After the
    /// call, `rewards()`/`terminated()`/`truncated()` describe this step, `vectors()`/`images()`
    /// hold the next observation (the first of a new episode where one auto-reset), and every
    /// episode that ended is appended to `episodes()` in environment-index order.
    pub fn step(&mut self, actions: &[f32]) -> Result<(), VecEnvError> {
        if !self.started {
            return Err(VecEnvError::NotReset);
        }
        let al = self.action_len;
        if actions.len() != self.slots.len() * al {
            return Err(VecEnvError::ActionsLen {
                expected: self.slots.len() * al,
                got: actions.len(),
            });
        }
        // Every value finite (one pass the compiler vectorises) is the usual case; otherwise the
        // first active environment with a bad action is named. `active` mirrors every slot's
        // flag between calls; reading it, not the slots, keeps the slots in the cache of the
        // thread that steps them.
        let all_finite = actions.iter().fold(true, |ok, a| ok & a.is_finite());
        if !all_finite {
            for (i, (&active, a)) in self.active.iter().zip(actions.chunks(al)).enumerate() {
                if active {
                    check_action(a, al).map_err(|source| VecEnvError::Env { env: i, source })?;
                }
            }
        }
        let auto = self.auto_reset == AutoReset::On;
        let results = self.step_parts(actions, auto, self.timing);
        self.collect_seconds();
        self.steps += 1;
        if results.is_err() {
            // Only reachable through an Env that fails where check_action passed.
            self.started = false;
        }
        results
    }

    /// Steps every environment (see [`VecEnv::step`]): with one thread all on the calling
    /// thread, else on the crew, each thread taking the next chunk of environments not yet taken
    /// until none is left. A chunk is sized from the last step's cost so that a take is a few
    /// microseconds of work ([`chunk_len`]): physics-only environments go in chunks of tens, so
    /// the take's atomic add is shared by many steps and no clock is read per environment;
    /// rendering environments go one at a time, the slowest of the last step first, which keeps
    /// both threads busy when frames differ in cost and lets the last ones taken be short. A
    /// chunk's environments write their own rewards, flags and final observations, so a slot
    /// stays with the thread that steps it; finished episodes are collected afterwards from the
    /// slots, in index order. Which thread steps an environment never changes what it computes,
    /// so results do not depend on the thread count or on the order chunks were taken.
    fn step_parts(&mut self, actions: &[f32], auto: bool, timing: bool) -> Result<(), VecEnvError> {
        let n = self.slots.len();
        let Some(crew) = self.crew.take() else {
            // One thread: every environment in order on the caller, no clock, no chunks.
            let outcome = {
                let buffers = StepBuffers::new(self, actions);
                // SAFETY: one thread, one call covering every environment once.
                unsafe { buffers.step_range(0..n, auto, timing) }
            };
            self.collect_finished(0..n, outcome.finished);
            return outcome.error.map_or(Ok(()), Err);
        };
        let m = self.chunk;
        let n_chunks = n.div_ceil(m);
        // Moved out for the step (no allocation) and back in below.
        let mut outcomes = std::mem::take(&mut self.outcomes);
        if outcomes.len() != n_chunks {
            outcomes.resize_with(n_chunks, ChunkOutcome::default);
        }
        let one_at_a_time = m == 1;
        let wall = self.run_chunks(&crew, &mut outcomes, actions, auto, timing);
        // In index order; the first error in that order is the one reported.
        let mut result = Ok(());
        for (c, slot) in outcomes.iter_mut().enumerate() {
            let outcome = std::mem::take(slot);
            let range = c * m..((c + 1) * m).min(n);
            if one_at_a_time {
                self.step_cost[c] = outcome.seconds;
            }
            self.collect_finished(range, outcome.finished);
            if result.is_ok() {
                if let Some(e) = outcome.error {
                    result = Err(e);
                }
            }
        }
        if one_at_a_time {
            sort_costliest_first(&mut self.step_order, &self.step_cost);
        }
        self.chunk = chunk_len(wall, n, crew.parts());
        self.outcomes = outcomes;
        self.crew = Some(crew);
        result
    }

    /// Steps every environment on `crew`, chunk by chunk (see [`VecEnv::step_parts`]), each
    /// chunk's outcome into `outcomes`; the wall seconds it took.
    fn run_chunks(
        &mut self,
        crew: &Crew,
        outcomes: &mut [ChunkOutcome],
        actions: &[f32],
        auto: bool,
        timing: bool,
    ) -> f64 {
        let (n, m, n_chunks) = (self.slots.len(), self.chunk, outcomes.len());
        let one_at_a_time = m == 1;
        let order = std::mem::take(&mut self.step_order);
        let cursors = std::mem::take(&mut self.cursors);
        let threads = crew.parts();
        if !one_at_a_time {
            for (t, cursor) in cursors.iter().enumerate() {
                cursor.0.store(t * n_chunks / threads, Ordering::Relaxed);
            }
        }
        let started = Instant::now();
        {
            let buffers = StepBuffers::new(self, actions);
            let shared_outcomes = SharedSlice::new(outcomes);
            let next = AtomicUsize::new(0);
            let step_chunk = |c: usize| {
                let range = c * m..((c + 1) * m).min(n);
                let t0 = one_at_a_time.then(Instant::now);
                // SAFETY: each chunk index is handed to exactly one thread (one fetch_add
                // returns it), and chunks are disjoint ranges of environments; outcome `c` is
                // written by that thread alone.
                let mut outcome = unsafe { buffers.step_range(range, auto, timing) };
                outcome.seconds = t0.map_or(0.0, |t| t.elapsed().as_secs_f64());
                unsafe { shared_outcomes.range(c..c + 1)[0] = outcome };
            };
            let cursors = &cursors;
            let take_chunks = |thread: usize| {
                if one_at_a_time {
                    while let Some(&c) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                        step_chunk(c);
                    }
                    return;
                }
                // Its own share first, then what is left of the others' (the same share each
                // step keeps an environment's memory in one core's cache).
                for u in (0..threads).map(|k| (thread + k) % threads) {
                    let end = (u + 1) * n_chunks / threads;
                    loop {
                        let c = cursors[u].0.fetch_add(1, Ordering::Relaxed);
                        if c >= end {
                            break;
                        }
                        step_chunk(c);
                    }
                }
            };
            crew.run(&take_chunks);
        }
        self.step_order = order;
        self.cursors = cursors;
        started.elapsed().as_secs_f64()
    }

    /// Moves the episodes that environments `range` finished in this step into `episodes`, in
    /// index order (`any`: whether one did).
    fn collect_finished(&mut self, range: std::ops::Range<usize>, any: bool) {
        if any {
            let finished = self.slots[range]
                .iter_mut()
                .filter_map(|s| s.just_finished.take());
            self.episodes.extend(finished);
        }
    }

    /// Observation vectors, `n · vector_len`, row-major.
    pub fn vectors(&self) -> &[f32] {
        &self.vectors
    }

    /// Images, `n · h · w · 3` bytes (empty without images).
    pub fn images(&self) -> &[u8] {
        &self.images
    }

    /// Last observation of the episode that env `i` finished in the last step (valid where
    /// `terminated()[i] || truncated()[i]`), for bootstrapping truncated episodes.
    pub fn final_vector(&self, i: usize) -> &[f32] {
        let vl = self.spec.vector_len;
        &self.final_vectors[i * vl..(i + 1) * vl]
    }

    /// Final image of env `i`'s finished episode (see [`VecEnv::final_vector`]); empty without images.
    pub fn final_image(&self, i: usize) -> &[u8] {
        let il = self.spec.image_len();
        &self.final_images[i * il..(i + 1) * il]
    }

    /// Rewards of the last step (0 for inactive environments).
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }

    /// Which environments' episodes terminated in the last step.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    /// Which environments' episodes were truncated in the last step.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// Which environments are running an episode (all, with auto-reset on).
    pub fn active(&self) -> &[bool] {
        &self.active
    }

    /// Episodes env `i` has finished since the last `reset_all`.
    pub fn finished_since_reset(&self, i: usize) -> u32 {
        self.slots[i].finished_since_reset
    }

    /// Every environment has finished at least one episode since the last `reset_all`.
    pub fn all_finished_once(&self) -> bool {
        self.slots.iter().all(|s| s.finished_since_reset > 0)
    }

    /// Finished episodes not yet taken, in the order they ended (step, then env index).
    pub fn episodes(&self) -> &[EpisodeStats] {
        &self.episodes
    }

    /// Take the finished episodes, leaving the list empty.
    pub fn take_episodes(&mut self) -> Vec<EpisodeStats> {
        std::mem::take(&mut self.episodes)
    }

    /// `step` calls since construction.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The environments, e.g. to read scenario-specific state.
    pub fn envs(&self) -> impl Iterator<Item = &E> {
        self.slots.iter().map(|s| &s.env)
    }

    /// Run `policy` and `step` until every environment has finished an episode since the last
    /// `reset_all`, or `max_steps` steps. `policy(self, actions)` sees the current observations
    /// (and the previous step's rewards and flags) and writes `n · action_len` actions. Returns
    /// the steps taken. With [`AutoReset::Off`] this collects exactly one episode per environment.
    pub fn run_until_all_finished(
        &mut self,
        max_steps: u64,
        actions: &mut [f32],
        mut policy: impl FnMut(&Self, &mut [f32]),
    ) -> Result<u64, VecEnvError> {
        let mut taken = 0;
        while taken < max_steps && !self.all_finished_once() {
            policy(self, actions);
            self.step(actions)?;
            taken += 1;
        }
        Ok(taken)
    }
}

/// How a chunk of environments' step went, written by the thread that stepped it; aligned to
/// a cache line so that two threads never write the same line.
#[derive(Default)]
#[repr(align(64))]
struct ChunkOutcome {
    /// The chunk's first failing environment's error (its later environments are not stepped).
    error: Option<VecEnvError>,
    /// Whether an episode ended in the chunk.
    finished: bool,
    /// Wall seconds the chunk took (measured only when chunks are single environments).
    seconds: f64,
}

/// The next chunk of one thread's share not yet taken, on a cache line of its own (the
/// threads of a step add to each other's once their own share is done).
#[derive(Default)]
#[repr(align(64))]
struct Cursor(AtomicUsize);

/// Wall seconds of work one take of a chunk should hold: enough that the take's shared atomic
/// add and the cache lines its writes share with the next chunk are a small part of it.
const TAKE_S: f64 = 5e-6;
/// Chunks each thread should get at least, so that threads still even out their loads.
const TAKES_PER_THREAD: usize = 4;

/// Environments per chunk for the next step: enough for [`TAKE_S`] of work at the cost per
/// environment the last step showed (`wall` seconds for `n` environments on `threads`), at most
/// what leaves every thread [`TAKES_PER_THREAD`] chunks, at least 1.
fn chunk_len(wall: f64, n: usize, threads: usize) -> usize {
    let per_env = wall * threads as f64 / n.max(1) as f64;
    let wanted = if per_env > 0.0 {
        (TAKE_S / per_env).ceil().min(n as f64) as usize
    } else {
        n
    };
    let most = (n / (threads * TAKES_PER_THREAD)).max(1);
    wanted.clamp(1, most)
}

/// A mutable slice whose disjoint ranges several threads take at once (borrowed for `'a`).
struct SharedSlice<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: only disjoint ranges are ever handed out at the same time (each user's contract), and
// the elements are `Send`, so each range is used by one thread as if it owned it.
unsafe impl<T: Send> Sync for SharedSlice<'_, T> {}

impl<'a, T> SharedSlice<'a, T> {
    fn new(slice: &'a mut [T]) -> Self {
        SharedSlice {
            ptr: slice.as_mut_ptr(),
            len: slice.len(),
            _borrow: std::marker::PhantomData,
        }
    }

    /// The elements in `range`.
    ///
    /// # Safety
    /// No other reference into `range` may be alive while the returned one is.
    #[allow(clippy::mut_from_ref)]
    unsafe fn range(&self, range: std::ops::Range<usize>) -> &mut [T] {
        assert!(range.start <= range.end && range.end <= self.len);
        // SAFETY: in bounds (checked above); exclusive by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.len()) }
    }
}

/// Every buffer a step writes, shared by the threads of one step; each take steps its own
/// range of environments in them.
struct StepBuffers<'a, E> {
    slots: SharedSlice<'a, Slot<E>>,
    actions: &'a [f32],
    vectors: SharedSlice<'a, f32>,
    final_vectors: SharedSlice<'a, f32>,
    images: SharedSlice<'a, u8>,
    final_images: SharedSlice<'a, u8>,
    rewards: SharedSlice<'a, f32>,
    terminated: SharedSlice<'a, bool>,
    truncated: SharedSlice<'a, bool>,
    active: SharedSlice<'a, bool>,
    al: usize,
    vl: usize,
    il: usize,
}

impl<'a, E: Env> StepBuffers<'a, E> {
    fn new(v: &'a mut VecEnv<E>, actions: &'a [f32]) -> Self {
        let (al, vl, il) = (v.action_len, v.spec.vector_len, v.spec.image_len());
        StepBuffers {
            slots: SharedSlice::new(&mut v.slots),
            actions,
            vectors: SharedSlice::new(&mut v.vectors),
            final_vectors: SharedSlice::new(&mut v.final_vectors),
            images: SharedSlice::new(&mut v.images),
            final_images: SharedSlice::new(&mut v.final_images),
            rewards: SharedSlice::new(&mut v.rewards),
            terminated: SharedSlice::new(&mut v.terminated),
            truncated: SharedSlice::new(&mut v.truncated),
            active: SharedSlice::new(&mut v.active),
            al,
            vl,
            il,
        }
    }

    /// Steps environments `range` in order, stopping at the first that fails.
    ///
    /// # Safety
    /// No other call with an overlapping range may run at the same time.
    unsafe fn step_range(
        &self,
        range: std::ops::Range<usize>,
        auto: bool,
        timing: bool,
    ) -> ChunkOutcome {
        let (al, vl, il) = (self.al, self.vl, self.il);
        let (a, b) = (range.start, range.end);
        // SAFETY: every buffer's part for environments `a..b`, exclusive by the contract.
        let (
            slots,
            vectors,
            final_vectors,
            images,
            final_images,
            rewards,
            terminated,
            truncated,
            active,
        ) = unsafe {
            (
                self.slots.range(a..b),
                self.vectors.range(a * vl..b * vl),
                self.final_vectors.range(a * vl..b * vl),
                self.images.range(a * il..b * il),
                self.final_images.range(a * il..b * il),
                self.rewards.range(a..b),
                self.terminated.range(a..b),
                self.truncated.range(a..b),
                self.active.range(a..b),
            )
        };
        let mut outcome = ChunkOutcome::default();
        for (k, slot) in slots.iter_mut().enumerate() {
            let buffers = SlotBuffers {
                action: &self.actions[(a + k) * al..(a + k + 1) * al],
                vector: &mut vectors[k * vl..(k + 1) * vl],
                image: &mut images[k * il..(k + 1) * il],
                final_vector: &mut final_vectors[k * vl..(k + 1) * vl],
                final_image: &mut final_images[k * il..(k + 1) * il],
            };
            let r = step_slot(a + k, slot, buffers, auto, timing);
            rewards[k] = slot.reward;
            terminated[k] = slot.terminated;
            truncated[k] = slot.truncated;
            active[k] = slot.active;
            outcome.finished |= slot.just_finished.is_some();
            if let Err(e) = r {
                outcome.error = Some(e);
                break;
            }
        }
        outcome
    }
}

/// Orders environment indices by `cost` (seconds), the costliest first; ties by index.
fn sort_costliest_first(order: &mut [usize], cost: &[f64]) {
    order.sort_by(|&a, &b| cost[b].total_cmp(&cost[a]).then(a.cmp(&b)));
}

/// One environment's slices of the `VecEnv`'s buffers for one step.
struct SlotBuffers<'a> {
    action: &'a [f32],
    vector: &'a mut [f32],
    image: &'a mut [u8],
    final_vector: &'a mut [f32],
    final_image: &'a mut [u8],
}

/// Steps one environment (auto-resetting it when its episode ended and `auto_reset`), timing it
/// into `slot.seconds` when `timing`.
#[inline]
fn step_slot<E: Env>(
    i: usize,
    slot: &mut Slot<E>,
    buffers: SlotBuffers<'_>,
    auto_reset: bool,
    timing: bool,
) -> Result<(), VecEnvError> {
    let (r, seconds) = timed(timing, || advance_slot(i, slot, buffers, auto_reset));
    slot.seconds = seconds;
    r
}

/// Runs `f`, with its wall time in seconds when `timing` (else 0, without reading the clock).
#[inline]
fn timed<T>(timing: bool, f: impl FnOnce() -> T) -> (T, f64) {
    if !timing {
        return (f(), 0.0);
    }
    let t0 = Instant::now();
    let r = f();
    (r, t0.elapsed().as_secs_f64())
}

#[inline]
fn advance_slot<E: Env>(
    i: usize,
    slot: &mut Slot<E>,
    buffers: SlotBuffers<'_>,
    auto_reset: bool,
) -> Result<(), VecEnvError> {
    let SlotBuffers {
        action,
        vector,
        image,
        final_vector,
        final_image,
    } = buffers;
    if !slot.active {
        slot.reward = 0.0;
        slot.terminated = false;
        slot.truncated = false;
        return Ok(());
    }
    let err = |source| VecEnvError::Env { env: i, source };
    let s = slot.env.step(action, vector, image).map_err(err)?;
    slot.reward = s.reward;
    slot.terminated = s.terminated;
    slot.truncated = s.truncated;
    slot.episode_return += s.reward as f64;
    slot.length += 1;
    if s.done() {
        slot.just_finished = Some(EpisodeStats {
            env: i,
            task: slot.task,
            episode_return: slot.episode_return,
            length: slot.length,
            time_limit: slot.env.time_limit(),
            goal_reached: slot.env.goal_reached(),
            terminated: s.terminated,
        });
        slot.finished_since_reset += 1;
        slot.episode_return = 0.0;
        slot.length = 0;
        final_vector.copy_from_slice(vector);
        final_image.copy_from_slice(image);
        if auto_reset {
            let task = slot.next_task;
            slot.task = task;
            slot.env
                .reset(task, &mut slot.rng, vector, image)
                .map_err(err)?;
        } else {
            slot.active = false;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Step;
    use rand::{Rng, RngCore};

    /// A walk toward a random goal: x += a[0]; terminates at x ≥ goal; time limit 3 + task.
    struct Walk {
        image: bool,
        x: f32,
        goal: f32,
        t: u32,
        limit: u32,
        reached: bool,
    }

    fn walk(image: bool) -> Walk {
        Walk {
            image,
            x: 0.0,
            goal: 0.0,
            t: 0,
            limit: 0,
            reached: false,
        }
    }

    impl Walk {
        fn obs(&self, vector: &mut [f32], image: &mut [u8]) {
            vector.copy_from_slice(&[self.x, self.goal]);
            image.fill(self.t as u8);
        }
    }

    impl Env for Walk {
        fn obs_spec(&self) -> ObsSpec {
            ObsSpec {
                vector_len: 2,
                image: self.image.then_some((2, 1)),
                planes: Default::default(),
            }
        }
        fn action_len(&self) -> usize {
            1
        }
        fn reset(
            &mut self,
            task: TaskId,
            rng: &mut dyn RngCore,
            vector: &mut [f32],
            image: &mut [u8],
        ) -> Result<(), EnvError> {
            if task.0 > 9 {
                return Err(EnvError::UnknownTask(task));
            }
            self.x = 0.0;
            self.goal = rng.random_range(1..=4) as f32;
            self.t = 0;
            self.limit = 3 + task.0 as u32;
            self.reached = false;
            self.obs(vector, image);
            Ok(())
        }
        fn step(
            &mut self,
            action: &[f32],
            vector: &mut [f32],
            image: &mut [u8],
        ) -> Result<Step, EnvError> {
            check_action(action, 1)?;
            self.x += action[0];
            self.t += 1;
            self.reached = self.x >= self.goal;
            let step = Step {
                reward: action[0],
                terminated: self.reached,
                truncated: !self.reached && self.t >= self.limit,
            };
            self.obs(vector, image);
            Ok(step)
        }
        fn time_limit(&self) -> u32 {
            self.limit
        }
        fn goal_reached(&self) -> bool {
            self.reached
        }
        fn save_episode(&self) -> Result<Vec<u8>, EnvError> {
            let words = [self.x.to_bits(), self.goal.to_bits(), self.t, self.limit];
            Ok(words.iter().flat_map(|w| w.to_le_bytes()).collect())
        }
        fn restore_episode(
            &mut self,
            bytes: &[u8],
            vector: &mut [f32],
            image: &mut [u8],
        ) -> Result<(), EnvError> {
            let word = |k: usize| u32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap());
            self.x = f32::from_bits(word(0));
            self.goal = f32::from_bits(word(1));
            self.t = word(2);
            self.limit = word(3);
            self.reached = false;
            self.obs(vector, image);
            Ok(())
        }
    }

    fn vec_env(n: usize, threads: usize, image: bool) -> VecEnv<Walk> {
        VecEnv::new((0..n).map(|_| walk(image)).collect(), threads, 42).unwrap()
    }

    /// Everything observable after a scripted run with a task switch.
    type Trace = (
        Vec<f32>,
        Vec<u8>,
        Vec<f32>,
        Vec<bool>,
        Vec<bool>,
        Vec<EpisodeStats>,
    );

    fn scripted_run(threads: usize) -> Trace {
        let mut v = vec_env(13, threads, true);
        v.reset_all(TaskId(1)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut trace: Trace = Default::default();
        for step in 0..300 {
            if step == 100 {
                v.set_task(TaskId(4));
            }
            if step == 200 {
                v.reset_all(TaskId(0)).unwrap();
            }
            let actions: Vec<f32> = (0..13).map(|_| rng.random_range(0.0..1.5)).collect();
            v.step(&actions).unwrap();
            trace.0.extend_from_slice(v.vectors());
            trace.1.extend_from_slice(v.images());
            trace.2.extend_from_slice(v.rewards());
            trace.3.extend_from_slice(v.terminated());
            trace.4.extend_from_slice(v.truncated());
        }
        trace.5 = v.take_episodes();
        trace
    }

    #[test]
    fn the_costliest_environment_is_taken_first() {
        let mut order: Vec<usize> = (0..5).collect();
        sort_costliest_first(&mut order, &[0.2, 0.9, 0.2, 0.0, 0.5]);
        assert_eq!(order, [1, 4, 0, 2, 3]);
    }

    #[test]
    fn a_crew_steps_every_environment_once_and_learns_their_costs() {
        let mut v = vec_env(5, 2, true);
        v.reset_all(TaskId(0)).unwrap();
        let actions = vec![0.1; 5 * v.action_len()];
        v.step(&actions).unwrap();
        let mut sorted = v.step_order.clone();
        sorted.sort();
        assert_eq!(sorted, [0, 1, 2, 3, 4]);
        assert!(v.step_cost.iter().all(|&c| c > 0.0), "{:?}", v.step_cost);
        let costs: Vec<f64> = v.step_order.iter().map(|&i| v.step_cost[i]).collect();
        assert!(costs.windows(2).all(|w| w[0] >= w[1]), "{costs:?}");
    }

    #[test]
    fn same_results_whatever_the_thread_count() {
        let one = scripted_run(1);
        assert!(one.5.len() > 100, "{} episodes", one.5.len());
        assert_eq!(one, scripted_run(2));
        assert_eq!(one, scripted_run(3));
    }

    #[test]
    fn auto_reset_statistics_are_right() {
        // Env 0 always steps 1.0, env 1 always 0.0 (never reaches its goal ≥ 1).
        let mut v = vec_env(2, 2, false);
        v.reset_all(TaskId(2)).unwrap();
        let goal0 = v.vectors()[1];
        assert_eq!(v.vectors()[0], 0.0);
        // Env 0 terminates after `goal0` steps with return goal0; env 1 truncates at 3 + 2 = 5.
        for t in 1..=5u32 {
            v.step(&[1.0, 0.0]).unwrap();
            assert_eq!(v.rewards(), &[1.0, 0.0]);
            if t <= goal0 as u32 {
                assert_eq!(v.terminated()[0], t == goal0 as u32, "t = {t}");
            }
            assert_eq!(v.truncated()[1], t == 5, "t = {t}");
        }
        let first = v.episodes()[0];
        assert_eq!(
            first,
            EpisodeStats {
                env: 0,
                task: TaskId(2),
                episode_return: goal0 as f64,
                length: goal0 as u32,
                time_limit: 5,
                goal_reached: true,
                terminated: true,
            }
        );
        let trunc = *v.episodes().iter().find(|e| e.env == 1).unwrap();
        assert_eq!(
            trunc,
            EpisodeStats {
                env: 1,
                task: TaskId(2),
                episode_return: 0.0,
                length: 5,
                time_limit: 5,
                goal_reached: false,
                terminated: false,
            }
        );
        assert_eq!(trunc.frac_time_limit(), 1.0);
        // Env 1 auto-reset: fresh episode at x = 0, final observation kept.
        assert_eq!(v.vectors()[2], 0.0);
        assert_eq!(v.final_vector(1)[0], 0.0);
        // Env 0's episodes all have length = its goal, and they tile the 5 steps.
        let lens: u32 = v
            .episodes()
            .iter()
            .filter(|e| e.env == 0)
            .map(|e| e.length)
            .sum();
        assert!(lens <= 5 && 5 - lens < 4);
        // A task set now applies to the next auto-reset only.
        v.set_task(TaskId(0));
        let _ = v.take_episodes();
        for _ in 0..3 {
            v.step(&[0.0, 0.0]).unwrap();
        }
        let eps = v.take_episodes();
        let e1: Vec<_> = eps.iter().filter(|e| e.env == 1).collect();
        assert_eq!(e1.len(), 0, "env 1's episode has limit 5");
        assert!(v.episodes().is_empty());
    }

    #[test]
    fn set_task_reaches_the_next_auto_reset() {
        let mut v = vec_env(1, 1, false);
        v.reset_all(TaskId(0)).unwrap();
        v.set_task(TaskId(5));
        for _ in 0..3 {
            v.step(&[0.0]).unwrap();
        }
        // The first episode (task 0, limit 3) ended; the next one is task 5 (limit 8).
        assert_eq!(v.episodes()[0].task, TaskId(0));
        for _ in 0..8 {
            v.step(&[0.0]).unwrap();
        }
        assert_eq!(v.episodes()[1].task, TaskId(5));
        assert_eq!(v.episodes()[1].time_limit, 8);
        assert_eq!(v.episodes()[1].length, 8);
    }

    #[test]
    fn without_auto_reset_each_env_runs_one_episode() {
        let mut v = vec_env(5, 2, true);
        v.set_auto_reset(AutoReset::Off);
        v.reset_all(TaskId(3)).unwrap();
        let mut actions = vec![0.0; 5];
        let steps = v
            .run_until_all_finished(100, &mut actions, |vec, a| {
                for (i, a) in a.iter_mut().enumerate() {
                    // Env i steps 0.5 per step while active.
                    assert_eq!(vec.active()[i], vec.finished_since_reset(i) == 0);
                    *a = 0.5;
                }
            })
            .unwrap();
        assert!(!v.active().iter().any(|&a| a));
        let eps = v.take_episodes();
        assert_eq!(eps.len(), 5);
        let mut envs: Vec<_> = eps.iter().map(|e| e.env).collect();
        envs.sort();
        assert_eq!(envs, [0, 1, 2, 3, 4]);
        assert_eq!(steps as u32, eps.iter().map(|e| e.length).max().unwrap());
        // Inactive envs report nothing on further steps.
        v.step(&[0.5; 5]).unwrap();
        assert_eq!(v.rewards(), &[0.0; 5]);
        assert!(v.episodes().is_empty());
        // reset_all starts them all again.
        v.reset_all(TaskId(3)).unwrap();
        assert!(v.active().iter().all(|&a| a));
    }

    #[test]
    fn each_env_auto_resets_into_its_own_next_task() {
        let mut v = vec_env(2, 2, false);
        v.reset_all(TaskId(0)).unwrap();
        v.set_env_task(1, TaskId(5)).unwrap();
        for _ in 0..3 {
            v.step(&[0.0, 0.0]).unwrap();
        }
        // Both first episodes (task 0, limit 3) ended; env 0 goes on with task 0, env 1 with 5.
        assert_eq!((v.env_task(0), v.env_task(1)), (TaskId(0), TaskId(5)));
        for _ in 0..8 {
            v.step(&[0.0, 0.0]).unwrap();
        }
        let of = |env: usize| -> Vec<TaskId> {
            v.episodes()
                .iter()
                .filter(|e| e.env == env)
                .map(|e| e.task)
                .collect()
        };
        assert_eq!(of(0), [TaskId(0); 3]);
        assert_eq!(of(1), [TaskId(0), TaskId(5)]);
        assert_eq!(
            v.set_env_task(2, TaskId(0)),
            Err(VecEnvError::EnvIndex { env: 2, n: 2 })
        );
    }

    /// Steps with auto-reset off and, after each step, resets every finished env into a task
    /// drawn on this thread in env order (the two-phase step of a task-per-episode curriculum).
    fn two_phase_run(threads: usize) -> (Vec<f32>, Vec<EpisodeStats>) {
        let mut v = vec_env(7, threads, true);
        v.set_auto_reset(AutoReset::Off);
        v.reset_all(TaskId(0)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut seen = Vec::new();
        for _ in 0..200 {
            let actions: Vec<f32> = (0..7).map(|_| rng.random_range(0.0..1.2)).collect();
            v.step(&actions).unwrap();
            let finished: Vec<(usize, TaskId)> = (0..7)
                .filter(|&i| v.terminated()[i] || v.truncated()[i])
                .map(|i| (i, TaskId(rng.random_range(0..6))))
                .collect();
            v.reset_envs(&finished).unwrap();
            assert!(v.active().iter().all(|&a| a), "every env runs again");
            seen.extend_from_slice(v.vectors());
        }
        (seen, v.take_episodes())
    }

    #[test]
    fn two_phase_resets_give_the_same_results_whatever_the_thread_count() {
        let one = two_phase_run(1);
        let tasks: std::collections::BTreeSet<_> = one.1.iter().map(|e| e.task).collect();
        assert!(
            one.1.len() > 100 && tasks.len() == 6,
            "{} episodes",
            one.1.len()
        );
        assert_eq!(one, two_phase_run(2));
        assert_eq!(one, two_phase_run(3));
    }

    #[test]
    fn reset_envs_resets_only_the_listed_envs() {
        let mut v = vec_env(3, 2, false);
        v.set_auto_reset(AutoReset::Off);
        v.reset_all(TaskId(1)).unwrap();
        v.step(&[1.0, 1.0, 1.0]).unwrap();
        let before = v.vectors().to_vec();
        v.reset_envs(&[(2, TaskId(3))]).unwrap();
        assert_eq!(&v.vectors()[..4], &before[..4], "envs 0 and 1 untouched");
        assert_eq!(v.vectors()[4], 0.0, "env 2 starts again at x = 0");
        assert_eq!(v.env_task(2), TaskId(3));
        assert_eq!(
            v.rewards(),
            &[1.0, 1.0, 1.0],
            "the last step's rewards are kept"
        );
        assert_eq!(
            v.reset_envs(&[(0, TaskId(0)), (0, TaskId(1))]),
            Err(VecEnvError::DuplicateEnv { env: 0 })
        );
        assert_eq!(
            v.reset_envs(&[(3, TaskId(0))]),
            Err(VecEnvError::EnvIndex { env: 3, n: 3 })
        );
    }

    #[test]
    fn saved_episodes_continue_exactly_in_another_vec_env() {
        let mut a = vec_env(4, 2, true);
        a.reset_all(TaskId(6)).unwrap();
        a.set_env_task(3, TaskId(2)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut act = || -> Vec<f32> { (0..4).map(|_| rng.random_range(0.0..0.4)).collect() };
        for _ in 0..5 {
            a.step(&act()).unwrap();
        }
        let saved = a.save_episodes().unwrap();
        let _ = a.take_episodes();
        let mut b = vec_env(4, 1, true);
        b.restore_episodes(&saved).unwrap();
        assert_eq!(a.vectors(), b.vectors());
        assert_eq!(a.images(), b.images());
        b.reseed(77);
        a.reseed(77);
        for _ in 0..40 {
            let x = act();
            a.step(&x).unwrap();
            b.step(&x).unwrap();
            assert_eq!((a.vectors(), a.rewards()), (b.vectors(), b.rewards()));
        }
        assert_eq!(a.take_episodes(), b.take_episodes());
        assert_eq!(
            b.restore_episodes(&saved[..2]),
            Err(VecEnvError::SnapshotCount {
                expected: 4,
                got: 2
            })
        );
    }

    #[test]
    fn timing_records_seconds_only_when_asked() {
        let mut v = vec_env(3, 2, true);
        v.reset_all(TaskId(0)).unwrap();
        v.step(&[0.1; 3]).unwrap();
        assert_eq!(v.env_seconds(), &[0.0; 3]);
        v.set_timing(true);
        v.step(&[0.1; 3]).unwrap();
        assert!(
            v.env_seconds().iter().all(|&s| s > 0.0),
            "{:?}",
            v.env_seconds()
        );
        v.set_auto_reset(AutoReset::Off);
        v.reset_envs(&[(1, TaskId(0))]).unwrap();
        let s = v.env_seconds();
        assert!(s[0] == 0.0 && s[1] > 0.0 && s[2] == 0.0, "{s:?}");
    }

    #[test]
    fn non_finite_action_names_env_and_component_and_steps_nothing() {
        let mut v = vec_env(3, 2, false);
        v.reset_all(TaskId(0)).unwrap();
        let before = v.vectors().to_vec();
        let err = v.step(&[0.5, 0.5, f32::NAN]).unwrap_err();
        assert!(matches!(
            err,
            VecEnvError::Env {
                env: 2,
                source: EnvError::NonFiniteAction { component: 0, value }
            } if value.is_nan()
        ));
        assert_eq!(
            err.to_string(),
            "environment 2: action component 0 is not finite (got NaN)"
        );
        assert_eq!(v.vectors(), &before[..]);
        assert_eq!(v.steps(), 0);
        assert!(matches!(
            v.step(&[0.5]),
            Err(VecEnvError::ActionsLen {
                expected: 3,
                got: 1
            })
        ));
    }

    #[test]
    fn construction_and_reset_errors() {
        assert!(matches!(
            VecEnv::<Walk>::new(vec![], 1, 0),
            Err(VecEnvError::Empty)
        ));
        assert!(matches!(
            VecEnv::new(vec![walk(false), walk(true)], 1, 0),
            Err(VecEnvError::MixedSpecs { env: 1 })
        ));
        let mut v = vec_env(3, 2, false);
        assert_eq!(v.step(&[0.0; 3]), Err(VecEnvError::NotReset));
        assert_eq!(
            v.reset_all(TaskId(10)),
            Err(VecEnvError::Env {
                env: 0,
                source: EnvError::UnknownTask(TaskId(10))
            })
        );
        assert_eq!(v.threads(), 2);
    }
}
