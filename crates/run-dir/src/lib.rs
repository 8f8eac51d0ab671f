//! ficl-run-dir: the run directory, the data contract between the run loop that writes it and
//! the report that reads it (as ripgrep's `Sink` is the contract between its searcher and its
//! printers):
//!
//! - [`layout`]: the files' names, the run directory's paths, the comparison manifest (with the
//!   declared analysis of a comparison's `[report]`);
//! - the rows and their readers: [`metrics`] (`iterations.csv`, `eval.csv`, `teacher.csv`,
//!   `generalisation.csv`, …), [`heldout`], [`references`], [`trajectories`], [`legs`] (each
//!   leg's wall time and machine figure), [`wall`] (a comparison's wall time per run), and
//!   [`summary`] (`summary.json`'s convergence points);
//! - [`migrate`]: the one place where older formats are read as today's;
//! - writing safely: [`durable`] (fsynced appends, atomic replacement), [`lock`] (one writer per
//!   directory), [`machine`] (the stamp every figure carries), and [`write_hooks`], the seam the
//!   reliability tests' fault injector plugs into (a no-op unless installed).
//!
//! It knows no learner, no scenario and no teacher: checkpoints, which hold the engine's own
//! state, are the engine's.

pub mod durable;
pub mod heldout;
pub mod layout;
pub mod legs;
pub mod lock;
pub mod machine;
pub mod metrics;
pub mod migrate;
pub mod references;
pub mod summary;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod trajectories;
pub mod wall;
pub mod write_hooks;
