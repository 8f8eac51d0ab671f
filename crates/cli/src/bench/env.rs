//! Placeholder until its issue lands: the command reports that it is not built yet.

#[derive(clap::Args)]
pub struct BenchEnvArgs {}

pub fn run(_args: BenchEnvArgs) -> anyhow::Result<()> {
    anyhow::bail!("this command is not implemented yet")
}
