//! `summary.json`: the verdict, the criteria and the figures of one run.

use crate::checks::{evaluate, Check};
use crate::data::{Aligned, FlightData};
use crate::metrics::{command_window, measure, Metrics};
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
}

/// One row of the switch table.
#[derive(Debug, Clone, Serialize)]
pub struct SwitchRow {
    /// Simulated time of the switch, s.
    pub t_s: f64,
    /// Tick.
    pub tick: u64,
    /// From (`primary`, `backup`, `none`).
    pub from: String,
    /// To.
    pub to: String,
    /// Why.
    pub cause: String,
    /// Elevator command jump at the switch, deg.
    pub elevator_jump_deg: f64,
    /// Largest |altitude command - altitude| over the 10 s after, ft.
    pub alt_error_after_ft: f64,
    /// Largest |theta reference - theta| over the 10 s after, deg.
    pub theta_error_after_deg: f64,
}

/// How long after a switch its deviation is measured, s.
pub const SWITCH_WINDOW_S: f64 = 10.0;

fn slot_name(code: u64) -> String {
    match code {
        bus_schema::arbitration::PRIMARY => "primary".into(),
        bus_schema::arbitration::BACKUP => "backup".into(),
        _ => "none".into(),
    }
}

fn switch_rows(d: &FlightData, a: &Aligned) -> Vec<SwitchRow> {
    d.switches()
        .iter()
        .map(|s| {
            let window = |f: &dyn Fn(usize) -> f64| {
                a.t_s
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| **t >= s.t_s && **t <= s.t_s + SWITCH_WINDOW_S)
                    .map(|(i, _)| f(i).abs())
                    .fold(0.0f64, f64::max)
            };
            SwitchRow {
                t_s: s.t_s,
                tick: s.tick,
                from: slot_name(s.from),
                to: slot_name(s.to),
                cause: bus_schema::arbitration::reason_name(s.reason).into(),
                elevator_jump_deg: s.elevator_jump_deg,
                alt_error_after_ft: window(&|i| a.guidance[i].alt_cmd_ft - a.truth[i].alt_ft),
                theta_error_after_deg: window(&|i| {
                    (a.refs[i].theta_ref_rad - a.truth[i].theta_rad).to_degrees()
                }),
            }
        })
        .collect()
}

/// Computes the summary of a run (plots and spectra are added by
/// [`write_report`](crate::write_report)); `grid` is the gain schedule flown, if any.
pub fn summarize(scn: &Scenario, d: &FlightData, grid: Option<&Grid>) -> Summary {
    let a = Aligned::new(d);
    let t = &a.t_s;
    let m = measure(scn, &a, d);
    let checks = evaluate(scn, &a, &m, grid);
    let t_last = t.last().copied().unwrap_or(0.0);
    let (t_start, t_end) = command_window(scn);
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
        simulated_s: t_last - t.first().copied().unwrap_or(0.0),
        samples: a.truth.len(),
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
        switches: switch_rows(d, &a),
        faults: d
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
