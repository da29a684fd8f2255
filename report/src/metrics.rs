//! The figures of a flight: what the run did, in numbers (folded tick by tick in
//! [`digest`](crate::digest)).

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
