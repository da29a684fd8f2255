//! The LQR point controller: full-state LQR about one trim point, the runtime's baseline.
//!
//! It tracks the inner-loop references the way the H-infinity inner loop does (roll,
//! pitch, sideslip and Mach: `y = [phi, theta, beta, mach]`): the state it regulates to is
//! the design trim moved to the references,
//!
//! - `phi = phi_ref`, `theta = theta_ref`;
//! - `u`, `w` the trim's scaled by `V_ref / V_trim`, with `V_ref = mach_ref * vt / mach`
//!   (the airspeed of the reference Mach at the measured speed of sound);
//! - `v = V_ref * sin(beta_ref)`;
//! - `alt` the measured altitude (the outer loops fly the altitude through `theta_ref`);
//! - `p`, `q`, `r` the trim's (zero),
//!
//! then `u = u_trim - K (x - x_ref)` on the design states. With `track_references =
//! false` (or before any reference: `mach_ref` not positive) it regulates to its design
//! trim and ignores the references, as the baseline first did.

use crate::law::{limit_command, measured_state, Controller, DESIGN_STATES};
use crate::spec::ControlError;
use bus_schema::{ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
use nalgebra::{DMatrix, SMatrix};
use plant::eom::{ix, Input, State};
use plant::vehicle::Limits;
use plant::Plant;

/// Bryson weights of the LQR baseline: the largest acceptable deviation of each design
/// state and input.
#[derive(Debug, Clone, Copy)]
pub struct LqrWeights {
    /// Per design state, same order as [`DESIGN_STATES`].
    pub state_max: [f64; 9],
    /// Per input `[aileron_deg, elevator_deg, rudder_deg, equivalence_ratio]`.
    pub input_max: [f64; 4],
}

impl Default for LqrWeights {
    fn default() -> Self {
        Self {
            state_max: [50.0, 5.0, 5.0, 5.0, 0.02, 0.01, 0.05, 0.02, 0.05],
            input_max: [2.0, 2.0, 2.0, 0.05],
        }
    }
}

/// The design point of `--controller lqr-point`.
pub const LQR_POINT: (f64, f64, f64) = (6.0, 80_000.0, 200_000.0);

/// Full-state LQR about one trim point, on deviations from trim (the baseline controller).
#[derive(Debug, Clone)]
pub struct LqrPoint {
    x_trim: State,
    u_trim: Input,
    gain: SMatrix<f64, 4, 9>,
    limits: Limits,
    closed_loop_abscissa: f64,
    status: ControllerStatus,
    design: (f64, f64, f64),
    /// Track the inner-loop references (else regulate to the design trim).
    track_references: bool,
    /// Trim airspeed, ft/s.
    v_trim_fps: f64,
}

impl LqrPoint {
    /// Designs the LQR at `(mach, alt_ft, weight_lb)` on a fresh linearization of `plant`.
    pub fn design(
        plant: &Plant,
        mach: f64,
        alt_ft: f64,
        weight_lb: f64,
        w: &LqrWeights,
    ) -> Result<Self, ControlError> {
        let t = plant::trim::trim(plant, mach, alt_ft, weight_lb, &Default::default())?;
        let lin = plant::linearize::linearize(plant, &t.state, &t.input);
        let n = DESIGN_STATES.len();
        let a = DMatrix::from_fn(n, n, |i, j| lin.a[(DESIGN_STATES[i], DESIGN_STATES[j])]);
        let b = DMatrix::from_fn(n, 4, |i, j| lin.b[(DESIGN_STATES[i], j)]);
        let q = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                1.0 / w.state_max[i].powi(2)
            } else {
                0.0
            }
        });
        let r = DMatrix::from_fn(4, 4, |i, j| {
            if i == j {
                1.0 / w.input_max[i].powi(2)
            } else {
                0.0
            }
        });
        let (k, _) = crate::synthesis::lqr(&a, &b, &q, &r, None)?;
        let acl = &a - &b * &k;
        let abscissa = plant::linearize::complex_eigenvalues(&acl)
            .map(|ev| ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max))
            .unwrap_or(f64::NAN);
        if abscissa.is_nan() || abscissa >= 0.0 {
            return Err(ControlError::Unstable(abscissa));
        }
        let gain = SMatrix::<f64, 4, 9>::from_fn(|i, j| k[(i, j)]);
        Ok(Self {
            x_trim: t.state,
            u_trim: t.input,
            gain,
            limits: plant.vehicle.limits,
            closed_loop_abscissa: abscissa,
            status: ControllerStatus {
                sched_mach: mach,
                sched_weight_lb: weight_lb,
                sched_alt_ft: alt_ft,
                ..Default::default()
            },
            design: (mach, alt_ft, weight_lb),
            track_references: true,
            v_trim_fps: (t.state[ix::U] * t.state[ix::U]
                + t.state[ix::V] * t.state[ix::V]
                + t.state[ix::W] * t.state[ix::W])
                .sqrt(),
        })
    }

    /// This design, tracking the inner-loop references (`true`, the default) or
    /// regulating to its design trim (`false`).
    pub fn with_reference_tracking(mut self, on: bool) -> Self {
        self.track_references = on;
        self
    }

    /// Whether it tracks the inner-loop references.
    pub fn tracks_references(&self) -> bool {
        self.track_references
    }

    /// The state it regulates to at this tick (see the module docs): the trim, moved to
    /// the references when it tracks them and has one.
    pub fn target_state(&self, m: &Measurement, r: &InnerLoopRef) -> State {
        let mut x = self.x_trim;
        if !(self.track_references && r.mach_ref > 0.0 && r.mach_ref.is_finite()) {
            return x;
        }
        let v_ref = r.mach_ref * (m.vt_fps / m.mach);
        let scale = v_ref / self.v_trim_fps;
        x[ix::ALT] = m.alt_ft;
        x[ix::U] = self.x_trim[ix::U] * scale;
        x[ix::W] = self.x_trim[ix::W] * scale;
        x[ix::V] = v_ref * r.beta_ref_rad.sin();
        x[ix::PHI] = r.phi_ref_rad;
        x[ix::THETA] = r.theta_ref_rad;
        x
    }

    /// Largest real part of the designed (linear, design-state) closed loop.
    pub fn closed_loop_abscissa(&self) -> f64 {
        self.closed_loop_abscissa
    }

    /// The trim point of the design (state and input): what it regulates to.
    pub fn trim(&self) -> (&State, &Input) {
        (&self.x_trim, &self.u_trim)
    }

    /// The state-feedback gain (4 x 9, on [`DESIGN_STATES`]).
    pub fn gain(&self) -> &SMatrix<f64, 4, 9> {
        &self.gain
    }
}

impl Controller for LqrPoint {
    fn boxed_clone(&self) -> Option<Box<dyn Controller>> {
        Some(Box::new(self.clone()))
    }

    fn name(&self) -> &'static str {
        "lqr-point"
    }

    fn step(&mut self, m: &Measurement, r: &InnerLoopRef, _dt_s: f64) -> SurfaceCommand {
        let x = measured_state(m);
        let target = self.target_state(m, r);
        let mut dx = SMatrix::<f64, 9, 1>::zeros();
        for (i, &s) in DESIGN_STATES.iter().enumerate() {
            dx[i] = x[s] - target[s];
        }
        let du = self.gain * dx;
        let raw = [
            self.u_trim[0] - du[0],
            self.u_trim[1] - du[1],
            self.u_trim[2] - du[2],
            self.u_trim[3] - du[3],
        ];
        let (u, flags) = limit_command(&raw, &self.limits);
        self.status.seq = m.seq;
        self.status.sim_time_ns = m.sim_time_ns;
        self.status.plant_seq = m.source_seq;
        self.status.saturation_flags = flags;
        self.status.sched_mach = self.design.0;
        self.status.sched_alt_ft = self.design.1;
        self.status.sched_weight_lb = self.design.2;
        self.status.health = if raw.iter().all(|v| v.is_finite()) {
            bus_schema::health::OK
        } else {
            bus_schema::health::FAILED
        };
        let mut c = SurfaceCommand::mixed(m.source_seq, u[0], u[1], u[2], u[3]);
        c.seq = m.seq;
        c.sim_time_ns = m.sim_time_ns;
        c
    }

    fn status(&self) -> ControllerStatus {
        self.status
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lqr_point_design_is_stable_and_tracks_trim_at_trim() {
        let p = plant::build_plant(plant::AeroKind::Ghv, None).unwrap();
        let mut c = LqrPoint::design(&p, 6.0, 80_000.0, 200_000.0, &LqrWeights::default()).unwrap();
        assert!(c.closed_loop_abscissa() < 0.0);
        let (x, u) = (*c.trim().0, *c.trim().1);
        let mut truth = bus_schema::PlantState::default();
        truth.set_state_vector(&x);
        let mut m = Measurement::from_truth(&truth);
        let cmd = c.step(&m, &InnerLoopRef::default(), 0.01);
        assert!(
            (cmd.elevator_deg - u[1]).abs() < 1e-12 && (cmd.equivalence_ratio - u[3]).abs() < 1e-12
        );
        assert_eq!(cmd.mixing_error_deg(), 0.0);
        // Above trim altitude the controller pitches down and/or throttles back.
        m.alt_ft += 100.0;
        let up = c.step(&m, &InnerLoopRef::default(), 0.01);
        assert!(up.elevator_deg != u[1] || up.equivalence_ratio != u[3]);
    }
}
