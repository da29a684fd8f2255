//! `ghv hinfsyn CASE.json`.

/// Arguments of `ghv hinfsyn`.
#[derive(clap::Args)]
pub struct HinfsynArgs {
    /// Case file in the format of shared/hinf-cases.
    pub case: std::path::PathBuf,
}

/// Runs `ghv hinfsyn`.
pub fn run(_args: &HinfsynArgs) -> anyhow::Result<()> {
    anyhow::bail!("hinfsyn is not built yet")
}
