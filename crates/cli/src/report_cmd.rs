//! `ficl report DIR`: rebuilds `report.md` and the figures from the run CSVs under DIR.

use std::path::PathBuf;

use ficl_report::build_report;
use ficl_run_dir::layout::CompareManifest;

#[derive(clap::Args)]
pub struct ReportArgs {
    /// A comparison folder (or any folder holding run directories).
    dir: PathBuf,
}

pub fn run_cmd(args: ReportArgs) -> anyhow::Result<()> {
    let order: Vec<String> = std::fs::read_to_string(args.dir.join("compare.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<CompareManifest>(&t).ok())
        .map(|m| m.methods)
        .unwrap_or_default();
    let path = build_report(&args.dir, &order)?;
    println!("{}", path.display());
    Ok(())
}
