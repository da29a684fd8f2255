//! The controller interface every inner loop implements, and the LQR baseline.
//!
//! A controller's step is plain code with no IPC: the in-process runner and the
//! controller process call the same `step`.

use bus_schema::{sat, ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
use nalgebra::{DMatrix, SMatrix};
use plant::eom::{ix, Input, State};
use plant::vehicle::Limits;
use plant::Plant;

/// Why a controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// The design point could not be trimmed.
    #[error("design point: {0}")]
    Trim(#[from] plant::trim::TrimError),
    /// The synthesis failed.
    #[error("synthesis: {0}")]
    Synthesis(#[from] crate::synthesis::SynthesisError),
    /// The designed loop is not stable.
    #[error("the designed loop is unstable: largest closed-loop real part {0:.3e}")]
    Unstable(f64),
    /// The gain schedule could not be loaded or built.
    #[error("{0}")]
    Schedule(#[from] crate::schedule::ScheduleError),
    /// Unknown controller name.
    #[error("unknown controller `{0}` (available: {1})")]
    Unknown(String, String),
}

/// An inner-loop controller hosted by the controller process or the in-process runner.
pub trait Controller: Send {
    /// Name used on the command line (`--controller NAME`).
    fn name(&self) -> &'static str;
    /// The trim point the controller starts from (state and input).
    fn trim(&self) -> (&State, &Input);
    /// Computes the surface command for one bus period from a measurement and references.
    fn step(&mut self, m: &Measurement, r: &InnerLoopRef, dt_s: f64) -> SurfaceCommand;
    /// Status of the last step.
    fn status(&self) -> ControllerStatus;
}

/// Names of the controllers this build provides.
pub const CONTROLLERS: &[&str] = &["lqr-point", "hinf-schedule"];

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
        let abscissa = acl
            .complex_eigenvalues()
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max);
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
        })
    }

    /// Largest real part of the designed (linear, design-state) closed loop.
    pub fn closed_loop_abscissa(&self) -> f64 {
        self.closed_loop_abscissa
    }

    /// The state-feedback gain (4 x 9, on [`DESIGN_STATES`]).
    pub fn gain(&self) -> &SMatrix<f64, 4, 9> {
        &self.gain
    }
}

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

impl Controller for LqrPoint {
    fn name(&self) -> &'static str {
        "lqr-point"
    }

    fn trim(&self) -> (&State, &Input) {
        (&self.x_trim, &self.u_trim)
    }

    fn step(&mut self, m: &Measurement, _r: &InnerLoopRef, _dt_s: f64) -> SurfaceCommand {
        // A regulator about its design trim: references are not tracked (that is the
        // gain-scheduled H-infinity loop's job); it holds straight-and-level flight.
        let x = measured_state(m);
        let mut dx = SMatrix::<f64, 9, 1>::zeros();
        for (i, &s) in DESIGN_STATES.iter().enumerate() {
            dx[i] = x[s] - self.x_trim[s];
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

/// Builds the controller `name` for `plant`. `hinf-schedule` loads its artifact from
/// `$GHV_SCHEDULE` or `runs/schedule/ghv_schedule.bin` (see [`build_controller_with`]).
pub fn build_controller(name: &str, plant: &Plant) -> Result<Box<dyn Controller>, ControlError> {
    build_controller_with(name, plant, None)
}

/// Builds the controller `name`; `schedule_path` overrides the artifact of `hinf-schedule`
/// (default: `$GHV_SCHEDULE`, else [`crate::schedule::DEFAULT_SCHEDULE_PATH`]). A missing
/// or stale artifact (vehicle data or code changed since it was built) is rebuilt in place
/// with its own weights and grid (Table 6 and the default weights when missing); a corrupt,
/// truncated or foreign file is refused with a one-line error saying how to rebuild it.
pub fn build_controller_with(
    name: &str,
    plant: &Plant,
    schedule_path: Option<&std::path::Path>,
) -> Result<Box<dyn Controller>, ControlError> {
    match name {
        "lqr-point" => {
            let (m, h, w) = LQR_POINT;
            Ok(Box::new(LqrPoint::design(
                plant,
                m,
                h,
                w,
                &LqrWeights::default(),
            )?))
        }
        "hinf-schedule" => {
            let path = match schedule_path {
                Some(p) => p.to_path_buf(),
                None => std::env::var_os(crate::schedule::SCHEDULE_ENV)
                    .map(std::path::PathBuf::from)
                    .unwrap_or_else(|| crate::schedule::DEFAULT_SCHEDULE_PATH.into()),
            };
            let s = crate::schedule::artifact::load_or_build(plant, &path, true)?;
            Ok(Box::new(crate::schedule::HinfSchedule::new(&s, plant)?))
        }
        other => Err(ControlError::Unknown(
            other.to_string(),
            CONTROLLERS.join(", "),
        )),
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

    #[test]
    fn limits_clamp_and_flag() {
        let p = plant::build_plant(plant::AeroKind::Ghv, None).unwrap();
        let (u, f) = limit_command(&[0.0, -40.0, f64::NAN, 0.1], &p.vehicle.limits);
        assert_eq!(u[1], -25.0);
        assert_eq!(u[2], 0.0);
        assert!(f & sat::ELEVATOR != 0 && f & sat::RUDDER != 0 && f & sat::AILERON == 0);
    }

    #[test]
    fn unknown_controllers_are_refused_by_name() {
        let p = plant::build_plant(plant::AeroKind::Ghv, None).unwrap();
        let e = build_controller("nope", &p).err().unwrap().to_string();
        assert!(
            e.contains("unknown controller `nope`") && e.contains("lqr-point"),
            "{e}"
        );
    }
}
