//! ficl-experiment: everything between the command line and the learning parts.
pub mod checkpoint;
pub mod config;
pub mod load;
pub mod machine;
pub mod metrics;
pub mod plots;
pub mod report;
pub mod run_dir;
pub mod runner;
pub mod stats;
pub mod student;
pub mod summary;
