//! `ficl eval`: a run's checkpoint on every difficulty × fidelity — the generalisation matrix,
//! written to the run's `generalisation.csv` and printed as a table.

use std::path::PathBuf;

use ficl_experiment::eval::{generalisation, table, TaskSelection};

use crate::train_cmd::stop_flag;

#[derive(clap::Args)]
pub struct EvalArgs {
    /// The run directory.
    #[arg(long)]
    run: PathBuf,
    /// Which checkpoint: best_return, best_frac_tmax or last.
    #[arg(long, default_value = "best_return")]
    checkpoint: String,
    /// Tasks: all (every difficulty × LF1, LF2, HF), run (the run's curriculum) or target.
    #[arg(long, default_value = "all")]
    tasks: TaskSelection,
    /// Deterministic episodes per task.
    #[arg(long, default_value_t = 20)]
    episodes: usize,
}

pub fn run_cmd(args: EvalArgs) -> anyhow::Result<()> {
    if args.episodes == 0 {
        anyhow::bail!("--episodes must be >= 1");
    }
    let stop = stop_flag();
    let rows = generalisation(
        &args.run,
        &args.checkpoint,
        &args.tasks,
        args.episodes,
        &stop,
    )?;
    println!(
        "checkpoint {} of {}: mean return (mean fraction of Tmax, success rate)\n",
        args.checkpoint,
        args.run.display()
    );
    print!("{}", table(&rows));
    println!(
        "\nwritten to {}",
        args.run.join("generalisation.csv").display()
    );
    Ok(())
}
