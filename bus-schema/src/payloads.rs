//! Every payload that crosses the bus.
//!
//! Plain `#[repr(C)]` structs of `f64`/`u64`/fixed arrays only: nalgebra types, enums,
//! `bool` and pointers cannot cross process (or language) boundaries safely. All fields are
//! 8-byte scalars except fixed byte arrays at the end, so no padding exists (checked at
//! compile time by [`bus_payload!`](crate::bus_payload)). Units are in the field names.

use crate::bus_payload;
use crate::services;
use crate::SCHEMA_VERSION;

/// Process roles used in `role` fields.
pub mod role {
    /// Plant (6-DoF simulation).
    pub const PLANT: u64 = 1;
    /// Flight controller (inner/outer loop).
    pub const CONTROLLER: u64 = 2;
    /// Guidance.
    pub const GUIDANCE: u64 = 3;
    /// Recorder.
    pub const RECORDER: u64 = 4;
    /// Supervisor / launcher.
    pub const SUPERVISOR: u64 = 5;
    /// The standby controller (`[backup_controller]`).
    pub const CONTROLLER_BACKUP: u64 = 6;

    /// Name of a role code, for logs (`unknown` for a code no role has).
    pub fn name(role: u64) -> &'static str {
        match role {
            PLANT => "plant",
            CONTROLLER => "controller",
            GUIDANCE => "guidance",
            RECORDER => "recorder",
            SUPERVISOR => "supervisor",
            CONTROLLER_BACKUP => "backup controller",
            _ => "unknown",
        }
    }
}

/// Bits of [`Measurement::flags`](crate::Measurement::flags).
pub mod meas_flags {
    /// Sensor noise from the config was added.
    pub const NOISE: u64 = 1 << 0;
    /// A configured disturbance (gust, bias) was active.
    pub const DISTURBANCE: u64 = 1 << 1;
}

/// Bits of [`ControllerStatus::saturation_flags`](crate::ControllerStatus::saturation_flags).
pub mod sat {
    /// Aileron command at its limit.
    pub const AILERON: u64 = 1 << 0;
    /// Elevator command at its limit.
    pub const ELEVATOR: u64 = 1 << 1;
    /// Rudder command at its limit.
    pub const RUDDER: u64 = 1 << 2;
    /// Equivalence ratio at its limit.
    pub const EQUIVALENCE_RATIO: u64 = 1 << 3;
    /// Left elevon at its limit.
    pub const LEFT_ELEVON: u64 = 1 << 4;
    /// Right elevon at its limit.
    pub const RIGHT_ELEVON: u64 = 1 << 5;
}

/// Values of [`ControllerStatus::health`](crate::ControllerStatus::health).
pub mod health {
    /// Nominal.
    pub const OK: u64 = 0;
    /// Running with reduced performance (e.g. extrapolated schedule, missed deadlines).
    pub const DEGRADED: u64 = 1;
    /// Output not to be trusted; the plant should hold or abort.
    pub const FAILED: u64 = 2;
}

/// Values of [`Heartbeat::state`](crate::Heartbeat::state).
pub mod hb_state {
    /// Initialising, not yet publishing.
    pub const STARTING: u64 = 0;
    /// Running normally.
    pub const RUNNING: u64 = 1;
    /// Shutting down cleanly.
    pub const STOPPING: u64 = 2;
}

/// Values of [`Fault::severity`](crate::Fault::severity).
pub mod severity {
    /// Informational.
    pub const INFO: u64 = 0;
    /// Degradation, run continues.
    pub const WARNING: u64 = 1;
    /// Error, the run is compromised.
    pub const ERROR: u64 = 2;
    /// Fatal, the run must stop.
    pub const FATAL: u64 = 3;
}

/// Values of [`Fault::code`](crate::Fault::code): what the raising process detected.
pub mod fault_code {
    /// The controller stopped publishing surface commands (raised by the plant).
    pub const CONTROLLER_LOST: u64 = 1;
    /// The guidance stopped publishing inner-loop references (raised by the controller).
    pub const GUIDANCE_LOST: u64 = 2;
    /// The recorder stopped acknowledging its progress (raised by the plant).
    pub const RECORDER_LOST: u64 = 3;
    /// A lost controller publishes on time again and is back in the loop (plant).
    pub const CONTROLLER_RECOVERED: u64 = 4;
    /// A lost guidance publishes on time again and is back in the loop (controller).
    pub const GUIDANCE_RECOVERED: u64 = 5;
    /// The plant switched controllers (scheduled, operator, or the active one failed).
    pub const CONTROLLER_SWITCHED: u64 = 6;
    /// An operator's switch request was refused (the target is not healthy).
    pub const SWITCH_REFUSED: u64 = 7;
    /// A lost controller answers again and stands by (plant).
    pub const CONTROLLER_REJOINED: u64 = 8;
    /// The plant ended before the flight's last tick (raised by the launcher).
    pub const PLANT_DIED: u64 = 9;
    /// The recorder died; the flight goes on unrecorded (raised by the launcher).
    pub const RECORDER_DIED: u64 = 10;

    /// The severity a fault of `code` carries: losses and deaths are errors, a peer
    /// coming back, a switch or a refused request a warning.
    pub fn severity(code: u64) -> u64 {
        match code {
            CONTROLLER_RECOVERED | GUIDANCE_RECOVERED | CONTROLLER_SWITCHED | SWITCH_REFUSED
            | CONTROLLER_REJOINED => crate::severity::WARNING,
            _ => crate::severity::ERROR,
        }
    }
}

/// Values of [`Arbitration`](crate::Arbitration) and
/// [`SwitchRequest`](crate::SwitchRequest) fields.
pub mod arbitration {
    /// Slot: the primary controller (`[controller]`).
    pub const PRIMARY: u64 = 0;
    /// Slot: the standby controller (`[backup_controller]`).
    pub const BACKUP: u64 = 1;
    /// Slot: none (no healthy controller: the plant's failsafe flies).
    pub const NONE: u64 = 2;
    /// Reason: the start (the primary flies).
    pub const REASON_START: u64 = 0;
    /// Reason: the active controller was lost (killed, stalled past the deadline).
    pub const REASON_LOST: u64 = 1;
    /// Reason: the active controller's command was non-finite or its health FAILED.
    pub const REASON_FAILED: u64 = 2;
    /// Reason: the active controller's schedule was clamped (policy).
    pub const REASON_CLAMPED: u64 = 3;
    /// Reason: the active controller saturated for longer than allowed (policy).
    pub const REASON_SATURATED: u64 = 4;
    /// Reason: a scheduled event (`[[events]]`).
    pub const REASON_SCHEDULED: u64 = 5;
    /// Reason: an operator's request.
    pub const REASON_OPERATOR: u64 = 6;
    /// Slot state: answering, healthy.
    pub const STATE_OK: u64 = 0;
    /// Slot state: answering, health DEGRADED or FAILED.
    pub const STATE_DEGRADED: u64 = 1;
    /// Slot state: lost.
    pub const STATE_LOST: u64 = 2;
    /// Slot state: not configured.
    pub const STATE_ABSENT: u64 = 3;
    /// Request result: none handled yet.
    pub const RESULT_NONE: u64 = 0;
    /// Request result: switched.
    pub const RESULT_DONE: u64 = 1;
    /// Request result: refused, the target is lost or unhealthy.
    pub const RESULT_REFUSED: u64 = 2;
    /// Request result: refused, the target already flies.
    pub const RESULT_ALREADY_ACTIVE: u64 = 3;

    /// Name of a reason code, for logs.
    pub fn reason_name(r: u64) -> &'static str {
        match r {
            REASON_START => "start",
            REASON_LOST => "lost",
            REASON_FAILED => "failed output",
            REASON_CLAMPED => "schedule clamped",
            REASON_SATURATED => "saturated too long",
            REASON_SCHEDULED => "scheduled",
            REASON_OPERATOR => "operator",
            _ => "unknown",
        }
    }
}

/// One enumerated value of a code/bit field, for the README.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CodeDesc {
    /// Field(s) the code applies to.
    pub field: &'static str,
    /// Symbolic name (Rust path).
    pub name: &'static str,
    /// Numeric value.
    pub value: u64,
}

/// Every enumerated code and bit, in README order.
pub const CODES: &[CodeDesc] = &[
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::CONTROLLER_LOST",
        value: fault_code::CONTROLLER_LOST,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::GUIDANCE_LOST",
        value: fault_code::GUIDANCE_LOST,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::RECORDER_LOST",
        value: fault_code::RECORDER_LOST,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::CONTROLLER_RECOVERED",
        value: fault_code::CONTROLLER_RECOVERED,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::GUIDANCE_RECOVERED",
        value: fault_code::GUIDANCE_RECOVERED,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::CONTROLLER_SWITCHED",
        value: fault_code::CONTROLLER_SWITCHED,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::SWITCH_REFUSED",
        value: fault_code::SWITCH_REFUSED,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::CONTROLLER_REJOINED",
        value: fault_code::CONTROLLER_REJOINED,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::PLANT_DIED",
        value: fault_code::PLANT_DIED,
    },
    CodeDesc {
        field: "Fault.code",
        name: "fault_code::RECORDER_DIED",
        value: fault_code::RECORDER_DIED,
    },
    CodeDesc {
        field: "role",
        name: "role::PLANT",
        value: role::PLANT,
    },
    CodeDesc {
        field: "role",
        name: "role::CONTROLLER",
        value: role::CONTROLLER,
    },
    CodeDesc {
        field: "role",
        name: "role::GUIDANCE",
        value: role::GUIDANCE,
    },
    CodeDesc {
        field: "role",
        name: "role::RECORDER",
        value: role::RECORDER,
    },
    CodeDesc {
        field: "role",
        name: "role::SUPERVISOR",
        value: role::SUPERVISOR,
    },
    CodeDesc {
        field: "role",
        name: "role::CONTROLLER_BACKUP",
        value: role::CONTROLLER_BACKUP,
    },
    CodeDesc {
        field: "Measurement.flags",
        name: "meas_flags::NOISE",
        value: meas_flags::NOISE,
    },
    CodeDesc {
        field: "Measurement.flags",
        name: "meas_flags::DISTURBANCE",
        value: meas_flags::DISTURBANCE,
    },
    CodeDesc {
        field: "ControllerStatus.saturation_flags",
        name: "sat::AILERON",
        value: sat::AILERON,
    },
    CodeDesc {
        field: "ControllerStatus.saturation_flags",
        name: "sat::ELEVATOR",
        value: sat::ELEVATOR,
    },
    CodeDesc {
        field: "ControllerStatus.saturation_flags",
        name: "sat::RUDDER",
        value: sat::RUDDER,
    },
    CodeDesc {
        field: "ControllerStatus.saturation_flags",
        name: "sat::EQUIVALENCE_RATIO",
        value: sat::EQUIVALENCE_RATIO,
    },
    CodeDesc {
        field: "ControllerStatus.saturation_flags",
        name: "sat::LEFT_ELEVON",
        value: sat::LEFT_ELEVON,
    },
    CodeDesc {
        field: "ControllerStatus.saturation_flags",
        name: "sat::RIGHT_ELEVON",
        value: sat::RIGHT_ELEVON,
    },
    CodeDesc {
        field: "ControllerStatus.health",
        name: "health::OK",
        value: health::OK,
    },
    CodeDesc {
        field: "ControllerStatus.health",
        name: "health::DEGRADED",
        value: health::DEGRADED,
    },
    CodeDesc {
        field: "ControllerStatus.health",
        name: "health::FAILED",
        value: health::FAILED,
    },
    CodeDesc {
        field: "Heartbeat.state",
        name: "hb_state::STARTING",
        value: hb_state::STARTING,
    },
    CodeDesc {
        field: "Heartbeat.state",
        name: "hb_state::RUNNING",
        value: hb_state::RUNNING,
    },
    CodeDesc {
        field: "Heartbeat.state",
        name: "hb_state::STOPPING",
        value: hb_state::STOPPING,
    },
    CodeDesc {
        field: "Fault.severity",
        name: "severity::INFO",
        value: severity::INFO,
    },
    CodeDesc {
        field: "Fault.severity",
        name: "severity::WARNING",
        value: severity::WARNING,
    },
    CodeDesc {
        field: "Fault.severity",
        name: "severity::ERROR",
        value: severity::ERROR,
    },
    CodeDesc {
        field: "Fault.severity",
        name: "severity::FATAL",
        value: severity::FATAL,
    },
    CodeDesc {
        field: "Arbitration.active_slot, Measurement.active_slot, SwitchRequest.target_slot",
        name: "arbitration::PRIMARY",
        value: arbitration::PRIMARY,
    },
    CodeDesc {
        field: "Arbitration.active_slot, Measurement.active_slot, SwitchRequest.target_slot",
        name: "arbitration::BACKUP",
        value: arbitration::BACKUP,
    },
    CodeDesc {
        field: "Arbitration.active_slot, Measurement.active_slot, SwitchRequest.target_slot",
        name: "arbitration::NONE",
        value: arbitration::NONE,
    },
    CodeDesc {
        field: "Arbitration.reason",
        name: "arbitration::REASON_START",
        value: arbitration::REASON_START,
    },
    CodeDesc {
        field: "Arbitration.reason",
        name: "arbitration::REASON_LOST",
        value: arbitration::REASON_LOST,
    },
    CodeDesc {
        field: "Arbitration.reason",
        name: "arbitration::REASON_FAILED",
        value: arbitration::REASON_FAILED,
    },
    CodeDesc {
        field: "Arbitration.reason",
        name: "arbitration::REASON_CLAMPED",
        value: arbitration::REASON_CLAMPED,
    },
    CodeDesc {
        field: "Arbitration.reason",
        name: "arbitration::REASON_SATURATED",
        value: arbitration::REASON_SATURATED,
    },
    CodeDesc {
        field: "Arbitration.reason",
        name: "arbitration::REASON_SCHEDULED",
        value: arbitration::REASON_SCHEDULED,
    },
    CodeDesc {
        field: "Arbitration.reason",
        name: "arbitration::REASON_OPERATOR",
        value: arbitration::REASON_OPERATOR,
    },
    CodeDesc {
        field: "Arbitration.primary_state, Arbitration.backup_state",
        name: "arbitration::STATE_OK",
        value: arbitration::STATE_OK,
    },
    CodeDesc {
        field: "Arbitration.primary_state, Arbitration.backup_state",
        name: "arbitration::STATE_DEGRADED",
        value: arbitration::STATE_DEGRADED,
    },
    CodeDesc {
        field: "Arbitration.primary_state, Arbitration.backup_state",
        name: "arbitration::STATE_LOST",
        value: arbitration::STATE_LOST,
    },
    CodeDesc {
        field: "Arbitration.primary_state, Arbitration.backup_state",
        name: "arbitration::STATE_ABSENT",
        value: arbitration::STATE_ABSENT,
    },
    CodeDesc {
        field: "Arbitration.request_result",
        name: "arbitration::RESULT_NONE",
        value: arbitration::RESULT_NONE,
    },
    CodeDesc {
        field: "Arbitration.request_result",
        name: "arbitration::RESULT_DONE",
        value: arbitration::RESULT_DONE,
    },
    CodeDesc {
        field: "Arbitration.request_result",
        name: "arbitration::RESULT_REFUSED",
        value: arbitration::RESULT_REFUSED,
    },
    CodeDesc {
        field: "Arbitration.request_result",
        name: "arbitration::RESULT_ALREADY_ACTIVE",
        value: arbitration::RESULT_ALREADY_ACTIVE,
    },
];

bus_payload! {
    /// Plant truth state: the 13 integrated states plus derived air data, propulsion and
    /// mass properties, and the inputs actually applied in this tick.
    pub struct PlantState as "PlantState", version SCHEMA_VERSION, service services::PLANT_STATE;
    {
        /// North position (flat earth).
        pub north_ft: f64 => "ft",
        /// East position (flat earth).
        pub east_ft: f64 => "ft",
        /// Altitude above sea level.
        pub alt_ft: f64 => "ft",
        /// Body-axis velocity, x.
        pub u_fps: f64 => "ft/s",
        /// Body-axis velocity, y.
        pub v_fps: f64 => "ft/s",
        /// Body-axis velocity, z.
        pub w_fps: f64 => "ft/s",
        /// Roll Euler angle.
        pub phi_rad: f64 => "rad",
        /// Pitch Euler angle.
        pub theta_rad: f64 => "rad",
        /// Yaw Euler angle (heading).
        pub psi_rad: f64 => "rad",
        /// Body roll rate.
        pub p_radps: f64 => "rad/s",
        /// Body pitch rate.
        pub q_radps: f64 => "rad/s",
        /// Body yaw rate.
        pub r_radps: f64 => "rad/s",
        /// Vehicle weight (decreases with fuel burn).
        pub weight_lb: f64 => "lb",
        /// Mach number.
        pub mach: f64 => "-",
        /// Angle of attack.
        pub alpha_rad: f64 => "rad",
        /// Sideslip angle.
        pub beta_rad: f64 => "rad",
        /// Flight-path angle.
        pub gamma_rad: f64 => "rad",
        /// Dynamic pressure.
        pub qbar_psf: f64 => "lbf/ft^2",
        /// True airspeed.
        pub vt_fps: f64 => "ft/s",
        /// Engine thrust.
        pub thrust_lbf: f64 => "lbf",
        /// Fuel mass flow (as weight flow).
        pub fuel_flow_lbps: f64 => "lb/s",
        /// Centre-of-gravity x station.
        pub x_cg_ft: f64 => "ft",
        /// Roll moment of inertia.
        pub ixx_slug_ft2: f64 => "slug*ft^2",
        /// Pitch moment of inertia.
        pub iyy_slug_ft2: f64 => "slug*ft^2",
        /// Yaw moment of inertia.
        pub izz_slug_ft2: f64 => "slug*ft^2",
        /// Roll-yaw product of inertia.
        pub ixz_slug_ft2: f64 => "slug*ft^2",
        /// Aileron deflection applied in this tick (after actuator limits).
        pub applied_aileron_deg: f64 => "deg",
        /// Elevator deflection applied in this tick.
        pub applied_elevator_deg: f64 => "deg",
        /// Rudder deflection applied in this tick.
        pub applied_rudder_deg: f64 => "deg",
        /// Equivalence ratio applied in this tick.
        pub applied_equivalence_ratio: f64 => "-",
    }
}

impl PlantState {
    /// The 13 integrated states in plant order
    /// `[north_ft, east_ft, alt_ft, u_fps, v_fps, w_fps, phi_rad, theta_rad, psi_rad,
    /// p_radps, q_radps, r_radps, weight_lb]`.
    pub fn state_vector(&self) -> [f64; 13] {
        [
            self.north_ft,
            self.east_ft,
            self.alt_ft,
            self.u_fps,
            self.v_fps,
            self.w_fps,
            self.phi_rad,
            self.theta_rad,
            self.psi_rad,
            self.p_radps,
            self.q_radps,
            self.r_radps,
            self.weight_lb,
        ]
    }

    /// Sets the 13 integrated states from a vector in plant order (see [`Self::state_vector`]).
    pub fn set_state_vector(&mut self, x: &[f64; 13]) {
        [
            self.north_ft,
            self.east_ft,
            self.alt_ft,
            self.u_fps,
            self.v_fps,
            self.w_fps,
            self.phi_rad,
            self.theta_rad,
            self.psi_rad,
            self.p_radps,
            self.q_radps,
            self.r_radps,
            self.weight_lb,
        ] = *x;
    }
}

bus_payload! {
    /// What a controller may use: the plant states and air data as sensed, with optional
    /// noise and disturbance from the run config (`flags` says which were applied).
    pub struct Measurement as "Measurement", version SCHEMA_VERSION, service services::MEASUREMENT;
    {
        /// `seq` of the PlantState this measurement was sampled from.
        pub source_seq: u64 => "-",
        /// Bit set of `meas_flags::*` (noise, disturbance applied).
        pub flags: u64 => "-",
        /// Measured north position.
        pub north_ft: f64 => "ft",
        /// Measured east position.
        pub east_ft: f64 => "ft",
        /// Measured altitude.
        pub alt_ft: f64 => "ft",
        /// Measured body velocity x.
        pub u_fps: f64 => "ft/s",
        /// Measured body velocity y.
        pub v_fps: f64 => "ft/s",
        /// Measured body velocity z.
        pub w_fps: f64 => "ft/s",
        /// Measured roll angle.
        pub phi_rad: f64 => "rad",
        /// Measured pitch angle.
        pub theta_rad: f64 => "rad",
        /// Measured heading.
        pub psi_rad: f64 => "rad",
        /// Measured roll rate.
        pub p_radps: f64 => "rad/s",
        /// Measured pitch rate.
        pub q_radps: f64 => "rad/s",
        /// Measured yaw rate.
        pub r_radps: f64 => "rad/s",
        /// Estimated weight (scheduling variable).
        pub weight_lb: f64 => "lb",
        /// Measured Mach (scheduling variable).
        pub mach: f64 => "-",
        /// Measured angle of attack.
        pub alpha_rad: f64 => "rad",
        /// Measured sideslip.
        pub beta_rad: f64 => "rad",
        /// Measured flight-path angle.
        pub gamma_rad: f64 => "rad",
        /// Measured dynamic pressure.
        pub qbar_psf: f64 => "lbf/ft^2",
        /// Measured true airspeed.
        pub vt_fps: f64 => "ft/s",
        /// Aileron the plant applied over the last period (after limits): what a standby
        /// controller conditions on.
        pub applied_aileron_deg: f64 => "deg",
        /// Elevator applied over the last period.
        pub applied_elevator_deg: f64 => "deg",
        /// Rudder applied over the last period.
        pub applied_rudder_deg: f64 => "deg",
        /// Equivalence ratio applied over the last period.
        pub applied_equivalence_ratio: f64 => "-",
        /// The controller slot whose command was applied (`arbitration::PRIMARY`, `BACKUP`,
        /// `NONE`): a controller that is not it stands by and tracks the applied command.
        pub active_slot: u64 => "-",
    }
}

impl Measurement {
    /// The 13 measured states in plant order (as [`PlantState::state_vector`]).
    pub fn state_vector(&self) -> [f64; 13] {
        [
            self.north_ft,
            self.east_ft,
            self.alt_ft,
            self.u_fps,
            self.v_fps,
            self.w_fps,
            self.phi_rad,
            self.theta_rad,
            self.psi_rad,
            self.p_radps,
            self.q_radps,
            self.r_radps,
            self.weight_lb,
        ]
    }

    /// Noise-free measurement of a truth state (header `seq`/`sim_time_ns` copied, `flags` 0).
    pub fn from_truth(x: &PlantState) -> Self {
        Self {
            seq: x.seq,
            sim_time_ns: x.sim_time_ns,
            mono_ns: 0,
            source_seq: x.seq,
            flags: 0,
            north_ft: x.north_ft,
            east_ft: x.east_ft,
            alt_ft: x.alt_ft,
            u_fps: x.u_fps,
            v_fps: x.v_fps,
            w_fps: x.w_fps,
            phi_rad: x.phi_rad,
            theta_rad: x.theta_rad,
            psi_rad: x.psi_rad,
            p_radps: x.p_radps,
            q_radps: x.q_radps,
            r_radps: x.r_radps,
            weight_lb: x.weight_lb,
            mach: x.mach,
            alpha_rad: x.alpha_rad,
            beta_rad: x.beta_rad,
            gamma_rad: x.gamma_rad,
            qbar_psf: x.qbar_psf,
            vt_fps: x.vt_fps,
            applied_aileron_deg: x.applied_aileron_deg,
            applied_elevator_deg: x.applied_elevator_deg,
            applied_rudder_deg: x.applied_rudder_deg,
            applied_equivalence_ratio: x.applied_equivalence_ratio,
            active_slot: crate::arbitration::PRIMARY,
        }
    }

    /// The input the plant applied over the last period, `[aileron, elevator, rudder, ER]`.
    pub fn applied(&self) -> [f64; 4] {
        [
            self.applied_aileron_deg,
            self.applied_elevator_deg,
            self.applied_rudder_deg,
            self.applied_equivalence_ratio,
        ]
    }
}

bus_payload! {
    /// Which controller flies and why: published by the plant every tick of a flight with a
    /// standby (`[backup_controller]`), after it decided the tick's command.
    pub struct Arbitration as "Arbitration", version SCHEMA_VERSION, service services::ARBITRATION;
    {
        /// The slot whose command was applied this tick (`arbitration::*`).
        pub active_slot: u64 => "-",
        /// Why the last switch happened (`arbitration::REASON_*`; `REASON_START` before any).
        pub reason: u64 => "-",
        /// Switches so far.
        pub switches: u64 => "-",
        /// State of the primary (`arbitration::STATE_*`).
        pub primary_state: u64 => "-",
        /// State of the standby (`arbitration::STATE_*`).
        pub backup_state: u64 => "-",
        /// Tick of the last switch.
        pub last_switch_seq: u64 => "-",
        /// Elevator command jump at the last switch, deg.
        pub last_elevator_jump_deg: f64 => "deg",
        /// `request_id` of the last operator request handled (0: none).
        pub request_id: u64 => "-",
        /// What became of it (`arbitration::RESULT_*`).
        pub request_result: u64 => "-",
    }
}

bus_payload! {
    /// An operator's request to switch controllers (`ghv ctl switch`).
    pub struct SwitchRequest as "SwitchRequest", version SCHEMA_VERSION, service services::SWITCH_REQUEST;
    {
        /// Chosen by the requester, echoed in `Arbitration.request_id` (non-zero).
        pub request_id: u64 => "-",
        /// The slot to switch to (`arbitration::PRIMARY` or `BACKUP`).
        pub target_slot: u64 => "-",
    }
}

bus_payload! {
    /// Guidance commands to the outer loop: Mach, altitude, sideslip and heading.
    pub struct GuidanceCommand as "GuidanceCommand", version SCHEMA_VERSION, service services::GUIDANCE_CMD;
    {
        /// Commanded Mach.
        pub mach_cmd: f64 => "-",
        /// Commanded altitude.
        pub alt_cmd_ft: f64 => "ft",
        /// Commanded sideslip (normally 0).
        pub beta_cmd_rad: f64 => "rad",
        /// Commanded heading.
        pub heading_cmd_rad: f64 => "rad",
    }
}

bus_payload! {
    /// Inner-loop references produced by the outer loop: bank, pitch, sideslip and Mach.
    pub struct InnerLoopRef as "InnerLoopRef", version SCHEMA_VERSION, service services::INNER_REF;
    {
        /// `seq` of the Measurement/PlantState these references were computed from.
        pub source_seq: u64 => "-",
        /// Bank angle reference.
        pub phi_ref_rad: f64 => "rad",
        /// Pitch angle reference.
        pub theta_ref_rad: f64 => "rad",
        /// Sideslip reference.
        pub beta_ref_rad: f64 => "rad",
        /// Mach reference.
        pub mach_ref: f64 => "-",
    }
}

bus_payload! {
    /// Surface and throttle commands to the plant, with the mixed elevons
    /// (`left = aileron + elevator`, `right = -aileron + elevator`).
    pub struct SurfaceCommand as "SurfaceCommand", version SCHEMA_VERSION, service services::SURFACE_CMD;
    {
        /// `seq` (tick k) of the plant state this command answers; lockstep waits on it.
        pub plant_seq: u64 => "-",
        /// Aileron command (virtual, before mixing).
        pub aileron_deg: f64 => "deg",
        /// Elevator command (virtual, before mixing).
        pub elevator_deg: f64 => "deg",
        /// Rudder command.
        pub rudder_deg: f64 => "deg",
        /// Scramjet fuel equivalence ratio command.
        pub equivalence_ratio: f64 => "-",
        /// Left elevon = aileron + elevator.
        pub left_elevon_deg: f64 => "deg",
        /// Right elevon = -aileron + elevator.
        pub right_elevon_deg: f64 => "deg",
    }
}

impl SurfaceCommand {
    /// Builds a command for tick `plant_seq` with the elevons mixed from aileron/elevator.
    pub fn mixed(
        plant_seq: u64,
        aileron_deg: f64,
        elevator_deg: f64,
        rudder_deg: f64,
        equivalence_ratio: f64,
    ) -> Self {
        Self {
            plant_seq,
            aileron_deg,
            elevator_deg,
            rudder_deg,
            equivalence_ratio,
            left_elevon_deg: aileron_deg + elevator_deg,
            right_elevon_deg: -aileron_deg + elevator_deg,
            ..Self::default()
        }
    }

    /// Whether the four commanded inputs are finite (a non-finite command marks a failed
    /// controller).
    pub fn inputs_finite(&self) -> bool {
        [
            self.aileron_deg,
            self.elevator_deg,
            self.rudder_deg,
            self.equivalence_ratio,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    /// Largest deviation of the elevon fields from the mixing law, deg; a receiver can
    /// refuse a command whose elevons disagree with its aileron/elevator.
    pub fn mixing_error_deg(&self) -> f64 {
        let l = self.left_elevon_deg - (self.aileron_deg + self.elevator_deg);
        let r = self.right_elevon_deg - (-self.aileron_deg + self.elevator_deg);
        l.abs().max(r.abs())
    }
}

bus_payload! {
    /// Controller status: the scheduling point in use, saturation flags and health.
    pub struct ControllerStatus as "ControllerStatus", version SCHEMA_VERSION, service services::CONTROLLER_STATUS;
    {
        /// `seq` of the input this status belongs to.
        pub plant_seq: u64 => "-",
        /// Scheduling point: Mach.
        pub sched_mach: f64 => "-",
        /// Scheduling point: weight.
        pub sched_weight_lb: f64 => "lb",
        /// Scheduling point: altitude.
        pub sched_alt_ft: f64 => "ft",
        /// Index of the nearest design point in the gain table (`u64::MAX` if none).
        pub sched_index: u64 => "-",
        /// Bit set of `sat::*` (which commands hit a limit).
        pub saturation_flags: u64 => "-",
        /// One of `health::*`.
        pub health: u64 => "-",
        /// Wall time of the last control step.
        pub loop_time_ns: u64 => "ns",
        /// Control steps that missed their deadline since start.
        pub deadline_misses: u64 => "-",
        /// 1 if the scheduling point was outside the envelope and clamped to it, else 0.
        pub sched_clamped: u64 => "-",
        /// H-infinity gamma of the schedule node nearest the scheduling point (0 if none).
        pub nearest_gamma: f64 => "-",
    }
}

bus_payload! {
    /// Liveness beacon every process sends at `HEARTBEAT_RATE_HZ`.
    pub struct Heartbeat as "Heartbeat", version SCHEMA_VERSION, service services::HEARTBEAT;
    {
        /// One of `role::*`.
        pub role: u64 => "-",
        /// OS process id of the sender.
        pub pid: u64 => "-",
        /// One of `hb_state::*`.
        pub state: u64 => "-",
        /// SCHEMA_VERSION the sender was built with.
        pub schema_version: u64 => "-",
    }
}

/// Capacity of [`LogLine::text`] in bytes.
pub const LOG_TEXT_LEN: usize = 160;

bus_payload! {
    /// One line of a process's log output (levels as foxglove.Log: 1 debug .. 5 fatal).
    pub struct LogLine as "LogLine", version SCHEMA_VERSION, service services::LOG;
    {
        /// One of `role::*`: the process that wrote the line.
        pub role: u64 => "-",
        /// 1 debug, 2 info, 3 warning, 4 error, 5 fatal.
        pub level: u64 => "-",
        /// The line, ASCII, NUL-padded (longer lines are cut).
        pub text: [u8; LOG_TEXT_LEN] => "-",
    }
}

impl LogLine {
    /// Sets the text (non-ASCII characters become `?`, the rest is cut at the capacity).
    pub fn set_text(&mut self, s: &str) {
        write_ascii(&mut self.text, s);
    }

    /// The text up to the first NUL.
    pub fn text(&self) -> String {
        read_ascii(&self.text)
    }
}

/// Writes `s` into a NUL-padded ASCII buffer (non-ASCII becomes `?`, the rest is cut).
fn write_ascii(buf: &mut [u8], s: &str) {
    buf.fill(0);
    for (dst, c) in buf.iter_mut().zip(s.chars()) {
        *dst = if c.is_ascii() && c != '\0' {
            c as u8
        } else {
            b'?'
        };
    }
}

/// Reads a NUL-padded ASCII buffer.
fn read_ascii(buf: &[u8]) -> String {
    buf.iter()
        .take_while(|&&b| b != 0)
        .map(|&b| if b.is_ascii() { b as char } else { '?' })
        .collect()
}

bus_payload! {
    /// The recorder's progress: everything up to `recorded_plant_seq` is in the log.
    pub struct RecorderProgress as "RecorderProgress", version SCHEMA_VERSION, service services::RECORDER_PROGRESS;
    {
        /// `seq` of the newest PlantState written to the log.
        pub recorded_plant_seq: u64 => "-",
        /// Samples lost to full queues so far (0 in a healthy run).
        pub missed: u64 => "-",
    }
}

/// Capacity of [`Fault::text`] in bytes.
pub const FAULT_TEXT_LEN: usize = 160;

bus_payload! {
    /// A fault raised by any process, with a short NUL-padded ASCII description.
    pub struct Fault as "Fault", version SCHEMA_VERSION, service services::FAULT;
    {
        /// One of `role::*` (who raised it).
        pub role: u64 => "-",
        /// OS process id of the sender.
        pub pid: u64 => "-",
        /// Sender-specific fault code.
        pub code: u64 => "-",
        /// One of `severity::*`.
        pub severity: u64 => "-",
        /// ASCII text, NUL padded, not necessarily NUL terminated.
        pub text: [u8; FAULT_TEXT_LEN] => "-",
    }
}

impl Fault {
    /// Stores `s` as ASCII, replacing other characters by `?` and truncating to
    /// [`FAULT_TEXT_LEN`] bytes.
    pub fn set_text(&mut self, s: &str) {
        write_ascii(&mut self.text, s);
    }

    /// The text up to the first NUL; non-ASCII bytes from a foreign peer become `?`.
    pub fn text(&self) -> String {
        read_ascii(&self.text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BusPayload;

    #[test]
    fn mixing_law() {
        let c = SurfaceCommand::mixed(7, 2.0, -3.0, 1.0, 0.5);
        assert_eq!(c.left_elevon_deg, -1.0);
        assert_eq!(c.right_elevon_deg, -5.0);
        assert_eq!(c.mixing_error_deg(), 0.0);
        assert_eq!(c.plant_seq, 7);
    }

    #[test]
    fn state_vector_round_trip() {
        let mut s = PlantState::default();
        let x: [f64; 13] = core::array::from_fn(|i| i as f64 + 0.5);
        s.set_state_vector(&x);
        assert_eq!(s.state_vector(), x);
        assert_eq!(s.weight_lb, 12.5);
        assert_eq!(s.north_ft, 0.5);
    }

    #[test]
    fn fault_text() {
        let mut f = Fault::default();
        f.set_text("surface cmd timeout é");
        assert_eq!(f.text(), "surface cmd timeout ?");
        f.set_text(&"x".repeat(FAULT_TEXT_LEN + 40));
        assert_eq!(f.text().len(), FAULT_TEXT_LEN);
    }

    #[test]
    fn type_names_carry_version_and_fingerprint() {
        let n = PlantState::bus_type_name();
        let p = crate::layout::ParsedTypeName::parse(n).expect("ghv name");
        assert_eq!(p.base, "PlantState");
        assert_eq!(p.version, SCHEMA_VERSION);
        assert_eq!(p.fingerprint, PlantState::FINGERPRINT);
    }

    #[test]
    fn table_lists_13_states_in_plant_order() {
        let names: Vec<_> = PlantState::FIELDS.iter().map(|f| f.name).collect();
        assert_eq!(
            &names[3..16],
            &[
                "north_ft",
                "east_ft",
                "alt_ft",
                "u_fps",
                "v_fps",
                "w_fps",
                "phi_rad",
                "theta_rad",
                "psi_rad",
                "p_radps",
                "q_radps",
                "r_radps",
                "weight_lb"
            ]
        );
    }
}
