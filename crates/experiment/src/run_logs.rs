//! The run directory's bookkeeping for the outer loop: its CSV files, the rows kept for the
//! summary, checkpoints, and what a resumed run restores.
//!
//! A fresh run gets a new directory with the resolved `config.toml` (written before training
//! starts) and empty `iterations.csv`, `teacher.csv`, `eval.csv`. A resumed run reopens them from
//! the `last` checkpoint: rows past the checkpoint's iteration (written by an iteration the
//! checkpoint does not describe) are dropped, and the teacher's observations are read back from
//! `teacher.csv` so the teacher can replay them. Every row is flushed as it is written, and
//! checkpoints are written atomically, so a killed run loses at most the iteration in progress.

use std::path::Path;

use anyhow::{bail, Context, Result};
use ficl_core::teacher::Outcome;
use ficl_core::TaskId;

use crate::checkpoint::{self, RunnerState};
use crate::config::ExperimentConfig;
use crate::metrics::{
    eval_columns, iteration_columns, read_evals, read_iterations, read_teacher, teacher_columns,
    CsvSink, EvalRow, IterationRow, TeacherRow,
};
use crate::run_dir::{write_atomic, RunDir};
use crate::student::Student;
use crate::summary::Summary;

/// The open files of a run directory and the rows written so far.
pub struct RunLogs {
    dir: RunDir,
    iteration_sink: CsvSink,
    teacher_sink: CsvSink,
    eval_sink: CsvSink,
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
}

impl RunLogs {
    /// A new run directory under `out` for `config`, with empty logs.
    pub fn create(
        out: &Path,
        config: &ExperimentConfig,
        config_name: &str,
        n_tasks: usize,
    ) -> Result<RunLogs> {
        let rc = &config.run;
        let dir = RunDir::create(out, &rc.method, config_name, rc.seed)?;
        let text = toml::to_string(config).context("while serialising the resolved config")?;
        write_atomic(&dir.config(), text.as_bytes())?;
        Ok(RunLogs {
            iteration_sink: CsvSink::create(&dir.iterations(), &iteration_columns(n_tasks))?,
            teacher_sink: CsvSink::create(&dir.teacher(), &teacher_columns(n_tasks))?,
            eval_sink: CsvSink::create(&dir.eval(), &eval_columns())?,
            dir,
            iterations: Vec::new(),
            evals: Vec::new(),
        })
    }

    /// Reopens the run in `path` at its `last` checkpoint.
    pub fn resume(path: &Path, n_tasks: usize) -> Result<(RunLogs, Resumed)> {
        let dir = RunDir::open(path)?;
        let last = dir.checkpoint("last");
        if !last.is_file() {
            bail!(
                "{} has no checkpoints/last.ckpt (the run stopped before its first iteration ended); start it again instead",
                path.display()
            );
        }
        let (state, student) = checkpoint::read(&last)?;
        let kept = state.iteration;
        if !dir.teacher().is_file() {
            rebuild_teacher_log(&dir, n_tasks)?;
        }
        let iteration_sink = CsvSink::resume(&dir.iterations(), &iteration_columns(n_tasks), kept)?;
        let teacher_sink = CsvSink::resume(&dir.teacher(), &teacher_columns(n_tasks), kept)?;
        let eval_sink = CsvSink::resume(&dir.eval(), &eval_columns(), kept)?;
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
            evals: read_evals(&dir.eval())?,
            iterations,
            dir,
        };
        let resumed = Resumed {
            state,
            student,
            teacher_outcomes,
        };
        Ok((logs, resumed))
    }

    pub fn root(&self) -> &Path {
        self.dir.root()
    }

    pub fn write_iteration(&mut self, row: IterationRow) -> Result<()> {
        self.iteration_sink.write_iteration(&row)?;
        self.iterations.push(row);
        Ok(())
    }

    pub fn write_teacher(&mut self, row: &TeacherRow) -> Result<()> {
        self.teacher_sink.write_teacher(row)
    }

    pub fn write_eval(&mut self, row: EvalRow) -> Result<()> {
        self.eval_sink.write_eval(&row)?;
        self.evals.push(row);
        Ok(())
    }

    /// Writes checkpoint `name` (`last`, `best_return`, `best_frac_tmax`) atomically.
    pub fn checkpoint(&self, name: &str, state: &RunnerState, student: &dyn Student) -> Result<()> {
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
