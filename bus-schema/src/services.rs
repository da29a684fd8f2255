//! Service names, limits and rates: the one place they are defined.
//!
//! A full iceoryx2 service name is `<prefix>/<topic>`; the default prefix is
//! [`DEFAULT_PREFIX`], tests and benchmarks use their own so parallel runs never meet.
//! Every publish-subscribe service has an iceoryx2 *event* service of the same name
//! (iceoryx2 keys services by name *and* messaging pattern, so they coexist) that the
//! publisher notifies after each send; subscribers block on it instead of polling.

/// Default service-name prefix of a production run.
pub const DEFAULT_PREFIX: &str = "ghv";

/// Longest service-name prefix of a run, bytes.
pub const MAX_PREFIX_LEN: usize = 64;

/// Checks a run's service-name prefix: 1 to [`MAX_PREFIX_LEN`] ASCII letters, digits, `_`
/// or `-` (it becomes part of every service and node name, and of file names iceoryx2
/// makes from them).
pub fn check_prefix(p: &str) -> Result<(), String> {
    if p.is_empty() {
        return Err("must not be empty".into());
    }
    if p.len() > MAX_PREFIX_LEN {
        return Err(format!("{} bytes, more than {MAX_PREFIX_LEN}", p.len()));
    }
    if let Some(c) = p
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
    {
        return Err(format!(
            "{:?} is not allowed (letters, digits, `_` and `-` only)",
            c
        ));
    }
    Ok(())
}

/// Rate of every bus topic in a normal run (plant state, measurements, commands), Hz.
pub const BUS_RATE_HZ: u32 = 100;
/// Plant integration rate, Hz; the plant publishes every `PLANT_INTEGRATION_HZ / BUS_RATE_HZ` steps.
pub const PLANT_INTEGRATION_HZ: u32 = 1000;
/// Heartbeat rate of every process, Hz.
pub const HEARTBEAT_RATE_HZ: u32 = 10;
/// Guidance command rate, Hz (outer loop, slower than the bus).
pub const GUIDANCE_RATE_HZ: u32 = 10;

/// Event id a publisher sends after every sample.
pub const EVENT_SAMPLE: usize = 1;
/// Event id iceoryx2 emits when a publisher's notifier is dropped (clean shutdown).
pub const EVENT_PUBLISHER_DROPPED: usize = 2;
/// Event id iceoryx2 emits when a publisher's node is found dead (crash).
pub const EVENT_PUBLISHER_DEAD: usize = 3;
/// Largest event id the event services carry (a peer may use any id up to it; 0 and 4..=7
/// are spare).
pub const EVENT_ID_MAX: usize = 7;

/// Who may publish on a service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServiceKind {
    /// Exactly one publisher (`max_publishers(1)`); a second one is refused. Commands to
    /// the plant or a loop must never have two authors.
    Command,
    /// One authoritative source (the plant) with a one-sample history for late joiners.
    Telemetry,
    /// Many publishers (every process), e.g. heartbeats and faults.
    Broadcast,
}

impl ServiceKind {
    /// Lower-case name for docs and error messages.
    pub const fn as_str(self) -> &'static str {
        match self {
            ServiceKind::Command => "command",
            ServiceKind::Telemetry => "telemetry",
            ServiceKind::Broadcast => "broadcast",
        }
    }
}

/// Static description of one service: topic, policy, rate and buffer sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceSpec {
    /// Topic, appended to the prefix: `<prefix>/<topic>`.
    pub topic: &'static str,
    /// Publisher policy.
    pub kind: ServiceKind,
    /// Nominal publish rate, Hz.
    pub rate_hz: u32,
    /// `max_publishers` of the service (1 for commands).
    pub max_publishers: usize,
    /// `max_subscribers` of the service.
    pub max_subscribers: usize,
    /// `subscriber_max_buffer_size`: samples queued per subscriber; with safe overflow the
    /// oldest is dropped, so a slow reader sees the newest data, never blocks the writer.
    pub subscriber_buffer: usize,
    /// `history_size`: samples a late subscriber receives on connect.
    pub history: usize,
}

/// Largest per-subscriber queue a service allows: sized for the recorder, which must keep
/// every sample while it compresses (10 s of a 100 Hz topic in real time); a lockstep plant
/// stays within [`RECORDER_MAX_LAG_TICKS`] of it, half this queue. iceoryx2 sizes each
/// publisher's shared-memory pool from it (`max_subscribers` times this, plus history),
/// and the pages of that pool become resident as samples first use them: a larger queue
/// made every process's memory creep up for hours as rare recorder stalls reached new
/// slots (BENCHMARKS.md, "Memory").
pub const RECORDER_BUFFER: usize = 1024;

impl ServiceSpec {
    /// `subscriber_max_buffer_size` of the service: room for a recorder-sized queue.
    pub const fn max_queue(&self) -> usize {
        if self.subscriber_buffer > RECORDER_BUFFER {
            self.subscriber_buffer
        } else {
            RECORDER_BUFFER
        }
    }

    /// Full iceoryx2 service name under `prefix`.
    pub fn service_name(&self, prefix: &str) -> String {
        format!("{prefix}/{}", self.topic)
    }
}

/// Plant truth state (plant → recorder, controller in truth mode).
pub const PLANT_STATE: ServiceSpec = ServiceSpec {
    topic: "plant_state",
    kind: ServiceKind::Telemetry,
    rate_hz: BUS_RATE_HZ,
    max_publishers: 1,
    max_subscribers: 8,
    subscriber_buffer: 4,
    // A controller that starts after the plant published tick 0 must still see it, or the
    // lockstep handshake would wait forever.
    history: 1,
};

/// Measurements a controller may use (plant → controller).
pub const MEASUREMENT: ServiceSpec = ServiceSpec {
    topic: "measurement",
    kind: ServiceKind::Telemetry,
    rate_hz: BUS_RATE_HZ,
    max_publishers: 1,
    max_subscribers: 8,
    subscriber_buffer: 4,
    history: 1,
};

/// Guidance commands (guidance → controller).
pub const GUIDANCE_CMD: ServiceSpec = ServiceSpec {
    topic: "guidance_cmd",
    kind: ServiceKind::Command,
    rate_hz: GUIDANCE_RATE_HZ,
    max_publishers: 1,
    max_subscribers: 8,
    subscriber_buffer: 4,
    // Guidance is slow; a controller (re)starting between two commands needs the last one.
    history: 1,
};

/// Inner-loop references (outer loop → inner loop, also recorded).
pub const INNER_REF: ServiceSpec = ServiceSpec {
    topic: "inner_ref",
    kind: ServiceKind::Command,
    rate_hz: BUS_RATE_HZ,
    max_publishers: 1,
    max_subscribers: 8,
    subscriber_buffer: 4,
    history: 0,
};

/// Surface and throttle commands (controller → plant).
pub const SURFACE_CMD: ServiceSpec = ServiceSpec {
    topic: "surface_cmd",
    kind: ServiceKind::Command,
    rate_hz: BUS_RATE_HZ,
    max_publishers: 1,
    max_subscribers: 8,
    subscriber_buffer: 4,
    // No history: a plant must never act on a command left over from before it connected.
    history: 0,
};

/// Surface and throttle commands of the standby controller (`[backup_controller]` →
/// plant): its own service, so every command service keeps one writer.
pub const SURFACE_CMD_BACKUP: ServiceSpec = ServiceSpec {
    topic: "surface_cmd_backup",
    ..SURFACE_CMD
};

/// Status of the standby controller.
pub const CONTROLLER_STATUS_BACKUP: ServiceSpec = ServiceSpec {
    topic: "controller_status_backup",
    ..CONTROLLER_STATUS
};

/// Which controller flies and why (plant → controllers, recorder, `ghv ctl`), every tick
/// of a flight with a standby.
pub const ARBITRATION: ServiceSpec = ServiceSpec {
    topic: "arbitration",
    kind: ServiceKind::Telemetry,
    rate_hz: BUS_RATE_HZ,
    max_publishers: 1,
    max_subscribers: 8,
    subscriber_buffer: 4,
    history: 1,
};

/// Operator requests to switch controllers (`ghv ctl switch` → plant).
pub const SWITCH_REQUEST: ServiceSpec = ServiceSpec {
    topic: "switch_request",
    kind: ServiceKind::Broadcast,
    rate_hz: 0,
    max_publishers: 8,
    max_subscribers: 8,
    subscriber_buffer: 16,
    history: 0,
};

/// Controller status (controller → recorder, supervisor).
pub const CONTROLLER_STATUS: ServiceSpec = ServiceSpec {
    topic: "controller_status",
    kind: ServiceKind::Telemetry,
    rate_hz: BUS_RATE_HZ,
    max_publishers: 1,
    max_subscribers: 8,
    subscriber_buffer: 4,
    history: 1,
};

/// Heartbeats of every process.
pub const HEARTBEAT: ServiceSpec = ServiceSpec {
    topic: "heartbeat",
    kind: ServiceKind::Broadcast,
    rate_hz: HEARTBEAT_RATE_HZ,
    max_publishers: 8,
    max_subscribers: 8,
    subscriber_buffer: 16,
    history: 0,
};

/// Faults raised by any process.
pub const FAULT: ServiceSpec = ServiceSpec {
    topic: "fault",
    kind: ServiceKind::Broadcast,
    rate_hz: 0,
    max_publishers: 8,
    max_subscribers: 8,
    // Faults are rare but must not be lost to a burst; rate 0 means "on event".
    subscriber_buffer: 32,
    history: 0,
};

/// Log lines of every process (the launcher forwards their tracing output; -> recorder).
pub const LOG: ServiceSpec = ServiceSpec {
    topic: "log",
    kind: ServiceKind::Broadcast,
    rate_hz: 0,
    max_publishers: 8,
    max_subscribers: 8,
    subscriber_buffer: 256,
    history: 0,
};

/// How far the recorder has got (recorder -> plant). In lockstep the plant lets itself run
/// at most [`RECORDER_MAX_LAG_TICKS`] ticks ahead of it, so the recorder's queues never
/// overflow however fast the loop is.
pub const RECORDER_PROGRESS: ServiceSpec = ServiceSpec {
    topic: "recorder_progress",
    kind: ServiceKind::Telemetry,
    rate_hz: 0,
    max_publishers: 1,
    max_subscribers: 8,
    subscriber_buffer: 4,
    history: 1,
};

/// Ticks a lockstep plant may run ahead of the recorder's progress (half its queue).
pub const RECORDER_MAX_LAG_TICKS: u64 = 512;

/// How often the recorder drains its per-tick queues. Polling keeps it off the control
/// chain (no listener to signal); at 500x real time 5 ms is 250 ticks, far below
/// [`RECORDER_MAX_LAG_TICKS`].
pub const RECORDER_POLL: core::time::Duration = core::time::Duration::from_millis(5);

/// The topic of `spec`'s primary service when `spec` is a standby's (`<topic>_backup`):
/// both carry the same payload.
pub fn primary_topic(spec: &ServiceSpec) -> &'static str {
    spec.topic.strip_suffix("_backup").unwrap_or(spec.topic)
}

/// Every service, in README order.
pub const ALL: &[ServiceSpec] = &[
    PLANT_STATE,
    MEASUREMENT,
    GUIDANCE_CMD,
    INNER_REF,
    SURFACE_CMD,
    CONTROLLER_STATUS,
    SURFACE_CMD_BACKUP,
    CONTROLLER_STATUS_BACKUP,
    ARBITRATION,
    SWITCH_REQUEST,
    HEARTBEAT,
    FAULT,
    LOG,
    RECORDER_PROGRESS,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topics_unique_and_commands_single_publisher() {
        for (i, a) in ALL.iter().enumerate() {
            for b in &ALL[i + 1..] {
                assert_ne!(a.topic, b.topic);
            }
            if a.kind == ServiceKind::Command {
                assert_eq!(a.max_publishers, 1, "{}", a.topic);
            }
            // iceoryx2 refuses a history that does not fit the subscriber buffer.
            assert!(a.history < a.subscriber_buffer, "{}", a.topic);
        }
        assert_eq!(PLANT_INTEGRATION_HZ % BUS_RATE_HZ, 0);
    }
}
