//! The run directory's bookkeeping for the outer loop: its CSV files, the rows kept for the
//! summary, checkpoints, and what a resumed run restores.
//!
//! A fresh run gets a new directory with the resolved `config.toml` (written before training
//! starts) and empty `iterations.csv`, `teacher.csv`, `eval.csv`. A resumed run reopens them from
//! the `last` checkpoint: rows past the checkpoint's iteration (written by an iteration the
//! checkpoint does not describe) are dropped, and the teacher's observations are read back from
//! `teacher.csv` so the teacher can replay them. Every row goes to the OS as it is written, the
//! rows are fsynced before every checkpoint, and checkpoints are written atomically and durably
//! (the ordering invariant is in `metrics`), so a killed run — or a lost host — loses at most the
//! iteration in progress, and a checkpoint is never ahead of its rows.
//!
//! The same rows also go to TensorBoard event files in the run directory, on the env-step
//! axis, with CleanRL's names: `charts/episodic_return`, `charts/episodic_length`,
//! `charts/SPS`, `charts/learning_rate`, `losses/{value_loss, policy_loss, entropy,
//! old_approx_kl, approx_kl, clipfrac, explained_variance}`; the agent's other metrics as
//! `losses/grad_norm`, `charts/epochs` and `charts/reward_std`; plus `eval/{mean_return, mean_frac_tmax, success_rate}` and
//! `teacher/p_<task>`, `teacher/q_<task>` (task as `difficulty_fidelity`). A resumed run opens a
//! new event file; TensorBoard reads them all.

use std::path::Path;

use anyhow::{bail, Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::teacher::{GateObservation, Outcome};
use ficl_core::TaskId;
use ficl_run_dir::layout::{write_atomic, RunDir, GATE_FILE, TASK_STEPS_FILE};
use ficl_run_dir::lock::RunLock;
use ficl_run_dir::metrics::{
    eval_columns, gate_columns, iteration_columns, read_evals, read_gates, read_iterations,
    read_teacher, task_steps_columns, teacher_columns, CsvSink, EvalRow, GateRow, IterationRow,
    TaskStepsRow, TeacherRow,
};
use ficl_run_dir::summary::Summary;
use ficl_tensorboard::EventWriter;

use crate::config::ExperimentConfig;
use crate::run::checkpoint::{self, RunnerState};
use crate::run::student::Student;

/// The open files of a run directory and the rows written so far.
pub struct RunLogs {
    dir: RunDir,
    /// This process's claim on the directory (one writer), released when the logs are dropped.
    _lock: RunLock,
    iteration_sink: CsvSink,
    teacher_sink: CsvSink,
    eval_sink: CsvSink,
    /// `gate.csv`, opened at the first row of a run whose teacher asks for gate evaluations.
    gate_sink: Option<CsvSink>,
    /// `task_steps.csv` (absent from run directories written before it existed).
    task_steps_sink: Option<CsvSink>,
    tensorboard: EventWriter,
    /// `difficulty_fidelity` of each task id, for the teacher's TensorBoard tags.
    task_tags: Vec<String>,
    pub iterations: Vec<IterationRow>,
    pub evals: Vec<EvalRow>,
}

/// What a resumed run continues from.
pub struct Resumed {
    pub state: RunnerState,
    /// The student's checkpoint bytes.
    pub student: Vec<u8>,
    /// Every outcome the teacher observed, in order.
    pub teacher_outcomes: Vec<Outcome>,
    /// Every gate evaluation the teacher observed (`gate.csv`), in order.
    pub gate_observations: Vec<GateObservation>,
}

impl RunLogs {
    /// A new run directory under `out` for `config`, with empty logs.
    pub fn create(
        out: &Path,
        config: &ExperimentConfig,
        config_name: &str,
        curriculum: &Curriculum,
    ) -> Result<RunLogs> {
        let n_tasks = curriculum.len();
        let rc = &config.run;
        let dir = RunDir::create(out, &rc.method, config_name, rc.seed)?;
        let lock = RunLock::acquire(dir.root(), false)?;
        let text = config.resolved_toml()?;
        write_atomic(&dir.config(), text.as_bytes())?;
        Ok(RunLogs {
            iteration_sink: CsvSink::create(&dir.iterations(), &iteration_columns(n_tasks))?,
            teacher_sink: CsvSink::create(&dir.teacher(), &teacher_columns(n_tasks))?,
            eval_sink: CsvSink::create(&dir.eval(), &eval_columns())?,
            gate_sink: None,
            task_steps_sink: Some(CsvSink::create(
                &dir.root().join(TASK_STEPS_FILE),
                &task_steps_columns(n_tasks),
            )?),
            tensorboard: open_tensorboard(&dir)?,
            task_tags: task_tags(curriculum),
            dir,
            _lock: lock,
            iterations: Vec::new(),
            evals: Vec::new(),
        })
    }

    /// Reopens the run in `path` at its `last` checkpoint, once this process holds its lock
    /// (refused while another process writes it; `break_lock` takes it over regardless).
    pub fn resume(
        path: &Path,
        curriculum: &Curriculum,
        break_lock: bool,
    ) -> Result<(RunLogs, Resumed)> {
        let n_tasks = curriculum.len();
        let dir = RunDir::open(path)?;
        let lock = RunLock::acquire(dir.root(), break_lock)?;
        let last = dir.checkpoint("last");
        if !last.is_file() {
            bail!(
                "{} has no checkpoints/last.ckpt (the run stopped before its first iteration ended); start it again instead",
                path.display()
            );
        }
        let (state, student) = checkpoint::read(&last)?;
        let kept = state.iteration;
        // What the interrupted leg left past the checkpoint: temp files of writes it did not
        // finish (this process holds the lock, so no one else is writing them), and events
        // after the checkpoint's step, which this leg logs again.
        ficl_run_dir::durable::remove_temp_files(dir.root())?;
        ficl_run_dir::durable::remove_temp_files(
            &dir.root().join(ficl_run_dir::layout::CHECKPOINT_DIR),
        )?;
        trim_event_files(&dir, state.cum_steps)?;
        if !dir.teacher().is_file() {
            rebuild_teacher_log(&dir, n_tasks)?;
        }
        let iteration_sink = CsvSink::resume(&dir.iterations(), &iteration_columns(n_tasks), kept)?;
        let teacher_sink = CsvSink::resume(&dir.teacher(), &teacher_columns(n_tasks), kept)?;
        let eval_sink = CsvSink::resume(&dir.eval(), &eval_columns(), kept)?;
        let steps_path = dir.root().join(TASK_STEPS_FILE);
        let task_steps_sink = steps_path
            .is_file()
            .then(|| CsvSink::resume(&steps_path, &task_steps_columns(n_tasks), kept))
            .transpose()?;
        let gate_path = dir.root().join(GATE_FILE);
        let gate_sink = gate_path
            .is_file()
            .then(|| CsvSink::resume(&gate_path, &gate_columns(), kept))
            .transpose()?;
        let gate_observations = if gate_sink.is_some() {
            read_gates(&gate_path)?
                .iter()
                .map(|r| GateObservation {
                    task: TaskId(r.task),
                    success: r.success_rate,
                    decisions: r.cum_steps,
                })
                .collect()
        } else {
            Vec::new()
        };
        let iterations = read_iterations(&dir.iterations())?;
        if iterations.len() as u64 != kept {
            bail!(
                "{} has {} iteration rows up to the checkpoint's iteration {kept}; cannot resume consistently",
                dir.iterations().display(),
                iterations.len(),
            );
        }
        let teacher_outcomes = read_teacher(&dir.teacher())?
            .iter()
            .map(|r| Outcome {
                task: TaskId(r.task),
                iteration: r.iteration,
                mean_return: r.mean_return,
                cost: r.cost_per_step,
            })
            .collect();
        let logs = RunLogs {
            iteration_sink,
            teacher_sink,
            eval_sink,
            gate_sink,
            task_steps_sink,
            tensorboard: open_tensorboard(&dir)?,
            task_tags: task_tags(curriculum),
            evals: read_evals(&dir.eval())?,
            iterations,
            dir,
            _lock: lock,
        };
        let resumed = Resumed {
            state,
            student,
            teacher_outcomes,
            gate_observations,
        };
        Ok((logs, resumed))
    }

    pub fn root(&self) -> &Path {
        self.dir.root()
    }

    pub fn write_iteration(&mut self, row: IterationRow) -> Result<()> {
        self.iteration_sink.write_iteration(&row)?;
        let u = &row.update;
        let mut scalars = vec![
            ("charts/SPS", row.steps_per_s),
            ("charts/learning_rate", u.learning_rate),
            ("losses/value_loss", u.value_loss),
            ("losses/policy_loss", u.policy_loss),
            ("losses/entropy", u.entropy),
            ("losses/old_approx_kl", u.old_approx_kl),
            ("losses/approx_kl", u.approx_kl),
            ("losses/clipfrac", u.clipfrac),
            ("losses/explained_variance", u.explained_variance),
            ("losses/grad_norm", u.grad_norm),
            ("charts/epochs", u.epochs),
            ("charts/reward_std", u.reward_std),
        ];
        if row.episodes > 0 {
            scalars.push(("charts/episodic_return", row.mean_return));
            scalars.push(("charts/episodic_length", row.mean_length));
        }
        let teacher: Vec<(String, f64)> = self
            .task_tags
            .iter()
            .zip(row.p.iter().zip(&row.q))
            .flat_map(|(task, (&p, &q))| {
                [
                    (format!("teacher/p_{task}"), p),
                    (format!("teacher/q_{task}"), q),
                ]
            })
            .collect();
        let mut all: Vec<(&str, f32)> = scalars.iter().map(|&(t, v)| (t, v as f32)).collect();
        all.extend(teacher.iter().map(|(t, v)| (t.as_str(), *v as f32)));
        self.tensorboard
            .add_scalars(row.cum_steps as i64, &all)
            .and_then(|()| self.tensorboard.flush())
            .context("while writing the TensorBoard event file")?;
        self.iterations.push(row);
        Ok(())
    }

    pub fn write_teacher(&mut self, row: &TeacherRow) -> Result<()> {
        self.teacher_sink.write_teacher(row)
    }

    /// Appends an iteration's decisions per task to `task_steps.csv` (where the run has it).
    pub fn write_task_steps(&mut self, row: &TaskStepsRow) -> Result<()> {
        match &mut self.task_steps_sink {
            Some(sink) => sink.write_task_steps(row),
            None => Ok(()),
        }
    }

    /// Appends a gate evaluation to `gate.csv` (created with the run's first).
    pub fn write_gate(&mut self, row: &GateRow) -> Result<()> {
        if self.gate_sink.is_none() {
            let path = self.dir.root().join(GATE_FILE);
            self.gate_sink = Some(CsvSink::create(&path, &gate_columns())?);
        }
        match &mut self.gate_sink {
            Some(sink) => sink.write_gate(row),
            None => unreachable!("created above"),
        }
    }

    pub fn write_eval(&mut self, row: EvalRow) -> Result<()> {
        self.eval_sink.write_eval(&row)?;
        let scalars = [
            ("eval/mean_return", row.mean_return as f32),
            ("eval/mean_frac_tmax", row.mean_frac_tmax as f32),
            ("eval/success_rate", row.success_rate as f32),
        ];
        self.tensorboard
            .add_scalars(row.cum_steps as i64, &scalars)
            .and_then(|()| self.tensorboard.flush())
            .context("while writing the TensorBoard event file")?;
        self.evals.push(row);
        Ok(())
    }

    /// Makes every row and event written so far durable (fsync).
    pub fn sync(&mut self) -> Result<()> {
        ficl_run_dir::durable::before_sync(self.dir.root())?;
        self.iteration_sink.sync()?;
        self.teacher_sink.sync()?;
        self.eval_sink.sync()?;
        if let Some(sink) = &mut self.gate_sink {
            sink.sync()?;
        }
        if let Some(sink) = &mut self.task_steps_sink {
            sink.sync()?;
        }
        let path = self.tensorboard.path().to_path_buf();
        self.tensorboard
            .sync()
            .and_then(|()| std::fs::metadata(&path))
            .map(|m| ficl_run_dir::write_hooks::synced(&path, m.len()))
            .map_err(|e| ficl_run_dir::durable::io_error(e, "while syncing", &path))
    }

    /// Writes checkpoint `name` (`last`, `best_return`, `best_frac_tmax`) atomically, after
    /// syncing the rows it describes (the ordering invariant of `metrics`).
    pub fn checkpoint(
        &mut self,
        name: &str,
        state: &RunnerState,
        student: &dyn Student,
    ) -> Result<()> {
        self.sync()?;
        let bytes = student.to_bytes()?;
        write_atomic(
            &self.dir.checkpoint(name),
            &checkpoint::encode(state, &bytes),
        )
    }

    pub fn write_summary(&self, summary: &Summary) -> Result<()> {
        write_atomic(&self.dir.summary(), summary.to_json().as_bytes())
    }
}

/// The settings changed when a run was resumed (`ficl train --resume … --set k=v`): one row per
/// change, `from_iteration,utc,set`, appended durably to the run directory's `settings.csv`, so
/// the run says which of its iterations ran with what. `from_iteration` is the first iteration
/// after the `last` checkpoint.
pub fn record_settings(path: &Path, sets: &[String]) -> Result<()> {
    if sets.is_empty() {
        return Ok(());
    }
    let dir = RunDir::open(path)?;
    let (state, _) = checkpoint::read(&dir.checkpoint("last"))?;
    let file = dir.root().join(SETTINGS_FILE);
    let mut encoder = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    let new = !file.is_file();
    if new {
        encoder.write_record(["from_iteration", "utc", "set"])?;
    }
    let utc = ficl_run_dir::layout::utc_timestamp(std::time::SystemTime::now());
    for set in sets {
        encoder.write_record([&(state.iteration + 1).to_string(), &utc, set])?;
    }
    let bytes = encoder
        .into_inner()
        .context("while encoding settings.csv")?;
    let mut out = if new {
        ficl_run_dir::durable::AppendFile::create(&file, &[])?
    } else {
        ficl_run_dir::durable::AppendFile::open(&file)?
    };
    out.append(&bytes)?;
    out.sync()
}

/// `settings.csv`: the settings changed on resume (see [`record_settings`]).
pub const SETTINGS_FILE: &str = "settings.csv";

/// Cuts every event file of `dir` back to the steps ≤ `max_step` (see
/// `ficl_tensorboard::writer::events_through`).
fn trim_event_files(dir: &RunDir, max_step: u64) -> Result<()> {
    let entries = std::fs::read_dir(dir.root())
        .with_context(|| format!("while listing {}", dir.root().display()))?;
    for entry in entries {
        let path = entry?.path();
        let is_events = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("events.out.tfevents."));
        if !is_events {
            continue;
        }
        let (kept, changed) = ficl_tensorboard::writer::events_through(&path, max_step as i64)
            .with_context(|| format!("while reading {}", path.display()))?;
        if changed {
            write_atomic(&path, &kept)?;
        }
    }
    Ok(())
}

fn open_tensorboard(dir: &RunDir) -> Result<EventWriter> {
    EventWriter::create(dir.root()).with_context(|| {
        format!(
            "while creating a TensorBoard event file in {}",
            dir.root().display()
        )
    })
}

/// `difficulty_fidelity` of every task id.
fn task_tags(curriculum: &Curriculum) -> Vec<String> {
    curriculum
        .tasks()
        .map(|t| {
            let d = &curriculum.difficulties()[t.difficulty];
            format!("{d}_{}", curriculum.fidelities()[t.fidelity])
        })
        .collect()
}

/// A run directory written before `teacher.csv` existed (iteration schedule only): its
/// teacher's observations are the iterations themselves.
fn rebuild_teacher_log(dir: &RunDir, n_tasks: usize) -> Result<()> {
    let mut sink = CsvSink::create(&dir.teacher(), &teacher_columns(n_tasks))?;
    for r in read_iterations(&dir.iterations())? {
        let Some(task) = r.task else {
            bail!(
                "{} has a mixed iteration but no teacher.csv",
                dir.root().display()
            );
        };
        sink.write_teacher(&TeacherRow {
            iteration: r.iteration,
            cum_steps: r.cum_steps,
            task,
            difficulty: r.difficulty,
            fidelity: r.fidelity,
            episodes: r.episodes,
            mean_return: r.mean_return,
            cost_per_step: r.cost_per_step,
            q: r.q,
            p: r.p,
        })?;
    }
    Ok(())
}
