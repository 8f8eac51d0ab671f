//! `ficl recost --run DIR --regime thesis --out DIR`: a finished run whose teacher ignores
//! costs (HF TSCL, HF non-CL), re-costed under another cost regime from its step counts
//! (ficl_experiment::campaign::recost), instead of running it again.

use std::path::PathBuf;

use anyhow::{Context, Result};
use ficl_experiment::campaign::recost::recost;
use ficl_experiment::config::load::load_resolved;
use ficl_experiment::config::CostRegime;

#[derive(clap::Args)]
pub struct RecostArgs {
    /// The finished run directory.
    #[arg(long)]
    run: PathBuf,
    /// The cost regime to re-cost under (`thesis`; a custom table: --set 'run.cost_regime={...}').
    #[arg(long, value_enum)]
    regime: Option<RegimeArg>,
    /// The re-costed run's `run.method` label (default: the run's own, plus `-<regime>`).
    #[arg(long)]
    method: Option<String>,
    /// Where the re-costed run directory goes (default: beside the run).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overrides of the run's config for the target regime, e.g. `run.cost_regime={ sample_s_per_step = {...} }` or
    /// `run.teacher_cost=sampling_and_update`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum RegimeArg {
    Thesis,
}

pub fn run_cmd(args: RecostArgs) -> Result<()> {
    let mut target = load_resolved(&args.run.join("config.toml"), &args.sets)
        .with_context(|| format!("while reading the config of {}", args.run.display()))?;
    if let Some(RegimeArg::Thesis) = args.regime {
        target.run.cost_regime = CostRegime::Thesis;
    }
    target.run.method = args
        .method
        .unwrap_or_else(|| format!("{}-{}", target.run.method, target.run.regime_name()));
    target.validate()?;
    let out = match args.out {
        Some(out) => out,
        None => args.run.parent().map(PathBuf::from).unwrap_or_default(),
    };
    let dir = recost(&args.run, &target, &out)?;
    println!("{}", dir.display());
    Ok(())
}
