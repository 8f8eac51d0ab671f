//! The outer loop: teacher → whole episodes → PPO update → outcome → evaluation → logs.
//!
//! One outer iteration `i` (counting from 1):
//!
//! 1. the teacher samples a task `a`;
//! 2. every environment of the `VecEnv` starts an episode of `a`; they run, auto-resetting,
//!    until at least `run.min_steps_per_iteration` steps are collected, then no new episode
//!    starts and the iteration ends when the last running one does — so the iteration holds
//!    **only whole episodes**, at least one per environment (DESIGN.md). Only the environments
//!    still running are passed to the policy;
//! 3. the student updates on them (`update_s`);
//! 4. the teacher observes `Outcome { task, i, mean return over the iteration's episodes,
//!    cost = rollout seconds / steps }` — rollout seconds include simulation, rendering and
//!    policy inference, and are measured for every method, also those that ignore them;
//! 5. every `eval_every` iterations, whenever the training seconds cross a multiple of
//!    `eval_every_train_s` (if set), before training and at the end, the deterministic
//!    policy runs `eval_episodes` episodes of the target task on a separate `VecEnv` whose
//!    seed is the same at every evaluation (every evaluation sees the same goals); its time is
//!    logged as `eval_s` and never charged to the training cost;
//! 6. the rows go to `iterations.csv` / `eval.csv` (flushed), better evaluations replace
//!    `best_return` / `best_frac_tmax`, and `last` is rewritten — so a killed run loses at most
//!    the iteration in progress.
//!
//! The run ends at the first budget limit reached (iterations, env steps, training seconds), at
//! Ctrl-C (the stop flag: a rollout in progress is dropped and the logs and `last` describe the
//! previous iteration; during an evaluation, that evaluation is skipped and `last` describes the
//! iteration just logged) or at an error of the student (a NaN loss: the message says where, `last`
//! keeps the last good parameters). `summary.json` is written in every case.
//!
//! With `run.fixed_cost` every time is modelled from step counts instead of measured, which
//! makes `iterations.csv` and `eval.csv` reproducible bit for bit. The training environments
//! are re-seeded from (run seed, iteration) at the start of every iteration, so a resumed run
//! draws the same episodes as an uninterrupted one and, with fixed costs, writes the same logs
//! (learning-rate annealing follows the budget, so it must not change between the legs).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::env::Env;
use ficl_core::teacher::{Outcome, Teacher};
use ficl_core::vec_env::{AutoReset, EpisodeStats, VecEnv};
use ficl_core::TaskId;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::checkpoint::{self, RunnerState};
use crate::config::ExperimentConfig;
use crate::machine::Machine;
use crate::metrics::{
    eval_columns, iteration_columns, read_iterations, CsvSink, EvalRow, IterationRow,
};
use crate::run_dir::{write_atomic, RunDir};
use crate::student::{StepRecord, Student};
use crate::summary::Summary;

/// Makes `n` environments that know every task id of the run's curriculum.
pub type EnvFactory<E> = Box<dyn Fn(usize) -> Result<Vec<E>>>;

/// Everything a run is made of, built from its config (see `scenario` for the drone).
pub struct RunSetup<E: Env> {
    /// The resolved config, written to `config.toml`.
    pub config: ExperimentConfig,
    /// `<config-name>` of the run directory (e.g. the config file's stem).
    pub config_name: String,
    pub curriculum: Curriculum,
    pub teacher: Box<dyn Teacher + Send>,
    pub student: Box<dyn Student>,
    pub make_envs: EnvFactory<E>,
}

/// Where a run starts.
#[derive(Clone, Debug)]
pub enum Start {
    /// A new run directory under this folder.
    Fresh(PathBuf),
    /// Continue the run in this directory from its `last` checkpoint.
    Resume(PathBuf),
}

/// How the caller wants the run driven.
#[derive(Clone, Default)]
pub struct RunOptions {
    /// Set (e.g. by a Ctrl-C handler) to stop after flushing logs.
    pub stop: Arc<AtomicBool>,
    /// Draw the progress bar into this group (compare with several jobs).
    pub multi: Option<MultiProgress>,
}

/// What a finished (or stopped) run left behind.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub dir: PathBuf,
    pub summary: Summary,
    pub interrupted: bool,
}

/// Thrown inside the loop when the stop flag is seen.
#[derive(Debug)]
struct Interrupted;
impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted")
    }
}
impl std::error::Error for Interrupted {}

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
    /// Aggregates finished episodes (SPEC §5: mean return, mean `T/Tmax`).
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

/// Seeds of the run's random streams, all derived from `run.seed`.
fn derive_seed(seed: u64, stream: u64, extra: u64) -> u64 {
    // SplitMix64 finaliser over the three words: distinct, well-mixed seeds.
    let mut z = seed
        ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ extra.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const STREAM_TEACHER: u64 = 1;
const STREAM_TRAIN_ENVS: u64 = 2;
const STREAM_EVAL_ENVS: u64 = 3;

/// Seed of the teacher-sampling RNG of a run.
pub fn teacher_seed(seed: u64) -> u64 {
    derive_seed(seed, STREAM_TEACHER, 0)
}

/// Seed of the evaluation environments (the same at every evaluation of a run).
pub fn eval_seed(seed: u64) -> u64 {
    derive_seed(seed, STREAM_EVAL_ENVS, 0)
}

/// What one evaluation runs: `episodes` deterministic episodes of `task`, at most `num_envs`
/// environments at a time on `threads` threads, environments seeded with `seed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvalPlan {
    pub task: TaskId,
    pub episodes: usize,
    pub num_envs: usize,
    pub threads: usize,
    pub seed: u64,
}

/// Runs `plan` with `student` on fresh environments and aggregates the episodes. Episodes are
/// taken in environment order within each round, never by finishing time (that would favour
/// short ones). Used by the loop (target task) and by `ficl eval` (every task).
pub fn evaluate<E: Env>(
    student: &mut dyn Student,
    make_envs: &dyn Fn(usize) -> Result<Vec<E>>,
    plan: &EvalPlan,
    stop: &AtomicBool,
) -> Result<EvalStats> {
    let EvalPlan {
        task,
        episodes,
        num_envs,
        threads,
        seed,
    } = *plan;
    let n = num_envs.min(episodes).max(1);
    let mut vec = VecEnv::new(make_envs(n)?, threads, seed).map_err(|e| anyhow!("{e}"))?;
    vec.set_auto_reset(AutoReset::Off);
    let mut collected: Vec<EpisodeStats> = Vec::with_capacity(episodes);
    let mut batch = Batch::new(&vec);
    while collected.len() < episodes {
        vec.reset_all(task)
            .map_err(|e| anyhow!("evaluation: {e}"))?;
        loop {
            if stop.load(Ordering::Relaxed) {
                return Err(Interrupted.into());
            }
            if !batch.gather(&vec) {
                break;
            }
            let act = student.act(&batch.vectors, &batch.images, batch.idx.len(), true)?;
            batch.scatter(&act.actions, vec.action_len());
            vec.step(&batch.actions)
                .map_err(|e| anyhow!("evaluation: {e}"))?;
        }
        let mut eps = vec.take_episodes();
        eps.sort_by_key(|e| e.env);
        let need = episodes - collected.len();
        collected.extend(eps.into_iter().take(need));
    }
    Ok(EvalStats::of(&collected))
}

/// The observations of the environments still running, packed for the policy.
struct Batch {
    idx: Vec<usize>,
    vectors: Vec<f32>,
    images: Vec<u8>,
    /// Full `n · action_len` action buffer (zeros for inactive environments).
    actions: Vec<f32>,
    vl: usize,
    il: usize,
}

impl Batch {
    fn new<E: Env>(vec: &VecEnv<E>) -> Batch {
        let spec = vec.obs_spec();
        Batch {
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
}

/// Times of the run: measured, or modelled from step counts (`run.fixed_cost`).
struct Clock {
    /// Seconds per step by task id, when fixed.
    fixed_sample: Option<Vec<f64>>,
    fixed_update: f64,
}

impl Clock {
    fn new(config: &ExperimentConfig, curriculum: &Curriculum) -> Result<Clock> {
        let Some(fc) = &config.run.fixed_cost else {
            return Ok(Clock {
                fixed_sample: None,
                fixed_update: 0.0,
            });
        };
        let mut per_task = Vec::with_capacity(curriculum.len());
        for t in curriculum.tasks() {
            let name = &curriculum.fidelities()[t.fidelity];
            let c = fc.sample_s_per_step.get(name).copied().ok_or_else(|| {
                anyhow!("run.fixed_cost.sample_s_per_step has no entry for fidelity {name:?}")
            })?;
            per_task.push(c);
        }
        Ok(Clock {
            fixed_sample: Some(per_task),
            fixed_update: fc.update_s_per_step,
        })
    }

    fn sample_s(&self, measured: f64, task: TaskId, steps: u64) -> f64 {
        match &self.fixed_sample {
            Some(c) => c[task.0] * steps as f64,
            None => measured,
        }
    }

    fn update_s(&self, measured: f64, steps: u64) -> f64 {
        match &self.fixed_sample {
            Some(_) => self.fixed_update * steps as f64,
            None => measured,
        }
    }
}

/// Trains one run to its budget. See the module docs for the loop.
pub fn run<E: Env>(setup: RunSetup<E>, start: Start, options: RunOptions) -> Result<RunOutcome> {
    let RunSetup {
        config,
        config_name,
        curriculum,
        mut teacher,
        mut student,
        make_envs,
    } = setup;
    let rc = &config.run;
    let threads = rc.threads as usize;
    let n_tasks = curriculum.len();
    let target = curriculum.target();
    let clock = Clock::new(&config, &curriculum)?;
    let machine = Machine::current();

    // Run directory, logs and state: fresh, or restored from `last`.
    let (dir, mut state, mut iter_rows, mut eval_rows, mut iter_sink, mut eval_sink) = match &start
    {
        Start::Fresh(out) => {
            let dir = RunDir::create(out, &rc.method, &config_name, rc.seed)?;
            let text = toml::to_string(&config).context("while serialising the resolved config")?;
            write_atomic(&dir.config(), text.as_bytes())?;
            let is = CsvSink::create(&dir.iterations(), &iteration_columns(n_tasks))?;
            let es = CsvSink::create(&dir.eval(), &eval_columns())?;
            (dir, RunnerState::default(), Vec::new(), Vec::new(), is, es)
        }
        Start::Resume(path) => {
            let dir = RunDir::open(path)?;
            let last = dir.checkpoint("last");
            if !last.is_file() {
                bail!(
                    "{} has no checkpoints/last.ckpt (the run stopped before its first iteration ended); start it again instead",
                    path.display()
                );
            }
            let (state, bytes) = checkpoint::read(&last)?;
            student
                .load_bytes(&bytes)
                .context("while restoring the student from checkpoints/last.ckpt")?;
            let is = CsvSink::resume(
                &dir.iterations(),
                &iteration_columns(n_tasks),
                state.iteration,
            )?;
            let es = CsvSink::resume(&dir.eval(), &eval_columns(), state.iteration)?;
            let iters = read_iterations(&dir.iterations())?;
            let evals = crate::metrics::read_evals(&dir.eval())?;
            if iters.len() as u64 != state.iteration {
                bail!(
                    "{} has {} iteration rows up to the checkpoint's iteration {}; cannot resume consistently",
                    dir.iterations().display(),
                    iters.len(),
                    state.iteration
                );
            }
            // The teacher is deterministic given its outcomes: replay them.
            for r in &iters {
                teacher.observe(&Outcome {
                    task: TaskId(r.task),
                    iteration: r.iteration,
                    mean_return: r.mean_return,
                    cost: r.cost_per_step,
                });
            }
            (dir, state, iters, evals, is, es)
        }
    };
    let resumed_at = state.iteration;
    let mut rng = ChaCha8Rng::seed_from_u64(teacher_seed(rc.seed));
    if let Ok(pos) = state.rng_word_pos.parse::<u128>() {
        rng.set_word_pos(pos);
    }

    // Training environments: re-seeded from (seed, iteration) before every iteration, so a
    // resumed run draws the same episodes as an uninterrupted one.
    let mut vec = VecEnv::new(
        make_envs(rc.num_envs as usize)?,
        threads,
        derive_seed(rc.seed, STREAM_TRAIN_ENVS, resumed_at),
    )
    .map_err(|e| anyhow!("{e}"))?;
    let al = vec.action_len();
    let mut batch = Batch::new(&vec);

    let bar = progress_bar(&config, &options, &dir);
    bar.set_position(progress_position(&config, &state));
    let stop = options.stop.clone();

    let budget = &rc.budget;
    let progress_of = |s: &RunnerState| -> f64 {
        let mut p: f64 = 0.0;
        if let Some(n) = budget.iterations {
            p = p.max(s.iteration as f64 / n as f64);
        }
        if let Some(n) = budget.env_steps {
            p = p.max(s.cum_steps as f64 / n as f64);
        }
        if let Some(t) = budget.train_seconds {
            p = p.max((s.cum_sample_s + s.cum_update_s) / t);
        }
        p.clamp(0.0, 1.0)
    };
    let exhausted = |s: &RunnerState| -> Option<&'static str> {
        if budget.iterations.is_some_and(|n| s.iteration >= n as u64) {
            return Some("budget: iterations");
        }
        if budget.env_steps.is_some_and(|n| s.cum_steps >= n as u64) {
            return Some("budget: env_steps");
        }
        if budget
            .train_seconds
            .is_some_and(|t| s.cum_sample_s + s.cum_update_s >= t)
        {
            return Some("budget: train_seconds");
        }
        None
    };

    let write_ckpt = |name: &str, state: &RunnerState, student: &dyn Student| -> Result<()> {
        let bytes = student.to_bytes()?;
        write_atomic(&dir.checkpoint(name), &checkpoint::encode(state, &bytes))
    };

    // One evaluation on the target task, logged and checkpointed.
    let do_eval = |state: &mut RunnerState,
                   student: &mut dyn Student,
                   eval_rows: &mut Vec<EvalRow>,
                   eval_sink: &mut CsvSink|
     -> Result<EvalRow> {
        let t0 = Instant::now();
        let plan = EvalPlan {
            task: target,
            episodes: rc.eval_episodes as usize,
            num_envs: rc.num_envs as usize,
            threads,
            seed: eval_seed(rc.seed),
        };
        let ev = evaluate(student, &*make_envs, &plan, &stop)?;
        let eval_s = match &clock.fixed_sample {
            Some(c) => c[target.0] * ev.steps as f64,
            None => t0.elapsed().as_secs_f64(),
        };
        let row = EvalRow {
            iteration: state.iteration,
            cum_train_s: state.cum_sample_s + state.cum_update_s,
            cum_sample_s: state.cum_sample_s,
            cum_steps: state.cum_steps,
            episodes: ev.episodes,
            mean_return: ev.mean_return,
            std_return: ev.std_return,
            mean_frac_tmax: ev.mean_frac_tmax,
            success_rate: ev.success_rate,
            mean_length: ev.mean_length,
            eval_s,
        };
        eval_sink.write_eval(&row)?;
        eval_rows.push(row.clone());
        state.last_eval = Some(state.iteration);
        if state.best_return.is_none_or(|(b, _)| row.mean_return > b) {
            state.best_return = Some((row.mean_return, row.iteration));
            write_ckpt("best_return", state, student)?;
        }
        if state
            .best_frac_tmax
            .is_none_or(|(b, _)| row.mean_frac_tmax < b)
        {
            state.best_frac_tmax = Some((row.mean_frac_tmax, row.iteration));
            write_ckpt("best_frac_tmax", state, student)?;
        }
        Ok(row)
    };

    let mut last_eval_return = eval_rows.last().map(|e| e.mean_return);
    let result: Result<&'static str> = (|| {
        if matches!(start, Start::Fresh(_)) {
            let row = do_eval(&mut state, &mut *student, &mut eval_rows, &mut eval_sink)?;
            last_eval_return = Some(row.mean_return);
            state.rng_word_pos = rng.get_word_pos().to_string();
            write_ckpt("last", &state, &*student)?;
        }
        loop {
            if let Some(reason) = exhausted(&state) {
                return Ok(reason);
            }
            let i = state.iteration + 1;
            let task = teacher.sample(&mut rng);
            let label = curriculum.label(task).unwrap_or_else(|| task.to_string());
            bar.set_message(format!(
                "it {i} · {label} · eval {}",
                fmt_opt(last_eval_return)
            ));

            // Rollout: whole episodes of `task`.
            let t0 = Instant::now();
            vec.set_auto_reset(AutoReset::On);
            vec.reseed(derive_seed(rc.seed, STREAM_TRAIN_ENVS, i));
            vec.reset_all(task)
                .map_err(|e| anyhow!("iteration {i}: {e}"))?;
            let min_steps = rc.min_steps_per_iteration as u64;
            let mut steps = 0u64;
            while batch.gather(&vec) {
                if stop.load(Ordering::Relaxed) {
                    return Err(Interrupted.into());
                }
                let k = batch.idx.len();
                if steps + k as u64 >= min_steps {
                    vec.set_auto_reset(AutoReset::Off);
                }
                let act = student.act(&batch.vectors, &batch.images, k, false)?;
                batch.scatter(&act.actions, al);
                vec.step(&batch.actions)
                    .map_err(|e| anyhow!("iteration {i}: {e}"))?;
                let (vl, il) = (batch.vl, batch.il);
                for (j, &e) in batch.idx.iter().enumerate() {
                    student.record(
                        e,
                        &StepRecord {
                            vector: &batch.vectors[j * vl..(j + 1) * vl],
                            image: &batch.images[j * il..(j + 1) * il],
                            sample: &act.samples[j * al..(j + 1) * al],
                            log_prob: act.log_probs[j],
                            value: act.values[j],
                            reward: vec.rewards()[e],
                            terminated: vec.terminated()[e],
                            truncated: vec.truncated()[e],
                            final_vector: vec.final_vector(e),
                            final_image: vec.final_image(e),
                        },
                    )?;
                }
                steps += k as u64;
            }
            let (vl, il) = (batch.vl, batch.il);
            for e in 0..vec.len() {
                student.cut(
                    e,
                    &vec.vectors()[e * vl..(e + 1) * vl],
                    &vec.images()[e * il..(e + 1) * il],
                )?;
            }
            let episodes = vec.take_episodes();
            let measured_sample = t0.elapsed().as_secs_f64();
            let stats = EvalStats::of(&episodes);

            // Update.
            let t1 = Instant::now();
            let update = student
                .update(progress_of(&state))
                .with_context(|| format!("PPO update of iteration {i} failed"))?;
            let sample_s = clock.sample_s(measured_sample, task, steps);
            let update_s = clock.update_s(t1.elapsed().as_secs_f64(), steps);

            // Teacher.
            let cost_per_step = sample_s / steps.max(1) as f64;
            let outcome = Outcome {
                task,
                iteration: i,
                mean_return: stats.mean_return,
                cost: cost_per_step,
            };
            outcome
                .validate(n_tasks)
                .map_err(|e| anyhow!("iteration {i}: outcome for the teacher: {e}"))?;
            teacher.observe(&outcome);

            state.iteration = i;
            state.cum_steps += steps;
            state.cum_episodes += episodes.len() as u64;
            state.cum_sample_s += sample_s;
            state.cum_update_s += update_s;
            let t = curriculum
                .task(task)
                .ok_or_else(|| anyhow!("teacher sampled task {task} outside the curriculum"))?;
            let row = IterationRow {
                iteration: i,
                task: task.0,
                difficulty: curriculum.difficulties()[t.difficulty].clone(),
                fidelity: curriculum.fidelities()[t.fidelity].clone(),
                steps,
                episodes: episodes.len() as u64,
                mean_return: stats.mean_return,
                mean_length: stats.mean_length,
                success_rate: stats.success_rate,
                cost_per_step,
                sample_s,
                update_s,
                cum_sample_s: state.cum_sample_s,
                cum_update_s: state.cum_update_s,
                cum_train_s: state.cum_sample_s + state.cum_update_s,
                cum_steps: state.cum_steps,
                steps_per_s: steps as f64 / (sample_s + update_s).max(1e-12),
                update,
                q: teacher.q_values(),
                p: teacher.probabilities(),
            };
            iter_sink.write_iteration(&row)?;
            iter_rows.push(row);

            let last_one = exhausted(&state).is_some();
            state.rng_word_pos = rng.get_word_pos().to_string();
            let train_s = state.cum_sample_s + state.cum_update_s;
            let last_eval_s = eval_rows.last().map_or(0.0, |e| e.cum_train_s);
            let by_time = rc
                .eval_every_train_s
                .is_some_and(|t| (train_s / t).floor() > (last_eval_s / t).floor());
            if i % rc.eval_every as u64 == 0 || last_one || by_time {
                match do_eval(&mut state, &mut *student, &mut eval_rows, &mut eval_sink) {
                    Ok(row) => last_eval_return = Some(row.mean_return),
                    Err(e) if e.is::<Interrupted>() => {
                        // Ctrl-C during the evaluation: the iteration itself is complete and
                        // logged, so checkpoint it; only this evaluation is skipped.
                        write_ckpt("last", &state, &*student)?;
                        return Err(e);
                    }
                    Err(e) => return Err(e),
                }
            }
            write_ckpt("last", &state, &*student)?;
            bar.set_position(progress_position(&config, &state));
        }
    })();

    let (stop_reason, interrupted, error) = match result {
        Ok(reason) => (reason.to_string(), false, None),
        Err(e) if e.is::<Interrupted>() => ("interrupted".to_string(), true, None),
        Err(e) => (format!("error: {e:#}"), false, Some(e)),
    };
    bar.finish_and_clear();
    let summary = Summary::from_rows(
        &rc.method,
        &config_name,
        rc.seed,
        machine,
        &stop_reason,
        &iter_rows,
        &eval_rows,
    );
    write_atomic(&dir.summary(), summary.to_json().as_bytes())?;
    if let Some(e) = error {
        return Err(e.context(format!(
            "run {} stopped at iteration {}; checkpoints/last.ckpt holds the last good state (resume with `ficl train --resume {}`)",
            dir.root().display(),
            state.iteration + 1,
            dir.root().display()
        )));
    }
    Ok(RunOutcome {
        dir: dir.root().to_path_buf(),
        summary,
        interrupted,
    })
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.4}"))
}

/// Progress bar over the run's primary budget (iterations, else steps, else seconds).
fn progress_bar(config: &ExperimentConfig, options: &RunOptions, dir: &RunDir) -> ProgressBar {
    let b = &config.run.budget;
    let (len, unit) = if let Some(n) = b.iterations {
        (n as u64, "it")
    } else if let Some(n) = b.env_steps {
        (n as u64, "steps")
    } else {
        (b.train_seconds.unwrap_or(1.0).ceil() as u64, "train s")
    };
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if !config.run.progress {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    let name = dir
        .root()
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let template =
        format!("{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit} · ETA {{eta}} · {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(name);
    match &options.multi {
        Some(m) => m.add(bar),
        None => bar,
    }
}

fn progress_position(config: &ExperimentConfig, s: &RunnerState) -> u64 {
    let b = &config.run.budget;
    if b.iterations.is_some() {
        s.iteration
    } else if b.env_steps.is_some() {
        s.cum_steps
    } else {
        (s.cum_sample_s + s.cum_update_s) as u64
    }
}

/// The `<config-name>` for a config file path: its file stem.
pub fn config_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "config".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Budget;
    use crate::metrics::read_evals;
    use crate::test_support::{config, setup, NudgeStudent};

    fn iterations(n: i64) -> Budget {
        Budget {
            iterations: Some(n),
            ..Budget::default()
        }
    }

    #[test]
    fn a_run_writes_every_file_and_evaluates_on_schedule() {
        let dir = tempfile::tempdir().unwrap();
        let out = run(
            setup(config(iterations(5), false), NudgeStudent::new(1)),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let rd = RunDir::open(&out.dir).unwrap();
        for name in ["best_return", "best_frac_tmax", "last"] {
            assert!(rd.checkpoint(name).is_file(), "{name}");
        }
        let its = read_iterations(&rd.iterations()).unwrap();
        assert_eq!(
            its.iter().map(|r| r.iteration).collect::<Vec<_>>(),
            vec![1, 2, 3, 4, 5]
        );
        for r in &its {
            assert!(r.steps >= 20, "min steps: {}", r.steps);
            assert!(r.episodes >= 2, "every env finishes an episode");
            assert!((r.p.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            assert!(
                r.cost_per_step > 0.0
                    && (r.cum_train_s - r.cum_sample_s - r.cum_update_s).abs() < 1e-9
            );
        }
        let evals = read_evals(&rd.eval()).unwrap();
        assert_eq!(
            evals.iter().map(|e| e.iteration).collect::<Vec<_>>(),
            vec![0, 2, 4, 5]
        );
        assert!(evals.iter().all(|e| e.episodes == 3));
        assert_eq!(evals[0].mean_return, 0.0, "w = 0 does not move");
        assert!(
            evals[3].mean_return > 1.0,
            "the nudged policy walks to the goal"
        );
        let s = Summary::read(&rd.summary()).unwrap();
        assert_eq!(s.stop_reason, "budget: iterations");
        assert_eq!(s.best_return, crate::summary::best_return(&evals));
        assert_eq!(s.totals.iterations, 5);
        let (state, _) = checkpoint::read(&rd.checkpoint("last")).unwrap();
        assert_eq!(state.iteration, 5);
        assert!(!out.interrupted);
        let cfg = crate::load::load_experiment(&rd.config(), &[]).unwrap();
        assert_eq!(
            cfg.run.budget,
            iterations(5),
            "config.toml is the resolved config"
        );
    }

    /// The thesis (iteration) schedule's logs with fixed costs, captured before the episode
    /// schedule was added: they must not move. `FICL_BLESS=1` rewrites the golden files (only
    /// for an intended change of the iteration schedule; say why in the commit).
    #[test]
    fn iteration_schedule_matches_its_golden_logs() {
        let dir = tempfile::tempdir().unwrap();
        let out = run(
            setup(config(iterations(8), true), NudgeStudent::new(1)),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/iteration-schedule");
        for f in ["iterations.csv", "eval.csv"] {
            let got = std::fs::read_to_string(out.dir.join(f)).unwrap();
            if std::env::var_os("FICL_BLESS").is_some() {
                std::fs::create_dir_all(&golden).unwrap();
                std::fs::write(golden.join(f), &got).unwrap();
            }
            let want = std::fs::read_to_string(golden.join(f)).unwrap();
            assert_eq!(
                got, want,
                "{f} moved from tests/golden/iteration-schedule/{f}"
            );
        }
    }

    #[test]
    fn fixed_costs_make_runs_identical() {
        let a = tempfile::tempdir().unwrap();
        let b = tempfile::tempdir().unwrap();
        let ra = run(
            setup(config(iterations(6), true), NudgeStudent::new(1)),
            Start::Fresh(a.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let rb = run(
            setup(config(iterations(6), true), NudgeStudent::new(1)),
            Start::Fresh(b.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        for f in ["iterations.csv", "eval.csv"] {
            let x = std::fs::read(ra.dir.join(f)).unwrap();
            assert_eq!(x, std::fs::read(rb.dir.join(f)).unwrap(), "{f}");
        }
        // The modelled clock: LF steps cost 1 ms, HF 5 ms, updates 0.1 ms per step.
        for r in read_iterations(&ra.dir.join("iterations.csv")).unwrap() {
            let c = if r.fidelity == "LF1" { 0.001 } else { 0.005 };
            assert!((r.cost_per_step - c).abs() < 1e-15);
            assert!((r.update_s - 0.0001 * r.steps as f64).abs() < 1e-12);
        }
    }

    #[test]
    fn time_budget_stops_at_the_first_iteration_past_it() {
        let dir = tempfile::tempdir().unwrap();
        let budget = Budget {
            train_seconds: Some(0.5),
            ..Budget::default()
        };
        let out = run(
            setup(config(budget, true), NudgeStudent::new(1)),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let its = read_iterations(&out.dir.join("iterations.csv")).unwrap();
        let n = its.len();
        assert!(its[n - 1].cum_train_s >= 0.5 && its[n - 2].cum_train_s < 0.5);
        assert_eq!(out.summary.stop_reason, "budget: train_seconds");
    }

    #[test]
    fn interrupted_then_resumed_run_has_no_duplicate_rows() {
        let dir = tempfile::tempdir().unwrap();
        let opts = RunOptions::default();
        let mut student = NudgeStudent::new(1);
        student.stop_after = Some((3, opts.stop.clone()));
        let out = run(
            setup(config(iterations(7), true), student),
            Start::Fresh(dir.path().into()),
            opts,
        )
        .unwrap();
        assert!(out.interrupted);
        assert_eq!(out.summary.stop_reason, "interrupted");
        let before = std::fs::read_to_string(out.dir.join("iterations.csv")).unwrap();
        assert_eq!(before.lines().count(), 1 + 3);
        // A kill between a row and the checkpoint leaves a row past the checkpoint.
        let mut extra = before.clone();
        extra.push_str(
            before
                .lines()
                .last()
                .unwrap()
                .replacen("3,", "4,", 1)
                .as_str(),
        );
        extra.push('\n');
        std::fs::write(out.dir.join("iterations.csv"), extra).unwrap();

        let res = run(
            setup(config(iterations(7), true), NudgeStudent::new(99)),
            Start::Resume(out.dir.clone()),
            RunOptions::default(),
        )
        .unwrap();
        assert!(!res.interrupted);
        let its = read_iterations(&res.dir.join("iterations.csv")).unwrap();
        assert_eq!(
            its.iter().map(|r| r.iteration).collect::<Vec<_>>(),
            (1..=7).collect::<Vec<_>>()
        );
        let after = std::fs::read_to_string(res.dir.join("iterations.csv")).unwrap();
        assert!(
            after.starts_with(&before),
            "rows up to the checkpoint are kept as they were"
        );
        // The student came back from the checkpoint (w after 3 updates), not from scratch.
        assert!(
            (its[3].update.policy_loss - (1.0 - 0.7f64.powi(4))).abs() < 1e-6,
            "{}",
            its[3].update.policy_loss
        );
        let evals = read_evals(&res.dir.join("eval.csv")).unwrap();
        assert_eq!(
            evals.iter().map(|e| e.iteration).collect::<Vec<_>>(),
            vec![0, 2, 4, 6, 7]
        );
        // Cumulative counters continue.
        assert!(its[3].cum_steps == its[2].cum_steps + its[3].steps);
    }

    #[test]
    fn a_failing_update_stops_with_a_message_and_keeps_the_last_good_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let mut student = NudgeStudent::new(1);
        student.fail_at = Some(3);
        let err = run(
            setup(config(iterations(6), true), student),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains("stopped at iteration 3"), "{msg}");
        assert!(msg.contains("non-finite value in policy_loss"), "{msg}");
        let run_dir = std::fs::read_dir(dir.path())
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let (state, _) = checkpoint::read(&run_dir.join("checkpoints/last.ckpt")).unwrap();
        assert_eq!(state.iteration, 2);
        let s = Summary::read(&run_dir.join("summary.json")).unwrap();
        assert!(
            s.stop_reason
                .starts_with("error: PPO update of iteration 3 failed"),
            "{}",
            s.stop_reason
        );
    }

    #[test]
    fn evaluations_also_follow_the_training_seconds_schedule() {
        let dir = tempfile::tempdir().unwrap();
        let mut cfg = config(iterations(8), true);
        cfg.run.eval_every = 1000;
        cfg.run.eval_every_train_s = Some(0.1);
        let out = run(
            setup(cfg, NudgeStudent::new(1)),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let its = read_iterations(&out.dir.join("iterations.csv")).unwrap();
        let evals = read_evals(&out.dir.join("eval.csv")).unwrap();
        // Expected: iteration 0, every iteration whose cum_train_s enters a new 0.1 s bucket, the last.
        let mut expected = vec![0u64];
        let mut last = 0.0f64;
        for r in &its {
            if (r.cum_train_s / 0.1).floor() > (last / 0.1).floor() || r.iteration == 8 {
                expected.push(r.iteration);
                last = r.cum_train_s;
            }
        }
        assert!(expected.len() > 3, "{expected:?}");
        assert_eq!(
            evals.iter().map(|e| e.iteration).collect::<Vec<_>>(),
            expected
        );
    }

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
}
