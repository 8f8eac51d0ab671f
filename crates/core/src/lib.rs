//! ficl-core: the environment-agnostic heart of FICL.
//!
//! It knows task ids, iteration indices, mean returns and sampling costs — never a drone, an
//! image format or a tensor library. Modules, in the order a run uses them:
//!
//! - [`task`]: `TaskId` and `Task`, the names every other part uses.
//! - [`curriculum`]: difficulty × fidelity names → tasks (fidelity-major ids) and the target.
//! - [`teacher`]: the TSCL family (Window, Online, Naive, Sampling) and absolute learning
//!   progress — the Q-value ones one generic teacher over a progress signal — uniform and fixed
//!   teachers, cost-aware meta-rewards (FICL), Boltzmann / ε-greedy policies with an exploration
//!   floor and a unit-free temperature. The tools that study them without an agent (synthetic
//!   students, the teacher bench) are the ficl-teacher-lab crate.
//! - [`schedule`]: the two ways an outer iteration is made (docs/method.md §8.1) and the defaults of
//!   their knobs, shared by the runner and the teacher lab.
//! - [`cost`]: per-task sampling-cost tracking (measured moving average or a fixed table).
//! - [`env`]: the allocation-free `Env` contract.
//! - [`vec_env`]: N environments stepped in parallel with auto-reset and episode statistics;
//!   [`crew`]: the short-job worker group its `step` runs on.

pub mod cost;
pub mod crew;
pub mod curriculum;
pub mod env;
pub mod schedule;
pub mod task;
pub mod teacher;
pub mod vec_env;

pub use curriculum::{ConfigError, Curriculum, CurriculumConfig};
pub use task::{Task, TaskId};
pub use teacher::{build_teacher, Outcome, Teacher, TeacherConfig};
