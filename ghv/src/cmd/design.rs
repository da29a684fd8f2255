//! `ghv design ...` (being written).

/// `ghv design` subcommands.
#[derive(clap::Subcommand)]
pub enum DesignCommand {
    /// Not built yet.
    Pending,
}

/// Runs `ghv design`.
pub fn run(_c: &DesignCommand) -> anyhow::Result<()> {
    anyhow::bail!("ghv design is not built yet")
}
