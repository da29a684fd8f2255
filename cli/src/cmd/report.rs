//! `ghv report RUN [--scenario FILE] [--mode M] [--controller C] [--out DIR]`: the report of
//! a recorded flight (a run folder or its `run.mcap`), e.g. after `ghv run --no-report` or
//! for a log recorded alongside a replay.

use anyhow::{anyhow, bail, Result};
use ghv_report::FlightData;
use ghv_runtime::scenario::{Mode, Scenario};
use std::path::PathBuf;

/// Arguments of `ghv report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// A run folder holding `run.mcap`, or an MCAP file.
    pub run: PathBuf,
    /// Scenario the flight flew, for its profile and pass criteria (default: the embedded
    /// configs/scenarios/climb_m5_m7.toml).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Mode the flight ran in, if not the scenario's.
    #[arg(long)]
    pub mode: Option<Mode>,
    /// Controller the flight used, if not the scenario's.
    #[arg(long)]
    pub controller: Option<String>,
    /// Report folder (default: `report/` next to the log).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Exit non-zero if the pass criteria fail.
    #[arg(long)]
    pub require_pass: bool,
}

/// Runs `ghv report`.
pub fn run(a: &ReportArgs) -> Result<()> {
    let scn = Scenario::resolve(a.scenario.as_deref(), a.mode, a.controller.as_deref())
        .map_err(|e| anyhow!(e))?;
    let (log, dir) = if a.run.is_dir() {
        (a.run.join("run.mcap"), a.run.clone())
    } else {
        let parent = a
            .run
            .parent()
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from("."));
        (a.run.clone(), parent)
    };
    if !log.is_file() {
        bail!(
            "{}: no such log (expected a run folder or an MCAP file)",
            log.display()
        );
    }
    let data = FlightData::from_mcap(&log).map_err(|e| anyhow!(e))?;
    let rt = std::fs::read_to_string(dir.join("realtime.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let out = a.out.clone().unwrap_or_else(|| dir.join("report"));
    println!(
        "{}: report of {} ({} samples)",
        scn.name,
        log.display(),
        data.truth.len()
    );
    let sum = super::run::report_to(&out, &scn, &data, None, rt)?;
    if a.require_pass && !sum.pass {
        bail!(
            "the flight failed its pass criteria (see {})",
            out.join("summary.md").display()
        );
    }
    Ok(())
}
