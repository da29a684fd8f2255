//! `ghv log ...` (being written).

/// `ghv log` subcommands.
#[derive(clap::Subcommand)]
pub enum LogCommand {
    /// Not built yet.
    Pending,
}

/// Runs `ghv log`.
pub fn run(_c: &LogCommand) -> anyhow::Result<()> {
    anyhow::bail!("ghv log is not built yet")
}
