//! ficl-run-dir: the run directory, the data contract between the run loop that writes it and
//! the report that reads it — its layout, names and comparison manifest ([`layout`], with the
//! declared analysis of a comparison's `[report]`), durable writes ([`durable`]: fsynced appends,
//! atomic replacement), the one-writer lock ([`lock`]), the machine stamp ([`machine`]), the CSV
//! row types and their readers ([`metrics`]: `iterations.csv`, `eval.csv`, `teacher.csv`, …),
//! the convergence points of `summary.json` ([`summary`]), and [`write_hooks`], the seam the
//! reliability tests' fault injector plugs into (a no-op unless installed).
//!
//! It knows no learner, no scenario and no teacher. ficl-experiment re-exports these modules
//! under their old paths (`run_dir` is [`layout`]). The held-out, reference and trajectory rows,
//! `legs.csv` and the checkpoints are still ficl-experiment's; they move here next.

pub mod durable;
pub mod layout;
pub mod lock;
pub mod machine;
pub mod metrics;
pub mod summary;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod write_hooks;
