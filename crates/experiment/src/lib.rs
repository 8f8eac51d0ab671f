//! ficl-experiment, the engine: everything between the command line and the learning parts —
//! configs, the outer loop, evaluation, comparisons across methods × seeds. It writes run
//! directories through ficl-run-dir and has ficl-report build the report from them; with those
//! two and the CLI, the only crates that touch the filesystem (ARCHITECTURE.md).
//!
//! A run, as `ficl train` drives it:
//!
//! ```text
//! config::load::load_experiment(path, --set…) → ExperimentConfig (base chain, overrides, validated)
//! run::scenario::build_run(config, name)     → RunSetup { curriculum, teacher, PpoStudent, drone envs }
//! run::runner::run(setup, Start::Fresh(out)) → run directory: config.toml, iterations.csv,
//!                                              teacher.csv, eval.csv,
//!                                              checkpoints/{best_return,best_frac_tmax,last}.ckpt,
//!                                              summary.json
//! ```
//! and `campaign::compare::compare` runs every method × seed of a compare config, then
//! `ficl_report::build_report` writes `report.md` and the PNG figures from the CSVs alone.
//!
//! Configs are TOML value trees until the last moment, so inheritance and `--set` work on any
//! table of any crate:
//!
//! ```
//! use ficl_experiment::config::load::{apply_set, parse_tree};
//! use ficl_experiment::config::ExperimentConfig;
//!
//! let mut tree: toml::Table = toml::from_str(r#"
//!     [run]
//!     method = "ficl"
//!     [curriculum]
//!     difficulties = ["near", "far"]
//!     fidelities = ["LF1", "HF"]
//! "#).unwrap();
//! apply_set(&mut tree, "run.budget.iterations=20").unwrap();
//! apply_set(&mut tree, "ppo.learning_rate=1e-4").unwrap();
//! let config: ExperimentConfig = parse_tree(tree).unwrap();
//! config.validate().unwrap();
//! assert_eq!(config.run.budget.iterations, Some(20));
//! assert_eq!(config.ppo.learning_rate, 1e-4);
//! ```
//!
//! Folders, in the order a run uses them:
//! - [`config`]: `ExperimentConfig` (`[run]` + the other crates' tables), `CompareConfig`; its
//!   `load` (files, `base` inheritance, `--set`, errors naming the field), `sweep` and
//!   `provenance` (`ficl config show`).
//! - [`run`](mod@run): one run — scenario, student seam, the outer loop, rollouts, clock, the run
//!   directory's files as the loop writes them, checkpoints, the one resume path.
//! - [`eval`]: evaluations outside the loop — the generalisation matrix, vision reliance,
//!   held-out episodes, the scripted references, trajectories and videos.
//! - [`campaign`]: many runs — methods × seeds (`compare`), sweeps, Slurm arrays, re-costing.
//!
//! What a run directory holds (its layout, rows, summary, durable writes, lock) is the
//! `ficl-run-dir` crate's, and the report built from it the `ficl-report` crate's: this engine
//! writes run directories and calls the report, and neither of those crates knows it.
//!
//! Tests only: `test_support` (a 1-D toy environment and a tiny student, so the loop's
//! bookkeeping is tested without a network) and `fuzz` (property-based fuzzing of the configs,
//! CSV files and checkpoint bytes a run reads).

pub mod campaign;
pub mod config;
pub mod eval;
#[cfg(test)]
mod fuzz;
pub mod run;
#[cfg(test)]
pub(crate) mod test_support;

pub use config::{CompareConfig, ExperimentConfig, RunConfig};
pub use run::runner::{run, RunOptions, RunOutcome, RunSetup, Start};
pub use run::student::Student;
