//! The launcher behind `ghv run`: cleans what dead nodes left, starts the process set,
//! waits until every node is connected, starts the clock, streams each child's output with a
//! `[role]` prefix, stops the set at the scenario's end or on Ctrl-C and reports how each
//! process ended.
//!
//! Tokio lives here only (child I/O, signals, timeouts). The bus side of the supervisor
//! (heartbeats, faults, dead-node cleanup) runs on one plain thread because iceoryx2 ports
//! are single-threaded.

use crate::nodes::rt::LoopSummary;
use crate::nodes::EXIT_INTERRUPTED;
use crate::scenario::{Mode, Scenario};
use bus_schema::{hb_state, role, Bus, CleanupReport, Fault, Heartbeat, LogLine, SCHEMA_VERSION};
use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::sync::mpsc as std_mpsc;
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, AsyncRead, BufReader};
use tokio::sync::mpsc;
use tokio::time::Instant;

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Scenario file passed to every node (`None`: the embedded default).
    pub scenario_file: Option<PathBuf>,
    /// The resolved scenario (overrides applied), for timeouts and the report.
    pub scenario: Scenario,
    /// iceoryx2 service prefix of this run.
    pub prefix: String,
    /// Output folder.
    pub out: PathBuf,
    /// The `ghv` executable, started as `ghv node ROLE` for each process.
    pub exe: PathBuf,
    /// How long to wait for every node to connect.
    pub ready_timeout: Duration,
}

/// How one process ended.
#[derive(Debug, Clone)]
pub struct ChildOutcome {
    /// Role name (`recorder`, `plant`, `controller`, `guidance`).
    pub role: &'static str,
    /// OS process id.
    pub pid: u32,
    /// Exit status.
    pub status: ExitStatus,
}

impl ChildOutcome {
    /// One-line description, e.g. `controller (pid 12) was killed by signal 9 (SIGKILL)`.
    pub fn describe(&self) -> String {
        let how = match (self.status.code(), self.status.signal()) {
            (Some(0), _) => "exited cleanly".to_string(),
            (Some(c), _) if c == i32::from(EXIT_INTERRUPTED) => {
                "stopped on request (exit code 130)".to_string()
            }
            (Some(c), _) => format!("failed with exit code {c}"),
            (None, Some(s)) => format!("was killed by signal {s} ({})", signal_name(s)),
            (None, None) => "ended without status".to_string(),
        };
        format!("{} (pid {}) {how}", self.role, self.pid)
    }

    fn ok(&self) -> bool {
        self.status.success()
    }
}

fn signal_name(s: i32) -> &'static str {
    match s {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        _ => "signal",
    }
}

/// What a launch produced.
#[derive(Debug)]
pub struct LaunchReport {
    /// Every process, in start order.
    pub children: Vec<ChildOutcome>,
    /// Faults published on the bus during the run (role, text).
    pub faults: Vec<(String, String)>,
    /// Ctrl-C (or SIGTERM) stopped the run.
    pub interrupted: bool,
    /// Why the run could not start (a node never connected), if so.
    pub start_error: Option<String>,
    /// Real-time loop summaries per role (realtime mode).
    pub realtime: BTreeMap<String, Vec<LoopSummary>>,
    /// Wall time of the flight, s: from the clock start to the plant's STOPPING beat (its
    /// last tick), or to its exit if that beat never came. What the plant writes after
    /// the flight (history.csv) is not flight time, as in the in-process runner.
    pub wall_s: f64,
}

impl LaunchReport {
    /// True when every process ended cleanly and the run was not interrupted.
    pub fn success(&self) -> bool {
        !self.interrupted && self.start_error.is_none() && self.children.iter().all(|c| c.ok())
    }
}

/// Why the launcher itself failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A node binary is missing or could not be started.
    #[error("cannot start {bin}: {err}")]
    Spawn {
        /// Binary path.
        bin: String,
        /// OS error.
        err: std::io::Error,
    },
    /// The supervisor's bus endpoint failed.
    #[error("supervisor bus: {0}")]
    Bus(String),
    /// Tokio could not start.
    #[error("runtime: {0}")]
    Runtime(std::io::Error),
}

/// Messages from the supervisor's bus thread.
enum BusEvent {
    Cleaned(CleanupReport),
    Ready(u64),
    /// A node beat STOPPING: its loop is over.
    Stopping(u64),
    Fault(Fault),
    Failed(String),
}

/// Requests to the supervisor's bus thread.
enum BusCmd {
    Start,
    Cleanup,
    Stop,
    /// A child's output line, forwarded to the recorder: (role, foxglove level, text).
    Log(u64, u64, String),
}

/// The running `ghv` executable: every node is the same build as the launcher.
pub fn default_exe() -> PathBuf {
    std::env::current_exe().unwrap_or_else(|_| PathBuf::from("ghv"))
}

/// Launches the process set and supervises it to the end.
pub fn launch(opts: &LaunchOptions) -> Result<LaunchReport, LaunchError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(LaunchError::Runtime)?;
    rt.block_on(supervise(opts))
}

fn say(msg: &str) {
    eprintln!("[ghv] {msg}");
}

fn bus_thread(
    prefix: String,
    events: mpsc::UnboundedSender<BusEvent>,
    cmds: std_mpsc::Receiver<BusCmd>,
) {
    let run = || -> Result<(), bus_schema::BusError> {
        let bus = Bus::new("ghv-launcher", &prefix)?;
        let _ = events.send(BusEvent::Cleaned(bus.cleanup_dead_nodes()?));
        let hb_sub = bus.subscriber::<Heartbeat>()?;
        let fault_sub = bus.subscriber::<Fault>()?;
        let hb_pub = bus.publisher::<Heartbeat>()?;
        let log_pub = bus.publisher::<LogLine>()?;
        // Log lines carry the newest simulated time any heartbeat reported.
        let mut sim_ns = 0u64;
        let mut started = false;
        let mut seen = 0u64;
        let mut stopped = 0u64;
        let beat = |state| {
            hb_pub.publish(&Heartbeat {
                role: role::SUPERVISOR,
                pid: u64::from(std::process::id()),
                state,
                schema_version: u64::from(SCHEMA_VERSION),
                ..Default::default()
            })
        };
        let mut last_beat = std::time::Instant::now();
        loop {
            match cmds.try_recv() {
                Ok(BusCmd::Log(r, level, text)) => {
                    let mut l = LogLine {
                        role: r,
                        level,
                        sim_time_ns: sim_ns,
                        ..Default::default()
                    };
                    l.set_text(&text);
                    log_pub.publish(&l)?;
                    continue;
                }
                Ok(BusCmd::Start) => {
                    started = true;
                    beat(hb_state::RUNNING)?;
                    last_beat = std::time::Instant::now();
                }
                Ok(BusCmd::Cleanup) => {
                    let _ = events.send(BusEvent::Cleaned(bus.cleanup_dead_nodes()?));
                }
                Ok(BusCmd::Stop) | Err(std_mpsc::TryRecvError::Disconnected) => {
                    let _ = beat(hb_state::STOPPING);
                    return Ok(());
                }
                Err(std_mpsc::TryRecvError::Empty) => {}
            }
            if started && last_beat.elapsed() >= Duration::from_millis(100) {
                beat(hb_state::RUNNING)?;
                last_beat = std::time::Instant::now();
            }
            // Supervision, not a control loop: a 20 ms wake-up bound is plenty.
            hb_sub.wait_event(Duration::from_millis(20))?;
            while let Some(h) = hb_sub.try_recv()? {
                sim_ns = sim_ns.max(h.sim_time_ns);
                let bit = 1u64 << h.role.min(63);
                if h.state == hb_state::RUNNING && h.role != role::SUPERVISOR && seen & bit == 0 {
                    seen |= bit;
                    let _ = events.send(BusEvent::Ready(h.role));
                }
                if h.state == hb_state::STOPPING && h.role != role::SUPERVISOR && stopped & bit == 0
                {
                    stopped |= bit;
                    let _ = events.send(BusEvent::Stopping(h.role));
                }
            }
            fault_sub.drain_events()?;
            while let Some(f) = fault_sub.try_recv()? {
                let _ = events.send(BusEvent::Fault(f));
            }
        }
    };
    if let Err(e) = run() {
        let _ = events.send(BusEvent::Failed(e.to_string()));
    }
}

/// Foxglove level of a tracing-formatted line (`... INFO ...`), info when none is found.
fn level_of(line: &str) -> u64 {
    let head: String = line.chars().take(48).collect();
    if head.contains(" ERROR ") || line.starts_with("error") {
        4
    } else if head.contains(" WARN ") || head.contains("[W]") {
        3
    } else if head.contains(" DEBUG ") || head.contains(" TRACE ") {
        1
    } else {
        2
    }
}

async fn stream<R: AsyncRead + Unpin>(role: &'static str, r: R, log: std_mpsc::Sender<BusCmd>) {
    let role_id = match role {
        "plant" => role::PLANT,
        "controller" => role::CONTROLLER,
        "guidance" => role::GUIDANCE,
        "recorder" => role::RECORDER,
        _ => role::SUPERVISOR,
    };
    let mut r = BufReader::new(r);
    let mut line = Vec::new();
    loop {
        line.clear();
        match r.read_until(b'\n', &mut line).await {
            Ok(0) | Err(_) => return,
            Ok(_) => {
                let text = String::from_utf8_lossy(&line);
                let text = text.trim_end();
                eprintln!("[{role}] {text}");
                // The recorder's own lines would only echo what it is writing.
                if role != "recorder" && !text.is_empty() {
                    let _ = log.send(BusCmd::Log(role_id, level_of(text), text.to_string()));
                }
            }
        }
    }
}

fn send_signal(pid: u32, sig: i32) {
    // SAFETY: plain kill(2) on a child we spawned and have not reaped yet.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}

struct Slot {
    role: &'static str,
    pid: u32,
    status: Option<ExitStatus>,
}

async fn supervise(opts: &LaunchOptions) -> Result<LaunchReport, LaunchError> {
    let scn = &opts.scenario;
    // Before anything is started, so a Ctrl-C during start-up is handled too.
    let mut sigint = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::interrupt())
        .map_err(LaunchError::Runtime)?;
    let mut sigterm = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .map_err(LaunchError::Runtime)?;
    let (ev_tx, mut ev_rx) = mpsc::unbounded_channel();
    let (cmd_tx, cmd_rx) = std_mpsc::channel();
    let prefix = opts.prefix.clone();
    let bus = std::thread::spawn(move || bus_thread(prefix, ev_tx, cmd_rx));
    // The bus thread cleans dead nodes and subscribes to heartbeats before any child exists,
    // so no RUNNING heartbeat can be missed.
    match ev_rx.recv().await {
        Some(BusEvent::Cleaned(r)) => report_cleanup(&r, "before start"),
        Some(BusEvent::Failed(e)) => return Err(LaunchError::Bus(e)),
        _ => return Err(LaunchError::Bus("supervisor thread ended".into())),
    }

    let mode = match scn.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    // The recorder first, so it is subscribed to everything before anyone publishes.
    let roles: [(&'static str, u64); 4] = [
        ("recorder", role::RECORDER),
        ("guidance", role::GUIDANCE),
        ("controller", role::CONTROLLER),
        ("plant", role::PLANT),
    ];
    let (exit_tx, mut exit_rx) = mpsc::unbounded_channel::<(usize, ExitStatus)>();
    let mut slots = Vec::new();
    let mut streams = Vec::new();
    for (i, (name, _)) in roles.iter().enumerate() {
        let bin = &opts.exe;
        let mut cmd = tokio::process::Command::new(bin);
        cmd.args(["node", name]);
        if let Some(f) = &opts.scenario_file {
            cmd.arg("--config").arg(f);
        }
        cmd.args(["--prefix", &opts.prefix, "--mode", mode]);
        if *name == "recorder" {
            cmd.arg("--out").arg(opts.out.join("run.mcap"));
        } else {
            cmd.args(["--controller", &scn.controller])
                .arg("--out")
                .arg(&opts.out);
        }
        cmd.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            // Own process group: a terminal's Ctrl-C reaches only the launcher, which then
            // stops the children in order.
            .process_group(0)
            .kill_on_drop(true);
        if *name == "plant" {
            cmd.args(["--wait-start", "--recorder"]);
        }
        let mut child = match cmd.spawn() {
            Ok(c) => c,
            Err(err) => {
                for s in &slots {
                    let s: &Slot = s;
                    send_signal(s.pid, libc::SIGKILL);
                }
                return Err(LaunchError::Spawn {
                    bin: bin.display().to_string(),
                    err,
                });
            }
        };
        let pid = child.id().unwrap_or(0);
        say(&format!("started {name} (pid {pid})"));
        if let Some(o) = child.stdout.take() {
            streams.push(tokio::spawn(stream(name, o, cmd_tx.clone())));
        }
        if let Some(e) = child.stderr.take() {
            streams.push(tokio::spawn(stream(name, e, cmd_tx.clone())));
        }
        let tx = exit_tx.clone();
        tokio::spawn(async move {
            if let Ok(st) = child.wait().await {
                let _ = tx.send((i, st));
            }
        });
        slots.push(Slot {
            role: name,
            pid,
            status: None,
        });
    }
    drop(exit_tx);

    let mut ready = 0usize;
    let mut started_at: Option<Instant> = None;
    let mut wall_s = 0.0;
    let mut flight_s: Option<f64> = None;
    let mut faults = Vec::new();
    let mut interrupted = false;
    let mut start_error = None;
    let mut any_killed = false;
    // Deadlines of the shutdown sequence: SIGINT the stragglers, then SIGKILL them.
    let mut ready_deadline = Some(Instant::now() + opts.ready_timeout);
    let mut int_deadline: Option<Instant> = None;
    let mut kill_deadline: Option<Instant> = None;
    let far = Instant::now() + Duration::from_secs(365 * 86_400);
    let running = |slots: &[Slot]| slots.iter().filter(|s| s.status.is_none()).count();

    while running(&slots) > 0 {
        let next = [ready_deadline, int_deadline, kill_deadline]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(far);
        tokio::select! {
            ev = ev_rx.recv() => match ev {
                Some(BusEvent::Ready(r)) => {
                    if roles.iter().any(|(_, x)| *x == r) {
                        ready += 1;
                        say(&format!("{} connected", bus_schema::role::name(r)));
                    }
                    if ready == roles.len() && started_at.is_none() {
                        let _ = cmd_tx.send(BusCmd::Start);
                        started_at = Some(Instant::now());
                        ready_deadline = None;
                        say(&format!("all {} nodes connected; clock started ({mode}, prefix {})", roles.len(), opts.prefix));
                    }
                }
                Some(BusEvent::Fault(f)) => {
                    let who = bus_schema::role::name(f.role).to_string();
                    say(&format!("fault from {who} (pid {}) at tick {}: {}", f.pid, f.seq, f.text()));
                    faults.push((who, f.text()));
                }
                Some(BusEvent::Stopping(r)) if r == role::PLANT && flight_s.is_none() => {
                    flight_s = started_at.map(|t| t.elapsed().as_secs_f64());
                }
                Some(BusEvent::Stopping(_)) => {}
                Some(BusEvent::Cleaned(r)) => report_cleanup(&r, "after the run"),
                Some(BusEvent::Failed(e)) => say(&format!("supervisor bus failed: {e}")),
                None => {}
            },
            Some((i, st)) = exit_rx.recv() => {
                slots[i].status = Some(st);
                let o = ChildOutcome { role: slots[i].role, pid: slots[i].pid, status: st };
                say(&o.describe());
                any_killed |= st.signal().is_some();
                if slots[i].role == "plant" {
                    if let Some(t) = started_at {
                        wall_s = t.elapsed().as_secs_f64();
                    }
                }
                // Once plant, controller and guidance are gone, nothing more will be
                // published: let the recorder drain its queues and finalize the log.
                let flying = slots.iter().filter(|s| s.role != "recorder" && s.status.is_none()).count();
                if flying == 0 {
                    for s in slots.iter().filter(|s| s.role == "recorder" && s.status.is_none()) {
                        send_signal(s.pid, libc::SIGTERM);
                    }
                }
                if started_at.is_none() && int_deadline.is_none() && kill_deadline.is_none() {
                    // A node died before the start: the others would wait for it in vain.
                    start_error = Some(format!("{} before every node connected", o.describe()));
                    stop_all(&slots, &mut kill_deadline);
                } else if slots[i].role == "plant" && int_deadline.is_none() && kill_deadline.is_none() {
                    // The plant owns the clock; its peers finish within a period of it.
                    int_deadline = Some(Instant::now() + Duration::from_secs(3));
                }
            },
            _ = sigint.recv() => {
                say("interrupted: stopping the process set");
                interrupted = true;
                stop_all(&slots, &mut kill_deadline);
            },
            _ = sigterm.recv() => {
                say("terminated: stopping the process set");
                interrupted = true;
                stop_all(&slots, &mut kill_deadline);
            },
            _ = tokio::time::sleep_until(next) => {
                let now = Instant::now();
                if ready_deadline.is_some_and(|d| now >= d) {
                    ready_deadline = None;
                    start_error = Some(format!(
                        "not every node connected within {:.0} s ({ready} of {})",
                        opts.ready_timeout.as_secs_f64(), roles.len()
                    ));
                    say(start_error.as_deref().unwrap_or_default());
                    stop_all(&slots, &mut kill_deadline);
                }
                if int_deadline.is_some_and(|d| now >= d) {
                    int_deadline = None;
                    say("the plant has ended; stopping the remaining processes");
                    stop_all(&slots, &mut kill_deadline);
                }
                if kill_deadline.is_some_and(|d| now >= d) {
                    kill_deadline = None;
                    for s in slots.iter().filter(|s| s.status.is_none()) {
                        say(&format!("{} (pid {}) did not stop; killing it", s.role, s.pid));
                        send_signal(s.pid, libc::SIGKILL);
                    }
                }
            },
        }
    }
    for s in streams {
        let _ = s.await;
    }
    if any_killed {
        // A killed process leaves its ports behind; remove them the iceoryx2 way now so the
        // next run starts without manual steps.
        let _ = cmd_tx.send(BusCmd::Cleanup);
        if let Ok(Some(BusEvent::Cleaned(r))) =
            tokio::time::timeout(Duration::from_secs(5), recv_cleaned(&mut ev_rx)).await
        {
            report_cleanup(&r, "after the run");
        }
    }
    let _ = cmd_tx.send(BusCmd::Stop);
    let _ = tokio::task::spawn_blocking(move || bus.join()).await;

    let realtime = if scn.mode == Mode::Realtime {
        collect_realtime(&opts.out, &roles.map(|r| r.0))
    } else {
        BTreeMap::new()
    };
    let children = slots
        .iter()
        .filter_map(|s| {
            s.status.map(|status| ChildOutcome {
                role: s.role,
                pid: s.pid,
                status,
            })
        })
        .collect();
    Ok(LaunchReport {
        children,
        faults,
        interrupted,
        start_error,
        realtime,
        wall_s: flight_s.unwrap_or(wall_s),
    })
}

async fn recv_cleaned(rx: &mut mpsc::UnboundedReceiver<BusEvent>) -> Option<BusEvent> {
    while let Some(ev) = rx.recv().await {
        if matches!(ev, BusEvent::Cleaned(_)) {
            return Some(ev);
        }
    }
    None
}

fn stop_all(slots: &[Slot], kill_deadline: &mut Option<Instant>) {
    for s in slots.iter().filter(|s| s.status.is_none()) {
        send_signal(s.pid, libc::SIGINT);
    }
    if kill_deadline.is_none() {
        *kill_deadline = Some(Instant::now() + Duration::from_secs(5));
    }
}

fn report_cleanup(r: &CleanupReport, when: &str) {
    for n in &r.removed {
        say(&format!(
            "dead-node cleanup {when}: removed stale resources of {} (pid {})",
            n.node_name.as_deref().unwrap_or("?"),
            n.pid.map_or("?".into(), |p| p.to_string())
        ));
    }
    for (n, why) in &r.failed {
        say(&format!(
            "dead-node cleanup {when}: could not clean {}: {why}",
            n.node_name.as_deref().unwrap_or("?")
        ));
    }
}

/// Reads `realtime_<role>.json` of every role and writes them together to `realtime.json`.
fn collect_realtime(out: &Path, roles: &[&str]) -> BTreeMap<String, Vec<LoopSummary>> {
    let mut all = BTreeMap::new();
    for r in roles {
        let p = out.join(format!("realtime_{r}.json"));
        if let Some(v) = std::fs::read_to_string(&p)
            .ok()
            .and_then(|t| serde_json::from_str::<Vec<LoopSummary>>(&t).ok())
        {
            all.insert((*r).to_string(), v);
        }
    }
    if !all.is_empty() {
        if let Ok(t) = serde_json::to_string_pretty(&all) {
            let _ = std::fs::write(out.join("realtime.json"), t);
        }
    }
    all
}
