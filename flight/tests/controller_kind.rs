//! A Rust controller from outside the controller crate: implement the trait and a kind,
//! register it with one line, fly it.

use bus_schema::{ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
use controller::law::Controller;
use controller::registry::{ConfigError, ControlError, Kind, ParamCtx, Registry, Spec};
use ghv_flight::runner::{run_in_process, setup};
use ghv_flight::scenario::{Scenario, HOLD_SCENARIO};
use plant::eom::Input;
use std::sync::Arc;

/// Holds a fixed elevator offset from the trim it was built at: trivial, and visible.
struct Offset {
    u: Input,
    elevator_offset_deg: f64,
    status: ControllerStatus,
}

impl Controller for Offset {
    fn name(&self) -> &'static str {
        "elevator-offset"
    }
    fn step(&mut self, m: &Measurement, _r: &InnerLoopRef, _dt_s: f64) -> SurfaceCommand {
        self.status.seq = m.seq;
        let mut c = SurfaceCommand::mixed(
            m.source_seq,
            self.u[0],
            self.u[1] + self.elevator_offset_deg,
            self.u[2],
            self.u[3],
        );
        c.seq = m.seq;
        c.sim_time_ns = m.sim_time_ns;
        c
    }
    fn status(&self) -> ControllerStatus {
        self.status
    }
}

#[derive(Debug)]
struct OffsetSpec(f64);

impl Spec for OffsetSpec {
    fn kind(&self) -> &'static str {
        "elevator-offset"
    }
    fn params(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("kind".into(), self.kind().into());
        t.insert("offset_deg".into(), self.0.into());
        t
    }
    fn describe(&self) -> String {
        format!("elevator-offset {} deg", self.0)
    }
    fn build(&self, plant: &plant::Plant) -> Result<Box<dyn Controller>, ControlError> {
        let t = plant::trim::trim(plant, 6.0, 80_000.0, 200_000.0, &Default::default())?;
        Ok(Box::new(Offset {
            u: t.input,
            elevator_offset_deg: self.0,
            status: ControllerStatus::default(),
        }))
    }
}

fn configure(t: &toml::Table, ctx: &ParamCtx) -> Result<Arc<dyn Spec>, ConfigError> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct P {
        offset_deg: f64,
    }
    let p: P = ctx.parse(t)?;
    ctx.range("offset_deg", p.offset_deg, -5.0, 5.0)?;
    Ok(Arc::new(OffsetSpec(p.offset_deg)))
}

const OFFSET: Kind = Kind {
    name: "elevator-offset",
    about: "trim plus a fixed elevator offset",
    configure,
};

fn scenario(reg: &Registry, table: &str) -> Result<Scenario, String> {
    let text = HOLD_SCENARIO
        .replace("duration_s = 60.0", "duration_s = 5.0")
        .replace("kind = \"lqr-point\"", table);
    Scenario::from_toml_with(&text, "s.toml", None, reg).map_err(|e| e.to_string())
}

#[test]
fn a_kind_registered_from_outside_the_controller_crate_flies() {
    let reg = controller::registry::builtin().with(OFFSET);
    let scn = scenario(&reg, "kind = \"elevator-offset\"\noffset_deg = 0.5").unwrap();
    assert_eq!(scn.controller_name(), "elevator-offset");
    let mut s = setup(&scn).unwrap();
    let out = run_in_process(&mut s, scn.ticks());
    assert_eq!(out.history.len(), 501);
    let trim_elevator = out.history[0].applied_elevator_deg;
    // Every command is the trim plus the offset, and the plant applied it.
    assert!(out
        .commands
        .iter()
        .all(|c| c.elevator_deg == out.commands[0].elevator_deg));
    let applied = out.history[1].applied_elevator_deg;
    assert!(
        (applied - trim_elevator - 0.5).abs() < 1e-9,
        "{applied} vs {trim_elevator}"
    );
    // The pitch-up offset moves the vehicle off the trim: the flight is really this law's.
    assert!(out.history.last().unwrap().q_radps.abs() > 0.0);
    // Its parameters are checked like a built-in kind's.
    let e = scenario(&reg, "kind = \"elevator-offset\"\noffset_deg = 50.0").unwrap_err();
    assert!(
        e.starts_with("s.toml: controller.offset_deg: must be within"),
        "{e}"
    );
    // Without the registration line the kind is unknown, with the list of what is.
    let e = scenario(
        &controller::registry::builtin(),
        "kind = \"elevator-offset\"\noffset_deg = 0.5",
    )
    .unwrap_err();
    assert!(
        e.contains("unknown controller `elevator-offset` (available: lqr-point, hinf-schedule)"),
        "{e}"
    );
}
