# Generated from the bus-schema field tables by `cargo test -p bus-schema --test bindings` (BLESS=1 rewrites it). Do not edit.
"""GHV bus messages (schema version 2) as ctypes structures for PyPI `iceoryx2`."""

import ctypes
from typing import NamedTuple

SCHEMA_VERSION = 2

# Event ids of every event service.
EVENT_SAMPLE = 1
EVENT_PUBLISHER_DROPPED = 2
EVENT_PUBLISHER_DEAD = 3
EVENT_ID_MAX = 7


class Service(NamedTuple):
    """Settings of one publish-subscribe service (and its event service)."""

    topic: str
    kind: str
    max_publishers: int
    max_subscribers: int
    subscriber_max_buffer_size: int
    subscriber_buffer_size: int
    history_size: int


class PlantState(ctypes.Structure):
    """Plant truth state: the 13 integrated states plus derived air data, propulsion and mass properties, and the inputs actually applied in this tick."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("north_ft", ctypes.c_double),  # ft
        ("east_ft", ctypes.c_double),  # ft
        ("alt_ft", ctypes.c_double),  # ft
        ("u_fps", ctypes.c_double),  # ft/s
        ("v_fps", ctypes.c_double),  # ft/s
        ("w_fps", ctypes.c_double),  # ft/s
        ("phi_rad", ctypes.c_double),  # rad
        ("theta_rad", ctypes.c_double),  # rad
        ("psi_rad", ctypes.c_double),  # rad
        ("p_radps", ctypes.c_double),  # rad/s
        ("q_radps", ctypes.c_double),  # rad/s
        ("r_radps", ctypes.c_double),  # rad/s
        ("weight_lb", ctypes.c_double),  # lb
        ("mach", ctypes.c_double),  # -
        ("alpha_rad", ctypes.c_double),  # rad
        ("beta_rad", ctypes.c_double),  # rad
        ("gamma_rad", ctypes.c_double),  # rad
        ("qbar_psf", ctypes.c_double),  # lbf/ft^2
        ("vt_fps", ctypes.c_double),  # ft/s
        ("thrust_lbf", ctypes.c_double),  # lbf
        ("fuel_flow_lbps", ctypes.c_double),  # lb/s
        ("x_cg_ft", ctypes.c_double),  # ft
        ("ixx_slug_ft2", ctypes.c_double),  # slug*ft^2
        ("iyy_slug_ft2", ctypes.c_double),  # slug*ft^2
        ("izz_slug_ft2", ctypes.c_double),  # slug*ft^2
        ("ixz_slug_ft2", ctypes.c_double),  # slug*ft^2
        ("applied_aileron_deg", ctypes.c_double),  # deg
        ("applied_elevator_deg", ctypes.c_double),  # deg
        ("applied_rudder_deg", ctypes.c_double),  # deg
        ("applied_equivalence_ratio", ctypes.c_double),  # -
    ]
    SIZE = 264
    SERVICE = Service(topic="plant_state", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1)
    SERVICES = (
        Service(topic="plant_state", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.PlantState.v2.95b1c34537f09ac4"


class Measurement(ctypes.Structure):
    """What a controller may use: the plant states and air data as sensed, with optional noise and disturbance from the run config (`flags` says which were applied)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("source_seq", ctypes.c_uint64),  # -
        ("flags", ctypes.c_uint64),  # -
        ("north_ft", ctypes.c_double),  # ft
        ("east_ft", ctypes.c_double),  # ft
        ("alt_ft", ctypes.c_double),  # ft
        ("u_fps", ctypes.c_double),  # ft/s
        ("v_fps", ctypes.c_double),  # ft/s
        ("w_fps", ctypes.c_double),  # ft/s
        ("phi_rad", ctypes.c_double),  # rad
        ("theta_rad", ctypes.c_double),  # rad
        ("psi_rad", ctypes.c_double),  # rad
        ("p_radps", ctypes.c_double),  # rad/s
        ("q_radps", ctypes.c_double),  # rad/s
        ("r_radps", ctypes.c_double),  # rad/s
        ("weight_lb", ctypes.c_double),  # lb
        ("mach", ctypes.c_double),  # -
        ("alpha_rad", ctypes.c_double),  # rad
        ("beta_rad", ctypes.c_double),  # rad
        ("gamma_rad", ctypes.c_double),  # rad
        ("qbar_psf", ctypes.c_double),  # lbf/ft^2
        ("vt_fps", ctypes.c_double),  # ft/s
        ("applied_aileron_deg", ctypes.c_double),  # deg
        ("applied_elevator_deg", ctypes.c_double),  # deg
        ("applied_rudder_deg", ctypes.c_double),  # deg
        ("applied_equivalence_ratio", ctypes.c_double),  # -
        ("active_slot", ctypes.c_uint64),  # -
    ]
    SIZE = 232
    SERVICE = Service(topic="measurement", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1)
    SERVICES = (
        Service(topic="measurement", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.Measurement.v2.dd825f8726b3b131"


class GuidanceCommand(ctypes.Structure):
    """Guidance commands to the outer loop: Mach, altitude, sideslip and heading."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("mach_cmd", ctypes.c_double),  # -
        ("alt_cmd_ft", ctypes.c_double),  # ft
        ("beta_cmd_rad", ctypes.c_double),  # rad
        ("heading_cmd_rad", ctypes.c_double),  # rad
    ]
    SIZE = 56
    SERVICE = Service(topic="guidance_cmd", kind="command", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1)
    SERVICES = (
        Service(topic="guidance_cmd", kind="command", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.GuidanceCommand.v2.d1a0bd065b1894d1"


class InnerLoopRef(ctypes.Structure):
    """Inner-loop references produced by the outer loop: bank, pitch, sideslip and Mach."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("source_seq", ctypes.c_uint64),  # -
        ("phi_ref_rad", ctypes.c_double),  # rad
        ("theta_ref_rad", ctypes.c_double),  # rad
        ("beta_ref_rad", ctypes.c_double),  # rad
        ("mach_ref", ctypes.c_double),  # -
    ]
    SIZE = 64
    SERVICE = Service(topic="inner_ref", kind="command", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=0)
    SERVICES = (
        Service(topic="inner_ref", kind="command", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=0),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.InnerLoopRef.v2.cec1720efc6b0a09"


class SurfaceCommand(ctypes.Structure):
    """Surface and throttle commands to the plant, with the mixed elevons (`left = aileron + elevator`, `right = -aileron + elevator`)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("plant_seq", ctypes.c_uint64),  # -
        ("aileron_deg", ctypes.c_double),  # deg
        ("elevator_deg", ctypes.c_double),  # deg
        ("rudder_deg", ctypes.c_double),  # deg
        ("equivalence_ratio", ctypes.c_double),  # -
        ("left_elevon_deg", ctypes.c_double),  # deg
        ("right_elevon_deg", ctypes.c_double),  # deg
    ]
    SIZE = 80
    SERVICE = Service(topic="surface_cmd", kind="command", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=0)
    SERVICES = (
        Service(topic="surface_cmd", kind="command", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=0),
        Service(topic="surface_cmd_backup", kind="command", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=0),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.SurfaceCommand.v2.964ced85b5265662"


class ControllerStatus(ctypes.Structure):
    """Controller status: the scheduling point in use, saturation flags and health."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("plant_seq", ctypes.c_uint64),  # -
        ("sched_mach", ctypes.c_double),  # -
        ("sched_weight_lb", ctypes.c_double),  # lb
        ("sched_alt_ft", ctypes.c_double),  # ft
        ("sched_index", ctypes.c_uint64),  # -
        ("saturation_flags", ctypes.c_uint64),  # -
        ("health", ctypes.c_uint64),  # -
        ("loop_time_ns", ctypes.c_uint64),  # ns
        ("deadline_misses", ctypes.c_uint64),  # -
        ("sched_clamped", ctypes.c_uint64),  # -
        ("nearest_gamma", ctypes.c_double),  # -
    ]
    SIZE = 112
    SERVICE = Service(topic="controller_status", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1)
    SERVICES = (
        Service(topic="controller_status", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1),
        Service(topic="controller_status_backup", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.ControllerStatus.v2.8e719b68c4b85cf8"


class Arbitration(ctypes.Structure):
    """Which controller flies and why: published by the plant every tick of a flight with a standby (`[backup_controller]`), after it decided the tick's command."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("active_slot", ctypes.c_uint64),  # -
        ("reason", ctypes.c_uint64),  # -
        ("switches", ctypes.c_uint64),  # -
        ("primary_state", ctypes.c_uint64),  # -
        ("backup_state", ctypes.c_uint64),  # -
        ("last_switch_seq", ctypes.c_uint64),  # -
        ("last_elevator_jump_deg", ctypes.c_double),  # deg
        ("request_id", ctypes.c_uint64),  # -
        ("request_result", ctypes.c_uint64),  # -
    ]
    SIZE = 96
    SERVICE = Service(topic="arbitration", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1)
    SERVICES = (
        Service(topic="arbitration", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.Arbitration.v2.e890ecb02e02d86b"


class SwitchRequest(ctypes.Structure):
    """An operator's request to switch controllers (`ghv ctl switch`)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("request_id", ctypes.c_uint64),  # -
        ("target_slot", ctypes.c_uint64),  # -
    ]
    SIZE = 40
    SERVICE = Service(topic="switch_request", kind="broadcast", max_publishers=8, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=16, history_size=0)
    SERVICES = (
        Service(topic="switch_request", kind="broadcast", max_publishers=8, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=16, history_size=0),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.SwitchRequest.v2.05823578d5144dc6"


class Heartbeat(ctypes.Structure):
    """Liveness beacon every process sends at `HEARTBEAT_RATE_HZ`."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("role", ctypes.c_uint64),  # -
        ("pid", ctypes.c_uint64),  # -
        ("state", ctypes.c_uint64),  # -
        ("schema_version", ctypes.c_uint64),  # -
    ]
    SIZE = 56
    SERVICE = Service(topic="heartbeat", kind="broadcast", max_publishers=8, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=16, history_size=0)
    SERVICES = (
        Service(topic="heartbeat", kind="broadcast", max_publishers=8, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=16, history_size=0),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.Heartbeat.v2.78ab742f4cb18a75"


class Fault(ctypes.Structure):
    """A fault raised by any process, with a short NUL-padded ASCII description."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("role", ctypes.c_uint64),  # -
        ("pid", ctypes.c_uint64),  # -
        ("code", ctypes.c_uint64),  # -
        ("severity", ctypes.c_uint64),  # -
        ("text", ctypes.c_uint8 * 160),  # -
    ]
    SIZE = 216
    SERVICE = Service(topic="fault", kind="broadcast", max_publishers=8, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=32, history_size=0)
    SERVICES = (
        Service(topic="fault", kind="broadcast", max_publishers=8, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=32, history_size=0),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.Fault.v2.83f9040d64545283"


class LogLine(ctypes.Structure):
    """One line of a process's log output (levels as foxglove.Log: 1 debug .. 5 fatal)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("role", ctypes.c_uint64),  # -
        ("level", ctypes.c_uint64),  # -
        ("text", ctypes.c_uint8 * 160),  # -
    ]
    SIZE = 200
    SERVICE = Service(topic="log", kind="broadcast", max_publishers=8, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=256, history_size=0)
    SERVICES = (
        Service(topic="log", kind="broadcast", max_publishers=8, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=256, history_size=0),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.LogLine.v2.edbef21a48ba5164"


class RecorderProgress(ctypes.Structure):
    """The recorder's progress: everything up to `recorded_plant_seq` is in the log."""

    _fields_ = [
        ("seq", ctypes.c_uint64),  # -
        ("sim_time_ns", ctypes.c_uint64),  # ns
        ("mono_ns", ctypes.c_uint64),  # ns
        ("recorded_plant_seq", ctypes.c_uint64),  # -
        ("missed", ctypes.c_uint64),  # -
    ]
    SIZE = 40
    SERVICE = Service(topic="recorder_progress", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1)
    SERVICES = (
        Service(topic="recorder_progress", kind="telemetry", max_publishers=1, max_subscribers=8, subscriber_max_buffer_size=1024, subscriber_buffer_size=4, history_size=1),
    )

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (with size and alignment, what peers are matched by)."""
        return "ghv.RecorderProgress.v2.d210c3350c8e5222"


class fault_code:
    """Values of `Fault.code`."""

    CONTROLLER_LOST = 1
    GUIDANCE_LOST = 2
    RECORDER_LOST = 3
    CONTROLLER_RECOVERED = 4
    GUIDANCE_RECOVERED = 5
    CONTROLLER_SWITCHED = 6
    SWITCH_REFUSED = 7
    CONTROLLER_REJOINED = 8
    PLANT_DIED = 9
    RECORDER_DIED = 10

class role:
    """Values of `role`."""

    PLANT = 1
    CONTROLLER = 2
    GUIDANCE = 3
    RECORDER = 4
    SUPERVISOR = 5
    CONTROLLER_BACKUP = 6

class meas_flags:
    """Values of `Measurement.flags`."""

    NOISE = 1
    DISTURBANCE = 2

class sat:
    """Values of `ControllerStatus.saturation_flags`."""

    AILERON = 1
    ELEVATOR = 2
    RUDDER = 4
    EQUIVALENCE_RATIO = 8
    LEFT_ELEVON = 16
    RIGHT_ELEVON = 32

class health:
    """Values of `ControllerStatus.health`."""

    OK = 0
    DEGRADED = 1
    FAILED = 2

class hb_state:
    """Values of `Heartbeat.state`."""

    STARTING = 0
    RUNNING = 1
    STOPPING = 2

class severity:
    """Values of `Fault.severity`."""

    INFO = 0
    WARNING = 1
    ERROR = 2
    FATAL = 3

class arbitration:
    """Values of `Arbitration.active_slot, Measurement.active_slot, SwitchRequest.target_slot`."""

    PRIMARY = 0
    BACKUP = 1
    NONE = 2
    REASON_START = 0
    REASON_LOST = 1
    REASON_FAILED = 2
    REASON_CLAMPED = 3
    REASON_SATURATED = 4
    REASON_SCHEDULED = 5
    REASON_OPERATOR = 6
    STATE_OK = 0
    STATE_DEGRADED = 1
    STATE_LOST = 2
    STATE_ABSENT = 3
    RESULT_NONE = 0
    RESULT_DONE = 1
    RESULT_REFUSED = 2
    RESULT_ALREADY_ACTIVE = 3


class EnvVar(NamedTuple):
    """One variable of the process contract (bus-schema/README.md, "External processes")."""

    name: str
    applies: str  # "every process" or "controllers"
    meaning: str


# What the launcher sets for every process it starts (bus_schema::process::ENV).
ENVIRONMENT = (
    EnvVar("GHV_ROLE", "every process", "`controller` (either controller slot), `guidance`, `plant` or `recorder`"),
    EnvVar("GHV_ROLE_CODE", "every process", "the role code its heartbeats and faults carry (`role::CONTROLLER`, `role::CONTROLLER_BACKUP`, `role::GUIDANCE`, ...)"),
    EnvVar("GHV_SLOT", "controllers", "`primary` (`[controller]`) or `backup` (`[backup_controller]`, the hot standby)"),
    EnvVar("GHV_COMMAND_TOPIC", "controllers", "the topic of its `SurfaceCommand`s (`surface_cmd`, or `surface_cmd_backup` for the standby)"),
    EnvVar("GHV_STATUS_TOPIC", "controllers", "the topic of its `ControllerStatus` (`controller_status`, or `controller_status_backup`)"),
    EnvVar("GHV_PREFIX", "every process", "service-name prefix of the run"),
    EnvVar("GHV_MODE", "every process", "`lockstep` or `realtime`"),
    EnvVar("GHV_BUS_HZ", "every process", "bus rate, Hz (period `10^9 / GHV_BUS_HZ` ns)"),
    EnvVar("GHV_PLANT_INTEGRATION_HZ", "every process", "the plant's integration rate, Hz"),
    EnvVar("GHV_TICKS", "every process", "ticks to answer: `0 .. GHV_TICKS - 1`"),
    EnvVar("GHV_DURATION_S", "every process", "simulated duration, s"),
    EnvVar("GHV_SCENARIO", "every process", "absolute path of the resolved scenario flown (TOML; command-line overrides applied, paths absolute)"),
    EnvVar("GHV_OUT", "every process", "absolute path of the run's output folder"),
    EnvVar("GHV_SCHEMA_VERSION", "every process", "the bus schema version the runtime speaks"),
    EnvVar("GHV_LOCKSTEP_TIMEOUT_MS", "every process", "the plant's wait for a command in lockstep, ms"),
    EnvVar("GHV_DEADLINE_PERIODS", "every process", "real time: periods without a command before the failsafe"),
    EnvVar("GHV_RECOVER_PERIODS", "every process", "on-time periods (real time) or answered ticks (lockstep) after which a lost controller or guidance is taken back (0: never)"),
)
