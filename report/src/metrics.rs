//! The figures of a flight: what the run did, in numbers, computed from the aligned series.

use crate::data::{Aligned, FlightData};
use bus_schema::PlantState;
use ghv_flight::scenario::Scenario;
use serde::Serialize;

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
    /// Faults of severity error or worse.
    pub error_faults: u64,
    /// Seconds flown on the failsafe (no controller's command applied).
    pub failsafe_s: f64,
}

pub(crate) fn minmax(v: impl Iterator<Item = f64>) -> [f64; 2] {
    v.fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], x| {
        [a.min(x), b.max(x)]
    })
}

/// Overshoot past the final command, percent of the change (NaN without a change).
pub(crate) fn overshoot_pct(t: &[f64], y: &[f64], start_s: f64, from: f64, to: f64) -> f64 {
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

/// The command window of the scenario: when the transition starts and ends, s (both 0 for
/// a hold).
pub(crate) fn command_window(scn: &Scenario) -> (f64, f64) {
    let prof = scn.command_profile();
    if scn.profile.is_some() {
        (prof.start_s, prof.end_s())
    } else {
        (0.0, 0.0)
    }
}

/// Every figure of the run.
pub(crate) fn measure(scn: &Scenario, a: &Aligned, d: &FlightData) -> Metrics {
    let mut m = Metrics::default();
    tracking(scn, a, &mut m);
    surfaces(a, &mut m);
    fuel(a, &mut m);
    track(a, &mut m);
    faults(scn, d, &mut m);
    m
}

/// Faults and the time flown on the failsafe. With a standby the arbiter says, tick by
/// tick, whether any controller flew; without one a controller lost at `t1` and taken back
/// at `t2` (or never) means the failsafe flew in between.
fn faults(scn: &Scenario, d: &FlightData, m: &mut Metrics) {
    use bus_schema::{arbitration, fault_code, role, severity};
    m.error_faults = d
        .faults
        .iter()
        .filter(|f| f.severity >= severity::ERROR)
        .count() as u64;
    let end_s = d.truth.last().map_or(0.0, |x| x.sim_time_ns as f64 * 1e-9);
    m.failsafe_s = if !d.arbitration.is_empty() {
        d.arbitration
            .iter()
            .filter(|a| a.active_slot == arbitration::NONE)
            .count() as f64
            / f64::from(scn.rates.bus_hz)
    } else {
        let mut total = 0.0;
        let mut since: Option<f64> = None;
        for f in d.faults.iter().filter(|f| f.role == role::PLANT) {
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
}

/// Overshoots, settling and attitude excursions: how well the commands were followed.
fn tracking(scn: &Scenario, a: &Aligned, m: &mut Metrics) {
    let t = &a.t_s;
    let prof = scn.command_profile();
    let i = &scn.initial;
    let cr = &scn.criteria;
    let (t_start, t_end) = command_window(scn);
    let mach = a.col(|x| x.mach);
    let alt = a.col(|x| x.alt_ft);
    m.alt_overshoot_pct = overshoot_pct(t, &alt, t_start, i.alt_ft, prof.alt_ft);
    m.mach_overshoot_pct = overshoot_pct(t, &mach, t_start, i.mach, prof.mach);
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
    m.mach_range = minmax(mach.iter().copied());
    m.alt_range_ft = minmax(alt.iter().copied());
    m.weight_range_lb = minmax(a.truth.iter().map(|x| x.weight_lb));
    m.alpha_range_deg = minmax(a.truth.iter().map(|x| x.alpha_rad.to_degrees()));
}

/// Surface ranges, saturation and schedule clamping.
fn surfaces(a: &Aligned, m: &mut Metrics) {
    m.saturated_ticks = a.status.iter().filter(|s| s.saturation_flags != 0).count() as u64;
    m.schedule_clamped_ticks = a.status.iter().filter(|s| s.sched_clamped != 0).count() as u64;
    m.elevator_range_deg = minmax(a.commands.iter().map(|c| c.elevator_deg));
    m.aileron_range_deg = minmax(a.commands.iter().map(|c| c.aileron_deg));
    m.rudder_range_deg = minmax(a.commands.iter().map(|c| c.rudder_deg));
    m.equivalence_ratio_range = minmax(a.commands.iter().map(|c| c.equivalence_ratio));
}

/// Weight lost against the integrated fuel flow: the mass model's consistency.
fn fuel(a: &Aligned, m: &mut Metrics) {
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
    m.final_mach = last.mach;
    m.final_alt_ft = last.alt_ft;
    m.final_weight_lb = last.weight_lb;
}

/// Ground track: cross-track drift and downrange from the initial heading.
fn track(a: &Aligned, m: &mut Metrics) {
    let first = a.truth.first().copied().unwrap_or_default();
    let last = a.truth.last().copied().unwrap_or_default();
    let (s0, c0) = first.psi_rad.sin_cos();
    let cross =
        |x: &PlantState| -(x.north_ft - first.north_ft) * s0 + (x.east_ft - first.east_ft) * c0;
    m.lateral_drift_ft = a.truth.iter().map(|x| cross(x).abs()).fold(0.0, f64::max);
    m.final_cross_track_ft = cross(&last);
    m.downrange_ft = (last.north_ft - first.north_ft) * c0 + (last.east_ft - first.east_ft) * s0;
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
}
