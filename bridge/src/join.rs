//! The joining host's end (`ghv-bridge join`, started by `ghv join`): asks the run at one
//! zenoh endpoint for its role, writes the scenario it flies, opens the role's ports on
//! this host's bus and carries them until the role's process ends (`ghv join` writes its
//! goodbye on the bridge's standard input) or the link goes down.

use crate::hello::{host_name, mismatch, our_types, Hello, Welcome};
use crate::link::{self, End, Locator, Way};
use crate::ports::{admissible, forward, inbound, outbound, Inbound, Outbound};
use crate::{BridgeError, Bye, BYE, PING, PONG};
use bus_schema::process::Role;
use bus_transport::Bus;
use ghv_sys::monotonic_ns;
use std::io::{BufRead, Read, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;
use zenoh::bytes::ZBytes;
use zenoh::Wait;

/// How long the joiner waits for the run's answer and its first ping.
pub const JOIN_TIMEOUT: Duration = Duration::from_secs(10);

/// Silence from the run after which the joiner gives up (the run pings every 10 ms).
pub const LINK_TIMEOUT: Duration = Duration::from_secs(3);

/// What `ghv-bridge join` is given.
#[derive(Debug, Clone)]
pub struct JoinOptions {
    /// The run's endpoint.
    pub connect: Locator,
    /// The user's zenoh configuration (credentials).
    pub config: Option<PathBuf>,
    /// This host's output folder (the scenario is written there).
    pub out: PathBuf,
}

pub use ghv_flight::link::{Joined, JOINED};

/// Joins, then carries the role's services until its goodbye or a link failure.
pub fn join(o: &JoinOptions) -> Result<(), BridgeError> {
    let cfg = link::config(End::Connect, &o.connect, o.config.as_deref())?;
    let session = link::open(cfg, End::Connect, &o.connect)?;
    let hello = Hello {
        schema_version: bus_schema::SCHEMA_VERSION,
        types: our_types(),
        host: host_name(),
        pid: std::process::id(),
    };
    let replies = session
        .get(link::JOIN_KEY)
        .payload(serde_json::to_string(&hello).expect("a hello serializes"))
        .timeout(JOIN_TIMEOUT)
        .wait()
        .map_err(|e| BridgeError::Link(link::one_line(&e.to_string())))?;
    let reply = replies.recv_timeout(JOIN_TIMEOUT + Duration::from_secs(1));
    let welcome: Welcome = match reply {
        Ok(Some(r)) => match r.result() {
            Ok(sample) => serde_json::from_slice(&sample.payload().to_bytes()).map_err(|e| {
                BridgeError::Link(format!(
                    "the run at {} answered with no welcome: {e}",
                    o.connect
                ))
            })?,
            Err(e) => {
                return Err(BridgeError::Refused(format!(
                    "refused by the run at {}: {}",
                    o.connect,
                    String::from_utf8_lossy(&e.payload().to_bytes())
                )))
            }
        },
        _ => {
            return Err(BridgeError::Link(format!(
                "the run at {} did not answer the join within {} s (is it a `ghv run --remote`?)",
                o.connect,
                JOIN_TIMEOUT.as_secs()
            )))
        }
    };
    let role = Role::from_name(&welcome.role)
        .filter(|r| r.may_be_remote())
        .ok_or_else(|| BridgeError::Link(format!("the run offers the role `{}`", welcome.role)))?;
    if let Some(m) = mismatch(role, &welcome.types, "the run") {
        return Err(BridgeError::Refused(format!(
            "refused the run at {}: {m}",
            o.connect
        )));
    }
    std::fs::create_dir_all(&o.out).map_err(|err| BridgeError::Io {
        path: o.out.display().to_string(),
        err,
    })?;
    let scenario = o.out.join("scenario.toml");
    std::fs::write(&scenario, &welcome.scenario_toml).map_err(|err| BridgeError::Io {
        path: scenario.display().to_string(),
        err,
    })?;
    let scenario = std::fs::canonicalize(&scenario).unwrap_or(scenario);
    let prefix = welcome.prefix.clone();
    bus_schema::services::check_prefix(&prefix)
        .map_err(|e| BridgeError::Link(format!("the run's prefix: {e}")))?;
    let token = welcome.token.clone();

    // What comes over the link goes onto this host's bus from one thread.
    let last_ping = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let (in_tx, in_rx) = mpsc::sync_channel::<(String, ZBytes)>(4096);
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), BridgeError>>();
    let inbound_thread = {
        let prefix = prefix.clone();
        let stop = stop.clone();
        let ready_tx = ready_tx.clone();
        std::thread::Builder::new()
            .name("bridge-in".into())
            .spawn(move || in_loop(role, &prefix, in_rx, &stop, ready_tx))
            .map_err(|e| BridgeError::Link(format!("thread: {e}")))?
    };
    wait_ready(&ready_rx)?;
    let pong = link::publisher(
        &session,
        &link::key(&token, Way::Up, PONG),
        welcome.lockstep,
    )?;
    let _sub = {
        let last_ping = last_ping.clone();
        session
            .declare_subscriber(link::key(&token, Way::Down, "*"))
            .callback(move |s| {
                let topic = s.key_expr().as_str().rsplit('/').next().unwrap_or("");
                if topic == PING {
                    // Answered at once, so the run measures the link and not this host.
                    let _ = pong.put(s.payload().clone()).wait();
                    last_ping.store(monotonic_ns(), Ordering::Relaxed);
                } else {
                    let _ = in_tx.try_send((topic.to_string(), s.payload().clone()));
                }
            })
            .wait()
            .map_err(|e| BridgeError::Link(link::one_line(&e.to_string())))?
    };
    // One publisher per service the role writes, in `Role::writes` order.
    let pubs = role
        .writes()
        .iter()
        .map(|s| {
            link::publisher(
                &session,
                &link::key(&token, Way::Up, s.topic),
                welcome.lockstep,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let bye_pub = link::publisher(&session, &link::key(&token, Way::Up, BYE), true)?;
    let outbound_thread = {
        let prefix = prefix.clone();
        let stop = stop.clone();
        std::thread::Builder::new()
            .name("bridge-out".into())
            .spawn(move || out_loop(role, &prefix, pubs, &stop, ready_tx))
            .map_err(|e| BridgeError::Link(format!("thread: {e}")))?
    };
    wait_ready(&ready_rx)?;
    // The run's publishers reach this host once its first ping does.
    let t0 = monotonic_ns();
    while last_ping.load(Ordering::Relaxed) == 0 {
        if monotonic_ns() - t0 > JOIN_TIMEOUT.as_nanos() as u64 {
            return Err(BridgeError::Link(format!(
                "joined the run at {} but nothing came over the link within {} s",
                o.connect,
                JOIN_TIMEOUT.as_secs()
            )));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let joined = Joined {
        role: role.name().to_string(),
        prefix,
        scenario,
    };
    {
        let mut out = std::io::stdout().lock();
        let line = format!(
            "{JOINED}{}\n",
            serde_json::to_string(&joined).expect("serializes")
        );
        out.write_all(line.as_bytes())
            .and_then(|_| out.flush())
            .map_err(|err| BridgeError::Io {
                path: "standard output".into(),
                err,
            })?;
    }
    // `ghv join` writes the goodbye (one JSON line) when the role's process has ended,
    // or closes the pipe when it dies itself.
    let (bye_tx, bye_rx) = mpsc::channel::<Option<Bye>>();
    std::thread::spawn(move || {
        let mut line = String::new();
        let mut stdin = std::io::stdin()
            .lock()
            .take(crate::link::MAX_MESSAGE_BYTES as u64 / 2);
        let got = stdin.read_line(&mut line).ok().filter(|n| *n > 0);
        let _ = bye_tx.send(got.and_then(|_| serde_json::from_str(line.trim()).ok()));
    });
    let link_down = || {
        BridgeError::Link(format!(
            "link down: nothing from the run at {} for {} s",
            o.connect,
            LINK_TIMEOUT.as_secs()
        ))
    };
    let quiet = || {
        monotonic_ns().saturating_sub(last_ping.load(Ordering::Relaxed))
            > LINK_TIMEOUT.as_nanos() as u64
    };
    let result = loop {
        // The link first: a goodbye over a dead link would wait on it.
        if quiet() {
            break Err(link_down());
        }
        if stop.load(Ordering::Relaxed) {
            // A thread failed on the link (zenoh closed the session when its lease
            // expired) or on this host's bus.
            break Err(BridgeError::Link(format!(
                "link down: the session with the run at {} closed",
                o.connect
            )));
        }
        match bye_rx.recv_timeout(Duration::from_millis(20)) {
            Ok(b) => break Ok(b),
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break Ok(None),
        }
    };
    // A lost link is not waited on: the threads and the session are left to the
    // process's end, which follows at once (a close would wait on the dead link).
    let bye = match result {
        Ok(b) => b,
        Err(e) => {
            ghv_sys::eprint_line(&format!("ghv-bridge: {e}"));
            std::process::exit(1);
        }
    };
    // What the role published last (its STOPPING heartbeat) leaves before the goodbye.
    std::thread::sleep(Duration::from_millis(50));
    stop.store(true, Ordering::Relaxed);
    let _ = outbound_thread.join();
    let _ = inbound_thread.join();
    let b = bye.unwrap_or(Bye {
        ok: false,
        status: "`ghv join` ended without saying how the role's process ended".into(),
        realtime: None,
    });
    // The goodbye and the close are bounded: a link that dies now must not hold the
    // joiner.
    let (done_tx, done_rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = bye_pub
            .put(serde_json::to_string(&b).expect("serializes"))
            .wait();
        let _ = session.close().wait();
        let _ = done_tx.send(());
    });
    if done_rx.recv_timeout(Duration::from_secs(3)).is_err() || quiet() {
        ghv_sys::eprint_line(&format!("ghv-bridge: {}", link_down()));
        std::process::exit(1);
    }
    std::mem::forget(_sub);
    Ok(())
}

fn wait_ready(rx: &mpsc::Receiver<Result<(), BridgeError>>) -> Result<(), BridgeError> {
    match rx.recv() {
        Ok(r) => r,
        Err(_) => Err(BridgeError::Link("a bridge thread ended".into())),
    }
}

/// The link to this host's bus: the services the role reads, published as they come.
fn in_loop(
    role: Role,
    prefix: &str,
    rx: mpsc::Receiver<(String, ZBytes)>,
    stop: &AtomicBool,
    ready: mpsc::Sender<Result<(), BridgeError>>,
) {
    let run = || -> Result<(), BridgeError> {
        let bus = Bus::new(&bus_transport::node_name("ghv-bridge-in", prefix), prefix)?;
        // A killed predecessor's ports must not block ours.
        bus.cleanup_dead_nodes()?;
        let ins: Vec<Box<dyn Inbound>> = role
            .reads()
            .iter()
            .map(|s| inbound(&bus, s))
            .collect::<Result<_, _>>()?;
        let _ = ready.send(Ok(()));
        while !stop.load(Ordering::Relaxed) {
            match rx.recv_timeout(Duration::from_millis(20)) {
                Ok((topic, payload)) => {
                    let bytes = payload.to_bytes();
                    if let Some(p) = ins.iter().find(|p| p.spec().topic == topic) {
                        if admissible(p.spec(), &bytes, role.code()) {
                            p.publish(&bytes)?;
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        Ok(())
    };
    if let Err(e) = run() {
        ghv_sys::eprint_line(&format!("[bridge] inbound: {e}"));
        let _ = ready.send(Err(e));
        stop.store(true, Ordering::Relaxed);
    }
}

/// This host's bus to the link: what the role writes (its own heartbeats, faults and log
/// lines only).
fn out_loop(
    role: Role,
    prefix: &str,
    pubs: Vec<zenoh::pubsub::Publisher<'static>>,
    stop: &AtomicBool,
    ready: mpsc::Sender<Result<(), BridgeError>>,
) {
    let run = || -> Result<(), BridgeError> {
        let bus = Bus::new(&bus_transport::node_name("ghv-bridge-out", prefix), prefix)?;
        let writes = role.writes();
        let outs: Vec<Box<dyn Outbound>> = writes
            .iter()
            .map(|s| outbound(&bus, s))
            .collect::<Result<_, _>>()?;
        let _ = ready.send(Ok(()));
        forward(
            &outs,
            Duration::from_millis(20),
            || Ok(!stop.load(Ordering::Relaxed)),
            |i, bytes| {
                if !admissible(&writes[i], bytes, role.code()) {
                    return Ok(());
                }
                pubs[i]
                    .put(bytes.to_vec())
                    .wait()
                    .map_err(|e| BridgeError::Link(link::one_line(&e.to_string())))
            },
        )
    };
    if let Err(e) = run() {
        let _ = ready.send(Err(e));
        stop.store(true, Ordering::Relaxed);
    }
}
