//! ficl-report: the comparison report — `report.md` plus PNG figures — rebuilt from run
//! directories alone (`ficl report <folder>`; `ficl compare` calls it after its runs).
//!
//! [`build_report`] finds every run directory under a folder (one holding `config.toml` and
//! `eval.csv`, up to three levels deep), groups runs by `run.method`, and writes `report.md` and
//! its figures, section by section ([`sections`]):
//!
//! - [`sections::thresholds`] — the headline (docs/method.md §9.5): cost to each declared return
//!   and success threshold (training seconds, env steps, HF frames; censored seeds counted), the
//!   price per step × steps split, the area under the return curve at equal cost, with the
//!   threshold figures, and the opt-in sections a comparison's `[report]` declares;
//! - [`sections::tables`] — final and best evaluations (best labelled *selected*), the
//!   probability of improvement, cost to the convergence points, converged quality, a row per
//!   run, measured sampling cost per step;
//! - [`sections::vision`] — vision reliance (camera on vs blanked); [`sections::heldout`] — best
//!   and last checkpoints on held-out episodes in three camera conditions, and the scripted
//!   references; [`sections::ranking`] — a sweep's variants ranked (`ranking.csv`);
//! - [`sections::figures`] — sample-efficiency curves per cost regime and on the env-steps axis,
//!   teacher probabilities, costs per step, the generalisation matrix, the best runs' paths
//!   from above.
//!
//! [`runs`] loads the run directories (through ficl-run-dir, the run directory's crate) and
//! [`curves`] puts seeds on shared axes; [`stats`] (IQM, stratified-bootstrap intervals,
//! probability of improvement, costs to a threshold with censored seeds, Wilson intervals),
//! [`plots`] (PNG figures) and [`top_down`] (maps of episodes) need numbers only. Nothing is
//! retrained and no summary.json is trusted for numbers: every figure is recomputed from the
//! CSVs (summary.json only supplies the machine description and whether a run finished).
//!
//! It knows no learner, no drone and no engine: its dependency tree has no burn, no ficl-agent,
//! no ficl-drone (the invariant ARCHITECTURE.md states; the engine's `crate_graph` test holds it).

mod build;
pub mod curves;
pub mod plots;
pub mod runs;
pub mod sections;
pub mod stats;
pub mod top_down;

pub use build::build_report;
pub use curves::{band, interpolate, iqm_band, Axis, ENV_STEPS, TRAIN_SECONDS};
pub use runs::{find_runs, RunData};
