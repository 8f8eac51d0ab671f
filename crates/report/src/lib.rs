//! ficl-report: the report's building blocks that need numbers only — statistics across seeds
//! ([`stats`]: IQM, stratified-bootstrap intervals, probability of improvement, costs to a
//! threshold with censored seeds, Wilson intervals), PNG figures ([`plots`]) and top-down maps
//! of episodes ([`top_down`]).
//!
//! It knows no learner, no drone and no run directory: its dependency tree has no burn (the
//! invariant ARCHITECTURE.md states; `cargo tree -p ficl-report` shows it). The report sections
//! that read run directories live in ficl-experiment's `report` module, which builds on these;
//! they move here once the run directory's row types have a crate of their own.

pub mod plots;
pub mod stats;
pub mod top_down;
