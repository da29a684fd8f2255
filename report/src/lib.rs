//! The run report: `DIR/report/summary.json`, `summary.md` and PNG plots equivalent to the
//! spec's Figures 32-48, computed from what the run recorded (the MCAP log, or the
//! in-process runner's output). The pass criteria of the climb are checked here, so the
//! end-to-end test, the CLI and a user reading `summary.json` see the same verdict.

pub mod psd;

use crate::runner::RunOutput;
use crate::scenario::{Mode, Scenario};
use bus_schema::{
    ControllerStatus, Fault, GuidanceCommand, InnerLoopRef, PlantState, SurfaceCommand,
};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Everything one run recorded, each series in time order.
#[derive(Debug, Default, Clone)]
pub struct FlightData {
    /// Plant truth, one per bus tick.
    pub truth: Vec<PlantState>,
    /// Guidance commands (every tick in-process, at the guidance rate on the bus).
    pub guidance: Vec<GuidanceCommand>,
    /// Inner-loop references.
    pub refs: Vec<InnerLoopRef>,
    /// Surface commands.
    pub commands: Vec<SurfaceCommand>,
    /// Controller status.
    pub status: Vec<ControllerStatus>,
    /// Faults the processes raised (failsafe engaged, peer lost or recovered).
    pub faults: Vec<Fault>,
}

impl FlightData {
    /// The in-process runner's output.
    pub fn from_run(out: RunOutput) -> Self {
        Self {
            truth: out.history,
            guidance: out.guidance,
            refs: out.refs,
            commands: out.commands,
            status: out.status,
            faults: Vec::new(),
        }
    }

    /// Reads a run's MCAP log.
    pub fn from_mcap(path: &Path) -> Result<Self, String> {
        let mut d = Self::default();
        recorder::tools::read_payload_sets(
            path,
            &mut [
                &mut d.truth,
                &mut d.guidance,
                &mut d.refs,
                &mut d.commands,
                &mut d.status,
                &mut d.faults,
            ],
        )
        .map_err(|e| e.to_string())?;
        d.truth.sort_by_key(|x| x.sim_time_ns);
        d.guidance.sort_by_key(|x| x.sim_time_ns);
        d.refs.sort_by_key(|x| x.sim_time_ns);
        d.commands.sort_by_key(|x| x.sim_time_ns);
        d.status.sort_by_key(|x| x.sim_time_ns);
        if d.truth.is_empty() {
            return Err(format!("{}: no PlantState messages", path.display()));
        }
        Ok(d)
    }
}

/// The other series sampled-and-held onto the truth's ticks.
struct Aligned<'a> {
    t_s: Vec<f64>,
    truth: &'a [PlantState],
    guidance: Vec<GuidanceCommand>,
    refs: Vec<InnerLoopRef>,
    commands: Vec<SurfaceCommand>,
    status: Vec<ControllerStatus>,
}

/// The latest sample at or before each time in `at` (the first sample before it starts).
fn hold<T: Copy + Default>(series: &[T], time: impl Fn(&T) -> u64, at: &[u64]) -> Vec<T> {
    let mut out = Vec::with_capacity(at.len());
    let mut j = 0;
    for &t in at {
        while j + 1 < series.len() && time(&series[j + 1]) <= t {
            j += 1;
        }
        out.push(series.get(j).copied().unwrap_or_default());
    }
    out
}

impl<'a> Aligned<'a> {
    fn new(d: &'a FlightData) -> Self {
        let at: Vec<u64> = d.truth.iter().map(|x| x.sim_time_ns).collect();
        Self {
            t_s: at.iter().map(|t| *t as f64 * 1e-9).collect(),
            truth: &d.truth,
            guidance: hold(&d.guidance, |x| x.sim_time_ns, &at),
            refs: hold(&d.refs, |x| x.sim_time_ns, &at),
            commands: hold(&d.commands, |x| x.sim_time_ns, &at),
            status: hold(&d.status, |x| x.sim_time_ns, &at),
        }
    }

    fn col(&self, f: impl Fn(&PlantState) -> f64) -> Vec<f64> {
        self.truth.iter().map(f).collect()
    }
}

/// One pass criterion.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Short name.
    pub name: String,
    /// What was measured.
    pub value: f64,
    /// The limit it is held to.
    pub limit: f64,
    /// Whether the run could be judged on it (a run too short for the settling window
    /// is not).
    pub evaluated: bool,
    /// Whether it passed.
    pub pass: bool,
    /// One line for a human.
    pub detail: String,
}

/// What the run did, in numbers.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Metrics {
    /// Altitude overshoot, percent of the commanded change (null without a change).
    pub alt_overshoot_pct: f64,
    /// Mach overshoot, percent of the commanded change.
    pub mach_overshoot_pct: f64,
    /// Largest |Mach error| in the settling window.
    pub settled_max_mach_error: f64,
    /// Largest |altitude error| in the settling window, ft.
    pub settled_max_alt_error_ft: f64,
    /// Time after the command ends when |Mach error| last left its band, s.
    pub mach_settling_s: f64,
    /// Time after the command ends when |altitude error| last left its band, s.
    pub alt_settling_s: f64,
    /// Largest |beta| over the run, deg.
    pub max_abs_beta_deg: f64,
    /// Largest |phi| over the run, deg.
    pub max_abs_phi_deg: f64,
    /// Largest |theta reference - theta| over the run, deg.
    pub max_abs_theta_tracking_deg: f64,
    /// Ticks on which the controller's command was limited.
    pub saturated_ticks: u64,
    /// Range of the elevator command, deg.
    pub elevator_range_deg: [f64; 2],
    /// Range of the aileron command, deg.
    pub aileron_range_deg: [f64; 2],
    /// Range of the rudder command, deg.
    pub rudder_range_deg: [f64; 2],
    /// Range of the equivalence ratio command.
    pub equivalence_ratio_range: [f64; 2],
    /// Weight lost over the run, lb.
    pub fuel_burnt_lb: f64,
    /// Integral of the reported fuel flow over the run, lb.
    pub integrated_fuel_flow_lb: f64,
    /// |weight lost - integrated fuel flow| / integrated fuel flow, percent.
    pub fuel_mismatch_pct: f64,
    /// Ticks on which the weight went up.
    pub weight_increase_ticks: u64,
    /// Largest |cross-track offset| from the initial ground track, ft.
    pub lateral_drift_ft: f64,
    /// Cross-track offset at the end, ft (positive right of track).
    pub final_cross_track_ft: f64,
    /// Along-track distance flown, ft.
    pub downrange_ft: f64,
    /// Mach, altitude, weight at the end.
    pub final_mach: f64,
    /// Altitude at the end, ft.
    pub final_alt_ft: f64,
    /// Weight at the end, lb.
    pub final_weight_lb: f64,
    /// Envelope actually flown: `[min, max]` of Mach, altitude ft, weight lb, alpha deg.
    pub mach_range: [f64; 2],
    /// Altitude range, ft.
    pub alt_range_ft: [f64; 2],
    /// Weight range, lb.
    pub weight_range_lb: [f64; 2],
    /// Angle-of-attack range, deg.
    pub alpha_range_deg: [f64; 2],
    /// Ticks on which the gain schedule clamped its point to the grid.
    pub schedule_clamped_ticks: u64,
}

/// Band powers of one signal, `[below 0.2 Hz, 0.2-4 Hz, above 4 Hz]`, unit^2.
#[derive(Debug, Clone, Serialize)]
pub struct BandPowers {
    /// Signal name with unit.
    pub signal: String,
    /// This run.
    pub run: [f64; 3],
    /// The nominal twin (same flight without noise or disturbance), if flown.
    pub nominal: Option<[f64; 3]>,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// `lockstep` or `realtime`.
    pub mode: String,
    /// Inner-loop controller.
    pub controller: String,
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
}

fn minmax(v: impl Iterator<Item = f64>) -> [f64; 2] {
    v.fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], x| {
        [a.min(x), b.max(x)]
    })
}

/// Overshoot past the final command, percent of the change (NaN without a change).
fn overshoot_pct(t: &[f64], y: &[f64], start_s: f64, from: f64, to: f64) -> f64 {
    let d = to - from;
    if d.abs() < 1e-9 {
        return f64::NAN;
    }
    let worst = t
        .iter()
        .zip(y)
        .filter(|(ti, _)| **ti >= start_s)
        .map(|(_, yi)| (yi - to) * d.signum())
        .fold(0.0f64, f64::max);
    100.0 * worst / d.abs()
}

/// Computes the summary of a run (plots and spectra are added by [`write_report`]).
pub fn summarize(scn: &Scenario, d: &FlightData) -> Summary {
    let a = Aligned::new(d);
    let t = &a.t_s;
    let prof = scn.command_profile();
    let i = &scn.initial;
    let cr = &scn.criteria;
    let (t_start, t_end) = if scn.profile.is_some() {
        (prof.start_s, prof.end_s())
    } else {
        (0.0, 0.0)
    };
    let mach = a.col(|x| x.mach);
    let alt = a.col(|x| x.alt_ft);
    let mut m = Metrics {
        alt_overshoot_pct: overshoot_pct(t, &alt, t_start, i.alt_ft, prof.alt_ft),
        mach_overshoot_pct: overshoot_pct(t, &mach, t_start, i.mach, prof.mach),
        ..Default::default()
    };
    // Errors against what guidance commanded, held onto the truth ticks.
    let mach_err: Vec<f64> = a
        .guidance
        .iter()
        .zip(&mach)
        .map(|(g, y)| g.mach_cmd - y)
        .collect();
    let alt_err: Vec<f64> = a
        .guidance
        .iter()
        .zip(&alt)
        .map(|(g, y)| g.alt_cmd_ft - y)
        .collect();
    let settle_from = t_end + cr.settle_s;
    let t_last = t.last().copied().unwrap_or(0.0);
    let window = t_last >= settle_from;
    let max_in = |e: &[f64]| {
        t.iter()
            .zip(e)
            .filter(|(ti, _)| **ti >= settle_from)
            .map(|(_, v)| v.abs())
            .fold(0.0f64, f64::max)
    };
    let last_out = |e: &[f64], band: f64| {
        t.iter()
            .zip(e)
            .filter(|(ti, v)| **ti >= t_end && v.abs() >= band)
            .map(|(ti, _)| ti - t_end)
            .fold(0.0f64, f64::max)
    };
    m.settled_max_mach_error = max_in(&mach_err);
    m.settled_max_alt_error_ft = max_in(&alt_err);
    m.mach_settling_s = last_out(&mach_err, cr.mach_error);
    m.alt_settling_s = last_out(&alt_err, cr.alt_error_ft);
    m.max_abs_beta_deg = a
        .truth
        .iter()
        .map(|x| x.beta_rad.abs().to_degrees())
        .fold(0.0, f64::max);
    m.max_abs_phi_deg = a
        .truth
        .iter()
        .map(|x| x.phi_rad.abs().to_degrees())
        .fold(0.0, f64::max);
    m.max_abs_theta_tracking_deg = a
        .refs
        .iter()
        .zip(a.truth)
        .map(|(r, x)| (r.theta_ref_rad - x.theta_rad).abs().to_degrees())
        .fold(0.0, f64::max);
    m.saturated_ticks = a.status.iter().filter(|s| s.saturation_flags != 0).count() as u64;
    m.schedule_clamped_ticks = a.status.iter().filter(|s| s.sched_clamped != 0).count() as u64;
    m.elevator_range_deg = minmax(a.commands.iter().map(|c| c.elevator_deg));
    m.aileron_range_deg = minmax(a.commands.iter().map(|c| c.aileron_deg));
    m.rudder_range_deg = minmax(a.commands.iter().map(|c| c.rudder_deg));
    m.equivalence_ratio_range = minmax(a.commands.iter().map(|c| c.equivalence_ratio));
    let first = a.truth.first().copied().unwrap_or_default();
    let last = a.truth.last().copied().unwrap_or_default();
    m.fuel_burnt_lb = first.weight_lb - last.weight_lb;
    m.integrated_fuel_flow_lb = a
        .truth
        .windows(2)
        .map(|w| {
            0.5 * (w[0].fuel_flow_lbps + w[1].fuel_flow_lbps)
                * (w[1].sim_time_ns - w[0].sim_time_ns) as f64
                * 1e-9
        })
        .sum();
    m.fuel_mismatch_pct = if m.integrated_fuel_flow_lb > 0.0 {
        100.0 * (m.fuel_burnt_lb - m.integrated_fuel_flow_lb).abs() / m.integrated_fuel_flow_lb
    } else {
        f64::NAN
    };
    m.weight_increase_ticks = a
        .truth
        .windows(2)
        .filter(|w| w[1].weight_lb > w[0].weight_lb)
        .count() as u64;
    let psi0 = first.psi_rad;
    let (s0, c0) = psi0.sin_cos();
    let cross =
        |x: &PlantState| -(x.north_ft - first.north_ft) * s0 + (x.east_ft - first.east_ft) * c0;
    m.lateral_drift_ft = a.truth.iter().map(|x| cross(x).abs()).fold(0.0, f64::max);
    m.final_cross_track_ft = cross(&last);
    m.downrange_ft = (last.north_ft - first.north_ft) * c0 + (last.east_ft - first.east_ft) * s0;
    m.final_mach = last.mach;
    m.final_alt_ft = last.alt_ft;
    m.final_weight_lb = last.weight_lb;
    m.mach_range = minmax(mach.iter().copied());
    m.alt_range_ft = minmax(alt.iter().copied());
    m.weight_range_lb = minmax(a.truth.iter().map(|x| x.weight_lb));
    m.alpha_range_deg = minmax(a.truth.iter().map(|x| x.alpha_rad.to_degrees()));

    let grid = controller::schedule::grid::Grid::table6();
    let bounds = |v: &[f64]| [v[0], v[v.len() - 1]];
    let (gm, gw, gh) = (
        bounds(&grid.mach),
        bounds(&grid.weight_lb),
        bounds(&grid.alt_ft),
    );
    let finite = a
        .truth
        .iter()
        .all(|x| x.state_vector().iter().all(|v| v.is_finite()) && x.mach.is_finite());
    let inside = a
        .truth
        .iter()
        .filter(|x| {
            !(x.mach >= gm[0]
                && x.mach <= gm[1]
                && x.weight_lb >= gw[0]
                && x.weight_lb <= gw[1]
                && x.alt_ft >= gh[0]
                && x.alt_ft <= gh[1])
        })
        .count();
    let mut checks = Vec::new();
    let mut check =
        |name: &str, value: f64, limit: f64, evaluated: bool, pass: bool, detail: String| {
            checks.push(Check {
                name: name.into(),
                value,
                limit,
                evaluated,
                pass: evaluated && pass,
                detail,
            });
        };
    check(
        "finite",
        if finite { 0.0 } else { 1.0 },
        0.0,
        true,
        finite,
        if finite {
            "every state finite".into()
        } else {
            "non-finite states".into()
        },
    );
    check(
        "envelope",
        inside as f64,
        0.0,
        true,
        inside == 0,
        format!(
            "{inside} samples outside Mach {}-{}, {}-{} lb, {}-{} ft (flown: Mach {:.3}-{:.3}, {:.0}-{:.0} lb, {:.0}-{:.0} ft)",
            gm[0], gm[1], gw[0], gw[1], gh[0], gh[1], m.mach_range[0], m.mach_range[1], m.weight_range_lb[0], m.weight_range_lb[1], m.alt_range_ft[0], m.alt_range_ft[1]
        ),
    );
    for (name, v, lim) in [
        (
            "alt_overshoot_pct",
            m.alt_overshoot_pct,
            cr.alt_overshoot_pct,
        ),
        (
            "mach_overshoot_pct",
            m.mach_overshoot_pct,
            cr.mach_overshoot_pct,
        ),
    ] {
        let ev = v.is_finite();
        check(
            name,
            v,
            lim,
            ev,
            v <= lim,
            if ev {
                format!("{v:.3} % of the commanded change (limit {lim} %)")
            } else {
                "no commanded change".into()
            },
        );
    }
    let win = if window {
        format!(
            "from t = {settle_from:.0} s ({} s after the command ends) to the end",
            cr.settle_s
        )
    } else {
        format!("not evaluated: the run ends at {t_last:.0} s, before t = {settle_from:.0} s")
    };
    check(
        "settled_mach_error",
        m.settled_max_mach_error,
        cr.mach_error,
        window,
        m.settled_max_mach_error < cr.mach_error,
        format!("max |Mach error| {:.5} {win}", m.settled_max_mach_error),
    );
    check(
        "settled_alt_error_ft",
        m.settled_max_alt_error_ft,
        cr.alt_error_ft,
        window,
        m.settled_max_alt_error_ft < cr.alt_error_ft,
        format!(
            "max |altitude error| {:.1} ft {win}",
            m.settled_max_alt_error_ft
        ),
    );
    check(
        "max_abs_beta_deg",
        m.max_abs_beta_deg,
        cr.beta_deg,
        true,
        m.max_abs_beta_deg < cr.beta_deg,
        format!("max |beta| {:.4} deg over the run", m.max_abs_beta_deg),
    );
    check(
        "max_abs_phi_deg",
        m.max_abs_phi_deg,
        cr.phi_deg,
        true,
        m.max_abs_phi_deg < cr.phi_deg,
        format!("max |phi| {:.4} deg over the run", m.max_abs_phi_deg),
    );
    check(
        "saturation",
        m.saturated_ticks as f64,
        0.0,
        cr.no_saturation,
        m.saturated_ticks == 0,
        format!(
            "{} saturated ticks; elevator {:.2}..{:.2} deg, aileron {:.3}..{:.3} deg, rudder {:.3}..{:.3} deg, equivalence ratio {:.3}..{:.3}",
            m.saturated_ticks, m.elevator_range_deg[0], m.elevator_range_deg[1], m.aileron_range_deg[0], m.aileron_range_deg[1], m.rudder_range_deg[0], m.rudder_range_deg[1], m.equivalence_ratio_range[0], m.equivalence_ratio_range[1]
        ),
    );
    let fuel_ok = m.weight_increase_ticks == 0
        && m.fuel_mismatch_pct.is_finite()
        && m.fuel_mismatch_pct < 1.0;
    check(
        "weight_vs_fuel_flow",
        m.fuel_mismatch_pct,
        1.0,
        true,
        fuel_ok,
        format!(
            "weight fell {:.1} lb; integrated fuel flow {:.1} lb ({:.4} % apart); weight rose on {} ticks",
            m.fuel_burnt_lb, m.integrated_fuel_flow_lb, m.fuel_mismatch_pct, m.weight_increase_ticks
        ),
    );
    let pass = checks.iter().filter(|c| c.evaluated).all(|c| c.pass);
    Summary {
        scenario: scn.name.clone(),
        mode: match scn.mode {
            Mode::Lockstep => "lockstep".into(),
            Mode::Realtime => "realtime".into(),
        },
        controller: scn.controller.clone(),
        guidance: scn.guidance.law.clone(),
        disturbed: scn.sensors.is_active(),
        simulated_s: t_last - t.first().copied().unwrap_or(0.0),
        samples: a.truth.len(),
        command_window_s: [t_start, t_end],
        pass,
        checks,
        metrics: m,
        spectra: Vec::new(),
        wall_s: None,
        speedup: None,
        realtime: None,
        plots: Vec::new(),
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

/// Signals whose spectra the report shows: (name with unit, from truth or command).
type Sig = (&'static str, fn(&PlantState, &SurfaceCommand) -> f64);
const OUTPUT_SIGNALS: [Sig; 4] = [
    ("phi (deg)", |x, _| x.phi_rad.to_degrees()),
    ("theta (deg)", |x, _| x.theta_rad.to_degrees()),
    ("beta (deg)", |x, _| x.beta_rad.to_degrees()),
    ("Mach", |x, _| x.mach),
];
const SURFACE_SIGNALS: [Sig; 4] = [
    ("aileron (deg)", |_, c| c.aileron_deg),
    ("elevator (deg)", |_, c| c.elevator_deg),
    ("rudder (deg)", |_, c| c.rudder_deg),
    ("equivalence ratio", |_, c| c.equivalence_ratio),
];

fn signal(a: &Aligned, f: fn(&PlantState, &SurfaceCommand) -> f64) -> Vec<f64> {
    a.truth
        .iter()
        .zip(&a.commands)
        .map(|(x, c)| f(x, c))
        .collect()
}

/// Welch segment: ~41 s at 100 Hz, resolving 0.025 Hz.
const PSD_SEGMENT: usize = 4096;
const BANDS_HZ: [(f64, f64); 3] = [(0.0, 0.2), (0.2, 4.0), (4.0, f64::INFINITY)];

fn sample_rate_hz(a: &Aligned) -> f64 {
    match (a.t_s.first(), a.t_s.get(1)) {
        (Some(x), Some(y)) if y > x => 1.0 / (y - x),
        _ => 100.0,
    }
}

/// Writes `dir/summary.json`, `dir/summary.md` and the plots; `nominal` is the same
/// flight without noise or disturbance, for the spectra of a disturbed run.
pub fn write_report(
    dir: &Path,
    scn: &Scenario,
    d: &FlightData,
    nominal: Option<&FlightData>,
    mut summary: Summary,
) -> Result<Summary, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let a = Aligned::new(d);
    let an = nominal.map(Aligned::new);
    let fs = sample_rate_hz(&a);
    let mut spectra_out = Vec::new();
    let mut spectra_sur = Vec::new();
    for (set, out) in [
        (&OUTPUT_SIGNALS, &mut spectra_out),
        (&SURFACE_SIGNALS, &mut spectra_sur),
    ] {
        for (name, f) in set.iter() {
            let p = psd::welch(&signal(&a, *f), fs, PSD_SEGMENT);
            let pn = an
                .as_ref()
                .map(|n| psd::welch(&signal(n, *f), sample_rate_hz(n), PSD_SEGMENT));
            summary.spectra.push(BandPowers {
                signal: name.to_string(),
                run: BANDS_HZ.map(|(lo, hi)| p.band_power(lo, hi)),
                nominal: pn
                    .as_ref()
                    .map(|q| BANDS_HZ.map(|(lo, hi)| q.band_power(lo, hi))),
            });
            out.push((name.to_string(), p, pn));
        }
    }
    summary.plots = plots(dir, scn, &a, &spectra_out, &spectra_sur)?;
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    let jp = dir.join("summary.json");
    std::fs::write(&jp, json + "\n").map_err(|e| format!("{}: {e}", jp.display()))?;
    let mp = dir.join("summary.md");
    std::fs::write(&mp, markdown(&summary)).map_err(|e| format!("{}: {e}", mp.display()))?;
    Ok(summary)
}

fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        "n/a".into()
    } else if v == 0.0 || (v.abs() >= 0.01 && v.abs() < 1e6) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

fn markdown(s: &Summary) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# {} — {}\n",
        s.scenario,
        if s.pass { "PASS" } else { "FAIL" }
    );
    let _ = writeln!(
        o,
        "{} run, controller `{}`, guidance `{}`{}; {:.1} s simulated, {} samples; command from {:.0} s to {:.0} s.",
        s.mode,
        s.controller,
        s.guidance,
        if s.disturbed { ", with sensor noise and disturbances" } else { "" },
        s.simulated_s,
        s.samples,
        s.command_window_s[0],
        s.command_window_s[1]
    );
    if let (Some(w), Some(x)) = (s.wall_s, s.speedup) {
        let _ = writeln!(o, "\nWall time {w:.2} s ({x:.1}x real time).");
    }
    let _ = writeln!(o, "\n## Pass criteria\n\n| check | value | limit | result | detail |\n|---|---:|---:|---|---|");
    for c in &s.checks {
        let r = if !c.evaluated {
            "not evaluated"
        } else if c.pass {
            "pass"
        } else {
            "**FAIL**"
        };
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} |",
            c.name,
            fmt_num(c.value),
            fmt_num(c.limit),
            r,
            c.detail.replace('|', "\\|")
        );
    }
    let m = &s.metrics;
    let _ = writeln!(o, "\n## Figures\n\n| figure | value |\n|---|---:|");
    for (k, v) in [
        ("final Mach", m.final_mach),
        ("final altitude (ft)", m.final_alt_ft),
        ("final weight (lb)", m.final_weight_lb),
        ("Mach settling after command end (s)", m.mach_settling_s),
        ("altitude settling after command end (s)", m.alt_settling_s),
        (
            "max theta tracking error, ref - theta (deg)",
            m.max_abs_theta_tracking_deg,
        ),
        ("fuel burnt (lb)", m.fuel_burnt_lb),
        ("lateral drift, max cross-track (ft)", m.lateral_drift_ft),
        ("final cross-track (ft)", m.final_cross_track_ft),
        ("downrange (ft)", m.downrange_ft),
        ("schedule clamped ticks", m.schedule_clamped_ticks as f64),
    ] {
        let _ = writeln!(o, "| {k} | {} |", fmt_num(v));
    }
    if !s.faults.is_empty() {
        let _ = writeln!(o, "\n## Faults\n");
        for f in &s.faults {
            let _ = writeln!(o, "- {f}");
        }
    }
    if let Some(rt) = &s.realtime {
        let _ = writeln!(
            o,
            "\n## Real-time loops\n\n```json\n{}\n```",
            serde_json::to_string_pretty(rt).unwrap_or_default()
        );
    }
    if !s.spectra.is_empty() {
        let _ = writeln!(o, "\n## Spectral band power (unit^2)\n\n| signal | < 0.2 Hz | 0.2-4 Hz | > 4 Hz | nominal < 0.2 Hz | nominal 0.2-4 Hz | nominal > 4 Hz |\n|---|---:|---:|---:|---:|---:|---:|");
        for b in &s.spectra {
            let n =
                b.nominal
                    .map(|n| n.map(fmt_num))
                    .unwrap_or(["-".into(), "-".into(), "-".into()]);
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} | {} | {} | {} |",
                b.signal,
                fmt_num(b.run[0]),
                fmt_num(b.run[1]),
                fmt_num(b.run[2]),
                n[0],
                n[1],
                n[2]
            );
        }
    }
    let _ = writeln!(o, "\n## Plots\n");
    for p in &s.plots {
        let _ = writeln!(o, "![{p}]({p})");
    }
    o
}

type SpecRow = (String, psd::Psd, Option<psd::Psd>);

fn line<'a>(label: &'a str, y: &'a [f64], k: usize, dashed: bool) -> crate::plot::Series<'a> {
    let c = crate::plot::PALETTE;
    crate::plot::Series {
        label,
        y,
        color: c[k % c.len()],
        dashed,
    }
}

fn plots(
    dir: &Path,
    scn: &Scenario,
    a: &Aligned,
    so: &[SpecRow],
    ss: &[SpecRow],
) -> Result<Vec<String>, String> {
    use crate::plot::{path_panels, spectra_panels, time_panels, Panel, Spectrum, PALETTE};
    crate::plot::register_font(None)?;
    let t = &a.t_s;
    let mut files = Vec::new();
    let mut emit = |name: &str| -> PathBuf {
        files.push(name.to_string());
        dir.join(name)
    };
    let deg = |f: fn(&PlantState) -> f64| a.col(move |x| f(x).to_degrees());
    let g = &a.guidance;
    let r = &a.refs;
    let c = &a.commands;
    let col_g = |f: fn(&GuidanceCommand) -> f64| g.iter().map(f).collect::<Vec<f64>>();
    let col_r = |f: fn(&InnerLoopRef) -> f64| r.iter().map(f).collect::<Vec<f64>>();
    let col_c = |f: fn(&SurfaceCommand) -> f64| c.iter().map(f).collect::<Vec<f64>>();
    let title = |what: &str| format!("{} — {what}", scn.name);

    // Figure 33 (and 34 for the long run): commanded vs flown Mach and altitude.
    let (mach, alt) = (a.col(|x| x.mach), a.col(|x| x.alt_ft));
    let (mc, hc) = (col_g(|x| x.mach_cmd), col_g(|x| x.alt_cmd_ft));
    let (betac, psic) = (
        col_g(|x| x.beta_cmd_rad.to_degrees()),
        col_g(|x| x.heading_cmd_rad.to_degrees()),
    );
    let (beta, psi, phi, theta) = (
        deg(|x| x.beta_rad),
        deg(|x| x.psi_rad),
        deg(|x| x.phi_rad),
        deg(|x| x.theta_rad),
    );
    time_panels(
        &emit("outer_loop.png"),
        &title("outer loop: commands vs outputs (Fig. 33)"),
        t,
        &[
            Panel {
                ylabel: "Mach",
                series: vec![
                    line("Mach cmd", &mc, 1, true),
                    line("Mach", &mach, 0, false),
                ],
            },
            Panel {
                ylabel: "altitude (ft)",
                series: vec![line("alt cmd", &hc, 1, true), line("alt", &alt, 0, false)],
            },
            Panel {
                ylabel: "beta (deg)",
                series: vec![
                    line("beta cmd", &betac, 1, true),
                    line("beta", &beta, 0, false),
                ],
            },
            Panel {
                ylabel: "psi (deg)",
                series: vec![line("psi cmd", &psic, 1, true), line("psi", &psi, 0, false)],
            },
        ],
    )?;
    // Figure 32: inner-loop references vs outputs.
    let (phir, thetar, betar, machr) = (
        col_r(|x| x.phi_ref_rad.to_degrees()),
        col_r(|x| x.theta_ref_rad.to_degrees()),
        col_r(|x| x.beta_ref_rad.to_degrees()),
        col_r(|x| x.mach_ref),
    );
    time_panels(
        &emit("inner_loop.png"),
        &title("inner loop: references vs outputs (Fig. 32)"),
        t,
        &[
            Panel {
                ylabel: "phi (deg)",
                series: vec![line("phi ref", &phir, 1, true), line("phi", &phi, 0, false)],
            },
            Panel {
                ylabel: "theta (deg)",
                series: vec![
                    line("theta ref", &thetar, 1, true),
                    line("theta", &theta, 0, false),
                ],
            },
            Panel {
                ylabel: "beta (deg)",
                series: vec![
                    line("beta ref", &betar, 1, true),
                    line("beta", &beta, 0, false),
                ],
            },
            Panel {
                ylabel: "Mach",
                series: vec![
                    line("Mach ref", &machr, 1, true),
                    line("Mach", &mach, 0, false),
                ],
            },
        ],
    )?;
    // Figure 35: surfaces.
    let (ail, ele, rud, er, le, re) = (
        col_c(|x| x.aileron_deg),
        col_c(|x| x.elevator_deg),
        col_c(|x| x.rudder_deg),
        col_c(|x| x.equivalence_ratio),
        col_c(|x| x.left_elevon_deg),
        col_c(|x| x.right_elevon_deg),
    );
    time_panels(
        &emit("surfaces.png"),
        &title("control surfaces (Fig. 35)"),
        t,
        &[
            Panel {
                ylabel: "aileron (deg)",
                series: vec![line("aileron", &ail, 0, false)],
            },
            Panel {
                ylabel: "elevator (deg)",
                series: vec![line("elevator", &ele, 0, false)],
            },
            Panel {
                ylabel: "elevons (deg)",
                series: vec![line("left", &le, 0, false), line("right", &re, 1, true)],
            },
            Panel {
                ylabel: "rudder (deg)",
                series: vec![line("rudder", &rud, 0, false)],
            },
            Panel {
                ylabel: "equivalence ratio",
                series: vec![line("equivalence ratio", &er, 0, false)],
            },
        ],
    )?;
    // Figures 36-38: body and stability-axis angles.
    time_panels(
        &emit("body_angles.png"),
        &title("body-axis angles (Figs. 36, 38)"),
        t,
        &[
            Panel {
                ylabel: "phi (deg)",
                series: vec![line("phi", &phi, 0, false)],
            },
            Panel {
                ylabel: "theta (deg)",
                series: vec![line("theta", &theta, 0, false)],
            },
            Panel {
                ylabel: "psi (deg)",
                series: vec![line("psi", &psi, 0, false)],
            },
        ],
    )?;
    let (alpha, gamma) = (deg(|x| x.alpha_rad), deg(|x| x.gamma_rad));
    time_panels(
        &emit("stability_angles.png"),
        &title("stability-axis angles (Figs. 37, 38)"),
        t,
        &[
            Panel {
                ylabel: "alpha (deg)",
                series: vec![line("alpha", &alpha, 0, false)],
            },
            Panel {
                ylabel: "beta (deg)",
                series: vec![line("beta", &beta, 0, false)],
            },
            Panel {
                ylabel: "gamma (deg)",
                series: vec![line("gamma", &gamma, 0, false)],
            },
        ],
    )?;
    // Figures 39-40: angular rates.
    let (p, q, rr) = (deg(|x| x.p_radps), deg(|x| x.q_radps), deg(|x| x.r_radps));
    time_panels(
        &emit("rates.png"),
        &title("angular rates (Figs. 39, 40)"),
        t,
        &[
            Panel {
                ylabel: "p (deg/s)",
                series: vec![line("p", &p, 0, false)],
            },
            Panel {
                ylabel: "q (deg/s)",
                series: vec![line("q", &q, 0, false)],
            },
            Panel {
                ylabel: "r (deg/s)",
                series: vec![line("r", &rr, 0, false)],
            },
        ],
    )?;
    // Figure 41: body velocities.
    let (u, v, w) = (a.col(|x| x.u_fps), a.col(|x| x.v_fps), a.col(|x| x.w_fps));
    time_panels(
        &emit("velocities.png"),
        &title("body velocities (Fig. 41)"),
        t,
        &[
            Panel {
                ylabel: "u (ft/s)",
                series: vec![line("u", &u, 0, false)],
            },
            Panel {
                ylabel: "v (ft/s)",
                series: vec![line("v", &v, 0, false)],
            },
            Panel {
                ylabel: "w (ft/s)",
                series: vec![line("w", &w, 0, false)],
            },
        ],
    )?;
    // Figure 42: position.
    let (n, e) = (a.col(|x| x.north_ft), a.col(|x| x.east_ft));
    time_panels(
        &emit("position.png"),
        &title("position (Fig. 42)"),
        t,
        &[
            Panel {
                ylabel: "north (ft)",
                series: vec![line("north", &n, 0, false)],
            },
            Panel {
                ylabel: "east (ft)",
                series: vec![line("east", &e, 0, false)],
            },
            Panel {
                ylabel: "altitude (ft)",
                series: vec![line("altitude", &alt, 0, false)],
            },
        ],
    )?;
    // Figure 43: mass properties and thrust.
    let (wt, xcg, ixx, iyy, izz, thr, ff) = (
        a.col(|x| x.weight_lb),
        a.col(|x| x.x_cg_ft),
        a.col(|x| x.ixx_slug_ft2),
        a.col(|x| x.iyy_slug_ft2),
        a.col(|x| x.izz_slug_ft2),
        a.col(|x| x.thrust_lbf),
        a.col(|x| x.fuel_flow_lbps),
    );
    time_panels(
        &emit("mass_properties.png"),
        &title("mass properties and thrust (Fig. 43)"),
        t,
        &[
            Panel {
                ylabel: "weight (lb)",
                series: vec![line("weight", &wt, 0, false)],
            },
            Panel {
                ylabel: "x_cg (ft)",
                series: vec![line("x_cg", &xcg, 0, false)],
            },
            Panel {
                ylabel: "inertia (slug ft^2)",
                series: vec![
                    line("Ixx", &ixx, 0, false),
                    line("Iyy", &iyy, 1, false),
                    line("Izz", &izz, 2, false),
                ],
            },
            Panel {
                ylabel: "thrust (lbf)",
                series: vec![line("thrust", &thr, 0, false)],
            },
            Panel {
                ylabel: "fuel flow (lb/s)",
                series: vec![line("fuel flow", &ff, 0, false)],
            },
        ],
    )?;
    // Figure 44: the scheduling point's path through the grid.
    let grid = controller::schedule::grid::Grid::table6();
    let s = &a.status;
    let path_mh: Vec<(f64, f64)> = s.iter().map(|x| (x.sched_mach, x.sched_alt_ft)).collect();
    let path_mw: Vec<(f64, f64)> = s
        .iter()
        .map(|x| (x.sched_mach, x.sched_weight_lb))
        .collect();
    let path_wh: Vec<(f64, f64)> = s
        .iter()
        .map(|x| (x.sched_weight_lb, x.sched_alt_ft))
        .collect();
    let cross = |xs: &[f64], ys: &[f64]| {
        xs.iter()
            .flat_map(|x| ys.iter().map(move |y| (*x, *y)))
            .collect::<Vec<_>>()
    };
    if s.iter().any(|x| x.sched_mach != 0.0) {
        path_panels(
            &emit("schedule_path.png"),
            &title("scheduling point through the Mach/weight/altitude grid (Fig. 44)"),
            &[
                (
                    "Mach".into(),
                    "altitude (ft)".into(),
                    cross(&grid.mach, &grid.alt_ft),
                    path_mh,
                ),
                (
                    "Mach".into(),
                    "weight (lb)".into(),
                    cross(&grid.mach, &grid.weight_lb),
                    path_mw,
                ),
                (
                    "weight (lb)".into(),
                    "altitude (ft)".into(),
                    cross(&grid.weight_lb, &grid.alt_ft),
                    path_wh,
                ),
            ],
        )?;
    }
    // Figures 45-48: spectra, this run against its nominal twin.
    for (name, rows, what) in [
        ("psd_outputs.png", so, "outputs (Figs. 45, 46)"),
        ("psd_surfaces.png", ss, "surfaces (Figs. 47, 48)"),
    ] {
        let panels: Vec<(String, Vec<Spectrum>)> = rows
            .iter()
            .map(|(sig, p, pn)| {
                let mut v = vec![Spectrum {
                    label: if pn.is_some() { "this run" } else { "run" },
                    f_hz: &p.f_hz,
                    psd: &p.psd,
                    color: PALETTE[1],
                }];
                if let Some(q) = pn {
                    v.push(Spectrum {
                        label: "nominal",
                        f_hz: &q.f_hz,
                        psd: &q.psd,
                        color: PALETTE[0],
                    });
                }
                (format!("PSD {sig}^2/Hz"), v)
            })
            .collect();
        spectra_panels(
            &emit(name),
            &title(&format!("power spectral density of the {what}")),
            &panels,
        )?;
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overshoot_is_measured_past_the_final_command_in_its_direction() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let up = overshoot_pct(&t, &[0.0, 5.0, 10.2, 10.0], 0.0, 0.0, 10.0);
        assert!((up - 2.0).abs() < 1e-9, "{up}");
        let down = overshoot_pct(&t, &[10.0, 5.0, -0.5, 0.0], 0.0, 10.0, 0.0);
        assert!((down - 5.0).abs() < 1e-9, "{down}");
        assert!(overshoot_pct(&t, &[1.0; 4], 0.0, 1.0, 1.0).is_nan());
    }

    #[test]
    fn hold_samples_the_latest_value_at_each_time() {
        let s = [(0u64, 1.0), (10, 2.0), (30, 3.0)];
        let at = [0, 5, 10, 29, 30, 100];
        let v: Vec<f64> = hold(&s, |x| x.0, &at).iter().map(|x| x.1).collect();
        assert_eq!(v, [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]);
    }
}
