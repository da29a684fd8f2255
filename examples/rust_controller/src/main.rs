//! A GHV controller written outside the runtime: full-state feedback about the Mach 6 /
//! 80,000 ft trim that tracks the inner-loop references, the gain designed by the SDK's
//! LQR routine. The law is `step` below; `main` hands it to the runtime's controller node.

use ghv_sdk::nalgebra::SMatrix;
use ghv_sdk::{
    limit_command, measured_state, run_controller, Controller, ControllerStatus, InnerLoopRef,
    LqrPoint, LqrWeights, Measurement, SurfaceCommand, DESIGN_STATES,
};

/// The law: `u = u_trim - K (x - x_ref)` on the design states, clamped to the limits.
struct TrackingLqr {
    design: LqrPoint,
    limits: ghv_sdk::plant::vehicle::Limits,
    status: ControllerStatus,
}

impl Controller for TrackingLqr {
    fn name(&self) -> &'static str {
        "rust_controller (tracking LQR)"
    }

    fn step(&mut self, m: &Measurement, r: &InnerLoopRef, _dt_s: f64) -> SurfaceCommand {
        let x = measured_state(m);
        // The trim moved to the references (roll, pitch, sideslip, Mach).
        let x_ref = self.design.target_state(m, r);
        let mut dx = SMatrix::<f64, 9, 1>::zeros();
        for (i, &s) in DESIGN_STATES.iter().enumerate() {
            dx[i] = x[s] - x_ref[s];
        }
        let du = self.design.gain() * dx;
        let u_trim = self.design.trim().1;
        let raw = [
            u_trim[0] - du[0],
            u_trim[1] - du[1],
            u_trim[2] - du[2],
            u_trim[3] - du[3],
        ];
        let (u, saturated) = limit_command(&raw, &self.limits);
        let finite = raw.iter().all(|v| v.is_finite());
        self.status = ControllerStatus {
            seq: m.seq,
            sim_time_ns: m.sim_time_ns,
            plant_seq: m.source_seq,
            saturation_flags: saturated,
            sched_mach: 6.0,
            sched_alt_ft: 80_000.0,
            sched_weight_lb: 200_000.0,
            health: if finite { ghv_sdk::health::OK } else { ghv_sdk::health::FAILED },
            ..Default::default()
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

fn main() -> std::process::ExitCode {
    run_controller(|_scenario, plant| {
        let design = LqrPoint::design(plant, 6.0, 80_000.0, 200_000.0, &LqrWeights::default())
            .map_err(|e| format!("LQR design: {e}"))?;
        Ok(Box::new(TrackingLqr {
            design,
            limits: plant.vehicle.limits,
            status: ControllerStatus::default(),
        }))
    })
}
