//! `ghv compare RUN_A RUN_B [...] --out DIR`: flights side by side (criteria, figures and
//! their differences, overlay plots), from their run folders (`report/summary.json` and
//! `run.mcap` of `ghv run`).

use anyhow::{anyhow, Result};
use ghv_report::compare::{compare, Run};
use std::path::PathBuf;

/// Arguments of `ghv compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// Run folders of `ghv run` (at least two).
    #[arg(required = true, num_args = 2..)]
    pub runs: Vec<PathBuf>,
    /// Output folder (summary.json, summary.md, overlay plots).
    #[arg(long, default_value = "runs/compare")]
    pub out: PathBuf,
}

/// Runs `ghv compare`.
pub fn run(a: &CompareArgs) -> Result<()> {
    let runs = a
        .runs
        .iter()
        .map(|d| Run::load(d).map_err(|e| anyhow!(e)))
        .collect::<Result<Vec<_>>>()?;
    let c = compare(&runs, &a.out).map_err(|e| anyhow!(e))?;
    for (i, label) in c.runs.iter().enumerate() {
        outln!(
            "run {}: {label}: {}{}",
            i + 1,
            if c.pass[i] { "PASS" } else { "FAIL" },
            if c.failed[i].is_empty() {
                String::new()
            } else {
                format!(" ({})", c.failed[i].join(", "))
            }
        );
    }
    outln!(
        "comparison: {} (summary.md, summary.json, {} plots)",
        a.out.display(),
        c.plots.len()
    );
    Ok(())
}
