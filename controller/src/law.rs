//! The controller interface every inner loop implements, and what every law shares: the
//! design states and the actuator position limits. A leaf: the LQR baseline, the gain
//! schedule and the registry build on it.
//!
//! A controller's step is plain code with no IPC: the in-process runner and the
//! controller process call the same `step`.

use bus_schema::{sat, ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
use plant::eom::{ix, Input, State};
use plant::vehicle::Limits;

/// An inner-loop controller hosted by the controller process or the in-process runner.
pub trait Controller: Send {
    /// Name used on the command line (`--controller NAME`).
    fn name(&self) -> &'static str;
    /// Computes the surface command for one bus period from a measurement and references.
    fn step(&mut self, m: &Measurement, r: &InnerLoopRef, dt_s: f64) -> SurfaceCommand;
    /// Status of the last step.
    fn status(&self) -> ControllerStatus;
    /// Standing by: conditions the controller on `applied`, the command the plant applied
    /// over the last period (another controller's), before this tick's `step`, so that it
    /// can take over without a jump. A static law (the LQR point) needs nothing: its
    /// command depends on the measurement alone. Called only while the controller does
    /// not fly; `applied` is finite and inside the limits.
    fn track(&mut self, _applied: &Input) {}
    /// A copy in the same state, if the law can be copied (a Monte Carlo campaign builds
    /// one controller and flies a copy of it per run instead of loading its data again).
    /// A copy of a freshly built controller must step exactly as a freshly built one.
    fn boxed_clone(&self) -> Option<Box<dyn Controller>> {
        None
    }
}

/// Whether `u` may condition a standby: finite and inside the position limits (a command
/// from a failing controller must not be inherited).
pub fn trackable(u: &Input, l: &Limits) -> bool {
    let ranges = [
        l.aileron_deg,
        l.elevator_deg,
        l.rudder_deg,
        l.equivalence_ratio,
    ];
    u.iter()
        .zip(ranges)
        .all(|(v, r)| v.is_finite() && *v >= r[0] && *v <= r[1])
}

/// Design states of the baseline: `[alt, u, v, w, phi, theta, p, q, r]` (position, heading
/// and weight are not fed back).
pub const DESIGN_STATES: [usize; 9] = [
    ix::ALT,
    ix::U,
    ix::V,
    ix::W,
    ix::PHI,
    ix::THETA,
    ix::P,
    ix::Q,
    ix::R,
];

/// Measurement as a plant state vector.
pub fn measured_state(m: &Measurement) -> State {
    m.state_vector()
}

/// Clamps a command to the position limits and reports which channels were limited.
pub fn limit_command(u: &Input, l: &Limits) -> (Input, u64) {
    let ranges = [
        l.aileron_deg,
        l.elevator_deg,
        l.rudder_deg,
        l.equivalence_ratio,
    ];
    let bits = [
        sat::AILERON,
        sat::ELEVATOR,
        sat::RUDDER,
        sat::EQUIVALENCE_RATIO,
    ];
    let mut out = *u;
    let mut flags = 0;
    for i in 0..4 {
        if !(u[i] >= ranges[i][0] && u[i] <= ranges[i][1]) {
            flags |= bits[i];
            out[i] = if u[i].is_nan() {
                (ranges[i][0] + ranges[i][1]) / 2.0
            } else {
                u[i].clamp(ranges[i][0], ranges[i][1])
            };
        }
    }
    let (le, re) = plant::eom::mix_elevons(out[0], out[1]);
    if !(le >= l.elevon_deg[0] && le <= l.elevon_deg[1]) {
        flags |= sat::LEFT_ELEVON;
    }
    if !(re >= l.elevon_deg[0] && re <= l.elevon_deg[1]) {
        flags |= sat::RIGHT_ELEVON;
    }
    (out, flags)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_clamp_and_flag() {
        let p = plant::build_plant(plant::AeroKind::Ghv, None).unwrap();
        let (u, f) = limit_command(&[0.0, -40.0, f64::NAN, 0.1], &p.vehicle.limits);
        assert_eq!(u[1], -25.0);
        assert_eq!(u[2], 0.0);
        assert!(f & sat::ELEVATOR != 0 && f & sat::RUDDER != 0 && f & sat::AILERON == 0);
    }
}
