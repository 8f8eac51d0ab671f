//! ficl-experiment: everything between the command line and the learning parts — the outer
//! loop, evaluation, run directories, metrics files, comparisons across methods × seeds and
//! the report. With the CLI, the only crate that touches the filesystem (ARCHITECTURE.md).
//!
//! A run, as `ficl train` drives it:
//!
//! ```text
//! load::load_experiment(path, --set…)   → ExperimentConfig (base chain, overrides, validated)
//! scenario::build_run(config, name)     → RunSetup { curriculum, teacher, PpoStudent, drone envs }
//! runner::run(setup, Start::Fresh(out)) → run directory: config.toml, iterations.csv,
//!                                         teacher.csv, eval.csv,
//!                                         checkpoints/{best_return,best_frac_tmax,last}.ckpt,
//!                                         summary.json
//! ```
//! and `compare::compare` runs every method × seed of a compare config, then
//! `report::build_report` writes `report.md` and the PNG figures from the CSVs alone.
//!
//! Configs are TOML value trees until the last moment, so inheritance and `--set` work on any
//! table of any crate:
//!
//! ```
//! use ficl_experiment::load::{apply_set, parse_tree};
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
//! Modules, in the order a run uses them:
//! - [`config`]: `ExperimentConfig` (`[run]` + the other crates' tables), `CompareConfig`.
//! - [`load`]: files, `base` inheritance, `--set`, errors naming the field.
//! - [`student`]: the `Student` seam the loop trains; [`ppo_student`]: ficl-agent's PPO behind it.
//! - [`scenario`]: the drone environments, teacher and student built from a config.
//! - [`runner`]: the outer loop (collect → update → observe → log → evaluate → checkpoint),
//!   budgets, resume, Ctrl-C; [`rollout`]: the collect phase of each schedule and evaluation
//!   episodes; [`clock`]: measured or modelled times.
//! - [`run_logs`]: the run directory's files as the loop writes them; [`run_dir`]: directory
//!   layout; [`durable`]: fsynced appends and atomic writes; [`lock`]: one writer per
//!   directory; [`checkpoint`]: run checkpoints; [`write_hooks`]: the seam the
//!   reliability tests' fault injector (the `ficl-faults` crate) plugs into.
//! - [`metrics`]: `iterations.csv`, `teacher.csv`, `eval.csv`, `generalisation.csv` columns.
//! - [`summary`]: convergence points (docs/method.md §5) → `summary.json`; [`legs`]: `legs.csv`, each
//!   leg's wall time and a speed figure of the machine it ran on.
//! - [`eval`]: the generalisation matrix (`ficl eval`) and vision reliance; [`trajectory`]: the
//!   evaluation episodes' paths (`trajectories.csv`) the report draws (as maps: [`top_down`]); [`video`]: `ficl eval --video`, episodes as an animated GIF;
//!   [`heldout`]: best and last checkpoints on held-out episodes in three camera conditions
//!   (`heldout.csv`); [`references`]: the scripted blind and oracle policies on every task
//!   (`ficl reference`, `references.csv`).
//! - [`compare`]: methods × seeds; [`sweep`]: methods × variants of `--set`s and the
//!   confirmation round; [`sweep_results`]: their ranking and the wall time the machine-hour cap
//!   counts; [`slurm`]: the same as a Slurm job array;
//!   [`recost`]: a cost-blind run under another cost regime.
//! - [`report`], [`machine`]: `report.md` (headline: cost to declared thresholds and area at
//!   equal cost; the held-out and references sections); the machine stamp every figure carries.
//!   Its statistics, PNG figures and top-down maps are the `ficl-report` crate's ([`stats`],
//!   [`plots`], [`top_down`], re-exported here under their old paths), which has no burn in
//!   its dependency tree.
//! - Tests only: `test_support` (a 1-D toy environment and a tiny student, so the loop's
//!   bookkeeping is tested without a network) and `fuzz` (property-based fuzzing of the configs,
//!   CSV files and checkpoint bytes a run reads).

pub mod checkpoint;
pub mod clock;
pub mod compare;
pub mod config;
pub mod eval;
#[cfg(test)]
mod fuzz;
pub mod heldout;
pub mod legs;
pub mod load;
pub mod ppo_student;
pub mod provenance;
pub mod recost;
pub mod references;
pub mod report;
pub mod resume;
pub mod rollout;
pub mod run_logs;
pub mod runner;
pub mod scenario;
pub mod slurm;
pub mod student;
pub mod sweep;
pub mod sweep_results;
#[cfg(test)]
pub(crate) mod test_support;
pub mod trajectory;
pub mod video;

/// The report's statistics, figures and top-down maps: ficl-report's, under their old paths.
pub use ficl_report::{plots, stats, top_down};
/// The run directory's layout, durable writes, lock, machine stamp and fault seam:
/// ficl-run-dir's, under their old paths.
pub use ficl_run_dir::layout as run_dir;
pub use ficl_run_dir::{durable, lock, machine, metrics, summary, write_hooks};

pub use config::{CompareConfig, ExperimentConfig, RunConfig};
pub use runner::{run, RunOptions, RunOutcome, RunSetup, Start};
pub use student::Student;
pub use summary::Summary;
