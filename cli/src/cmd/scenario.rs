//! `ghv scenario check FILE...`: everything `ghv run` checks before it flies, without
//! flying (every field against its documented range, the slots configured, the guidance
//! gains loaded, the trim at the initial condition, every external process startable); one
//! line per file, non-zero exit if any is refused.

use anyhow::{bail, Result};
use ghv_flight::scenario::Scenario;
use std::path::PathBuf;

/// `ghv scenario ...` subcommands.
#[derive(clap::Subcommand)]
pub enum ScenarioCommand {
    /// Check scenario files as `ghv run` does before it flies (nothing is flown, no
    /// schedule is built).
    Check {
        /// Scenario files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
}

/// Runs `ghv scenario`.
pub fn run(c: &ScenarioCommand) -> Result<()> {
    match c {
        ScenarioCommand::Check { files } => {
            let mut refused = 0;
            for f in files {
                match Scenario::load(f)
                    .map_err(anyhow::Error::from)
                    .and_then(|s| ghv_fly::check(&s).map(|()| s).map_err(Into::into))
                {
                    Ok(s) => outln!(
                        "{}: ok: `{}`, {} s {:?} ({} bus ticks at {} Hz), controller {}{}",
                        f.display(),
                        s.name,
                        s.duration_s,
                        s.mode,
                        s.ticks(),
                        s.rates.bus_hz,
                        s.controller().describe(),
                        s.backup()
                            .map(|b| format!(", standby {}", b.describe()))
                            .unwrap_or_default()
                    ),
                    // One file: its error is the command's one line.
                    Err(e) if files.len() == 1 => bail!(e),
                    Err(e) => {
                        ghv_sys::eprint_line(&format!("error: {e}"));
                        refused += 1;
                    }
                }
            }
            if refused > 0 {
                bail!("{refused} of {} scenario files refused", files.len());
            }
            Ok(())
        }
    }
}
