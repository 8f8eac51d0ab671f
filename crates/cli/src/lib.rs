//! `ficl`: the command-line front end of the FICL framework, as a library so that two binaries
//! share it: `ficl` (`src/main.rs`, what users run) and the reliability tests' `ficl-faulty`
//! (the `ficl-faults` crate: the same commands with fault hooks installed).
//!
//! Each subcommand lives in its own module; [`main`] only parses arguments, dispatches, and
//! prints the error chain (`{:#}`) with a non-zero exit code on failure.
//!
//! The commands ficl-experiment implements: `train_cmd`, `compare_cmd` (here or as a Slurm
//! array), `eval_cmd` (matrix, vision, held-out, video), `report_cmd`, `recost_cmd`,
//! `reference_cmd`, `config_cmd` (the resolved config and each value's source). The tools that drive the crates owning the work directly: `render_cmd` and
//! `trace_cmd` (ficl-drone's camera and dynamics), `teacher_cmd` (ficl-core's teachers and
//! ficl-teacher-lab's simulation and bench), `bench` (ficl-core's `VecEnv`, ficl-drone's
//! renderer, ficl-agent's learner). `malloc_tuning`: glibc's allocator told to keep freed
//! tensor buffers rather than unmap them.

mod bench;
mod compare_cmd;
mod config_cmd;
mod eval_cmd;
mod malloc_tuning;
mod recost_cmd;
mod reference_cmd;
mod render_cmd;
mod report_cmd;
mod teacher_cmd;
mod trace_cmd;
mod train_cmd;

use clap::{Parser, Subcommand};

/// Fidelity Invariance Curriculum Learning: a cost-aware teacher-student curriculum.
#[derive(Parser)]
#[command(name = "ficl", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train one method with one seed into a run directory (or --resume one).
    Train(train_cmd::TrainArgs),
    /// Run every method × seed of a compare config, then write the report.
    Compare(compare_cmd::CompareArgs),
    /// Rebuild a comparison's report.md and figures from its run CSVs.
    Report(report_cmd::ReportArgs),
    /// Evaluate a run's checkpoint on every difficulty × fidelity (generalisation matrix).
    Eval(eval_cmd::EvalArgs),
    /// Scripted references (no learning): blind search and oracle detector on each task.
    Reference(reference_cmd::ReferenceArgs),
    /// Re-cost a finished cost-blind run (HF TSCL, HF non-CL) under another cost regime.
    Recost(recost_cmd::RecostArgs),
    /// Research tools for the curriculum teacher (replay a log, simulate students).
    #[command(subcommand)]
    Teacher(teacher_cmd::TeacherCommand),
    /// Run one drone episode from a CSV of actions and print the trajectory as CSV.
    Trace(trace_cmd::TraceArgs),
    /// Render camera views of the drone scenario to PNG.
    Render(render_cmd::RenderArgs),
    /// Benchmarks: environment, renderer, agent.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Inspect configs: the resolved values and where each came from.
    #[command(subcommand)]
    Config(config_cmd::ConfigCommand),
}

/// The whole command line: parses `std::env::args`, runs the subcommand, and exits with status
/// 1 after printing the error chain if it fails.
pub fn main() {
    let cli = Cli::parse();
    malloc_tuning::keep_freed_memory();
    let result = match cli.command {
        Command::Train(args) => train_cmd::run_cmd(args),
        Command::Compare(args) => compare_cmd::run_cmd(args),
        Command::Report(args) => report_cmd::run_cmd(args),
        Command::Eval(args) => eval_cmd::run_cmd(args),
        Command::Reference(args) => reference_cmd::run_cmd(args),
        Command::Recost(args) => recost_cmd::run_cmd(args),
        Command::Teacher(cmd) => teacher_cmd::run(cmd),
        Command::Trace(args) => trace_cmd::run(args),
        Command::Render(args) => render_cmd::run(args),
        Command::Bench(cmd) => bench::run(cmd),
        Command::Config(cmd) => config_cmd::run(cmd),
    };
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(1);
    }
}
