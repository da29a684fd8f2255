//! The plant's step in a run: hold the latest surface command, apply the actuator limits,
//! integrate at the plant rate over one bus period, and report truth as a bus payload.
//!
//! Plain code, no IPC: the in-process runner and the plant process call the same methods,
//! which is what makes their state histories bit-identical.

use crate::eom::{iu, Input, Plant, State};
use bus_schema::{PlantState, SurfaceCommand};

/// Why a stepper could not be built.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum StepperError {
    /// Rates are not positive or the integration rate is not a multiple of the bus rate.
    #[error("rates: {0}")]
    Rates(String),
    /// The initial state is not finite.
    #[error("initial state: {0}")]
    State(String),
}

/// Integrates the plant one bus period at a time.
#[derive(Debug, Clone)]
pub struct PlantStepper {
    plant: Plant,
    x: State,
    applied: Input,
    saturated: [bool; 4],
    seq: u64,
    sim_time_ns: u64,
    bus_period_ns: u64,
    substeps: u32,
    dt_s: f64,
    rejected_commands: u64,
    /// The actuator errors of a dispersed plant (None: the applied input is the limited
    /// command, held over the bus period).
    actuators: Option<Box<Actuators>>,
}

/// Gain, bias, transport delay and rate limit between the command and the surfaces,
/// stepped at the integration rate (allocation-free: the delay line is sized once).
#[derive(Debug, Clone)]
struct Actuators {
    gain: [f64; 3],
    bias: [f64; 3],
    /// Integration steps of delay (the ring's length).
    ring: Vec<Input>,
    head: usize,
    /// Largest change per integration step, deg (infinite: no rate limit).
    rate_step_deg: f64,
    /// The limited target the surfaces are driven to.
    target: Input,
}

impl Actuators {
    fn new(a: &crate::dispersion::ActuatorDispersion, u0: Input, integration_hz: u32) -> Self {
        let steps = (a.delay_s * f64::from(integration_hz)).round() as usize;
        Self {
            gain: [a.aileron_gain, a.elevator_gain, a.rudder_gain],
            bias: [a.aileron_bias_deg, a.elevator_bias_deg, a.rudder_bias_deg],
            ring: vec![u0; steps],
            head: 0,
            rate_step_deg: if a.rate_limit_dps > 0.0 {
                a.rate_limit_dps / f64::from(integration_hz)
            } else {
                f64::INFINITY
            },
            target: u0,
        }
    }

    /// The surface position after one integration step from `pos`.
    fn step(&mut self, plant: &Plant, pos: &Input) -> Input {
        let delayed = if self.ring.is_empty() {
            self.target
        } else {
            let out = self.ring[self.head];
            self.ring[self.head] = self.target;
            self.head = (self.head + 1) % self.ring.len();
            out
        };
        if self.rate_step_deg.is_infinite() {
            return delayed;
        }
        let mut p = delayed;
        for i in 0..3 {
            p[i] = pos[i] + (delayed[i] - pos[i]).clamp(-self.rate_step_deg, self.rate_step_deg);
        }
        // Channel-wise rate limiting may leave the elevon mix's polygon in a corner.
        plant.apply_limits(&p).input
    }
}

impl PlantStepper {
    /// Starts at `(x0, u0)`; `integration_hz` must be a whole multiple of `bus_hz`.
    pub fn new(
        plant: Plant,
        x0: State,
        u0: Input,
        bus_hz: u32,
        integration_hz: u32,
    ) -> Result<Self, StepperError> {
        if bus_hz == 0 || integration_hz == 0 || !integration_hz.is_multiple_of(bus_hz) {
            return Err(StepperError::Rates(format!(
                "plant integration rate {integration_hz} Hz must be a positive whole multiple of the bus rate {bus_hz} Hz"
            )));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(StepperError::State(format!(
                "{} is not finite",
                crate::eom::STATE_NAMES[i]
            )));
        }
        let lim = plant.apply_limits(&u0);
        let actuators = plant
            .actuator
            .map(|a| Box::new(Actuators::new(&a, lim.input, integration_hz)));
        Ok(Self {
            actuators,
            plant,
            x: x0,
            applied: lim.input,
            saturated: lim.saturated,
            seq: 0,
            sim_time_ns: 0,
            bus_period_ns: 1_000_000_000 / bus_hz as u64,
            substeps: integration_hz / bus_hz,
            dt_s: 1.0 / integration_hz as f64,
            rejected_commands: 0,
        })
    }

    /// The plant being integrated.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Current state.
    pub fn state(&self) -> &State {
        &self.x
    }

    /// Tick number of the current state.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Simulation time of the current state, ns.
    pub fn sim_time_ns(&self) -> u64 {
        self.sim_time_ns
    }

    /// Bus period, ns.
    pub fn bus_period_ns(&self) -> u64 {
        self.bus_period_ns
    }

    /// Input applied over the last period (after limits).
    pub fn applied(&self) -> &Input {
        &self.applied
    }

    /// Per channel: whether the last command was limited.
    pub fn saturated(&self) -> [bool; 4] {
        self.saturated
    }

    /// Truth at the current tick as the bus payload (wall stamp left to the publisher).
    pub fn truth(&self) -> PlantState {
        let (_, d) = self.plant.derivative(&self.x, &self.applied);
        let mut s = PlantState {
            seq: self.seq,
            sim_time_ns: self.sim_time_ns,
            mach: d.mach,
            alpha_rad: d.alpha_rad,
            beta_rad: d.beta_rad,
            gamma_rad: d.gamma_rad,
            qbar_psf: d.qbar_psf,
            vt_fps: d.airspeed_fps,
            thrust_lbf: d.thrust_lbf,
            fuel_flow_lbps: d.fuel_flow_lbps,
            x_cg_ft: d.x_cg_ft,
            ixx_slug_ft2: d.ixx_slug_ft2,
            iyy_slug_ft2: d.iyy_slug_ft2,
            izz_slug_ft2: d.izz_slug_ft2,
            ixz_slug_ft2: 0.0,
            applied_aileron_deg: self.applied[iu::AILERON],
            applied_elevator_deg: self.applied[iu::ELEVATOR],
            applied_rudder_deg: self.applied[iu::RUDDER],
            applied_equivalence_ratio: self.applied[iu::ER],
            ..Default::default()
        };
        s.set_state_vector(&self.x);
        s
    }

    /// Holds `cmd` (after limits) and integrates one bus period.
    pub fn advance(&mut self, cmd: &SurfaceCommand) {
        let u = [
            cmd.aileron_deg,
            cmd.elevator_deg,
            cmd.rudder_deg,
            cmd.equivalence_ratio,
        ];
        self.advance_input(&u);
    }

    /// Holds the raw input `u` (after limits) and integrates one bus period.
    pub fn advance_input(&mut self, u: &Input) {
        if self.actuators.is_some() {
            return self.advance_actuated(u);
        }
        // A non-finite command must never reach the integrator: hold the last good one.
        if u.iter().all(|v| v.is_finite()) {
            let lim = self.plant.apply_limits(u);
            self.applied = lim.input;
            self.saturated = lim.saturated;
        } else {
            self.rejected_commands += 1;
        }
        for _ in 0..self.substeps {
            self.plant.rk4_step(&mut self.x, &self.applied, self.dt_s);
        }
        self.seq += 1;
        self.sim_time_ns += self.bus_period_ns;
    }

    /// [`Self::advance_input`] through the dispersed actuators: position = limits(gain x
    /// command + bias), delayed, rate limited, stepped at the integration rate.
    fn advance_actuated(&mut self, u: &Input) {
        let Some(act) = self.actuators.as_deref_mut() else {
            return;
        };
        if u.iter().all(|v| v.is_finite()) {
            let mut v = *u;
            for i in 0..3 {
                v[i] = act.gain[i] * u[i] + act.bias[i];
            }
            let lim = self.plant.apply_limits(&v);
            act.target = lim.input;
            self.saturated = lim.saturated;
        } else {
            self.rejected_commands += 1;
        }
        for _ in 0..self.substeps {
            self.applied = act.step(&self.plant, &self.applied);
            self.plant.rk4_step(&mut self.x, &self.applied, self.dt_s);
        }
        self.seq += 1;
        self.sim_time_ns += self.bus_period_ns;
    }

    /// Commands rejected for non-finite values (the last good command was held instead).
    pub fn rejected_commands(&self) -> u64 {
        self.rejected_commands
    }

    /// True if every state is finite.
    pub fn is_finite(&self) -> bool {
        self.x.iter().all(|v| v.is_finite())
    }
}
