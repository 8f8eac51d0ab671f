//! The sections of `report.md`, each appended by a function of its module, in the order
//! `build_report` calls them.

pub mod figures;
pub mod heldout;
pub mod ranking;
pub mod tables;
pub mod task_shares;
pub mod thresholds;
pub mod vision;
