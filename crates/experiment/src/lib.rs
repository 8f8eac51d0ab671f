//! ficl-experiment: everything between the command line and the learning parts.
pub mod checkpoint;
pub mod compare;
pub mod config;
pub mod eval;
pub mod load;
pub mod machine;
pub mod metrics;
pub mod plots;
pub mod ppo_student;
pub mod report;
pub mod run_dir;
pub mod runner;
pub mod scenario;
pub mod stats;
pub mod student;
pub mod summary;
