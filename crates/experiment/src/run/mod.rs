//! One run, from a config to a finished run directory, in the order the loop uses the parts:
//! [`scenario`] builds the drone environments, teacher and student from a config; [`student`]
//! is the seam the loop trains and [`ppo_student`] ficl-agent's PPO behind it; [`runner`] is the
//! outer loop (collect → update → observe → log → evaluate → checkpoint), budgets and Ctrl-C;
//! [`rollout`] the collect phase of each schedule and the evaluation episodes; [`clock`] measured
//! or modelled times; [`run_logs`] the run directory's files as the loop writes them;
//! [`checkpoint`] the run's checkpoints (the engine's state, so not the run-directory crate's);
//! [`resume`] the one path every resume takes; [`legs`] the machine figure each leg starts with.

pub mod checkpoint;
pub mod clock;
pub mod legs;
pub mod ppo_student;
pub mod resume;
pub mod rollout;
pub mod run_logs;
pub mod runner;
pub mod scenario;
pub mod student;
