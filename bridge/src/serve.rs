//! The simulation host's end of a remote role's link (`ghv-bridge serve`, started by
//! `ghv run --remote ROLE` in the role's place): listens on one zenoh endpoint, accepts
//! one joiner for the role (schema checked), then carries what the role reads to it and
//! what it writes back, supervises the link and measures its round trips.

use crate::hello::{link_services, mismatch, Hello, Welcome, MAX_HELLO_BYTES};
use crate::link::{self, End, Locator, Way};
use crate::ports::{admissible, forward, inbound, outbound, type_name, Inbound, Outbound};
use crate::stats::{LinkReport, Outage, Series};
use crate::{BridgeError, Bye, BYE, PING, PONG};
use bus_schema::process::{ProcessEnv, Role};
use bus_schema::services::{primary_topic, MEASUREMENT};
use bus_schema::{fault_code, role, Fault, Measurement, SurfaceCommand, SCHEMA_VERSION};
use bus_transport::Bus;
use ghv_sys::monotonic_ns;
use std::cell::OnceCell;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::bytes::ZBytes;
use zenoh::Wait;

/// How often the run pings the joiner.
pub const PING_EVERY: Duration = Duration::from_millis(10);

/// How long the link's receive loop waits for the joiner before looking at the clock.
const POLL: Duration = Duration::from_millis(5);

/// Ticks whose measurement send time is kept, to time the command answering each.
const RING: usize = 4096;

/// What `ghv-bridge serve` is given.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The remote role's contract in this run (role, prefix, scenario, output folder,
    /// timing).
    pub env: ProcessEnv,
    /// Where to listen.
    pub listen: Locator,
    /// The user's zenoh configuration (credentials).
    pub config: Option<PathBuf>,
}

/// How the link ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ServeEnd {
    /// The remote role ended cleanly (or the flight did, and the run stopped the bridge).
    Clean,
    /// The run stopped the bridge before the flight's end (Ctrl-C, a failed start).
    Interrupted,
    /// The remote role failed on its host: how.
    RemoteFailed(String),
}

/// State the bridge's threads share.
struct Shared {
    stop: AtomicBool,
    /// Newest measurement tick carried (for the faults' tick).
    last_seq: AtomicU64,
    last_sim_ns: AtomicU64,
    /// `(tick + 1, send time)` of the last [`RING`] measurements.
    sent_seq: Vec<AtomicU64>,
    sent_ns: Vec<AtomicU64>,
    /// Send time of the oldest ping or measurement since the joiner was last heard
    /// (0: none outstanding). Silence counts from a question, so a bridge that was itself
    /// not scheduled (and so asked nothing) does not blame the link.
    asked_ns: AtomicU64,
    /// Send time of the last tick's measurement (0: not sent yet). Anything heard after it
    /// ends the flight's part of the link; the rest is the goodbye.
    last_tick_sent_ns: AtomicU64,
}

impl Shared {
    /// Notes a question to the joiner sent at `ns`, unless an older one is unanswered.
    fn asked(&self, ns: u64) {
        let _ = self
            .asked_ns
            .compare_exchange(0, ns.max(1), Ordering::Relaxed, Ordering::Relaxed);
    }
}

/// Runs the simulation host's end until the remote role ends or the run stops it.
pub fn serve(o: &ServeOptions) -> Result<ServeEnd, BridgeError> {
    let role = o.env.role;
    if !role.may_be_remote() {
        return Err(BridgeError::Usage(format!(
            "--remote {}: only the controllers and the guidance fly on another host (the plant owns the clock, the recorder the log)",
            role.name()
        )));
    }
    let scenario_toml = std::fs::read_to_string(&o.env.scenario).map_err(|e| BridgeError::Io {
        path: o.env.scenario.display().to_string(),
        err: e,
    })?;
    let cfg = link::config(End::Listen, &o.listen, o.config.as_deref())?;
    let session = link::open(cfg, End::Listen, &o.listen)?;
    let shared = Arc::new(Shared {
        stop: AtomicBool::new(false),
        last_seq: AtomicU64::new(0),
        last_sim_ns: AtomicU64::new(0),
        sent_seq: (0..RING).map(|_| AtomicU64::new(0)).collect(),
        sent_ns: (0..RING).map(|_| AtomicU64::new(0)).collect(),
        asked_ns: AtomicU64::new(0),
        last_tick_sent_ns: AtomicU64::new(0),
    });
    // The ports on this host's bus exist before anyone joins: the plant publishes only
    // after the remote role's first heartbeat, which comes over the link.
    let (down_tx, down_rx) = mpsc::channel::<Down>();
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), BridgeError>>();
    let out = {
        let shared = shared.clone();
        let env = o.env.clone();
        let ready_tx = ready_tx.clone();
        std::thread::Builder::new()
            .name("bridge-out".into())
            .spawn(move || out_loop(&env, &shared, down_rx, ready_tx))
            .map_err(|e| BridgeError::Link(format!("thread: {e}")))?
    };
    let (in_tx, in_rx) = mpsc::sync_channel::<(String, ZBytes, u64)>(4096);
    let inbound_bus = Bus::new(
        &bus_transport::node_name("ghv-bridge-in", &o.env.prefix),
        &o.env.prefix,
    )?;
    let ins: Vec<Box<dyn Inbound>> = role
        .writes()
        .iter()
        .map(|s| inbound(&inbound_bus, s))
        .collect::<Result<_, _>>()?;
    match ready_rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(e),
        Err(_) => return Err(BridgeError::Link("the outbound thread ended".into())),
    }
    // One joiner, and only one, for the role.
    let (join_tx, join_rx) = mpsc::sync_channel::<(String, String)>(1);
    let lockstep = o.env.mode == bus_schema::process::Mode::Lockstep;
    let accepted: Arc<Mutex<Option<String>>> = Arc::new(Mutex::new(None));
    let _queryable = {
        let accepted = accepted.clone();
        let prefix = o.env.prefix.clone();
        session
            .declare_queryable(link::JOIN_KEY)
            .callback(move |q| {
                let answer = decide(&q, role, lockstep, &accepted, &prefix, &scenario_toml);
                let r = match answer {
                    Ok((welcome, peer)) => {
                        let text = serde_json::to_string(&welcome).expect("a welcome serializes");
                        let _ = join_tx.try_send((welcome.token.clone(), peer));
                        q.reply(q.key_expr().clone(), text).wait()
                    }
                    Err(reason) => q.reply_err(reason).wait(),
                };
                if let Err(e) = r {
                    ghv_sys::eprint_line(&format!(
                        "[bridge] cannot answer a join: {}",
                        link::one_line(&e.to_string())
                    ));
                }
            })
            .wait()
            .map_err(|e| BridgeError::Link(link::one_line(&e.to_string())))?
    };
    ghv_sys::eprint_line(&format!(
        "[bridge] {} waits for a joiner on {} (ghv join --zenoh-connect {})",
        role.label(),
        o.listen,
        o.listen
    ));
    let (token, peer) = loop {
        if ghv_sys::stop_requested() {
            shared.stop.store(true, Ordering::Relaxed);
            let _ = out.join();
            return Ok(ServeEnd::Interrupted);
        }
        match join_rx.recv_timeout(Duration::from_millis(20)) {
            Ok(j) => break j,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(BridgeError::Link("the join queryable ended".into()))
            }
        }
    };
    ghv_sys::eprint_line(&format!("[bridge] {} joined from {peer}", role.label()));
    let _sub = {
        session
            .declare_subscriber(link::key(&token, Way::Up, "*"))
            .callback(move |s| {
                let topic = s
                    .key_expr()
                    .as_str()
                    .rsplit('/')
                    .next()
                    .unwrap_or("")
                    .to_string();
                // A full queue means the bus side stalled; the sender's reliability and the
                // link timeout cover what is lost.
                let _ = in_tx.try_send((topic, s.payload().clone(), monotonic_ns()));
            })
            .wait()
            .map_err(|e| BridgeError::Link(link::one_line(&e.to_string())))?
    };
    let down = Down {
        pubs: role
            .reads()
            .iter()
            .map(|s| link::publisher(&session, &link::key(&token, Way::Down, s.topic), lockstep))
            .collect::<Result<_, _>>()?,
        ping: link::publisher(&session, &link::key(&token, Way::Down, PING), lockstep)?,
    };
    down_tx
        .send(down)
        .map_err(|_| BridgeError::Link("the outbound thread ended".into()))?;
    let end = in_loop(o, &shared, &ins, in_rx, &peer);
    shared.stop.store(true, Ordering::Relaxed);
    let _ = out.join();
    // A close over a dead link waits on it: bounded, and what is still declared is left
    // to the process's end rather than undeclared over the dead link.
    let (done_tx, done_rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = session.close().wait();
        let _ = done_tx.send(());
    });
    let _ = done_rx.recv_timeout(Duration::from_secs(1));
    std::mem::forget(_sub);
    std::mem::forget(_queryable);
    end
}

/// The answer to one join request: the welcome and the joiner's name, or why not.
fn decide(
    q: &zenoh::query::Query,
    role: Role,
    lockstep: bool,
    accepted: &Mutex<Option<String>>,
    prefix: &str,
    scenario_toml: &str,
) -> Result<(Welcome, String), String> {
    let bytes = q
        .payload()
        .map(|p| p.to_bytes().into_owned())
        .unwrap_or_default();
    if bytes.len() > MAX_HELLO_BYTES {
        return Err(format!(
            "a join request of {} bytes (at most {MAX_HELLO_BYTES})",
            bytes.len()
        ));
    }
    let hello: Hello = serde_json::from_slice(&bytes)
        .map_err(|e| format!("the join request is not a ghv join: {e}"))?;
    let peer = format!("{} pid {}", hello.host, hello.pid);
    if hello.schema_version != SCHEMA_VERSION {
        return Err(format!(
            "the joiner speaks bus schema version {}, this run {SCHEMA_VERSION}: build both hosts from the same source",
            hello.schema_version
        ));
    }
    if let Some(m) = mismatch(role, &hello.types, "the joiner") {
        return Err(m);
    }
    let mut a = accepted.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(first) = a.as_ref() {
        return Err(format!(
            "the {} of this run is already joined (by {first})",
            role.label()
        ));
    }
    *a = Some(peer.clone());
    let token = format!(
        "{:016x}{:016x}",
        rand::random::<u64>(),
        rand::random::<u64>()
    );
    let types = link_services(role)
        .iter()
        .filter_map(|s| type_name(s).map(|t| (s.topic.to_string(), t.to_string())))
        .collect();
    Ok((
        Welcome {
            role: role.name().to_string(),
            prefix: prefix.to_string(),
            scenario_toml: scenario_toml.to_string(),
            token,
            types,
            lockstep,
        },
        peer,
    ))
}

/// The link's publishers, once a joiner is accepted: one per service the role reads (in
/// `Role::reads` order) and the ping.
struct Down {
    pubs: Vec<zenoh::pubsub::Publisher<'static>>,
    ping: zenoh::pubsub::Publisher<'static>,
}

/// This host's bus to the link: wakes on every carried service (and every ping period),
/// sends each sample's bytes. Before the join, samples are drained and dropped.
fn out_loop(
    env: &ProcessEnv,
    shared: &Shared,
    down_rx: mpsc::Receiver<Down>,
    ready: mpsc::Sender<Result<(), BridgeError>>,
) {
    let link_err = |e: zenoh::Error| BridgeError::Link(link::one_line(&e.to_string()));
    let run = || -> Result<(), BridgeError> {
        let bus = Bus::new(
            &bus_transport::node_name("ghv-bridge-out", &env.prefix),
            &env.prefix,
        )?;
        let reads = env.role.reads();
        let outs: Vec<Box<dyn Outbound>> = reads
            .iter()
            .map(|s| outbound(&bus, s))
            .collect::<Result<_, _>>()?;
        let measurement = reads
            .iter()
            .position(|s| primary_topic(s) == MEASUREMENT.topic);
        let _ = ready.send(Ok(()));
        let down: OnceCell<Down> = OnceCell::new();
        let mut ping_seq = 0u64;
        let mut last_ping = 0u64;
        forward(
            &outs,
            PING_EVERY,
            || {
                if down.get().is_none() {
                    if let Ok(d) = down_rx.try_recv() {
                        let _ = down.set(d);
                    }
                }
                let now = monotonic_ns();
                if let Some(d) = down.get() {
                    if now.saturating_sub(last_ping) >= PING_EVERY.as_nanos() as u64 {
                        last_ping = now;
                        ping_seq += 1;
                        let mut b = [0u8; 16];
                        b[..8].copy_from_slice(&ping_seq.to_le_bytes());
                        b[8..].copy_from_slice(&now.to_le_bytes());
                        d.ping.put(b.to_vec()).wait().map_err(link_err)?;
                        shared.asked(now);
                    }
                }
                Ok(!shared.stop.load(Ordering::Relaxed) && !ghv_sys::stop_requested())
            },
            |i, bytes| {
                let Some(d) = down.get() else { return Ok(()) };
                let mut last_tick = false;
                if Some(i) == measurement {
                    if let Ok(m) = bytemuck::try_pod_read_unaligned::<Measurement>(bytes) {
                        let k = (m.seq as usize) % RING;
                        shared.sent_ns[k].store(monotonic_ns(), Ordering::Relaxed);
                        shared.sent_seq[k].store(m.seq + 1, Ordering::Relaxed);
                        shared.last_seq.store(m.seq, Ordering::Relaxed);
                        shared.last_sim_ns.store(m.sim_time_ns, Ordering::Relaxed);
                        last_tick = m.seq + 1 >= env.ticks;
                    }
                }
                d.pubs[i].put(bytes.to_vec()).wait().map_err(link_err)?;
                let sent = monotonic_ns();
                shared.asked(sent);
                if last_tick {
                    shared.last_tick_sent_ns.store(sent, Ordering::Relaxed);
                }
                Ok(())
            },
        )
    };
    if let Err(e) = run() {
        let _ = ready.send(Err(BridgeError::Link(e.to_string())));
        ghv_sys::eprint_line(&format!("[bridge] outbound: {e}"));
        shared.stop.store(true, Ordering::Relaxed);
    }
}

/// The link to this host's bus: publishes what comes (admitted by size and role),
/// measures round trips, watches the link, writes `link_<role>.json` at the end.
fn in_loop(
    o: &ServeOptions,
    shared: &Shared,
    ins: &[Box<dyn Inbound>],
    rx: mpsc::Receiver<(String, ZBytes, u64)>,
    peer: &str,
) -> Result<ServeEnd, BridgeError> {
    let env = &o.env;
    let role = env.role;
    let period_ns = 1_000_000_000 / u64::from(env.bus_hz.max(1));
    // The plant's own patience: in lockstep its wait for a command, in real time the
    // deadline periods of its watch.
    let timeout_ns = match env.mode {
        bus_schema::process::Mode::Lockstep => env.lockstep_timeout_ms * 1_000_000,
        bus_schema::process::Mode::Realtime => u64::from(env.deadline_periods) * period_ns,
    }
    .max(2 * PING_EVERY.as_nanos() as u64);
    let mut ping = Series::with_capacity(16 * (env.duration_s as usize).max(60) * 100);
    let mut tick = Series::with_capacity(env.ticks as usize + 16);
    let mut refused = 0u64;
    let mut outages: Vec<Outage> = Vec::new();
    let mut last_rx = monotonic_ns();
    let mut down_since: Option<(u64, u64)> = None;
    let fault_port = ins
        .iter()
        .find(|p| p.spec().topic == bus_schema::services::FAULT.topic);
    let (lost_code, back_code) = if role.is_controller() {
        (
            fault_code::CONTROLLER_LOST,
            fault_code::CONTROLLER_RECOVERED,
        )
    } else {
        (fault_code::GUIDANCE_LOST, fault_code::GUIDANCE_RECOVERED)
    };
    let fault = |code: u64, text: &str| {
        let mut f = Fault {
            seq: shared.last_seq.load(Ordering::Relaxed),
            sim_time_ns: shared.last_sim_ns.load(Ordering::Relaxed),
            role: role::SUPERVISOR,
            pid: u64::from(std::process::id()),
            code,
            severity: fault_code::severity(code),
            ..Default::default()
        };
        f.set_text(text);
        ghv_sys::eprint_line(&format!("[bridge] {text}"));
        if let Some(p) = fault_port {
            let _ = p.publish(bytemuck::bytes_of(&f));
        }
    };
    let mut end = ServeEnd::Interrupted;
    // The link is watched while it carries the flight: once the joiner is heard after the
    // last tick's measurement, nothing it sends can change the flight (its goodbye and
    // the end of its host's processes are the launcher's to wait for).
    let mut flight_carried = false;
    let mut last_wake = monotonic_ns();
    loop {
        if shared.stop.load(Ordering::Relaxed) || ghv_sys::stop_requested() {
            let done = shared.last_seq.load(Ordering::Relaxed) + 1 >= env.ticks;
            if done {
                end = ServeEnd::Clean;
            }
            break;
        }
        let now = monotonic_ns();
        // A wake-up long after the last one means this bridge was not scheduled: what the
        // joiner sent meanwhile may still be queued behind its receive task.
        let scheduled = now.saturating_sub(last_wake) < 3 * POLL.as_nanos() as u64;
        last_wake = now;
        match rx.recv_timeout(POLL) {
            Ok((topic, payload, at)) => {
                last_rx = at;
                shared.asked_ns.store(0, Ordering::Relaxed);
                let last_tick = shared.last_tick_sent_ns.load(Ordering::Relaxed);
                flight_carried |= last_tick != 0 && at >= last_tick;
                if let Some((from_tick, since)) = down_since.take() {
                    let ms = (at - since) as f64 * 1e-6;
                    outages.push(Outage {
                        from_tick,
                        ms,
                        recovered: true,
                    });
                    fault(
                        back_code,
                        &format!(
                            "{} link up again after {ms:.0} ms ({})",
                            role.label(),
                            o.listen
                        ),
                    );
                }
                let bytes = payload.to_bytes();
                match topic.as_str() {
                    PONG => {
                        if bytes.len() == 16 {
                            let t = u64::from_le_bytes(bytes[8..].try_into().expect("8 bytes"));
                            ping.push(at.saturating_sub(t));
                        } else {
                            refused += 1;
                        }
                    }
                    BYE => {
                        let bye: Option<Bye> = serde_json::from_slice(&bytes).ok();
                        end = match bye {
                            Some(b) => {
                                if let Some(rt) = b.realtime {
                                    let _ = std::fs::write(
                                        env.out.join(format!("realtime_{}.json", role.name())),
                                        rt,
                                    );
                                }
                                if b.ok {
                                    ServeEnd::Clean
                                } else {
                                    ServeEnd::RemoteFailed(format!(
                                        "{} on {peer}: {}",
                                        role.label(),
                                        b.status
                                    ))
                                }
                            }
                            None => ServeEnd::RemoteFailed(format!(
                                "{} on {peer}: a goodbye that is not one",
                                role.label()
                            )),
                        };
                        break;
                    }
                    t => match ins.iter().find(|p| p.spec().topic == t) {
                        Some(p) if admissible(p.spec(), &bytes, role.code()) => {
                            p.publish(&bytes)?;
                            if primary_topic(p.spec()) == bus_schema::services::SURFACE_CMD.topic {
                                if let Ok(c) =
                                    bytemuck::try_pod_read_unaligned::<SurfaceCommand>(&bytes)
                                {
                                    let i = (c.plant_seq as usize) % RING;
                                    if shared.sent_seq[i].load(Ordering::Relaxed) == c.plant_seq + 1
                                    {
                                        let t0 = shared.sent_ns[i].load(Ordering::Relaxed);
                                        tick.push(at.saturating_sub(t0));
                                        shared.sent_seq[i].store(0, Ordering::Relaxed);
                                    }
                                }
                            }
                        }
                        _ => refused += 1,
                    },
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        let asked = shared.asked_ns.load(Ordering::Relaxed);
        if !flight_carried
            && scheduled
            && down_since.is_none()
            && asked != 0
            && now.saturating_sub(asked) > timeout_ns
        {
            down_since = Some((shared.last_seq.load(Ordering::Relaxed), last_rx));
            fault(
                lost_code,
                &format!(
                    "{} lost: link down (nothing from {peer} over {} for {:.0} ms)",
                    role.label(),
                    o.listen,
                    timeout_ns as f64 * 1e-6
                ),
            );
        }
    }
    if let Some((from_tick, since)) = down_since {
        outages.push(Outage {
            from_tick,
            ms: (monotonic_ns() - since) as f64 * 1e-6,
            recovered: false,
        });
    }
    let report = LinkReport {
        role: role.name().to_string(),
        endpoint: o.listen.to_string(),
        peer: Some(peer.to_string()),
        ping_rtt: ping.summary(),
        tick_rtt: tick.summary(),
        refused_messages: refused,
        outages,
        timeout_ms: timeout_ns as f64 * 1e-6,
    };
    let p = env.out.join(format!("link_{}.json", role.name()));
    std::fs::write(
        &p,
        serde_json::to_string_pretty(&report).expect("serializes"),
    )
    .map_err(|e| BridgeError::Io {
        path: p.display().to_string(),
        err: e,
    })?;
    Ok(end)
}
