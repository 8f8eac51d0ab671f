//! Placeholder until its issue lands: the command reports that it is not built yet.

#[derive(clap::Args)]
pub struct RenderArgs {}

pub fn run(_args: RenderArgs) -> anyhow::Result<()> {
    anyhow::bail!("this command is not implemented yet")
}
