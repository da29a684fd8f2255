//! `ghv report RUN [--scenario FILE] [--mode M] [--controller C] [--out DIR]`: the report of
//! a recorded flight (a run folder or its `run.mcap`) against the scenario it flew (the
//! resolved scenario its log records), e.g. after `ghv run --no-report`.

use anyhow::{bail, Result};
use ghv_flight::scenario::{Mode, Scenario};
use ghv_fly::{open, report, ReportOptions};
use std::path::PathBuf;

/// Arguments of `ghv report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// A run folder holding `run.mcap`, or an MCAP file.
    pub run: PathBuf,
    /// Judge the flight against this scenario instead of the one its log records (a
    /// scenario of another name is reported).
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
    /// A disturbed flight's report without its nominal twin.
    #[arg(long)]
    pub no_twin: bool,
    /// Exit non-zero if the pass criteria fail.
    #[arg(long)]
    pub require_pass: bool,
}

/// Runs `ghv report`.
pub fn run(a: &ReportArgs) -> Result<()> {
    let given = match &a.scenario {
        Some(p) => Some(Scenario::resolve(Some(p), a.mode, a.controller.as_deref())?),
        None => None,
    };
    let mut f = open(&a.run, given)?;
    if a.scenario.is_none() {
        if let Some(m) = a.mode {
            f.scenario.mode = m;
        }
        if a.controller.is_some() {
            bail!("--controller: give the scenario it belongs to with --scenario FILE (the log records the controller it flew)");
        }
    }
    let log = f.log.clone().unwrap_or_default();
    outln!(
        "{}: report of {} (scenario as {})",
        f.scenario.name,
        log.display(),
        if a.scenario.is_some() {
            "given by --scenario"
        } else {
            "the log records it"
        }
    );
    for n in &f.notes {
        outln!("  {n}");
    }
    let opts = ReportOptions {
        dir: a.out.clone(),
        no_twin: a.no_twin,
    };
    let mut notes = Vec::new();
    let r = report(&f, &opts, &mut notes);
    for n in &notes {
        outln!("  {n}");
    }
    let sum = r?;
    let dir = a.out.clone().unwrap_or_else(|| f.out.join("report"));
    super::run::print_verdict(&sum, &dir);
    if a.require_pass && !sum.pass {
        bail!(
            "the flight failed its pass criteria (see {})",
            dir.join("summary.md").display()
        );
    }
    Ok(())
}
