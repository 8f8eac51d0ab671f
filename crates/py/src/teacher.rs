//! `Teacher`: any ficl-core curriculum teacher, driven from Python.
//!
//! Built by ficl-core's `build_teacher` from the same `[curriculum]` and `[teacher]` tables as
//! `ficl teacher replay` and `ficl train`, so a teacher here and in a run agree number for number
//! on the same events. `observe` checks each outcome first and raises on a bad one (the Rust
//! teachers skip invalid outcomes silently, which would hide a caller's bug). The teacher's RNG
//! (for `sample`) is ChaCha8 seeded by the caller, so a seed fixes the task sequence.

use std::sync::Mutex;

use ficl_core::teacher::GateObservation;
use ficl_core::{build_teacher, Curriculum, CurriculumConfig, Outcome, TaskId, TeacherConfig};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use crate::config::{document, parse};

/// The tables a teacher is built from; both are required so that a misspelt table name is an
/// error (other top-level tables, as in a run's config.toml, are ignored).
#[derive(Deserialize)]
struct TeacherTables {
    curriculum: CurriculumConfig,
    teacher: TeacherConfig,
}

struct State {
    teacher: Box<dyn ficl_core::Teacher + Send>,
    rng: ChaCha8Rng,
}

/// A curriculum teacher over the tasks of a curriculum (ids are fidelity-major:
/// `id = fidelity · n_difficulties + difficulty`).
#[pyclass(frozen, module = "ficl._ficl")]
pub struct Teacher {
    state: Mutex<State>,
    curriculum: Curriculum,
    kind: &'static str,
}

impl Teacher {
    fn state(&self) -> PyResult<std::sync::MutexGuard<'_, State>> {
        self.state
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the teacher is in use by another thread"))
    }
}

#[pymethods]
impl Teacher {
    /// Builds a teacher from a config given as TOML text (`toml`) or as JSON text of a dict
    /// (`json`) with `curriculum` and `teacher` tables; `seed` seeds `sample`'s RNG.
    #[new]
    #[pyo3(signature = (*, toml=None, json=None, seed=0))]
    fn new(toml: Option<&str>, json: Option<&str>, seed: u64) -> PyResult<Self> {
        let doc = document(toml, json)?.ok_or_else(|| {
            PyValueError::new_err("a teacher needs a config with [curriculum] and [teacher] tables")
        })?;
        let tables: TeacherTables = parse(doc, "teacher config")?;
        let curriculum = Curriculum::from_config(&tables.curriculum)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let teacher = build_teacher(&tables.teacher, &curriculum)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            kind: teacher.name(),
            state: Mutex::new(State {
                teacher,
                rng: ChaCha8Rng::seed_from_u64(seed),
            }),
            curriculum,
        })
    }

    /// The teacher's kind as in the config (`window`, `online`, …).
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind
    }

    /// Number of tasks.
    #[getter]
    fn n_tasks(&self) -> usize {
        self.curriculum.len()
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

    /// Draws the task of the next iteration from `probabilities()`.
    fn sample(&self) -> PyResult<usize> {
        let mut s = self.state()?;
        let State { teacher, rng } = &mut *s;
        Ok(teacher.sample(rng).0)
    }

    /// Folds in one iteration's result: the task trained on, the outer-iteration index, the
    /// mean episodic return and the measured cost (seconds per environment step, > 0).
    fn observe(&self, task: usize, iteration: u64, mean_return: f64, cost: f64) -> PyResult<()> {
        let outcome = Outcome {
            task: TaskId(task),
            iteration,
            mean_return,
            cost,
        };
        outcome
            .validate(self.curriculum.len())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        self.state()?.teacher.observe(&outcome);
        Ok(())
    }

    /// The task whose periodic success the teacher decides by (a `gated` teacher's current
    /// stage), or None: evaluate it and pass the result to `observe_gate`.
    fn gate_task(&self) -> PyResult<Option<usize>> {
        Ok(self.state()?.teacher.gate_task().map(|t| t.0))
    }

    /// Folds in an evaluation of `gate_task()`: its success rate in [0, 1] and the decisions
    /// (environment steps) trained so far. Other teachers ignore it.
    fn observe_gate(&self, task: usize, success: f64, decisions: u64) -> PyResult<()> {
        if task >= self.curriculum.len() {
            return Err(PyValueError::new_err(format!(
                "task {task} is out of range (the curriculum has {} tasks)",
                self.curriculum.len()
            )));
        }
        if !(0.0..=1.0).contains(&success) {
            return Err(PyValueError::new_err(format!(
                "success must be a rate in [0, 1] (got {success})"
            )));
        }
        let observation = GateObservation {
            task: TaskId(task),
            success,
            decisions,
        };
        self.state()?.teacher.observe_gate(&observation);
        Ok(())
    }

    /// The distribution the next `sample()` draws from, by task id.
    fn probabilities(&self) -> PyResult<Vec<f64>> {
        Ok(self.state()?.teacher.probabilities())
    }

    /// The teacher's value per task (Q for the Q-value teachers).
    fn q_values(&self) -> PyResult<Vec<f64>> {
        Ok(self.state()?.teacher.q_values())
    }

    /// The sampling cost per task the teacher currently assumes (seconds per step).
    fn costs(&self) -> PyResult<Vec<f64>> {
        Ok(self.state()?.teacher.costs())
    }

    fn __repr__(&self) -> String {
        format!(
            "Teacher(kind={:?}, n_tasks={}, target={})",
            self.kind,
            self.curriculum.len(),
            self.curriculum.target().0
        )
    }
}

/// `(id, difficulty name, fidelity name)` of every task of `curriculum`.
pub fn task_table(curriculum: &Curriculum) -> Vec<(usize, String, String)> {
    curriculum
        .tasks()
        .map(|t| {
            (
                t.id.0,
                curriculum.difficulties()[t.difficulty].clone(),
                curriculum.fidelities()[t.fidelity].clone(),
            )
        })
        .collect()
}
