//! The outer loop: collect → update → observe → log → evaluate → checkpoint, once per
//! iteration, until the budget is spent.
//!
//! One outer iteration `i` (counting from 1):
//!
//! 1. **collect** (`rollout`): with `run.schedule = "iteration"` (the thesis schedule) the
//!    teacher samples one task and every environment runs whole episodes of it, at least one each
//!    and at least `run.min_steps_per_iteration` steps in all; with `"episode"` (docs/method.md §8.1) every
//!    environment takes `run.rollout_steps` steps and draws its own task from the teacher at each
//!    reset, its episodes running on across iterations. Rollout seconds include simulation,
//!    rendering and policy inference, and are measured for every method, also those that ignore
//!    them;
//! 2. **update**: the student learns from the iteration's steps (`update_s`);
//! 3. **observe**: the teacher sees one `Outcome { task, i, mean return, cost per step }` per
//!    task that finished episodes — the iteration's task, or with the episode schedule every task
//!    with finished episodes, each with its own cost (`Collected::task_costs`; with
//!    `run.teacher_cost = "sampling_and_update"` plus the update seconds per sample) — and each
//!    observation becomes a row of `teacher.csv`;
//! 4. **log**: a row of `iterations.csv`;
//! 5. **evaluate**: every `eval_every` iterations, whenever the training seconds cross a multiple
//!    of `eval_every_train_s` or the env steps one of `eval_every_env_steps` (if set), before
//!    training and at the end, the deterministic policy
//!    runs `eval_episodes` episodes of the target task on a separate `VecEnv` seeded from (run
//!    seed, iteration), fresh episodes at every evaluation; its time is logged as `eval_s` and
//!    never charged to the training cost; better evaluations replace `best_return` /
//!    `best_frac_tmax` (those are *selected* on these episodes: the held-out evaluation,
//!    `heldout`, measures them again on episodes of their own);
//! 6. **checkpoint**: `last` is rewritten, so a killed run loses at most the iteration in
//!    progress.
//!
//! The run ends at the first budget limit reached (iterations, env steps, training seconds), at
//! Ctrl-C (the stop flag: a rollout in progress is dropped and the logs and `last` describe the
//! previous iteration; during an evaluation, that evaluation is skipped and `last` describes the
//! iteration just logged) or at an error of the student (a NaN loss: the message says where, `last`
//! keeps the last good parameters). `summary.json` is written in every case.
//!
//! With a modelled cost regime (`run.cost_regime = "thesis"` or a cost table) every time is
//! modelled from step counts instead of measured (`clock`), which makes the logs reproducible
//! bit for bit. The training environments are re-seeded from (run
//! seed, iteration) at the start of every iteration, and with the episode schedule the episodes
//! in progress are part of the checkpoint, so a resumed run draws the same episodes as an
//! uninterrupted one and, with fixed costs, writes the same logs (learning-rate annealing follows
//! the budget, so it must not change between the legs).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::env::Env;
use ficl_core::teacher::{GateObservation, Outcome, Teacher};
use ficl_core::vec_env::VecEnv;
use ficl_core::TaskId;
use ficl_run_dir::machine::Machine;
use ficl_run_dir::metrics::{EvalRow, GateRow, IterationRow, TaskStepsRow, TeacherRow};
use ficl_run_dir::summary::Summary;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::config::{ExperimentConfig, Schedule, Spent, TeacherCost};
use crate::run::checkpoint::RunnerState;
use crate::run::clock::Clock;
use crate::run::rollout::{
    collect_steps, collect_whole_episodes, evaluate, Collected, EvalPlan, EvalStats,
};
use crate::run::run_logs::RunLogs;
use crate::run::student::Student;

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
    /// Take over the run directory's lock even if another process seems to hold it.
    pub break_lock: bool,
}

/// What a finished (or stopped) run left behind.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub dir: PathBuf,
    pub summary: Summary,
    pub interrupted: bool,
}

/// Why the loop ended without an error.
enum Ended {
    Budget(&'static str),
    Interrupted,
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
const STREAM_PERIODIC_EVAL: u64 = 4;
const STREAM_HELDOUT: u64 = 5;
const STREAM_GATE_EVAL: u64 = 6;

/// Seed of the teacher-sampling RNG of a run.
pub fn teacher_seed(seed: u64) -> u64 {
    derive_seed(seed, STREAM_TEACHER, 0)
}

/// Seed of `ficl eval`'s generalisation matrix and vision reliance (one seed per run; each task
/// of the matrix mixes in its id).
pub fn eval_seed(seed: u64) -> u64 {
    derive_seed(seed, STREAM_EVAL_ENVS, 0)
}

/// Seed of the periodic evaluation made after iteration `iteration` (0: before training): a
/// fresh set of episodes at every evaluation, so that the best of many evaluations is not
/// selected on one fixed set, and a function of the run seed and the iteration alone,
/// so a resumed or re-costed run draws the same ones.
pub fn periodic_eval_seed(seed: u64, iteration: u64) -> u64 {
    derive_seed(seed, STREAM_PERIODIC_EVAL, iteration)
}

/// Seed of the gate evaluation at `iteration` (a gated teacher's current stage), a stream of
/// its own so that the target's evaluations are those of a run without a gate.
fn gate_eval_seed(seed: u64, iteration: u64) -> u64 {
    derive_seed(seed, STREAM_GATE_EVAL, iteration)
}

/// Seed of the held-out evaluation of a run's checkpoints (`heldout.csv`): its own stream,
/// disjoint from the training and periodic ones, so no checkpoint was selected on these
/// episodes.
pub fn heldout_seed(seed: u64) -> u64 {
    derive_seed(seed, STREAM_HELDOUT, 0)
}

/// Seed of the training environments for iteration `i`.
fn train_env_seed(seed: u64, i: u64) -> u64 {
    derive_seed(seed, STREAM_TRAIN_ENVS, i)
}

/// Loads the student saved in the checkpoint file at `path` (`run.init_checkpoint`).
fn init_student(student: &mut dyn Student, path: &Path) -> Result<()> {
    let (_, bytes) = crate::run::checkpoint::read(path)
        .with_context(|| format!("run.init_checkpoint: cannot read {}", path.display()))?;
    student.load_bytes(&bytes).with_context(|| {
        format!(
            "run.init_checkpoint: the student in {} does not fit this run's",
            path.display()
        )
    })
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
    let leg = crate::run::legs::begin_leg();
    let (mut logs, state) = match &start {
        Start::Fresh(out) => {
            if let Some(path) = &config.run.init_checkpoint {
                init_student(&mut *student, Path::new(path))?;
            }
            (
                RunLogs::create(out, &config, &config_name, &curriculum)?,
                RunnerState::default(),
            )
        }
        Start::Resume(path) => {
            let (logs, resumed) = RunLogs::resume(path, &curriculum, options.break_lock)?;
            student
                .load_bytes(&resumed.student)
                .context("while restoring the student from checkpoints/last.ckpt")?;
            // The teacher is deterministic given its outcomes: replay them.
            for outcome in &resumed.teacher_outcomes {
                teacher.observe(outcome);
            }
            for gate in &resumed.gate_observations {
                teacher.observe_gate(gate);
            }
            (logs, resumed.state)
        }
    };
    let mut outer = OuterLoop::new(
        &config,
        &curriculum,
        &*make_envs,
        state,
        &options,
        logs.root(),
    )?;
    let ended = outer.train(&mut logs, &mut *teacher, &mut *student, &start);
    outer.bar.finish_and_clear();

    let (stop_reason, interrupted) = match &ended {
        Ok(Ended::Budget(reason)) => (reason.to_string(), false),
        Ok(Ended::Interrupted) => ("interrupted".to_string(), true),
        Err(e) => (format!("error: {e:#}"), false),
    };
    let rc = &config.run;
    let summary = Summary::from_rows(
        &rc.method,
        &config_name,
        rc.seed,
        Machine::current(),
        &stop_reason,
        &logs.iterations,
        &logs.evals,
    );
    let summary_written = logs
        .write_summary(&summary)
        .and_then(|()| leg.end(logs.root(), &stop_reason, rc.threads));
    let root = logs.root().display();
    if let Err(e) = ended {
        // The run's own error comes first (a full disk fails the summary too).
        if let Err(s) = summary_written {
            eprintln!("warning: summary.json not written either: {s:#}");
        }
        return Err(e.context(format!(
            "run {root} stopped at iteration {}; checkpoints/last.ckpt holds the last good state (resume with `ficl train --resume {root}`)",
            outer.state.iteration + 1,
        )));
    }
    summary_written?;
    Ok(RunOutcome {
        dir: logs.root().to_path_buf(),
        summary,
        interrupted,
    })
}

/// The loop's working state: the training environments, the teacher's RNG, the clock.
struct OuterLoop<'a, E: Env> {
    config: &'a ExperimentConfig,
    curriculum: &'a Curriculum,
    make_envs: &'a dyn Fn(usize) -> Result<Vec<E>>,
    clock: Clock,
    /// Where the run stands after the last completed iteration (what `last` holds).
    state: RunnerState,
    envs: VecEnv<E>,
    /// Episode schedule: whether `envs` hold episodes in progress.
    envs_running: bool,
    /// Draws the teacher's tasks.
    rng: ChaCha8Rng,
    stop: Arc<AtomicBool>,
    bar: ProgressBar,
}

impl<'a, E: Env> OuterLoop<'a, E> {
    fn new(
        config: &'a ExperimentConfig,
        curriculum: &'a Curriculum,
        make_envs: &'a dyn Fn(usize) -> Result<Vec<E>>,
        state: RunnerState,
        options: &RunOptions,
        dir: &Path,
    ) -> Result<Self> {
        let rc = &config.run;
        let mut rng = ChaCha8Rng::seed_from_u64(teacher_seed(rc.seed));
        if let Ok(pos) = state.rng_word_pos.parse::<u128>() {
            rng.set_word_pos(pos);
        }
        let mut envs = VecEnv::new(
            make_envs(rc.num_envs as usize)?,
            rc.threads as usize,
            train_env_seed(rc.seed, state.iteration),
        )?;
        let envs_running = !state.envs.is_empty();
        if envs_running {
            envs.restore_episodes(&state.envs)
                .context("while restoring the episodes in progress from checkpoints/last.ckpt")?;
        }
        let bar = progress_bar(config, options, dir);
        bar.set_position(config.run.budget.progress(&spent(&state)).1);
        Ok(OuterLoop {
            config,
            curriculum,
            make_envs,
            clock: Clock::new(config, curriculum)?,
            state,
            envs,
            envs_running,
            rng,
            stop: options.stop.clone(),
            bar,
        })
    }

    /// Iterations until the budget is spent or the stop flag is raised.
    fn train(
        &mut self,
        logs: &mut RunLogs,
        teacher: &mut dyn Teacher,
        student: &mut dyn Student,
        start: &Start,
    ) -> Result<Ended> {
        let config = self.config;
        let rc = &config.run;
        if matches!(start, Start::Fresh(_)) {
            if self.evaluate(logs, student)?.is_none()
                || self.evaluate_gate(logs, teacher, student)?.is_none()
            {
                return Ok(Ended::Interrupted);
            }
            self.checkpoint(logs, student)?;
        }
        for i in self.state.iteration + 1.. {
            let successes: Vec<f64> = logs.evals.iter().map(|e| e.success_rate).collect();
            if let Some(reason) = rc
                .budget
                .exhausted(&spent(&self.state))
                .or_else(|| rc.budget.success_reached(&successes))
            {
                return Ok(Ended::Budget(reason));
            }

            // 1. Collect.
            let Some((rollout, task)) = self
                .collect(i, teacher, student)
                .with_context(|| format!("iteration {i}"))?
            else {
                return Ok(Ended::Interrupted);
            };

            // 2. Update.
            let t0 = Instant::now();
            let update = student
                .update(rc.budget.fraction(&spent(&self.state)))
                .with_context(|| format!("PPO update of iteration {i} failed"))?;
            let cost = IterationCost {
                sample_s: match task {
                    Some(task) => self.clock.sample_s(rollout.wall_s, task, rollout.steps),
                    None => rollout.sample_s(&self.clock),
                },
                update_s: self
                    .clock
                    .update_s(t0.elapsed().as_secs_f64(), rollout.steps),
            };

            // 3. Observe.
            self.observe(i, &rollout, task, cost, teacher, logs)?;

            // 4. Log.
            self.log_iteration(i, &rollout, task, cost, update, teacher, logs)?;
            self.bar.set_message(format!(
                "it {i} · {} · eval {}",
                self.label(task),
                fmt_opt(logs.evals.last().map(|e| e.mean_return))
            ));

            // 5. Evaluate (a Ctrl-C here skips only the evaluation: the iteration is complete).
            if self.evaluation_due(logs)
                && (self.evaluate(logs, student)?.is_none()
                    || self.evaluate_gate(logs, teacher, student)?.is_none())
            {
                self.checkpoint(logs, student)?;
                return Ok(Ended::Interrupted);
            }

            // 6. Checkpoint.
            self.checkpoint(logs, student)?;
            self.bar
                .set_position(rc.budget.progress(&spent(&self.state)).1);
        }
        unreachable!("the iteration counter does not overflow")
    }

    /// The teacher observes iteration `i`: one outcome per task that finished episodes (the
    /// iteration's task on the thesis schedule), each also a row of `teacher.csv`.
    fn observe(
        &self,
        i: u64,
        rollout: &Collected,
        task: Option<TaskId>,
        cost: IterationCost,
        teacher: &mut dyn Teacher,
        logs: &mut RunLogs,
    ) -> Result<()> {
        let update_share = match self.config.run.teacher_cost {
            TeacherCost::Sampling => 0.0,
            TeacherCost::SamplingAndUpdate => cost.update_s / rollout.steps.max(1) as f64,
        };
        let outcomes = match task {
            Some(task) => {
                let c = cost.sample_s / rollout.steps.max(1) as f64 + update_share;
                vec![outcome_of(task, i, &rollout.episodes, c)]
            }
            None => per_task_outcomes(i, rollout, &self.clock, update_share),
        };
        for (outcome, episodes) in outcomes {
            outcome
                .validate(teacher.n_tasks())
                .with_context(|| format!("iteration {i}: outcome for the teacher"))?;
            teacher.observe(&outcome);
            let (difficulty, fidelity) = self.level_names(Some(outcome.task))?;
            logs.write_teacher(&TeacherRow {
                iteration: i,
                cum_steps: self.state.cum_steps + rollout.steps,
                task: outcome.task.0,
                difficulty,
                fidelity,
                episodes,
                mean_return: outcome.mean_return,
                cost_per_step: outcome.cost,
                q: teacher.q_values(),
                p: teacher.probabilities(),
            })?;
        }
        Ok(())
    }

    /// Counts iteration `i` into the runner state and writes its row of `iterations.csv`.
    #[allow(clippy::too_many_arguments)]
    fn log_iteration(
        &mut self,
        i: u64,
        rollout: &Collected,
        task: Option<TaskId>,
        cost: IterationCost,
        update: ficl_run_dir::metrics::UpdateMetrics,
        teacher: &dyn Teacher,
        logs: &mut RunLogs,
    ) -> Result<()> {
        let s = &mut self.state;
        s.iteration = i;
        s.cum_steps += rollout.steps;
        s.cum_episodes += rollout.episodes.len() as u64;
        s.cum_sample_s += cost.sample_s;
        s.cum_update_s += cost.update_s;
        let stats = EvalStats::of(&rollout.episodes);
        let (difficulty, fidelity) = self.level_names(task)?;
        let s = &self.state;
        logs.write_iteration(IterationRow {
            iteration: i,
            task: task.map(|t| t.0),
            difficulty,
            fidelity,
            steps: rollout.steps,
            episodes: rollout.episodes.len() as u64,
            mean_return: stats.mean_return,
            mean_length: stats.mean_length,
            success_rate: stats.success_rate,
            cost_per_step: cost.sample_s / rollout.steps.max(1) as f64,
            sample_s: cost.sample_s,
            update_s: cost.update_s,
            cum_sample_s: s.cum_sample_s,
            cum_update_s: s.cum_update_s,
            cum_train_s: s.cum_sample_s + s.cum_update_s,
            cum_steps: s.cum_steps,
            steps_per_s: rollout.steps as f64 / (cost.sample_s + cost.update_s).max(1e-12),
            update,
            q: teacher.q_values(),
            p: teacher.probabilities(),
        })?;
        logs.write_task_steps(&TaskStepsRow {
            iteration: i,
            steps: rollout.task_steps.clone(),
        })
    }

    /// The collect phase of iteration `i` under the run's schedule, and the iteration's task
    /// (`None` with the episode schedule). `None` when the stop flag was raised.
    fn collect(
        &mut self,
        i: u64,
        teacher: &mut dyn Teacher,
        student: &mut dyn Student,
    ) -> Result<Option<(Collected, Option<TaskId>)>> {
        let config = self.config;
        let rc = &config.run;
        let env_seed = train_env_seed(rc.seed, i);
        match rc.schedule {
            Schedule::Iteration => {
                let task = teacher.sample(&mut self.rng);
                self.bar
                    .set_message(format!("it {i} · {}", self.label(Some(task))));
                let rollout = collect_whole_episodes(
                    &mut self.envs,
                    student,
                    task,
                    rc.min_steps_per_iteration(),
                    env_seed,
                    teacher.n_tasks(),
                    &self.stop,
                )?;
                Ok(rollout.map(|r| (r, Some(task))))
            }
            Schedule::Episode => {
                let rollout = collect_steps(
                    &mut self.envs,
                    student,
                    teacher,
                    &mut self.rng,
                    self.envs_running,
                    rc.rollout_steps(),
                    env_seed,
                    &self.stop,
                )?;
                self.envs_running = true;
                Ok(rollout.map(|r| (r, None)))
            }
        }
    }

    /// Whether iteration `state.iteration` (just logged) is followed by an evaluation.
    fn evaluation_due(&self, logs: &RunLogs) -> bool {
        let rc = &self.config.run;
        let s = &self.state;
        let last_one = rc.budget.exhausted(&spent(s)).is_some();
        let train_s = s.cum_sample_s + s.cum_update_s;
        let last_eval_s = logs.evals.last().map_or(0.0, |e| e.cum_train_s);
        let by_time = rc
            .eval_every_train_s
            .is_some_and(|t| (train_s / t).floor() > (last_eval_s / t).floor());
        let last_eval_steps = logs.evals.last().map_or(0, |e| e.cum_steps);
        let by_steps = rc
            .eval_every_env_steps
            .is_some_and(|n| s.cum_steps / n as u64 > last_eval_steps / n as u64);
        s.iteration.is_multiple_of(rc.eval_every as u64) || last_one || by_time || by_steps
    }

    /// One evaluation on the target task, logged, with the best checkpoints updated; `None`
    /// when the stop flag was raised.
    fn evaluate(&mut self, logs: &mut RunLogs, student: &mut dyn Student) -> Result<Option<()>> {
        let config = self.config;
        let rc = &config.run;
        let target = self.curriculum.target();
        let t0 = Instant::now();
        let plan = self.eval_plan(target, periodic_eval_seed(rc.seed, self.state.iteration));
        let Some(ev) = evaluate(student, self.make_envs, &plan, &self.stop)? else {
            return Ok(None);
        };
        let s = &mut self.state;
        let row = EvalRow {
            iteration: s.iteration,
            cum_train_s: s.cum_sample_s + s.cum_update_s,
            cum_sample_s: s.cum_sample_s,
            cum_steps: s.cum_steps,
            episodes: ev.episodes,
            mean_return: ev.mean_return,
            std_return: ev.std_return,
            mean_frac_tmax: ev.mean_frac_tmax,
            success_rate: ev.success_rate,
            mean_length: ev.mean_length,
            eval_s: self
                .clock
                .fixed_step_s(target)
                .map_or(t0.elapsed().as_secs_f64(), |c| c * ev.steps as f64),
        };
        s.last_eval = Some(s.iteration);
        let better_return = s.best_return.is_none_or(|(b, _)| row.mean_return > b);
        let better_frac = s.best_frac_tmax.is_none_or(|(b, _)| row.mean_frac_tmax < b);
        if better_return {
            s.best_return = Some((row.mean_return, row.iteration));
        }
        if better_frac {
            s.best_frac_tmax = Some((row.mean_frac_tmax, row.iteration));
        }
        logs.write_eval(row)?;
        if better_return {
            logs.checkpoint("best_return", &self.state, student)?;
        }
        if better_frac {
            logs.checkpoint("best_frac_tmax", &self.state, student)?;
        }
        Ok(Some(()))
    }

    /// A periodic evaluation of `task`: `run.eval_episodes` fresh episodes of stream `seed`.
    fn eval_plan(&self, task: TaskId, seed: u64) -> EvalPlan {
        let rc = &self.config.run;
        EvalPlan {
            task,
            episodes: rc.eval_episodes as usize,
            num_envs: rc.num_envs as usize,
            threads: rc.threads as usize,
            seed,
            blank_camera: None,
        }
    }

    /// The gate evaluation beside a periodic one, for a teacher that decides by one task's
    /// success (`gated`): that task on `run.eval_episodes` fresh episodes of its own stream,
    /// into `gate.csv` and the teacher. Nothing for other teachers; `None` when interrupted.
    fn evaluate_gate(
        &mut self,
        logs: &mut RunLogs,
        teacher: &mut dyn Teacher,
        student: &mut dyn Student,
    ) -> Result<Option<()>> {
        let Some(task) = teacher.gate_task() else {
            return Ok(Some(()));
        };
        let seed = gate_eval_seed(self.config.run.seed, self.state.iteration);
        let plan = self.eval_plan(task, seed);
        let Some(ev) = evaluate(student, self.make_envs, &plan, &self.stop)? else {
            return Ok(None);
        };
        let row = GateRow {
            iteration: self.state.iteration,
            task: task.0,
            cum_steps: self.state.cum_steps,
            episodes: ev.episodes,
            success_rate: ev.success_rate,
            mean_return: ev.mean_return,
        };
        logs.write_gate(&row)?;
        teacher.observe_gate(&GateObservation {
            task,
            success: row.success_rate,
            decisions: row.cum_steps,
        });
        Ok(Some(()))
    }

    /// Rewrites `last`: the runner state, the teacher RNG's position, the episodes in progress.
    fn checkpoint(&mut self, logs: &mut RunLogs, student: &dyn Student) -> Result<()> {
        self.state.rng_word_pos = self.rng.get_word_pos().to_string();
        if self.envs_running {
            self.state.envs = self.envs.save_episodes()?;
        }
        logs.checkpoint("last", &self.state, student)
    }

    /// Difficulty and fidelity names of `task`, or `mixed` for an iteration without one task.
    fn level_names(&self, task: Option<TaskId>) -> Result<(String, String)> {
        let Some(task) = task else {
            return Ok(("mixed".into(), "mixed".into()));
        };
        let t = self
            .curriculum
            .task(task)
            .with_context(|| format!("teacher sampled task {task} outside the curriculum"))?;
        Ok((
            self.curriculum.difficulties()[t.difficulty].clone(),
            self.curriculum.fidelities()[t.fidelity].clone(),
        ))
    }

    fn label(&self, task: Option<TaskId>) -> String {
        match task {
            Some(t) => self.curriculum.label(t).unwrap_or_else(|| t.to_string()),
            None => "mixed".into(),
        }
    }
}

/// What one iteration's sampling and update cost on the run's clock, seconds.
#[derive(Clone, Copy)]
struct IterationCost {
    sample_s: f64,
    update_s: f64,
}

/// The budget spent by the iterations `state` describes.
fn spent(state: &RunnerState) -> Spent {
    Spent {
        iterations: state.iteration,
        env_steps: state.cum_steps,
        train_seconds: state.cum_sample_s + state.cum_update_s,
    }
}

/// The teacher's outcome of `task` from its finished `episodes`, with their count.
fn outcome_of(
    task: TaskId,
    iteration: u64,
    episodes: &[ficl_core::vec_env::EpisodeStats],
    cost: f64,
) -> (Outcome, u64) {
    let outcome = Outcome {
        task,
        iteration,
        mean_return: EvalStats::of(episodes).mean_return,
        cost,
    };
    (outcome, episodes.len() as u64)
}

/// Episode schedule: one outcome per task with finished episodes, in task-id order, each with
/// the mean return of those episodes and the task's own cost per step (plus `update_share`).
fn per_task_outcomes(
    iteration: u64,
    rollout: &Collected,
    clock: &Clock,
    update_share: f64,
) -> Vec<(Outcome, u64)> {
    let costs = rollout.task_costs(clock);
    (0..rollout.task_steps.len())
        .filter_map(|a| {
            let episodes: Vec<_> = rollout
                .episodes
                .iter()
                .filter(|e| e.task.0 == a)
                .copied()
                .collect();
            if episodes.is_empty() {
                return None;
            }
            let cost = costs[a]? + update_share;
            Some(outcome_of(TaskId(a), iteration, &episodes, cost))
        })
        .collect()
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.4}"))
}

/// Progress bar over the run's primary budget (iterations, else steps, else seconds).
fn progress_bar(config: &ExperimentConfig, options: &RunOptions, dir: &Path) -> ProgressBar {
    let (len, _, unit) = config.run.budget.progress(&Spent::default());
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if !config.run.progress {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    let name = dir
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
    use crate::run::checkpoint;
    use crate::test_support::{config, setup, LineEnv, NudgeStudent};
    use ficl_core::teacher::TeacherConfig;
    use ficl_run_dir::layout::RunDir;
    use ficl_run_dir::metrics::{read_evals, read_iterations, read_teacher};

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
        assert_eq!(s.best_return, ficl_run_dir::summary::best_return(&evals));
        assert_eq!(s.totals.iterations, 5);
        let (state, _) = checkpoint::read(&rd.checkpoint("last")).unwrap();
        assert_eq!(state.iteration, 5);
        assert!(!out.interrupted);
        let cfg = crate::config::load::load_resolved(&rd.config(), &[]).unwrap();
        assert_eq!(
            cfg.run.budget,
            iterations(5),
            "config.toml is the resolved config"
        );
    }

    #[test]
    fn seed_streams_are_fresh_per_evaluation_and_held_out_is_disjoint() {
        for seed in [0u64, 1, 7, u64::MAX] {
            let periodic: Vec<u64> = (0..2000).map(|i| periodic_eval_seed(seed, i)).collect();
            let training: Vec<u64> = (0..2000).map(|i| train_env_seed(seed, i)).collect();
            let mut all: Vec<u64> = periodic.iter().chain(&training).copied().collect();
            all.push(heldout_seed(seed));
            all.push(eval_seed(seed));
            all.push(teacher_seed(seed));
            let n = all.len();
            all.sort_unstable();
            all.dedup();
            assert_eq!(all.len(), n, "seed {seed}: two streams share a seed");
            // Reproducible from the run seed alone.
            assert_eq!(periodic_eval_seed(seed, 5), periodic[5]);
        }
        assert_ne!(heldout_seed(1), heldout_seed(2));
    }

    /// The episodes themselves: the held-out evaluation's (8 environments × 16 rounds) never
    /// appear among a run's first 500 training iterations' or periodic evaluations' first
    /// episodes of each environment stream (a goal drawn from a different stream coincides with
    /// probability ~0).
    #[test]
    fn held_out_episodes_are_none_of_the_training_or_periodic_ones() {
        use rand::Rng;
        let draw = |stream_seed: u64, env: u64, episodes: usize| -> Vec<u32> {
            let mut rng = ChaCha8Rng::seed_from_u64(stream_seed);
            rng.set_stream(env);
            (0..episodes).map(|_| rng.random::<u32>()).collect()
        };
        let seed = 3;
        let mut seen = std::collections::HashSet::new();
        for i in 0..500 {
            for env in 0..8 {
                seen.extend(draw(train_env_seed(seed, i), env, 4));
                seen.extend(draw(periodic_eval_seed(seed, i), env, 4));
            }
        }
        for env in 0..8 {
            for x in draw(heldout_seed(seed), env, 16) {
                assert!(
                    !seen.contains(&x),
                    "held-out draw {x} also drawn in training"
                );
            }
        }
    }

    /// `student` on the episodes of the periodic evaluation after `iteration` of a run of `cfg`.
    fn periodic_eval_of(
        student: &mut NudgeStudent,
        cfg: &ExperimentConfig,
        iteration: u64,
    ) -> crate::run::rollout::EvalStats {
        let curriculum = Curriculum::from_config(&cfg.curriculum).unwrap();
        let tasks: Vec<ficl_core::Task> = curriculum.tasks().collect();
        let make = move |n: usize| -> Result<Vec<LineEnv>> {
            Ok((0..n).map(|_| LineEnv::new(tasks.clone())).collect())
        };
        let plan = EvalPlan {
            task: curriculum.target(),
            episodes: cfg.run.eval_episodes as usize,
            num_envs: cfg.run.num_envs as usize,
            threads: 1,
            seed: periodic_eval_seed(cfg.run.seed, iteration),
            blank_camera: None,
        };
        evaluate(student, &make, &plan, &AtomicBool::new(false))
            .unwrap()
            .unwrap()
    }

    /// The runner evaluates each time on the episodes of (run seed, iteration): a policy that
    /// never changes gets different episodes (here: different mean lengths) at each evaluation,
    /// exactly those of `periodic_eval_seed`.
    #[test]
    fn every_periodic_evaluation_draws_its_own_episodes() {
        let dir = tempfile::tempdir().unwrap();
        let mut frozen = NudgeStudent::new(1);
        frozen.frozen = true;
        let cfg = config(iterations(6), true);
        let out = run(
            setup(cfg.clone(), frozen),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let evals = read_evals(&RunDir::open(&out.dir).unwrap().eval()).unwrap();
        assert!(evals.len() >= 3);
        for e in &evals {
            let s = periodic_eval_of(&mut NudgeStudent::new(1), &cfg, e.iteration);
            assert_eq!(s.mean_length, e.mean_length, "iteration {}", e.iteration);
        }
        let mut lengths: Vec<f64> = evals.iter().map(|e| e.mean_length).collect();
        lengths.dedup();
        assert!(
            lengths.len() > 1,
            "every evaluation replayed the same episodes"
        );
    }

    /// `run.init_checkpoint`: the run's first evaluation (before any update) plays the saved
    /// student, not a fresh one: the same as evaluating a student loaded from that checkpoint
    /// on the episodes of iteration 0, and unlike a fresh run's.
    #[test]
    fn a_run_starts_from_its_init_checkpoint() {
        let first = tempfile::tempdir().unwrap();
        let trained = run(
            setup(config(iterations(6), true), NudgeStudent::new(1)),
            Start::Fresh(first.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let ckpt = trained.dir.join("checkpoints/last.ckpt");
        let mut cfg = config(iterations(2), true);
        cfg.run.init_checkpoint = Some(ckpt.display().to_string());
        let second = tempfile::tempdir().unwrap();
        let warm = run(
            setup(cfg.clone(), NudgeStudent::new(1)),
            Start::Fresh(second.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let warm_first = &read_evals(&RunDir::open(&warm.dir).unwrap().eval()).unwrap()[0];
        let fresh_first = &read_evals(&RunDir::open(&trained.dir).unwrap().eval()).unwrap()[0];
        assert_eq!((warm_first.iteration, fresh_first.iteration), (0, 0));

        let mut loaded = NudgeStudent::new(1);
        let (_, bytes) = crate::run::checkpoint::read(&ckpt).unwrap();
        loaded.load_bytes(&bytes).unwrap();
        let want = periodic_eval_of(&mut loaded, &cfg, 0);
        assert_eq!(warm_first.mean_return, want.mean_return);
        assert_ne!(
            warm_first.mean_return, fresh_first.mean_return,
            "the warm-started run played a fresh student"
        );
        let resolved = std::fs::read_to_string(warm.dir.join("config.toml")).unwrap();
        assert!(resolved.contains("init_checkpoint"), "{resolved}");
    }

    #[test]
    fn a_missing_init_checkpoint_names_the_field_and_makes_no_run_directory() {
        let mut cfg = config(iterations(2), true);
        cfg.run.init_checkpoint = Some("no/such/last.ckpt".into());
        let dir = tempfile::tempdir().unwrap();
        let err = run(
            setup(cfg, NudgeStudent::new(1)),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap_err();
        let msg = format!("{err:#}");
        assert!(
            msg.contains("run.init_checkpoint") && msg.contains("no/such/last.ckpt"),
            "{msg}"
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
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

    fn episode_config(budget: Budget) -> ExperimentConfig {
        let mut cfg = config(budget, true);
        crate::test_support::on_episode_schedule(&mut cfg, 12);
        cfg.run.num_envs = 3;
        // Warm enough that the window teacher keeps sampling every task of this toy.
        cfg.teacher.temperature = 50.0;
        cfg
    }

    #[test]
    fn episode_schedule_mixes_tasks_and_every_episode_reaches_the_teacher_once() {
        let dir = tempfile::tempdir().unwrap();
        let out = run(
            setup(episode_config(iterations(10)), NudgeStudent::new(1)),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let its = read_iterations(&out.dir.join("iterations.csv")).unwrap();
        let obs = read_teacher(&out.dir.join("teacher.csv")).unwrap();
        assert_eq!(its.len(), 10);
        for it in &its {
            assert_eq!(it.steps, 3 * 12, "a fixed number of steps per iteration");
            assert_eq!((it.task, it.fidelity.as_str()), (None, "mixed"));
            let mine: Vec<_> = obs.iter().filter(|o| o.iteration == it.iteration).collect();
            assert_eq!(
                mine.iter().map(|o| o.episodes).sum::<u64>(),
                it.episodes,
                "iteration {}: every finished episode is observed once",
                it.iteration
            );
            let tasks: Vec<usize> = mine.iter().map(|o| o.task).collect();
            assert!(
                tasks.windows(2).all(|w| w[0] < w[1]),
                "one row per task: {tasks:?}"
            );
            for o in &mine {
                assert_eq!(o.cum_steps, it.cum_steps);
                let c = if o.fidelity == "LF1" { 0.001 } else { 0.005 };
                assert_eq!(o.cost_per_step, c, "each task its own cost");
            }
            if let Some(last) = mine.last() {
                assert_eq!(
                    last.p, it.p,
                    "iterations.csv has p after the last observation"
                );
            }
        }
        let mixed = its
            .iter()
            .filter(|it| obs.iter().filter(|o| o.iteration == it.iteration).count() >= 2)
            .count();
        assert!(mixed >= 5, "several tasks per iteration in {mixed} of 10");
        let seen: std::collections::BTreeSet<usize> = obs.iter().map(|o| o.task).collect();
        assert_eq!(seen.len(), 4, "every task observed");
        // Sampling seconds are each step's own task's cost.
        let total: f64 = its.iter().map(|r| r.sample_s).sum();
        assert!(total > 0.001 * 360.0 && total < 0.005 * 360.0, "{total}");
    }

    #[test]
    fn episode_schedule_resumes_exactly_after_ctrl_c() {
        let whole = tempfile::tempdir().unwrap();
        let full = run(
            setup(episode_config(iterations(9)), NudgeStudent::new(1)),
            Start::Fresh(whole.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let parts = tempfile::tempdir().unwrap();
        let opts = RunOptions::default();
        let mut student = NudgeStudent::new(1);
        student.stop_after = Some((3, opts.stop.clone()));
        let first = run(
            setup(episode_config(iterations(9)), student),
            Start::Fresh(parts.path().into()),
            opts,
        )
        .unwrap();
        assert!(first.interrupted);
        let (state, _) = checkpoint::read(&first.dir.join("checkpoints/last.ckpt")).unwrap();
        assert_eq!(state.iteration, 3);
        assert_eq!(
            state.envs.len(),
            3,
            "the episodes in progress are checkpointed"
        );
        assert!(state.envs.iter().any(|e| e.length > 0));
        // The same student seed: its checkpoint holds its RNG's position, not its seed.
        let resumed = run(
            setup(episode_config(iterations(9)), NudgeStudent::new(1)),
            Start::Resume(first.dir.clone()),
            RunOptions::default(),
        )
        .unwrap();
        for f in ["teacher.csv", "iterations.csv", "eval.csv"] {
            let a = std::fs::read_to_string(full.dir.join(f)).unwrap();
            let b = std::fs::read_to_string(resumed.dir.join(f)).unwrap();
            assert_eq!(a, b, "{f}");
        }
    }

    /// A gated chain near/LF1 → far/LF1 → far/HF on the toy, each stage ending after one
    /// evaluation at success ≥ 0.5 or 40 decisions in it.
    fn gated_config() -> ExperimentConfig {
        let mut cfg = config(iterations(12), true);
        cfg.teacher = TeacherConfig {
            kind: ficl_core::teacher::TeacherKind::Gated,
            cost_aware: false,
            stages: vec![0, 1, 3],
            gate_success: Some(0.5),
            gate_window: Some(1),
            stage_cap: Some(40),
            ..TeacherConfig::default()
        };
        cfg
    }

    #[test]
    fn a_gated_teacher_trains_its_chain_in_order_logs_its_gate_and_resumes_exactly() {
        let whole = tempfile::tempdir().unwrap();
        let full = run(
            setup(gated_config(), NudgeStudent::new(1)),
            Start::Fresh(whole.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        let gates = ficl_run_dir::metrics::read_gates(&full.dir.join("gate.csv")).unwrap();
        // One gate row per periodic evaluation (the one before training included).
        let evals = read_evals(&full.dir.join("eval.csv")).unwrap();
        assert_eq!(gates.len(), evals.len());
        let its = read_iterations(&full.dir.join("iterations.csv")).unwrap();
        let trained: Vec<usize> = its.iter().map(|r| r.task.unwrap()).collect();
        // The tasks trained follow the chain: never back, each stage before the next.
        assert!(
            trained
                .windows(2)
                .all(|w| [0, 1, 3].iter().position(|&t| t == w[0])
                    <= [0, 1, 3].iter().position(|&t| t == w[1])),
            "{trained:?}"
        );
        assert_eq!(trained.first(), Some(&0));
        assert_eq!(trained.last(), Some(&3), "{trained:?}");
        // Each gate row evaluates the stage being trained; the next iteration trains it again
        // or, when the row ended it, the next stage.
        let stage = |t: usize| [0, 1, 3].iter().position(|&s| s == t).unwrap();
        for g in &gates {
            if let Some(next) = its.iter().find(|r| r.iteration == g.iteration + 1) {
                let step = stage(next.task.unwrap()) - stage(g.task);
                assert!(step <= 1, "{g:?} then {:?}", next.task);
            }
        }
        assert!(
            gates.iter().any(|g| g.task == 1),
            "the middle stage is evaluated"
        );
        let parts = tempfile::tempdir().unwrap();
        let opts = RunOptions::default();
        let mut student = NudgeStudent::new(1);
        // Stopped after iteration 3, where no evaluation is due (every 2 iterations).
        student.stop_after = Some((3, opts.stop.clone()));
        let first = run(
            setup(gated_config(), student),
            Start::Fresh(parts.path().into()),
            opts,
        )
        .unwrap();
        assert!(first.interrupted);
        let resumed = run(
            setup(gated_config(), NudgeStudent::new(1)),
            Start::Resume(first.dir.clone()),
            RunOptions::default(),
        )
        .unwrap();
        for f in ["teacher.csv", "iterations.csv", "eval.csv", "gate.csv"] {
            let a = std::fs::read_to_string(full.dir.join(f)).unwrap();
            let b = std::fs::read_to_string(resumed.dir.join(f)).unwrap();
            assert_eq!(a, b, "{f}");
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
    fn a_success_goal_stops_the_run_after_the_first_evaluation_that_reaches_it() {
        let dir = tempfile::tempdir().unwrap();
        let budget = Budget {
            eval_success: Some(0.5),
            ..iterations(40)
        };
        let out = run(
            setup(config(budget, true), NudgeStudent::new(1)),
            Start::Fresh(dir.path().into()),
            RunOptions::default(),
        )
        .unwrap();
        assert_eq!(out.summary.stop_reason, "budget: eval_success");
        let evals = read_evals(&out.dir.join("eval.csv")).unwrap();
        let (last, before) = evals.split_last().unwrap();
        assert!(last.success_rate >= 0.5, "{}", last.success_rate);
        assert!(before.iter().all(|e| e.success_rate < 0.5), "{before:?}");
        let its = read_iterations(&out.dir.join("iterations.csv")).unwrap();
        let n = its.len() as u64;
        assert!(n < 40, "stopped early: {n} iterations");
        assert_eq!(
            last.iteration, n,
            "stopped at the evaluation that reached it"
        );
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
}
