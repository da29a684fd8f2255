//! The recorder process's loop: subscribe to every bus topic with recorder-sized queues,
//! wake on any of them (iceoryx2 WaitSet), drain everything into the MCAP file, count any
//! sample lost to a full queue (sequence gaps), and finalize on request.

use bus_schema::services::{
    ServiceSpec, CONTROLLER_STATUS_BACKUP, RECORDER_POLL, SURFACE_CMD_BACKUP,
};
use bus_schema::{
    severity, Arbitration, BusPayload, ControllerStatus, Fault, GuidanceCommand, Heartbeat,
    InnerLoopRef, LogLine, Measurement, PlantState, RecorderProgress, SurfaceCommand,
    SwitchRequest,
};
use bus_transport::iceoryx2::prelude::*;
use bus_transport::{Bus, BusError, BusSubscriber, PolledSubscriber, RECORDER_BUFFER};
use recorder::foxglove::Level;
use recorder::writer::{McapRecorder, RecordError, RecorderConfig};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Why the recorder stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Bus problem.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// File problem.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// WaitSet problem.
    #[error("recorder wait set: {0}")]
    Wait(String),
}

/// What a recording run wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordSummary {
    /// Messages per MCAP topic.
    pub counts: BTreeMap<String, u64>,
    /// Samples lost per bus topic (sequence gaps: the queue overflowed).
    pub missed: BTreeMap<String, u64>,
}

/// Where a tap's samples come from: a subscriber whose listener wakes the recorder (rare
/// topics), or one it polls (per-tick topics: signalling the recorder on every sample cost
/// the control chain a system call and a wake-up per message).
enum Port<T: BusPayload> {
    Woken(Box<BusSubscriber<T>>),
    Polled(PolledSubscriber<T>),
}

// Counters are Cells: the WaitSet guards borrow the subscribers' listeners for the whole run.
struct Tap<T: BusPayload> {
    port: Port<T>,
    last_seq: Cell<Option<u64>>,
    missed: Cell<u64>,
    /// Per-tick topics have consecutive sequence numbers; gaps there are lost samples.
    dense: bool,
}

impl<T: BusPayload> Tap<T> {
    fn polled(bus: &Bus, dense: bool) -> Result<Self, BusError> {
        Self::polled_on(bus, &T::SERVICE, dense)
    }

    fn polled_on(bus: &Bus, spec: &ServiceSpec, dense: bool) -> Result<Self, BusError> {
        Ok(Self::with(
            Port::Polled(bus.polled_subscriber_on::<T>(spec, RECORDER_BUFFER)?),
            dense,
        ))
    }

    fn woken(bus: &Bus) -> Result<Self, BusError> {
        Ok(Self::with(
            Port::Woken(Box::new(bus.subscriber_with_buffer::<T>(RECORDER_BUFFER)?)),
            false,
        ))
    }

    fn with(port: Port<T>, dense: bool) -> Self {
        Self {
            port,
            last_seq: Cell::new(None),
            missed: Cell::new(0),
            dense,
        }
    }

    fn listener(&self) -> Option<&bus_transport::iceoryx2::port::listener::Listener<ipc::Service>> {
        match &self.port {
            Port::Woken(s) => Some(s.listener()),
            Port::Polled(_) => None,
        }
    }

    fn drain(&self, mut f: impl FnMut(&T) -> Result<(), RecordError>) -> Result<usize, NodeError> {
        if let Port::Woken(s) = &self.port {
            s.drain_events()?;
        }
        let mut n = 0;
        loop {
            let next = match &self.port {
                Port::Woken(s) => s.try_recv()?,
                Port::Polled(s) => s.try_recv()?,
            };
            let Some(s) = next else { break };
            if self.dense {
                if let Some(prev) = self.last_seq.get() {
                    self.missed
                        .set(self.missed.get() + s.seq().saturating_sub(prev + 1));
                }
                self.last_seq.set(Some(s.seq()));
            }
            f(&s)?;
            n += 1;
        }
        Ok(n)
    }
}

/// Records everything published under `prefix` to `out` until `stop` is set, then drains
/// the queues once more and finalizes the file (summary and indexes).
pub fn record(
    bus: &Bus,
    out: &Path,
    cfg: RecorderConfig,
    metadata: &BTreeMap<String, String>,
    stop: &AtomicBool,
) -> Result<RecordSummary, NodeError> {
    let mut rec = McapRecorder::create(out, cfg)?;
    rec.write_metadata(recorder::tools::FLIGHT_METADATA, metadata)?;
    let plant = Tap::<PlantState>::polled(bus, true)?;
    let meas = Tap::<Measurement>::polled(bus, true)?;
    // Only the plant numbers its samples by tick and publishes every tick; the other
    // topics carry the tick they answered, which a real-time peer may skip legitimately,
    // so a gap there is no loss (their counts are checked against what was published).
    let gcmd = Tap::<GuidanceCommand>::polled(bus, false)?;
    let iref = Tap::<InnerLoopRef>::polled(bus, false)?;
    let scmd = Tap::<SurfaceCommand>::polled(bus, false)?;
    let stat = Tap::<ControllerStatus>::polled(bus, false)?;
    // The standby's ports and the arbiter's verdicts exist in every run; a flight without
    // a standby just never publishes on them.
    let scmd_b = Tap::<SurfaceCommand>::polled_on(bus, &SURFACE_CMD_BACKUP, false)?;
    let stat_b = Tap::<ControllerStatus>::polled_on(bus, &CONTROLLER_STATUS_BACKUP, false)?;
    let arb = Tap::<Arbitration>::polled(bus, false)?;
    let req = Tap::<SwitchRequest>::woken(bus)?;
    let hb = Tap::<Heartbeat>::woken(bus)?;
    let fault = Tap::<Fault>::woken(bus)?;
    let lines = Tap::<LogLine>::woken(bus)?;
    let ws = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| NodeError::Wait(format!("{e:?}")))?;
    let mut guards = Vec::new();
    for l in [
        hb.listener(),
        fault.listener(),
        lines.listener(),
        req.listener(),
    ]
    .into_iter()
    .flatten()
    {
        guards.push(
            ws.attach_notification(l)
                .map_err(|e| NodeError::Wait(format!("{e:?}")))?,
        );
    }
    let _poll = ws
        .attach_interval(RECORDER_POLL)
        .map_err(|e| NodeError::Wait(format!("{e:?}")))?;
    let mut last_sim_ns = 0u64;
    let mut hb_state: BTreeMap<(u64, u64), u64> = BTreeMap::new();
    let mut drain_all = |rec: &mut McapRecorder| -> Result<usize, NodeError> {
        let mut n = plant.drain(|s| {
            last_sim_ns = last_sim_ns.max(s.sim_time_ns);
            rec.record_plant_state(s)
        })?;
        n += meas.drain(|s| rec.record(s))?;
        n += gcmd.drain(|s| rec.record(s))?;
        n += iref.drain(|s| rec.record(s))?;
        n += scmd.drain(|s| rec.record(s))?;
        n += stat.drain(|s| rec.record(s))?;
        n += scmd_b.drain(|s| rec.record_on(SURFACE_CMD_BACKUP.topic, s))?;
        n += stat_b.drain(|s| rec.record_on(CONTROLLER_STATUS_BACKUP.topic, s))?;
        n += arb.drain(|s| rec.record(s))?;
        n += req.drain(|s| rec.record(s))?;
        n += hb.drain(|s| {
            rec.record(s)?;
            // Lifecycle changes go to the Log panel too.
            let key = (s.role, s.pid);
            if hb_state.insert(key, s.state) != Some(s.state) {
                let state = match s.state {
                    bus_schema::hb_state::STARTING => "starting",
                    bus_schema::hb_state::RUNNING => "running",
                    bus_schema::hb_state::STOPPING => "stopping",
                    _ => "unknown state",
                };
                rec.log(
                    s.sim_time_ns,
                    Level::Info,
                    bus_schema::role::name(s.role),
                    &format!("pid {} {state}", s.pid),
                )?;
            }
            Ok(())
        })?;
        n += fault.drain(|s| {
            rec.record(s)?;
            let level = match s.severity {
                severity::INFO => Level::Info,
                severity::WARNING => Level::Warning,
                severity::ERROR => Level::Error,
                _ => Level::Fatal,
            };
            rec.log(
                s.sim_time_ns,
                level,
                bus_schema::role::name(s.role),
                &format!("fault {}: {}", s.code, s.text()),
            )
        })?;
        n += lines.drain(|l| {
            let level = match l.level {
                1 => Level::Debug,
                2 => Level::Info,
                3 => Level::Warning,
                4 => Level::Error,
                _ => Level::Fatal,
            };
            // The processes' own log lines land on the Log panel, not as a bus topic.
            rec.log(
                l.sim_time_ns,
                level,
                bus_schema::role::name(l.role),
                &l.text(),
            )
        })?;
        Ok(n)
    };
    let progress = bus.publisher::<RecorderProgress>()?;
    // Every subscription exists now: announce it, so a launcher may start the clock.
    let hb_pub = bus.publisher::<Heartbeat>()?;
    let beat = |state: u64| {
        hb_pub.publish(&Heartbeat {
            role: bus_schema::role::RECORDER,
            pid: u64::from(std::process::id()),
            state,
            schema_version: u64::from(bus_schema::SCHEMA_VERSION),
            ..Default::default()
        })
    };
    beat(bus_schema::hb_state::RUNNING)?;
    let beat_every = Duration::from_secs(1) / bus_schema::services::HEARTBEAT_RATE_HZ;
    let mut last_beat = std::time::Instant::now();
    let mut acked: Option<u64> = None;
    let mut last_data = std::time::Instant::now();
    while !stop.load(Ordering::Relaxed) {
        // Beat on like every process: a supervisor that missed the first beat (its queue
        // overflowed while it was descheduled) still learns the recorder is up.
        if last_beat.elapsed() >= beat_every {
            beat(bus_schema::hb_state::RUNNING)?;
            last_beat = std::time::Instant::now();
        }
        ws.wait_and_process_once_with_timeout(
            |_| CallbackProgression::Stop,
            Duration::from_millis(100),
        )
        .map_err(|e| NodeError::Wait(format!("{e:?}")))?;
        // A bus quiet for 200 ms of wall time (a paused or finished run): put what is
        // buffered on disk. Busy runs flush every simulated second (see the writer).
        if drain_all(&mut rec)? > 0 {
            last_data = std::time::Instant::now();
        } else if last_data.elapsed() > Duration::from_millis(200) {
            rec.flush_if_dirty()?;
        }
        // Tell a lockstep plant how far it may run ahead (see RecorderGate).
        if plant.last_seq.get() != acked {
            acked = plant.last_seq.get();
            if let Some(seq) = acked {
                let missed = plant.missed.get()
                    + meas.missed.get()
                    + iref.missed.get()
                    + scmd.missed.get()
                    + stat.missed.get()
                    + gcmd.missed.get();
                progress.publish(&RecorderProgress {
                    recorded_plant_seq: seq,
                    missed,
                    ..Default::default()
                })?;
            }
        }
    }
    // Whatever was published before the stop request is still queued: keep it.
    while drain_all(&mut rec)? > 0 {}
    let mut missed = BTreeMap::new();
    for (topic, m) in [
        (PlantState::SERVICE.topic, plant.missed.get()),
        (Measurement::SERVICE.topic, meas.missed.get()),
        (GuidanceCommand::SERVICE.topic, gcmd.missed.get()),
        (InnerLoopRef::SERVICE.topic, iref.missed.get()),
        (SurfaceCommand::SERVICE.topic, scmd.missed.get()),
        (ControllerStatus::SERVICE.topic, stat.missed.get()),
    ] {
        missed.insert(topic.to_string(), m);
    }
    let total_missed: u64 = missed.values().sum();
    if total_missed > 0 {
        rec.log(
            last_sim_ns,
            Level::Error,
            "recorder",
            &format!("{total_missed} samples lost to full queues: {missed:?}"),
        )?;
    }
    let _ = beat(bus_schema::hb_state::STOPPING);
    let counts = rec.finish()?;
    Ok(RecordSummary { counts, missed })
}
