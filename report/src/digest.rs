//! Every figure of a flight folded tick by tick, so a flight of any length is judged in
//! bounded memory: the metrics, the criteria's inputs, the switch table, the spectra, and
//! the rows the time-history plots draw (every tick up to [`PLOT_ROWS`], then every
//! second, fourth, ... tick).
//!
//! The folds do the arithmetic of the batch definitions in the same order, so a flight
//! judged from the log and from memory gets the same numbers, bit for bit.

use crate::data::Aligned;
use crate::metrics::{command_window, Metrics};
use crate::psd::{Psd, WelchStream};
use crate::stream::{Tick, TickSink};
use bus_schema::{arbitration, fault_code, role, severity, Arbitration, Fault, PlantState};
use controller::schedule::Grid;
use ghv_flight::scenario::Scenario;
use serde::Serialize;

/// Most rows the time-history plots keep (a 1,000 s flight at 100 Hz is drawn tick by tick).
pub const PLOT_ROWS: usize = 100_000;

/// Welch segment: ~41 s at 100 Hz, resolving 0.025 Hz.
pub(crate) const PSD_SEGMENT: usize = 4096;

/// Signals whose spectra the report shows: (name with unit, from the tick).
type Sig = (&'static str, fn(&Tick) -> f64);
/// The outputs, then the surfaces.
pub(crate) const SIGNALS: [Sig; 8] = [
    ("phi (deg)", |t| t.truth.phi_rad.to_degrees()),
    ("theta (deg)", |t| t.truth.theta_rad.to_degrees()),
    ("beta (deg)", |t| t.truth.beta_rad.to_degrees()),
    ("Mach", |t| t.truth.mach),
    ("aileron (deg)", |t| t.command.aileron_deg),
    ("elevator (deg)", |t| t.command.elevator_deg),
    ("rudder (deg)", |t| t.command.rudder_deg),
    ("equivalence ratio", |t| t.command.equivalence_ratio),
];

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

/// `[min, max]` folded.
#[derive(Debug, Clone, Copy)]
struct Range([f64; 2]);

impl Default for Range {
    fn default() -> Self {
        Range([f64::INFINITY, f64::NEG_INFINITY])
    }
}

impl Range {
    fn add(&mut self, x: f64) {
        self.0 = [self.0[0].min(x), self.0[1].max(x)];
    }
}

/// Keeps every `stride`-th tick as plot columns, halving itself when full.
#[derive(Debug, Default)]
struct Decimator {
    rows: Aligned,
    stride: u64,
    seen: u64,
    last: Option<Tick>,
}

impl Decimator {
    fn push(&mut self, t: &Tick) {
        if self.stride == 0 {
            self.stride = 1;
        }
        if self.seen.is_multiple_of(self.stride) {
            if self.rows.t_s.len() == PLOT_ROWS {
                self.rows.keep_every_other();
                self.stride *= 2;
            }
            if self.seen.is_multiple_of(self.stride) {
                self.rows.push(t);
            }
        }
        self.seen += 1;
        self.last = Some(*t);
    }

    /// The kept rows, ending with the last tick.
    fn finish(mut self) -> Aligned {
        if let Some(l) = self.last {
            if !(self.seen - 1).is_multiple_of(self.stride) {
                self.rows.push(&l);
            }
        }
        self.rows
    }
}

/// The fold of one flight.
pub(crate) struct Digest {
    // The scenario's windows and commands.
    t_start: f64,
    t_end: f64,
    settle_from: f64,
    alt: (f64, f64),
    mach: (f64, f64),
    mach_band: f64,
    alt_band_ft: f64,
    bus_hz: f64,
    envelope: Option<[[f64; 2]; 3]>,
    outside_grid: u64,
    // Counts and ends.
    samples: u64,
    t_first: Option<f64>,
    t_second: Option<f64>,
    first: Option<PlantState>,
    prev: Option<PlantState>,
    finite: bool,
    m: Metrics,
    worst_alt: f64,
    worst_mach: f64,
    ranges: [Range; 8],
    fuel_flow_lb: f64,
    // The arbiter.
    arbitration: bool,
    failsafe_ticks: u64,
    prev_arb: Option<Arbitration>,
    switches: Vec<SwitchRow>,
    open_switch: usize,
    // Spectra and plots.
    welch: Vec<WelchStream>,
    plot: Option<Decimator>,
    // The span the log misses, from history.csv.
    logged: Option<PlantState>,
    gap: Option<[f64; 2]>,
    gap_ticks: u64,
    plot_held: Tick,
}

/// What the fold of a flight found.
pub struct Digested {
    /// The figures (the fault figures are [`Digested::fault_figures`]).
    pub metrics: Metrics,
    /// Every state finite.
    pub finite: bool,
    /// Ticks outside the gain schedule's grid box.
    pub outside_grid: u64,
    /// Simulated time of the first and last tick, s.
    pub t_s: [f64; 2],
    /// Ticks.
    pub samples: u64,
    /// The switch table.
    pub switches: Vec<SwitchRow>,
    /// Spectra of [`SIGNALS`], in order.
    pub spectra: Vec<Psd>,
    /// The rows the time-history plots draw (none when not asked for).
    pub plot: Aligned,
    arbitration: bool,
    failsafe_ticks: u64,
    bus_hz: f64,
    /// Simulated time of the last tick the log holds, s.
    pub logged_to_s: f64,
    /// The span the log misses and `history.csv` filled, first and last tick, s.
    pub gap: Option<[f64; 2]>,
    /// Ticks of that span.
    pub gap_ticks: u64,
}

impl Digest {
    /// A fold for a flight of `scn` on the gain schedule `grid` (its box is a criterion);
    /// `plot`: keep the rows the plots draw (a nominal twin needs only its spectra).
    pub fn new(scn: &Scenario, grid: Option<&Grid>, plot: bool) -> Self {
        let bounds = |v: &[f64]| [v[0], v[v.len() - 1]];
        let prof = scn.command_profile();
        let (t_start, t_end) = command_window(scn);
        Self {
            t_start,
            t_end,
            settle_from: t_end + scn.criteria.settle_s,
            alt: (scn.initial.alt_ft, prof.alt_ft),
            mach: (scn.initial.mach, prof.mach),
            mach_band: scn.criteria.mach_error,
            alt_band_ft: scn.criteria.alt_error_ft,
            bus_hz: f64::from(scn.rates.bus_hz),
            envelope: grid.map(|g| [bounds(&g.mach), bounds(&g.weight_lb), bounds(&g.alt_ft)]),
            outside_grid: 0,
            samples: 0,
            t_first: None,
            t_second: None,
            first: None,
            prev: None,
            finite: true,
            m: Metrics::default(),
            worst_alt: 0.0,
            worst_mach: 0.0,
            ranges: [Range::default(); 8],
            fuel_flow_lb: -0.0,
            arbitration: false,
            failsafe_ticks: 0,
            prev_arb: None,
            switches: Vec::new(),
            open_switch: 0,
            welch: SIGNALS
                .iter()
                .map(|_| WelchStream::new(PSD_SEGMENT))
                .collect(),
            plot: plot.then(Decimator::default),
            logged: None,
            gap: None,
            gap_ticks: 0,
            plot_held: Tick::default(),
        }
    }

    /// Ends the fold.
    pub fn finish(self) -> Digested {
        let mut m = self.m;
        let overshoot = |worst: f64, (from, to): (f64, f64)| {
            let d = to - from;
            if d.abs() < 1e-9 {
                f64::NAN
            } else {
                100.0 * worst / d.abs()
            }
        };
        m.alt_overshoot_pct = overshoot(self.worst_alt, self.alt);
        m.mach_overshoot_pct = overshoot(self.worst_mach, self.mach);
        let r = self.ranges.map(|r| r.0);
        m.mach_range = r[0];
        m.alt_range_ft = r[1];
        m.weight_range_lb = r[2];
        m.alpha_range_deg = r[3];
        m.elevator_range_deg = r[4];
        m.aileron_range_deg = r[5];
        m.rudder_range_deg = r[6];
        m.equivalence_ratio_range = r[7];
        let first = self.first.unwrap_or_default();
        let last = self.prev.unwrap_or_default();
        // The fuel flow is in the log only: the weight it is held to is the logged one.
        let logged = self.logged.or(self.prev).unwrap_or_default();
        m.fuel_burnt_lb = first.weight_lb - logged.weight_lb;
        m.integrated_fuel_flow_lb = self.fuel_flow_lb;
        m.fuel_mismatch_pct = if m.integrated_fuel_flow_lb > 0.0 {
            100.0 * (m.fuel_burnt_lb - m.integrated_fuel_flow_lb).abs() / m.integrated_fuel_flow_lb
        } else {
            f64::NAN
        };
        m.final_mach = last.mach;
        m.final_alt_ft = last.alt_ft;
        m.final_weight_lb = last.weight_lb;
        let (s0, c0) = first.psi_rad.sin_cos();
        m.final_cross_track_ft = cross_track(&first, &last, s0, c0);
        m.downrange_ft =
            (last.north_ft - first.north_ft) * c0 + (last.east_ft - first.east_ft) * s0;
        let fs = match (self.t_first, self.t_second) {
            (Some(x), Some(y)) if y > x => 1.0 / (y - x),
            _ => 100.0,
        };
        Digested {
            metrics: m,
            finite: self.finite,
            outside_grid: self.outside_grid,
            t_s: [
                self.t_first.unwrap_or(0.0),
                self.prev.map_or(0.0, |x| x.sim_time_ns as f64 * 1e-9),
            ],
            samples: self.samples,
            switches: self.switches,
            spectra: self.welch.into_iter().map(|w| w.finish(fs)).collect(),
            plot: self.plot.map(Decimator::finish).unwrap_or_default(),
            arbitration: self.arbitration,
            failsafe_ticks: self.failsafe_ticks,
            bus_hz: self.bus_hz,
            logged_to_s: logged.sim_time_ns as f64 * 1e-9,
            gap: self.gap,
            gap_ticks: self.gap_ticks,
        }
    }

    /// The simulated time of the last tick folded, ns (none yet: `None`).
    pub fn last_ns(&self) -> Option<u64> {
        self.prev.map(|x| x.sim_time_ns)
    }

    /// A tick the log misses, from `history.csv` (the truth and the applied surfaces):
    /// every figure of the truth and the surfaces takes it; the inner-loop references,
    /// the controller's status and the fuel flow are not in the history, so their figures
    /// stay on the logged span, and the settled errors take it only after the command
    /// window (the guidance's commands are then constant: the last logged ones, held).
    pub fn gap_tick(&mut self, x: &PlantState) {
        let t = x.sim_time_ns as f64 * 1e-9;
        if self.gap.is_none() {
            self.logged = self.prev;
        }
        let g = self.gap.get_or_insert([t, t]);
        g[1] = t;
        self.gap_ticks += 1;
        let held = self.plot_held;
        let k = Tick {
            truth: *x,
            guidance: held.guidance,
            refs: held.refs,
            command: bus_schema::SurfaceCommand {
                aileron_deg: x.applied_aileron_deg,
                elevator_deg: x.applied_elevator_deg,
                rudder_deg: x.applied_rudder_deg,
                equivalence_ratio: x.applied_equivalence_ratio,
                ..Default::default()
            },
            status: Default::default(),
        };
        self.tick(&k);
    }
}

fn cross_track(first: &PlantState, x: &PlantState, s0: f64, c0: f64) -> f64 {
    -(x.north_ft - first.north_ft) * s0 + (x.east_ft - first.east_ft) * c0
}

impl TickSink for Digest {
    fn arbitration(&mut self, a: &Arbitration) {
        self.arbitration = true;
        if a.active_slot == arbitration::NONE {
            self.failsafe_ticks += 1;
        }
        if let Some(p) = self.prev_arb {
            if a.switches > p.switches {
                let name = |code: u64| match code {
                    arbitration::PRIMARY => "primary",
                    arbitration::BACKUP => "backup",
                    _ => "none",
                };
                self.switches.push(SwitchRow {
                    t_s: a.sim_time_ns as f64 * 1e-9,
                    tick: a.seq,
                    from: name(p.active_slot).into(),
                    to: name(a.active_slot).into(),
                    cause: arbitration::reason_name(a.reason).into(),
                    elevator_jump_deg: a.last_elevator_jump_deg,
                    alt_error_after_ft: 0.0,
                    theta_error_after_deg: 0.0,
                });
            }
        }
        self.prev_arb = Some(*a);
    }

    fn tick(&mut self, k: &Tick) {
        let x = &k.truth;
        let t = k.t_s();
        self.samples += 1;
        match (self.t_first, self.t_second) {
            (None, _) => self.t_first = Some(t),
            (Some(_), None) => self.t_second = Some(t),
            _ => {}
        }
        let first = *self.first.get_or_insert(*x);
        self.finite &= x.state_vector().iter().all(|v| v.is_finite()) && x.mach.is_finite();
        if let Some([gm, gw, gh]) = self.envelope {
            let inside = x.mach >= gm[0]
                && x.mach <= gm[1]
                && x.weight_lb >= gw[0]
                && x.weight_lb <= gw[1]
                && x.alt_ft >= gh[0]
                && x.alt_ft <= gh[1];
            self.outside_grid += u64::from(!inside);
        }
        let m = &mut self.m;
        // Tracking.
        if t >= self.t_start {
            let sign = |(from, to): (f64, f64)| (to - from).signum();
            self.worst_alt = self.worst_alt.max((x.alt_ft - self.alt.1) * sign(self.alt));
            self.worst_mach = self
                .worst_mach
                .max((x.mach - self.mach.1) * sign(self.mach));
        }
        let in_gap = self.gap.is_some();
        // In the gap the guidance's commands are known only once they are constant.
        let commands_known = self.gap.is_none_or(|g| g[0] >= self.t_end);
        let mach_err = k.guidance.mach_cmd - x.mach;
        let alt_err = k.guidance.alt_cmd_ft - x.alt_ft;
        if t >= self.settle_from && commands_known {
            m.settled_max_mach_error = m.settled_max_mach_error.max(mach_err.abs());
            m.settled_max_alt_error_ft = m.settled_max_alt_error_ft.max(alt_err.abs());
        }
        if t >= self.t_end && commands_known {
            if mach_err.abs() >= self.mach_band {
                m.mach_settling_s = m.mach_settling_s.max(t - self.t_end);
            }
            if alt_err.abs() >= self.alt_band_ft {
                m.alt_settling_s = m.alt_settling_s.max(t - self.t_end);
            }
        }
        m.max_abs_beta_deg = m.max_abs_beta_deg.max(x.beta_rad.abs().to_degrees());
        m.max_abs_phi_deg = m.max_abs_phi_deg.max(x.phi_rad.abs().to_degrees());
        if !in_gap {
            m.max_abs_theta_tracking_deg = m
                .max_abs_theta_tracking_deg
                .max((k.refs.theta_ref_rad - x.theta_rad).abs().to_degrees());
        }
        let c = &k.command;
        for (r, v) in self.ranges.iter_mut().zip([
            x.mach,
            x.alt_ft,
            x.weight_lb,
            x.alpha_rad.to_degrees(),
            c.elevator_deg,
            c.aileron_deg,
            c.rudder_deg,
            c.equivalence_ratio,
        ]) {
            r.add(v);
        }
        // Surfaces and the schedule.
        m.saturated_ticks += u64::from(k.status.saturation_flags != 0);
        m.schedule_clamped_ticks += u64::from(k.status.sched_clamped != 0);
        // Fuel: the weight against the integrated flow, tick pair by tick pair.
        if let Some(p) = self.prev {
            if !in_gap {
                self.fuel_flow_lb += 0.5
                    * (p.fuel_flow_lbps + x.fuel_flow_lbps)
                    * (x.sim_time_ns - p.sim_time_ns) as f64
                    * 1e-9;
            }
            m.weight_increase_ticks += u64::from(x.weight_lb > p.weight_lb);
        }
        // Ground track.
        let (s0, c0) = first.psi_rad.sin_cos();
        m.lateral_drift_ft = m.lateral_drift_ft.max(cross_track(&first, x, s0, c0).abs());
        // The deviation after each switch.
        while self
            .switches
            .get(self.open_switch)
            .is_some_and(|s| t > s.t_s + SWITCH_WINDOW_S)
        {
            self.open_switch += 1;
        }
        for s in &mut self.switches[self.open_switch..] {
            if t >= s.t_s && t <= s.t_s + SWITCH_WINDOW_S && !in_gap {
                s.alt_error_after_ft = s.alt_error_after_ft.max(alt_err.abs());
                s.theta_error_after_deg = s
                    .theta_error_after_deg
                    .max((k.refs.theta_ref_rad - x.theta_rad).to_degrees().abs());
            }
        }
        for (w, (_, f)) in self.welch.iter_mut().zip(SIGNALS.iter()) {
            w.push(f(k));
        }
        if let Some(p) = self.plot.as_mut().filter(|_| !in_gap) {
            p.push(k);
        }
        self.plot_held = *k;
        self.prev = Some(*x);
    }
}

impl Digested {
    /// The fault figures `(faults of severity error or worse, seconds flown on the
    /// failsafe)` from the flight's faults (and, with a standby, the arbiter's verdicts):
    /// without a standby a controller lost at `t1` and taken back at `t2` (or never) means
    /// the failsafe flew in between.
    pub fn fault_figures(&self, faults: &[Fault]) -> (u64, f64) {
        let errors = faults
            .iter()
            .filter(|f| f.severity >= severity::ERROR)
            .count() as u64;
        let end_s = self.t_s[1];
        let failsafe_s = if self.arbitration {
            self.failsafe_ticks as f64 / self.bus_hz
        } else {
            let mut total = 0.0;
            let mut since: Option<f64> = None;
            for f in faults.iter().filter(|f| f.role == role::PLANT) {
                let t = f.sim_time_ns as f64 * 1e-9;
                match f.code {
                    fault_code::CONTROLLER_LOST if since.is_none() => since = Some(t),
                    fault_code::CONTROLLER_RECOVERED => {
                        if let Some(t0) = since.take() {
                            total += t - t0;
                        }
                    }
                    _ => {}
                }
            }
            total + since.map_or(0.0, |t0| end_s - t0)
        };
        (errors, failsafe_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick(i: u64) -> Tick {
        Tick {
            truth: PlantState {
                sim_time_ns: i * 10_000_000,
                mach: i as f64,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    #[test]
    fn the_plot_keeps_every_tick_up_to_its_bound_then_a_regular_subset_and_the_last() {
        let mut d = Decimator::default();
        for i in 0..1000 {
            d.push(&tick(i));
        }
        assert_eq!(d.finish().t_s.len(), 1000);
        let mut d = Decimator::default();
        let n = 3 * PLOT_ROWS as u64 + 7;
        for i in 0..n {
            d.push(&tick(i));
        }
        let rows = d.finish().truth;
        assert!(rows.len() <= PLOT_ROWS + 1, "{}", rows.len());
        assert!(rows.len() > PLOT_ROWS / 2, "{}", rows.len());
        let steps: Vec<f64> = rows.windows(2).map(|w| w[1].mach - w[0].mach).collect();
        assert!(
            steps[..steps.len() - 1].iter().all(|s| *s == steps[0]),
            "regular"
        );
        assert_eq!(rows.last().unwrap().mach, (n - 1) as f64);
    }
}
