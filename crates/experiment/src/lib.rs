//! ficl-experiment: everything between the command line and the learning parts.
pub mod config;
pub mod load;
pub mod machine;
pub mod metrics;
pub mod plots;
pub mod report;
pub mod run_dir;
pub mod stats;
pub mod summary;
