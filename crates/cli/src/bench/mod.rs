//! `ficl bench …`: throughput benchmarks printed as human-readable figures.
//!
//! Figures are reported, never asserted: the machines are noisy.

mod agent;
mod env;
mod render;
mod train;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Physics-only environment steps per second (single thread and VecEnv); with --camera, the
    /// rendering VecEnv of the Python package per fidelity level.
    Env(env::BenchEnvArgs),
    /// Milliseconds per frame and frames per second for each fidelity level.
    Render(render::BenchRenderArgs),
    /// Network inference / PPO training step timings and end-to-end learner throughput.
    Agent(agent::BenchAgentArgs),
    /// End-to-end policy decisions per second of a short real training run, split into
    /// sampling, update and evaluation.
    Train(train::BenchTrainArgs),
}

pub fn run(cmd: BenchCommand) -> anyhow::Result<()> {
    match cmd {
        BenchCommand::Env(args) => env::run(args),
        BenchCommand::Render(args) => render::run(args),
        BenchCommand::Agent(args) => agent::run(args),
        BenchCommand::Train(args) => train::run_bench(args),
    }
}
