//! `ficl compare`: every method × seed of a compare config, then `report.md` and its figures.

use std::path::PathBuf;

use ficl_experiment::compare::{compare, CompareOptions};
use ficl_experiment::runner::RunOptions;

use crate::train_cmd::stop_flag;

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Compare config: methods, seeds, overrides.
    #[arg(long, default_value = "configs/compare.toml")]
    config: PathBuf,
    /// Use seeds 1..=N instead of the config's list.
    #[arg(long)]
    seeds: Option<usize>,
    /// Parent folder of the comparison folder (<out>/<compare.name>/).
    #[arg(long, default_value = "runs/compare")]
    out: PathBuf,
    /// Runs at once. 1 (default) is the fair setting for cost comparisons.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Override a value in every method's config, e.g. --set run.budget.train_seconds=60.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Continue an existing comparison folder: finished runs are kept, others continue.
    #[arg(long)]
    resume: bool,
    /// Run only these methods (comma-separated labels); the report still covers every method.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// No progress bars.
    #[arg(long)]
    no_progress: bool,
}

pub fn run_cmd(args: CompareArgs) -> anyhow::Result<()> {
    let mut sets = args.sets;
    if args.no_progress {
        sets.push("run.progress=false".into());
    }
    let options = CompareOptions {
        out: args.out,
        seeds: args.seeds,
        jobs: args.jobs,
        sets,
        resume: args.resume,
        only: args.only,
        run: RunOptions {
            stop: stop_flag(),
            multi: None,
        },
    };
    let dir = compare(&args.config, &options)?;
    println!("comparison: {}", dir.display());
    println!("report: {}", dir.join("report.md").display());
    Ok(())
}
