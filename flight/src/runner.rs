//! The in-process runner: the same plant, controller and guidance steps as the processes,
//! called in one loop without IPC. The baseline for determinism and overhead.

use crate::arbiter::{Answer, Arbiter, Slot};
use crate::scenario::{ExternalSlot, FailsafePolicy, Scenario};
use bus_schema::{
    Arbitration, ControllerStatus, GuidanceCommand, InnerLoopRef, Measurement, PlantState,
    SurfaceCommand,
};
use controller::law::Controller;
use ghv_config::ConfigError;
use guidance::registry::GuidanceSetup;
use guidance::{Guidance, InitialTrim};
use plant::eom::Input;
use plant::sensors::Sensors;
use plant::sim::PlantStepper;
use plant::{build_plant, AeroKind};

/// Everything a run needs, built from a scenario.
pub struct RunSetup {
    /// The plant stepper at the initial trim.
    pub plant: PlantStepper,
    /// The inner-loop controller.
    pub controller: Box<dyn Controller>,
    /// The hot standby and the arbiter between the two, if the scenario names one.
    pub standby: Option<Standby>,
    /// The guidance law.
    pub guidance: Box<dyn Guidance>,
    /// The sensor model between the plant's truth and the measurements.
    pub sensors: Sensors,
    /// The plant's trim input: what hold-trim applies.
    pub trim_input: Input,
}

/// Why a flight could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The scenario (or a file it names) is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A slot holds an external process, which only the launcher starts.
    #[error(transparent)]
    External(#[from] ExternalSlot),
    /// The plant could not be built or trimmed at the initial condition.
    #[error("{0}")]
    Plant(String),
    /// A controller could not be prepared or built.
    #[error("{slot}{0}", slot = if *.1 { "backup_controller: " } else { "" })]
    Controller(controller::spec::ControlError, bool),
}

/// A hot standby: the backup controller, the arbiter, and the failsafe input when no
/// controller is healthy.
pub struct Standby {
    /// The `[backup_controller]`.
    pub backup: Box<dyn Controller>,
    /// Which of the two flies.
    pub arbiter: Arbiter,
    /// The failsafe policy of the scenario.
    pub policy: FailsafePolicy,
}

/// The plant side of a run: what the plant process needs, and what the others derive
/// their trim and rates from.
pub struct PlantSetup {
    /// The plant stepper at the initial trim (the scenario's `[dispersion]` applied).
    pub plant: PlantStepper,
    /// The sensor model between the plant's truth and the measurements.
    pub sensors: Sensors,
    /// The nominal plant model, without the dispersion: what controllers are designed and
    /// trimmed on (a controller does not know the flown plant's errors).
    pub nominal: plant::Plant,
    /// The plant's trim input at the initial condition: what hold-trim applies.
    pub trim_input: Input,
}

/// Builds the plant and trims it at the scenario's initial condition.
pub fn setup_plant(scn: &Scenario) -> Result<PlantSetup, SetupError> {
    let plant = build_plant(AeroKind::Ghv, None).map_err(|e| SetupError::Plant(e.to_string()))?;
    setup_plant_from(scn, plant)
}

/// [`setup_plant`] from an already built nominal plant (a campaign builds it once).
pub fn setup_plant_from(scn: &Scenario, nominal: plant::Plant) -> Result<PlantSetup, SetupError> {
    // The flown plant carries the dispersion and is trimmed with it: the vehicle starts
    // in longitudinal equilibrium whatever its errors (asymmetric elevons are trimmed at
    // their mean effectiveness: `Dispersion::for_trim`).
    let plant = nominal.clone().with_dispersion(&scn.dispersion);
    let i = &scn.initial;
    let trim_plant = nominal.clone().with_dispersion(&scn.dispersion.for_trim());
    let t = plant::trim::trim(
        &trim_plant,
        i.mach,
        i.alt_ft,
        i.weight_lb,
        &Default::default(),
    )
    .map_err(|e| SetupError::Plant(format!("scenario `{}`: initial condition: {e}", scn.name)))?;
    let mut x0 = t.state;
    x0[plant::eom::ix::PSI] = i.heading_deg.to_radians();
    let stepper = PlantStepper::new(
        plant,
        x0,
        t.input,
        scn.rates.bus_hz,
        scn.rates.plant_integration_hz,
    )
    .map_err(|e| SetupError::Plant(format!("scenario `{}`: {e}", scn.name)))?;
    Ok(PlantSetup {
        trim_input: *stepper.applied(),
        plant: stepper,
        sensors: Sensors::new(&scn.sensors, 1.0 / f64::from(scn.rates.bus_hz)),
        nominal,
    })
}

/// The scenario's guidance law (a kind of its `[guidance]` slot), starting from the
/// plant's initial trim.
pub fn build_guidance(
    scn: &Scenario,
    plant: &PlantStepper,
) -> Result<Box<dyn Guidance>, ExternalSlot> {
    let i = &scn.initial;
    let x0 = plant.state();
    let spec = scn.guidance().builtin("guidance")?;
    Ok(spec.build(&GuidanceSetup {
        profile: scn.command_profile(),
        trim: InitialTrim {
            mach: i.mach,
            alt_ft: i.alt_ft,
            heading_rad: x0[plant::eom::ix::PSI],
            theta_rad: x0[plant::eom::ix::THETA],
        },
    }))
}

/// Builds the plant (trimmed at the scenario's initial condition), the slot's controller
/// and the guidance; an external process in a slot cannot be hosted in one process.
pub fn setup(scn: &Scenario) -> Result<RunSetup, SetupError> {
    scn.guidance().builtin("guidance")?;
    setup_with(scn, setup_plant(scn)?)
}

/// [`setup`] on an already set-up plant side (a campaign builds the nominal plant once).
pub fn setup_with(scn: &Scenario, p: PlantSetup) -> Result<RunSetup, SetupError> {
    let (controller, backup) = build_controllers(scn, &p.nominal)?;
    setup_from_parts(scn, p, controller, backup)
}

/// The slot's controller and the standby's, if any, designed on the nominal plant.
pub type Controllers = (Box<dyn Controller>, Option<Box<dyn Controller>>);

/// Prepares and builds the scenario's controllers on `nominal`.
pub fn build_controllers(
    scn: &Scenario,
    nominal: &plant::Plant,
) -> Result<Controllers, SetupError> {
    let spec = scn.controller().builtin("controller")?;
    spec.prepare(nominal)
        .map_err(|e| SetupError::Controller(e, false))?;
    let controller = spec
        .build(nominal)
        .map_err(|e| SetupError::Controller(e, false))?;
    let backup = match scn.backup() {
        None => None,
        Some(b) => {
            let spec = b.builtin("backup controller")?;
            spec.prepare(nominal)
                .map_err(|e| SetupError::Controller(e, true))?;
            Some(
                spec.build(nominal)
                    .map_err(|e| SetupError::Controller(e, true))?,
            )
        }
    };
    Ok((controller, backup))
}

/// A run from its parts: the plant side and freshly built controllers.
pub fn setup_from_parts(
    scn: &Scenario,
    p: PlantSetup,
    controller: Box<dyn Controller>,
    backup: Option<Box<dyn Controller>>,
) -> Result<RunSetup, SetupError> {
    let standby = backup.map(|backup| Standby {
        backup,
        arbiter: Arbiter::new(scn.switching.health(), scn.rates.bus_hz, scn.events.clone()),
        policy: scn.failsafe.policy,
    });
    let guidance = build_guidance(scn, &p.plant)?;
    Ok(RunSetup {
        plant: p.plant,
        controller,
        standby,
        guidance,
        sensors: p.sensors,
        trim_input: p.trim_input,
    })
}

/// What a run produced.
#[derive(Debug, Default)]
pub struct RunOutput {
    /// Plant truth at every tick, including the final one.
    pub history: Vec<PlantState>,
    /// Surface command of every tick.
    pub commands: Vec<SurfaceCommand>,
    /// Guidance command of every tick.
    pub guidance: Vec<GuidanceCommand>,
    /// Inner-loop references of every tick.
    pub refs: Vec<InnerLoopRef>,
    /// Controller status of every tick (the active controller's).
    pub status: Vec<ControllerStatus>,
    /// With a standby: the arbiter's verdict of every tick.
    pub arbitration: Vec<Arbitration>,
}

/// Runs `ticks` bus periods in one process.
pub fn run_in_process(s: &mut RunSetup, ticks: u64) -> RunOutput {
    let dt_s = s.plant.bus_period_ns() as f64 * 1e-9;
    let n = ticks as usize;
    let mut out = RunOutput {
        history: Vec::with_capacity(n + 1),
        commands: Vec::with_capacity(n),
        guidance: Vec::with_capacity(n),
        refs: Vec::with_capacity(n),
        status: Vec::with_capacity(n),
        arbitration: Vec::new(),
    };
    if s.standby.is_some() {
        out.arbitration.reserve(n);
    }
    let mut active = Slot::Primary;
    for _ in 0..ticks {
        let truth = s.plant.truth();
        let mut meas = s.sensors.measure(&truth);
        meas.active_slot = active.code();
        let (cmd, refs) = s.guidance.step(&meas, dt_s);
        let Some(sb) = s.standby.as_mut() else {
            let c = s.controller.step(&meas, &refs, dt_s);
            s.plant.advance(&c);
            out.history.push(truth);
            out.commands.push(c);
            out.guidance.push(cmd);
            out.refs.push(refs);
            out.status.push(s.controller.status());
            continue;
        };
        // Both controllers on the same inputs; the one that does not fly tracks what did.
        let applied = meas.applied();
        let limits = &s.plant.plant().vehicle.limits;
        let trackable = controller::law::trackable(&applied, limits);
        let c1 = step_slot(
            &mut *s.controller,
            active != Slot::Primary && trackable,
            &meas,
            &refs,
            dt_s,
            &applied,
        );
        let c2 = step_slot(
            &mut *sb.backup,
            active != Slot::Backup && trackable,
            &meas,
            &refs,
            dt_s,
            &applied,
        );
        let d = sb.arbiter.decide(
            truth.seq,
            truth.sim_time_ns,
            Answer::Command(c1.0, c1.1),
            Answer::Command(c2.0, c2.1),
            None,
        );
        active = d.active;
        let u = crate::failsafe::applied_input(
            d.command.as_ref(),
            sb.policy,
            &s.trim_input,
            s.plant.applied(),
        );
        let (c, st) = match (d.command, d.active) {
            (Some(c), Slot::Primary) => (c, c1.1),
            (Some(c), Slot::Backup) => (c, c2.1),
            (None, _) => {
                let mut f = SurfaceCommand::mixed(truth.seq, u[0], u[1], u[2], u[3]);
                f.seq = truth.seq;
                f.sim_time_ns = truth.sim_time_ns;
                (f, c1.1)
            }
        };
        s.plant.advance_input(&u);
        out.arbitration.push(arbitration_of(
            &sb.arbiter,
            &d,
            truth.seq,
            truth.sim_time_ns,
        ));
        out.history.push(truth);
        out.commands.push(c);
        out.guidance.push(cmd);
        out.refs.push(refs);
        out.status.push(st);
    }
    out.history.push(s.plant.truth());
    out
}

/// One slot's tick: track the applied command when standing by, then step.
fn step_slot(
    c: &mut dyn Controller,
    standing_by: bool,
    m: &Measurement,
    r: &InnerLoopRef,
    dt_s: f64,
    applied: &plant::eom::Input,
) -> (SurfaceCommand, ControllerStatus) {
    if standing_by {
        c.track(applied);
    }
    let cmd = c.step(m, r, dt_s);
    (cmd, c.status())
}

/// The bus form of the arbiter's verdict for tick `seq`.
pub fn arbitration_of(
    a: &Arbiter,
    d: &crate::arbiter::Decision,
    seq: u64,
    sim_time_ns: u64,
) -> Arbitration {
    let last = a.switches().last();
    Arbitration {
        seq,
        sim_time_ns,
        active_slot: if d.command.is_some() {
            d.active.code()
        } else {
            bus_schema::arbitration::NONE
        },
        reason: last.map_or(bus_schema::arbitration::REASON_START, |s| s.reason),
        switches: a.switches().len() as u64,
        primary_state: a.state_of(Slot::Primary),
        backup_state: a.state_of(Slot::Backup),
        last_switch_seq: last.map_or(0, |s| s.tick),
        last_elevator_jump_deg: last.map_or(0.0, |s| s.elevator_jump_deg),
        ..Default::default()
    }
}
