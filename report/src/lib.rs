//! The run report: `DIR/report/summary.json`, `summary.md` and PNG plots equivalent to the
//! spec's Figures 32-48, computed from what the run recorded (the MCAP log, or the
//! in-process runner's output). The pass criteria are checked here, so the end-to-end
//! tests, the CLI and a user reading `summary.json` see the same verdict.
//!
//! Data flow: the log streamed in one pass ([`stream`]) or the runner's [`FlightData`] ->
//! ticks, each series sampled-and-held onto the truth -> folded into every figure in
//! bounded memory ([`digest`]: [`metrics`], the switch table, the spectra, the plotted
//! rows) -> [`checks`] (criteria) -> [`Summary`] -> JSON, Markdown and the [`figures`].

pub mod checks;
pub mod compare;
pub mod data;
pub mod digest;
pub mod figures;
pub mod flight;
mod markdown;
pub mod metrics;
pub mod modes;
pub mod plot;
pub mod psd;
pub mod spectra;
pub mod stream;
pub mod summary;

pub use checks::Check;
pub use data::FlightData;
pub use flight::Flight;
pub use metrics::Metrics;
pub use spectra::BandPowers;
pub use summary::{summarize, summarize_flight, Summary};

use std::path::Path;

/// Writes `dir/summary.json`, `dir/summary.md` and the plots; `nominal` is the same
/// flight without noise or disturbance, for the spectra of a disturbed run.
pub fn write_report(
    dir: &Path,
    f: &Flight,
    nominal: Option<&Flight>,
    mut summary: Summary,
) -> Result<Summary, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let (bands, out, sur) = spectra::spectra(&f.digest, nominal.map(|n| &n.digest));
    summary.spectra = bands;
    let markers: Vec<f64> = summary.switches.iter().map(|s| s.t_s).collect();
    summary.plots = figures::draw_all(
        dir,
        &summary.scenario,
        &f.digest.plot,
        f.grid.as_ref(),
        (&out, &sur),
        &markers,
    )?;
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    let jp = dir.join("summary.json");
    std::fs::write(&jp, json + "\n").map_err(|e| format!("{}: {e}", jp.display()))?;
    let mp = dir.join("summary.md");
    std::fs::write(&mp, markdown::markdown(&summary))
        .map_err(|e| format!("{}: {e}", mp.display()))?;
    Ok(summary)
}
