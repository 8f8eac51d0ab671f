//! `ficl config show`: the resolved config of a run config (or of one method of a compare
//! config), every value with the layer it came from (`ficl_experiment::config::provenance`).

use std::path::PathBuf;

use ficl_experiment::config::provenance::{render, show};

#[derive(clap::Subcommand)]
pub enum ConfigCommand {
    /// Print the resolved config, each value with its source: default, a file of the base
    /// chain, a compare config's override, a sweep variant or --set.
    Show(ShowArgs),
}

#[derive(clap::Args)]
pub struct ShowArgs {
    /// A run config, or a compare config together with --method.
    #[arg(long)]
    config: PathBuf,
    /// The method of a compare config (its run.method label, a sweep variant's included).
    #[arg(long)]
    method: Option<String>,
    /// Override a config value, as `ficl train --set` does (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

pub fn run(cmd: ConfigCommand) -> anyhow::Result<()> {
    match cmd {
        ConfigCommand::Show(args) => {
            let values = show(&args.config, args.method.as_deref(), &args.sets)?;
            print!("{}", render(&values));
            Ok(())
        }
    }
}
