//! The run report: `DIR/report/summary.json`, `summary.md` and PNG plots equivalent to the
//! spec's Figures 32-48, computed from what the run recorded (the MCAP log, or the
//! in-process runner's output). The pass criteria are checked here, so the end-to-end
//! tests, the CLI and a user reading `summary.json` see the same verdict.
//!
//! Data flow: [`FlightData`] (from the log or the runner) -> sampled-and-held onto the truth
//! ticks -> [`metrics`] (figures) -> [`checks`] (criteria) -> [`Summary`] -> JSON, Markdown
//! and the [`figures`] table.

pub mod checks;
pub mod compare;
pub mod data;
pub mod figures;
mod markdown;
pub mod metrics;
pub mod modes;
pub mod plot;
pub mod psd;
pub mod spectra;
pub mod summary;

pub use checks::Check;
pub use data::FlightData;
pub use metrics::Metrics;
pub use spectra::BandPowers;
pub use summary::{summarize, Summary};

use controller::schedule::Grid;
use data::Aligned;
use std::path::Path;

/// Writes `dir/summary.json`, `dir/summary.md` and the plots; `nominal` is the same
/// flight without noise or disturbance, for the spectra of a disturbed run; `grid` the
/// gain schedule that was flown, if any.
pub fn write_report(
    dir: &Path,
    d: &FlightData,
    nominal: Option<&FlightData>,
    grid: Option<&Grid>,
    mut summary: Summary,
) -> Result<Summary, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let a = Aligned::new(d);
    let an = nominal.map(Aligned::new);
    let (bands, out, sur) = spectra::spectra(&a, an.as_ref());
    summary.spectra = bands;
    let markers: Vec<f64> = summary.switches.iter().map(|s| s.t_s).collect();
    summary.plots = figures::draw_all(dir, &summary.scenario, &a, grid, (&out, &sur), &markers)?;
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    let jp = dir.join("summary.json");
    std::fs::write(&jp, json + "\n").map_err(|e| format!("{}: {e}", jp.display()))?;
    let mp = dir.join("summary.md");
    std::fs::write(&mp, markdown::markdown(&summary))
        .map_err(|e| format!("{}: {e}", mp.display()))?;
    Ok(summary)
}
