//! Task identity: a task is one (difficulty, fidelity) pair of a curriculum.
//!
//! Kept apart from `curriculum` so that environments can name tasks without depending on how a
//! curriculum is built.

use serde::{Deserialize, Serialize};

/// Index of a task in its curriculum. Ids are fidelity-major:
/// `id = fidelity_index * n_difficulties + difficulty_index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TaskId(pub usize);

/// One task of a curriculum: which difficulty level and which fidelity level it combines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Task {
    pub id: TaskId,
    /// Index into the curriculum's difficulty names.
    pub difficulty: usize,
    /// Index into the curriculum's fidelity names.
    pub fidelity: usize,
}

impl std::fmt::Display for TaskId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}
