//! `summary.json`: the verdict, the criteria and the figures of one run.

use crate::checks::{evaluate, Check};
use crate::data::FlightData;
use crate::flight::Flight;
use crate::metrics::{command_window, Metrics};
use crate::spectra::BandPowers;
use controller::schedule::Grid;
use ghv_flight::scenario::{Mode, Scenario};
use serde::Serialize;

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// `lockstep` or `realtime`.
    pub mode: String,
    /// Inner-loop controller (its kind).
    pub controller: String,
    /// The controller in one line (its parameters, the artifact it flies).
    pub controller_detail: String,
    /// Guidance law.
    pub guidance: String,
    /// Whether sensor noise or disturbances were on.
    pub disturbed: bool,
    /// Simulated time covered by the log, s.
    pub simulated_s: f64,
    /// Truth samples.
    pub samples: usize,
    /// When the command transition starts and ends, s.
    pub command_window_s: [f64; 2],
    /// Every evaluated check passed.
    pub pass: bool,
    /// The pass criteria.
    pub checks: Vec<Check>,
    /// Measured figures.
    pub metrics: Metrics,
    /// Spectral band powers of the outputs and surfaces.
    pub spectra: Vec<BandPowers>,
    /// Why a disturbed flight's spectra have no noise-free baseline, when they have none.
    pub spectra_note: Option<String>,
    /// Wall time of the flight, s, and simulated seconds per wall second.
    pub wall_s: Option<f64>,
    /// Simulated seconds per wall second.
    pub speedup: Option<f64>,
    /// Real-time loop statistics (`realtime.json`), in realtime mode.
    pub realtime: Option<serde_json::Value>,
    /// PNG files written, relative to the report folder.
    pub plots: Vec<String>,
    /// Faults raised during the run, as `t = ... s, tick ...: text`.
    pub faults: Vec<String>,
    /// Controller switches of a flight with a standby.
    pub switches: Vec<SwitchRow>,
    /// The span of the flight its log misses (its recorder died), judged from
    /// `history.csv`: what it is and what could not be judged over it.
    pub log_gap: Option<LogGap>,
    /// The links of roles that flew on another host (`link_<role>.json`): round trips and
    /// outages, measured on this host's clock.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub links: Vec<ghv_flight::link::LinkReport>,
}

/// The span of a flight its log misses.
#[derive(Debug, Clone, Serialize)]
pub struct LogGap {
    /// Simulated time of the first and last tick missing from the log, s.
    pub missing_s: [f64; 2],
    /// Ticks missing from the log (taken from `history.csv`).
    pub ticks: u64,
    /// One line for a human.
    pub note: String,
}

pub use crate::digest::{SwitchRow, SWITCH_WINDOW_S};

/// Computes the summary of a flight in memory (plots and spectra are added by
/// [`write_report`](crate::write_report)); `grid` is the gain schedule flown, if any.
pub fn summarize(scn: &Scenario, d: &FlightData, grid: Option<&Grid>) -> Summary {
    summarize_flight(scn, &Flight::from_data(scn, d, grid.cloned(), false))
}

/// Computes the summary of a digested flight.
pub fn summarize_flight(scn: &Scenario, f: &Flight) -> Summary {
    let grid = f.grid.as_ref();
    let g = &f.digest;
    let mut m = g.metrics.clone();
    (m.error_faults, m.failsafe_s) = g.fault_figures(&f.faults);
    let mut checks = evaluate(scn, g.finite, g.t_s[1], g.outside_grid, &m, grid);
    let (t_start, t_end) = command_window(scn);
    let log_gap = g.gap.map(|[a, b]| {
        let logged = format!("over the logged span (to t = {:.2} s)", g.logged_to_s);
        for c in &mut checks {
            match c.name.as_str() {
                "settled_mach_error" | "settled_alt_error_ft" if c.evaluated && a < t_end => {
                    c.evaluated = false;
                    c.pass = false;
                    c.detail = format!(
                        "not evaluated: the log misses t = {a:.2}-{b:.2} s, which starts before the command ends ({t_end:.0} s), and history.csv holds no guidance commands"
                    );
                }
                "settled_mach_error" | "settled_alt_error_ft" if c.evaluated => {
                    c.detail += "; after the log ends the last logged (constant) command is held";
                }
                "saturation" | "weight_vs_fuel_flow" => {
                    c.detail += &format!(" ({logged}: history.csv holds no controller status or fuel flow)");
                }
                _ => {}
            }
        }
        LogGap {
            missing_s: [a, b],
            ticks: g.gap_ticks,
            note: format!(
                "the log misses t = {a:.2}-{b:.2} s ({} ticks); they are judged from history.csv: the states and the applied surfaces over the whole flight, the inner-loop references, the controller's status and the fuel flow {logged}, and the plots end with the log",
                g.gap_ticks
            ),
        }
    });
    Summary {
        scenario: scn.name.clone(),
        mode: match scn.mode {
            Mode::Lockstep => "lockstep".into(),
            Mode::Realtime => "realtime".into(),
        },
        controller: scn.controller_name().to_string(),
        controller_detail: scn.controller().describe(),
        guidance: scn.guidance().kind().to_string(),
        disturbed: scn.sensors.is_active(),
        simulated_s: g.t_s[1] - g.t_s[0],
        samples: g.samples as usize,
        command_window_s: [t_start, t_end],
        pass: checks.iter().filter(|c| c.evaluated).all(|c| c.pass),
        checks,
        metrics: m,
        spectra: Vec::new(),
        spectra_note: None,
        wall_s: None,
        speedup: None,
        realtime: None,
        plots: Vec::new(),
        switches: g.switches.clone(),
        log_gap,
        links: Vec::new(),
        faults: f
            .faults
            .iter()
            .map(|f| {
                format!(
                    "t = {:.2} s, tick {}: {}",
                    f.sim_time_ns as f64 * 1e-9,
                    f.seq,
                    f.text()
                )
            })
            .collect(),
    }
}
