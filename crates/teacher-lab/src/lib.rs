//! ficl-teacher-lab: the curriculum teachers of ficl-core studied without an agent, in
//! milliseconds (`ficl teacher sim` and `ficl teacher bench`).
//!
//! Nothing here trains a network or steps an environment: a synthetic student stands in for the
//! agent, and the runner's two schedules are modelled in environment steps with the parameter
//! names and defaults of `ficl_core::schedule`, which the runner reads too. Like ficl-core it
//! does no IO: the cli reads the configs and writes the CSVs. Modules, in reading order:
//!
//! - [`synthetic`]: synthetic students (logistic learning curves with transfer, forgetting and
//!   prerequisites; noisy costs per fidelity) and `ficl teacher sim`'s simulation of one
//!   teacher on one of them, iteration by iteration.
//! - [`schedule`]: the iteration and episode schedules of docs/method.md §8.1 on such a student, counted
//!   in environment steps.
//! - [`bench`]: every teacher of a bench config over many seeds, scored on collapse and on the
//!   cost to learn the target (`docs/teacher-bench.md`).
//!
//! The golden files that pin ficl-core's teachers digit for digit (`tests/golden.rs`) live here
//! because they drive the teachers with the synthetic student.
//!
//! ```
//! use ficl_teacher_lab::synthetic::{simulate, SimConfig};
//!
//! let config: SimConfig =
//!     toml::from_str(include_str!("../../../configs/teacher/sim-ficl.toml")).unwrap();
//! let rows = simulate(&config).unwrap();
//! assert_eq!(rows.len() as u64, config.iterations);
//! ```

pub mod bench;
pub mod schedule;
pub mod synthetic;
