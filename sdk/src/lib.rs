//! Write a GHV flight controller in your own crate.
//!
//! Your law implements [`Controller`] (`step(measurement, references, dt) -> command`,
//! `status`, optionally `track` for a bumpless hot standby); your `main` hands a builder of
//! it to [`run_controller`], which runs the runtime's own controller node around it: the
//! process contract read from the environment the launcher sets (`GHV_*`), the ports of
//! the slot it fills (primary or hot standby), the start barrier, heartbeats, lockstep
//! waits, real-time deadlines and statistics, the guidance-loss fault, shutdown and exit
//! status, exactly as for the built-in controllers. A scenario flies it with
//!
//! ```toml
//! [controller]            # or [backup_controller]
//! kind = "process"
//! command = ["target/release/my_controller"]
//! ```
//!
//! ```no_run
//! use ghv_sdk::{run_controller, Controller, ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
//!
//! struct Hold {
//!     trim: [f64; 4],
//!     status: ControllerStatus,
//! }
//!
//! impl Controller for Hold {
//!     fn name(&self) -> &'static str {
//!         "hold"
//!     }
//!     fn step(&mut self, m: &Measurement, _r: &InnerLoopRef, _dt_s: f64) -> SurfaceCommand {
//!         let [a, e, r, er] = self.trim;
//!         let mut c = SurfaceCommand::mixed(m.source_seq, a, e, r, er);
//!         c.seq = m.seq;
//!         c.sim_time_ns = m.sim_time_ns;
//!         c
//!     }
//!     fn status(&self) -> ControllerStatus {
//!         self.status
//!     }
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     run_controller(|scn, plant| {
//!         let i = &scn.initial;
//!         let t = ghv_sdk::plant::trim::trim(plant, i.mach, i.alt_ft, i.weight_lb, &Default::default())
//!             .map_err(|e| e.to_string())?;
//!         Ok(Box::new(Hold { trim: t.input, status: ControllerStatus::default() }))
//!     })
//! }
//! ```

pub use bus_schema::{health, sat, ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
pub use controller::law::{limit_command, measured_state, trackable, Controller, DESIGN_STATES};
pub use controller::lqr_point::{LqrPoint, LqrWeights, LQR_POINT};
pub use ghv_flight::scenario::Scenario;
pub use plant::Plant;
pub use {bus_schema, controller, nalgebra, plant};

use bus_schema::process::Role;
use ghv_nodes::node::{node_main, NodeArgs, NodeError};
use std::process::ExitCode;

/// Runs this process as the controller of the slot the launcher started it for (the
/// primary or the hot standby: `GHV_SLOT`), with the law `build` makes from the scenario
/// flown and the nominal plant model (what a law is designed and trimmed on). Returns the
/// exit code to end `main` with: 0 after the flight, 130 when stopped by SIGINT/SIGTERM, 1
/// with one line on stderr for an error (a bad environment, `build`'s error, a lost plant).
pub fn run_controller<F>(build: F) -> ExitCode
where
    F: FnOnce(&Scenario, &Plant) -> Result<Box<dyn Controller>, String>,
{
    node_main(|| {
        let args = NodeArgs::from_env(&[Role::Controller, Role::Backup], false, false, 30.0)?;
        ghv_nodes::controller::run_with(&args, |scn, plant| {
            build(scn, plant).map_err(NodeError::Setup)
        })
    })
}
