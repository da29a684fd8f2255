//! `ghv analyze ...` (placeholder being replaced by the mode-analysis work).

/// `ghv analyze` subcommands.
#[derive(clap::Subcommand)]
pub enum AnalyzeCommand {
    /// Chapter-4 mode analysis.
    Modes,
}

/// Runs `ghv analyze`.
pub fn run(_c: &AnalyzeCommand) -> anyhow::Result<()> {
    anyhow::bail!("mode analysis is not built yet")
}
