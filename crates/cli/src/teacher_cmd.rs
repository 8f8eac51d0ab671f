//! Placeholder until its issue lands: the command reports that it is not built yet.

#[derive(clap::Subcommand)]
pub enum TeacherCommand {
    /// Replay a teacher log.
    Replay,
}

pub fn run(_cmd: TeacherCommand) -> anyhow::Result<()> {
    anyhow::bail!("this command is not implemented yet")
}
