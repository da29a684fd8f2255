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
    /// Messages the live view dropped: from its queue, and frames slow viewers lost; never
    /// lost to the log.
    pub live_dropped: (u64, u64),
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

/// Every topic the recorder taps.
struct Taps {
    plant: Tap<PlantState>,
    meas: Tap<Measurement>,
    gcmd: Tap<GuidanceCommand>,
    iref: Tap<InnerLoopRef>,
    scmd: Tap<SurfaceCommand>,
    stat: Tap<ControllerStatus>,
    scmd_b: Tap<SurfaceCommand>,
    stat_b: Tap<ControllerStatus>,
    arb: Tap<Arbitration>,
    req: Tap<SwitchRequest>,
    hb: Tap<Heartbeat>,
    fault: Tap<Fault>,
    lines: Tap<LogLine>,
}

/// Simulated time of the newest plant state and each process's last heartbeat state, for
/// the Log entries the drain adds.
#[derive(Default)]
struct DrainState {
    last_sim_ns: u64,
    hb_state: BTreeMap<(u64, u64), u64>,
}

impl Taps {
    fn open(bus: &Bus) -> Result<Self, BusError> {
        Ok(Self {
            plant: Tap::polled(bus, true)?,
            meas: Tap::polled(bus, true)?,
            // Only the plant numbers its samples by tick and publishes every tick; the
            // other topics carry the tick they answered, which a real-time peer may skip
            // legitimately, so a gap there is no loss (their counts are checked against
            // what was published).
            gcmd: Tap::polled(bus, false)?,
            iref: Tap::polled(bus, false)?,
            scmd: Tap::polled(bus, false)?,
            stat: Tap::polled(bus, false)?,
            // The standby's ports and the arbiter's verdicts exist in every run; a flight
            // without a standby just never publishes on them.
            scmd_b: Tap::polled_on(bus, &SURFACE_CMD_BACKUP, false)?,
            stat_b: Tap::polled_on(bus, &CONTROLLER_STATUS_BACKUP, false)?,
            arb: Tap::polled(bus, false)?,
            req: Tap::woken(bus)?,
            hb: Tap::woken(bus)?,
            fault: Tap::woken(bus)?,
            lines: Tap::woken(bus)?,
        })
    }

    /// The listeners of the rare topics, which wake the recorder (the guards the WaitSet
    /// returns borrow them for the whole run).
    fn listeners(
        &self,
    ) -> impl Iterator<Item = &bus_transport::iceoryx2::port::listener::Listener<ipc::Service>>
    {
        [
            self.hb.listener(),
            self.fault.listener(),
            self.lines.listener(),
            self.req.listener(),
        ]
        .into_iter()
        .flatten()
    }

    /// Writes every queued sample; returns how many.
    fn drain(&self, rec: &mut McapRecorder, st: &mut DrainState) -> Result<usize, NodeError> {
        let mut n = self.plant.drain(|s| {
            st.last_sim_ns = st.last_sim_ns.max(s.sim_time_ns);
            rec.record_plant_state(s)
        })?;
        n += self.meas.drain(|s| rec.record(s))?;
        n += self.gcmd.drain(|s| rec.record(s))?;
        n += self.iref.drain(|s| rec.record(s))?;
        n += self.scmd.drain(|s| rec.record(s))?;
        n += self.stat.drain(|s| rec.record(s))?;
        n += self
            .scmd_b
            .drain(|s| rec.record_on(SURFACE_CMD_BACKUP.topic, s))?;
        n += self
            .stat_b
            .drain(|s| rec.record_on(CONTROLLER_STATUS_BACKUP.topic, s))?;
        n += self.arb.drain(|s| rec.record(s))?;
        n += self.req.drain(|s| rec.record(s))?;
        n += self.hb.drain(|s| {
            rec.record_heartbeat(s)?;
            // Lifecycle changes go to the Log panel too.
            if st.hb_state.insert((s.role, s.pid), s.state) != Some(s.state) {
                rec.log(
                    s.sim_time_ns,
                    Level::Info,
                    bus_schema::role::name(s.role),
                    &format!("pid {} {}", s.pid, hb_state_name(s.state)),
                )?;
            }
            Ok(())
        })?;
        n += self.fault.drain(|s| {
            rec.record(s)?;
            rec.log(
                s.sim_time_ns,
                severity_level(s.severity),
                bus_schema::role::name(s.role),
                &format!("fault {}: {}", s.code, s.text()),
            )
        })?;
        // The processes' own log lines land on the Log panel, not as a bus topic.
        n += self.lines.drain(|l| {
            rec.log(
                l.sim_time_ns,
                line_level(l.level),
                bus_schema::role::name(l.role),
                &l.text(),
            )
        })?;
        Ok(n)
    }

    /// Samples lost so far on the plant-numbered and per-tick topics.
    fn missed_total(&self) -> u64 {
        self.plant.missed.get()
            + self.meas.missed.get()
            + self.iref.missed.get()
            + self.scmd.missed.get()
            + self.stat.missed.get()
            + self.gcmd.missed.get()
    }

    /// Samples lost per bus topic.
    fn missed_by_topic(&self) -> BTreeMap<String, u64> {
        [
            (PlantState::SERVICE.topic, self.plant.missed.get()),
            (Measurement::SERVICE.topic, self.meas.missed.get()),
            (GuidanceCommand::SERVICE.topic, self.gcmd.missed.get()),
            (InnerLoopRef::SERVICE.topic, self.iref.missed.get()),
            (SurfaceCommand::SERVICE.topic, self.scmd.missed.get()),
            (ControllerStatus::SERVICE.topic, self.stat.missed.get()),
        ]
        .into_iter()
        .map(|(t, m)| (t.to_string(), m))
        .collect()
    }
}

fn hb_state_name(state: u64) -> &'static str {
    match state {
        bus_schema::hb_state::STARTING => "starting",
        bus_schema::hb_state::RUNNING => "running",
        bus_schema::hb_state::STOPPING => "stopping",
        _ => "unknown state",
    }
}

fn severity_level(severity: u64) -> Level {
    match severity {
        severity::INFO => Level::Info,
        severity::WARNING => Level::Warning,
        severity::ERROR => Level::Error,
        _ => Level::Fatal,
    }
}

/// The Log level of a `LogLine` level (1 debug .. 4 error, above that fatal).
fn line_level(level: u64) -> Level {
    match level {
        1 => Level::Debug,
        2 => Level::Info,
        3 => Level::Warning,
        4 => Level::Error,
        _ => Level::Fatal,
    }
}

/// Records everything published under `prefix` to `out` (and serves it on `live`) until
/// `stop` is set, then drains the queues once more and finalizes the file (summary and
/// indexes).
pub fn record(
    bus: &Bus,
    out: &Path,
    cfg: RecorderConfig,
    metadata: &BTreeMap<String, String>,
    live: Option<recorder::live::LiveServer>,
    stop: &AtomicBool,
) -> Result<RecordSummary, NodeError> {
    let mut rec = McapRecorder::create(out, cfg)?;
    if let Some(l) = live {
        rec.serve_live(l);
    }
    rec.write_metadata(recorder::tools::FLIGHT_METADATA, metadata)?;
    let taps = Taps::open(bus)?;
    let ws = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| NodeError::Wait(format!("{e:?}")))?;
    let mut guards = Vec::new();
    for l in taps.listeners() {
        guards.push(
            ws.attach_notification(l)
                .map_err(|e| NodeError::Wait(format!("{e:?}")))?,
        );
    }
    let _poll = ws
        .attach_interval(RECORDER_POLL)
        .map_err(|e| NodeError::Wait(format!("{e:?}")))?;
    let mut st = DrainState::default();
    let progress = bus.publisher::<RecorderProgress>()?;
    // Every subscription exists now: announce it, so a launcher may start the clock.
    let hb_pub = bus.publisher::<Heartbeat>()?;
    // Stamped with the newest simulated time recorded: the recorder has no tick of its own,
    // and its beats then sit in the log where the flight was when they were sent.
    let beat = |state: u64, sim_time_ns: u64| {
        hb_pub.publish(&Heartbeat {
            role: bus_schema::role::RECORDER,
            pid: u64::from(std::process::id()),
            state,
            schema_version: u64::from(bus_schema::SCHEMA_VERSION),
            sim_time_ns,
            ..Default::default()
        })
    };
    beat(bus_schema::hb_state::RUNNING, 0)?;
    let beat_every = Duration::from_secs(1) / bus_schema::services::HEARTBEAT_RATE_HZ;
    let mut last_beat = std::time::Instant::now();
    let mut acked: Option<u64> = None;
    let mut last_data = std::time::Instant::now();
    while !stop.load(Ordering::Relaxed) {
        // Beat on like every process: a supervisor that missed the first beat (its queue
        // overflowed while it was descheduled) still learns the recorder is up.
        if last_beat.elapsed() >= beat_every {
            beat(bus_schema::hb_state::RUNNING, st.last_sim_ns)?;
            last_beat = std::time::Instant::now();
        }
        ws.wait_and_process_once_with_timeout(
            |_| CallbackProgression::Stop,
            Duration::from_millis(100),
        )
        .map_err(|e| NodeError::Wait(format!("{e:?}")))?;
        // A bus quiet for 200 ms of wall time (a paused or finished run): put what is
        // buffered on disk. Busy runs flush every simulated second (see the writer).
        if taps.drain(&mut rec, &mut st)? > 0 {
            last_data = std::time::Instant::now();
        } else if last_data.elapsed() > Duration::from_millis(200) {
            rec.flush_if_dirty()?;
        }
        // Tell a lockstep plant how far it may run ahead (see RecorderGate).
        if taps.plant.last_seq.get() != acked {
            acked = taps.plant.last_seq.get();
            if let Some(seq) = acked {
                progress.publish(&RecorderProgress {
                    recorded_plant_seq: seq,
                    missed: taps.missed_total(),
                    ..Default::default()
                })?;
            }
        }
    }
    // Whatever was published before the stop request is still queued: keep it.
    while taps.drain(&mut rec, &mut st)? > 0 {}
    let missed = taps.missed_by_topic();
    let total_missed: u64 = missed.values().sum();
    if total_missed > 0 {
        rec.log(
            st.last_sim_ns,
            Level::Error,
            "recorder",
            &format!("{total_missed} samples lost to full queues: {missed:?}"),
        )?;
    }
    let _ = beat(bus_schema::hb_state::STOPPING, st.last_sim_ns);
    let live_dropped = rec.stop_live();
    let counts = rec.finish()?;
    Ok(RecordSummary {
        counts,
        missed,
        live_dropped,
    })
}
