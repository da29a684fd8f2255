//! The launcher behind `ghv run`: cleans what dead nodes left, starts the process set as
//! `ghv-node ROLE` processes, waits until every node is connected, starts the clock, streams
//! each child's output with a `[role]` prefix, stops the set at the scenario's end or on
//! Ctrl-C and reports how each process ended.
//!
//! Tokio lives here only (child I/O and timers). The bus side of the supervisor
//! (heartbeats, faults, dead-node cleanup) runs on one plain thread because iceoryx2 ports
//! are single-threaded. Children are reaped by this module's own `try_wait` calls only,
//! so a signal is never sent to a process id that was already reaped (and could have been
//! reused).

use bus_schema::process::{ProcessEnv, Role, ENV};
use bus_schema::{hb_state, role, Fault, Heartbeat, LogLine, SCHEMA_VERSION};
use bus_transport::{Bus, CleanupReport};
use ghv_flight::scenario::{Mode, Scenario};
use ghv_nodes::node::rt::LoopSummary;
use ghv_nodes::node::EXIT_INTERRUPTED;
use ghv_sys::Sig;
use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::sync::mpsc as std_mpsc;
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, AsyncRead, BufReader};
use tokio::sync::mpsc;
use tokio::time::Instant;

pub mod join;
pub use join::{join, JoinOptions, JoinReport};

/// Environment variable naming the node executable (default: `ghv-node` beside the
/// running executable).
pub const NODE_EXE_ENV: &str = "GHV_NODE_EXE";

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Where the scenario came from (a file, or the embedded default), for the header of
    /// the resolved copy every process reads.
    pub source: String,
    /// The scenario (command-line overrides applied); written resolved to
    /// `OUT/scenario.toml`, which every process reads (`GHV_SCENARIO`).
    pub scenario: Scenario,
    /// iceoryx2 service prefix of this run.
    pub prefix: String,
    /// Output folder.
    pub out: PathBuf,
    /// The node executable, started as `NODE_EXE ROLE ARGS` for each process.
    pub node_exe: PathBuf,
    /// How long to wait for every node to connect.
    pub ready_timeout: Duration,
    /// `--live ADDR`: the recorder also serves the flight over the Foxglove WebSocket
    /// protocol.
    pub live: Option<String>,
    /// `--log-epoch`: the log time of simulated time 0, ns (default: the recorder's
    /// wall-clock start).
    pub log_epoch_ns: Option<u64>,
    /// `--remote ROLE`: that role flies on another host, joined over zenoh; a bridge
    /// (`ghv-bridge serve`) is started in its place.
    pub remote: Option<Remote>,
}

/// A role that flies on another host (`ghv run --remote ROLE`).
#[derive(Debug, Clone)]
pub struct Remote {
    /// The role (a controller slot or the guidance).
    pub role: Role,
    /// The zenoh endpoint the bridge listens on (`--zenoh-listen`).
    pub listen: String,
    /// The zenoh configuration file (`--zenoh-config`: credentials).
    pub config: Option<PathBuf>,
    /// The bridge executable.
    pub bridge_exe: PathBuf,
}

/// Environment variable naming the bridge executable (default: `ghv-bridge` beside the
/// running executable).
pub const BRIDGE_EXE_ENV: &str = "GHV_BRIDGE_EXE";

/// The bridge executable: `$GHV_BRIDGE_EXE`, else `ghv-bridge` beside the running
/// executable. It is not part of the default build (it links zenoh).
pub fn bridge_exe() -> Result<PathBuf, LaunchError> {
    if let Some(p) = std::env::var_os(BRIDGE_EXE_ENV) {
        return Ok(PathBuf::from(p));
    }
    let me = std::env::current_exe().map_err(|e| LaunchError::NodeExe(e.to_string()))?;
    let p = me.with_file_name("ghv-bridge");
    if p.is_file() {
        Ok(p)
    } else {
        Err(LaunchError::NodeExe(format!(
            "{} not found beside {}: a role on another host needs the zenoh bridge (`cargo build --release -p ghv-bridge`, or set {BRIDGE_EXE_ENV})",
            p.display(),
            me.display()
        )))
    }
}

/// The node executable: `$GHV_NODE_EXE`, else `ghv-node` beside the running executable
/// (every node is then the same build as the launcher).
pub fn node_exe() -> Result<PathBuf, LaunchError> {
    if let Some(p) = std::env::var_os(NODE_EXE_ENV) {
        return Ok(PathBuf::from(p));
    }
    let me = std::env::current_exe().map_err(|e| LaunchError::NodeExe(e.to_string()))?;
    let p = me.with_file_name("ghv-node");
    if p.is_file() {
        Ok(p)
    } else {
        Err(LaunchError::NodeExe(format!(
            "{} not found beside {} (build both with `cargo build --release`, or set {NODE_EXE_ENV})",
            p.display(),
            me.display()
        )))
    }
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
        9 => "SIGKILL",
        15 => "SIGTERM",
        2 => "SIGINT",
        11 => "SIGSEGV",
        6 => "SIGABRT",
        7 => "SIGBUS",
        _ => "signal",
    }
}

/// What a launch produced.
#[derive(Debug)]
pub struct LaunchReport {
    /// Every process, in start order.
    pub children: Vec<ChildOutcome>,
    /// Faults published on the bus during the run, the launcher's own included.
    pub faults: Vec<Fault>,
    /// Simulated time the plant reached, s (its STOPPING heartbeat, or the newest
    /// heartbeat of any process when the plant died).
    pub flown_s: f64,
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
    /// The node executable is missing or could not be started.
    #[error("cannot start {bin}: {err}")]
    Spawn {
        /// Binary path.
        bin: String,
        /// OS error.
        err: std::io::Error,
    },
    /// The node executable could not be located.
    #[error("node executable: {0}")]
    NodeExe(String),
    /// Another flight runs on this prefix.
    #[error("prefix `{prefix}` is in use by a running flight ({who}); choose another --prefix or stop that flight")]
    PrefixInUse {
        /// The prefix.
        prefix: String,
        /// Its live nodes and their process ids.
        who: String,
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
    /// A node's first RUNNING heartbeat: its role, pid and schema version.
    Ready(Heartbeat),
    /// A node beat STOPPING: its loop is over (role, simulated time of the beat).
    Stopping(u64, u64),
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
    /// A fault the launcher itself raises (code, text), on the bus as the supervisor's.
    Fault(u64, String),
}

/// The processes of a run, in start order: the recorder first, so it is subscribed to
/// everything before anyone publishes; the standby (`backup`) when the scenario has one.
pub fn roles(scn: &Scenario) -> Vec<Role> {
    let mut r = vec![Role::Recorder, Role::Guidance, Role::Controller];
    if scn.backup().is_some() {
        r.push(Role::Backup);
    }
    r.push(Role::Plant);
    r
}

/// Launches the process set and supervises it to the end.
pub fn launch(opts: &LaunchOptions) -> Result<LaunchReport, LaunchError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(LaunchError::Runtime)?;
    ghv_sys::install_stop_signals().map_err(LaunchError::Runtime)?;
    rt.block_on(supervise(opts))
}

fn say(msg: &str) {
    ghv_sys::eprint_line(&format!("[ghv] {msg}"));
}

/// The supervisor's bus side: cleans dead nodes, forwards RUNNING/STOPPING heartbeats and
/// faults as events, beats for the supervisor once started, publishes children's log lines.
fn bus_thread(
    prefix: String,
    bus_hz: u32,
    events: mpsc::UnboundedSender<BusEvent>,
    cmds: std_mpsc::Receiver<BusCmd>,
) {
    let period_ns = 1_000_000_000 / u64::from(bus_hz.max(1));
    let run = || -> Result<(), bus_transport::BusError> {
        let bus = Bus::new(&bus_transport::node_name("ghv-launcher", &prefix), &prefix)?;
        let _ = events.send(BusEvent::Cleaned(bus.cleanup_dead_nodes()?));
        let hb_sub = bus.subscriber::<Heartbeat>()?;
        let fault_sub = bus.subscriber::<Fault>()?;
        let hb_pub = bus.publisher::<Heartbeat>()?;
        let log_pub = bus.publisher::<LogLine>()?;
        let fault_pub = bus.publisher::<Fault>()?;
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
                Ok(BusCmd::Fault(code, text)) => {
                    let mut f = Fault {
                        // The tick the plant had reached when the launcher saw it.
                        seq: sim_ns / period_ns,
                        sim_time_ns: sim_ns,
                        role: role::SUPERVISOR,
                        pid: u64::from(std::process::id()),
                        code,
                        severity: bus_schema::fault_code::severity(code),
                        ..Default::default()
                    };
                    f.set_text(&text);
                    fault_pub.publish(&f)?;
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
                    let _ = events.send(BusEvent::Ready(h));
                }
                if h.state == hb_state::STOPPING && h.role != role::SUPERVISOR && stopped & bit == 0
                {
                    stopped |= bit;
                    let _ = events.send(BusEvent::Stopping(h.role, h.sim_time_ns));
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

/// Echoes a child's output lines with its role and forwards them to the Log channel.
async fn stream<R: AsyncRead + Unpin>(role: Role, r: R, log: std_mpsc::Sender<BusCmd>) {
    let mut r = BufReader::new(r);
    let mut line = Vec::new();
    loop {
        line.clear();
        match r.read_until(b'\n', &mut line).await {
            Ok(0) | Err(_) => return,
            Ok(_) => {
                let text = String::from_utf8_lossy(&line);
                let text = text.trim_end();
                ghv_sys::eprint_line(&format!("[{}] {text}", role.name()));
                // The recorder's own lines would only echo what it is writing.
                if role != Role::Recorder && !text.is_empty() {
                    let _ = log.send(BusCmd::Log(role.code(), level_of(text), text.to_string()));
                }
            }
        }
    }
}

/// One child process, the leader of its own process group; only [`Proc::reap`] collects
/// its status.
struct Proc {
    role: Role,
    /// The bridge of a role that flies on another host.
    remote: bool,
    pid: u32,
    child: tokio::process::Child,
    status: Option<ExitStatus>,
}

impl Proc {
    /// Collects the exit status if the child has ended (once).
    fn reap(&mut self) -> Option<ExitStatus> {
        if self.status.is_some() {
            return None;
        }
        match self.child.try_wait() {
            Ok(Some(st)) => {
                self.status = Some(st);
                Some(st)
            }
            _ => None,
        }
    }

    /// Whether the child or anything it started (its process group: the program behind a
    /// wrapper such as `sh -c` or `uv run`) still runs.
    fn alive(&self) -> bool {
        self.status.is_none() || ghv_sys::group_alive(self.pid)
    }

    /// Signals the child's process group while any of it lives. The group id is the
    /// child's pid, which the kernel does not reuse while the group has a member, so the
    /// signal cannot reach another process.
    fn signal(&self, sig: Sig) {
        if self.alive() {
            let _ = ghv_sys::send_group_signal(self.pid, sig);
        }
    }

    fn outcome(&self) -> Option<ChildOutcome> {
        self.status.map(|status| ChildOutcome {
            role: if self.remote {
                match self.role {
                    Role::Controller => "remote controller's bridge",
                    Role::Backup => "remote backup's bridge",
                    _ => "remote guidance's bridge",
                }
            } else {
                self.role.name()
            },
            pid: self.pid,
            status,
        })
    }
}

/// Writes the resolved scenario every process reads to `OUT/scenario.toml`: the command
/// line's overrides applied and every path absolute, so a peer in another folder (and
/// `ghv report` later) reads exactly what flies.
pub fn write_resolved_scenario(opts: &LaunchOptions) -> Result<PathBuf, LaunchError> {
    let p = opts.out.join("scenario.toml");
    let text = format!(
        "# The scenario `{}` as flown by `ghv run` (from {}), resolved: command-line overrides\n# applied, paths absolute. Every process of the run reads this file (GHV_SCENARIO).\n{}",
        opts.scenario.name,
        opts.source,
        opts.scenario.resolved_toml()
    );
    let io = |err| LaunchError::Spawn {
        bin: p.display().to_string(),
        err,
    };
    std::fs::write(&p, text).map_err(io)?;
    std::fs::canonicalize(&p).map_err(io)
}

/// The process contract of `role` in this run.
pub fn process_env(opts: &LaunchOptions, role: Role, scenario: &Path) -> ProcessEnv {
    let scn = &opts.scenario;
    ProcessEnv {
        role,
        prefix: opts.prefix.clone(),
        mode: scn.mode,
        bus_hz: scn.rates.bus_hz,
        plant_integration_hz: scn.rates.plant_integration_hz,
        ticks: scn.ticks(),
        duration_s: scn.duration_s,
        scenario: scenario.to_path_buf(),
        out: std::fs::canonicalize(&opts.out).unwrap_or_else(|_| opts.out.clone()),
        schema_version: SCHEMA_VERSION,
        lockstep_timeout_ms: scn.failsafe.lockstep_timeout_ms,
        deadline_periods: scn.failsafe.deadline_periods,
        recover_periods: scn.failsafe.recover_periods,
    }
}

/// The external process a role's slot holds, if any.
fn external(scn: &Scenario, role: Role) -> Option<&ghv_flight::scenario::ProcessSpec> {
    match role {
        Role::Controller => scn.controller().process(),
        Role::Backup => scn.backup().and_then(|b| b.process()),
        Role::Guidance => scn.guidance_process(),
        Role::Plant | Role::Recorder => None,
    }
}

/// The command line of `role`: `ghv-node ROLE ...`, or the scenario's external process;
/// either way with the process contract's environment.
fn node_command(
    opts: &LaunchOptions,
    role: Role,
    scenario: &Path,
) -> (tokio::process::Command, String) {
    let remote = opts.remote.as_ref().filter(|r| r.role == role);
    let (mut cmd, what) = match (remote, external(&opts.scenario, role)) {
        (Some(r), _) => {
            let mut cmd = tokio::process::Command::new(&r.bridge_exe);
            cmd.args(["serve", "--zenoh-listen", &r.listen]);
            if let Some(c) = &r.config {
                cmd.arg("--zenoh-config").arg(c);
            }
            (
                cmd,
                format!("{}'s bridge ({})", role.label(), r.bridge_exe.display()),
            )
        }
        (None, Some(p)) => {
            let mut cmd = tokio::process::Command::new(&p.command[0]);
            cmd.args(&p.command[1..]);
            if let Some(d) = &p.cwd {
                cmd.current_dir(d);
            }
            cmd.envs(&p.env);
            (
                cmd,
                format!("{} command `{}`", role.label(), p.command.join(" ")),
            )
        }
        (None, None) => {
            let mut cmd = tokio::process::Command::new(&opts.node_exe);
            cmd.arg(if role == Role::Backup {
                "controller"
            } else {
                role.name()
            });
            match role {
                Role::Recorder => {
                    if let Some(addr) = &opts.live {
                        cmd.args(["--live", addr]);
                    }
                    if let Some(ns) = opts.log_epoch_ns {
                        cmd.arg("--log-epoch").arg(format!(
                            "{}.{:09}",
                            ns / 1_000_000_000,
                            ns % 1_000_000_000
                        ));
                    }
                }
                Role::Plant => {
                    cmd.args(["--wait-start", "--recorder"]);
                }
                _ => {}
            }
            (
                cmd,
                format!("{} ({})", role.label(), opts.node_exe.display()),
            )
        }
    };
    // The contract, and none of its variables that do not apply (a stale GHV_SLOT in the
    // launcher's own environment must not reach the guidance).
    for v in ENV {
        cmd.env_remove(v.name);
    }
    cmd.envs(process_env(opts, role, scenario).vars());
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    supervised(&mut cmd);
    (cmd, what)
}

/// What every child of the launcher (and of `ghv join`) gets: its own process group, so a
/// terminal's Ctrl-C reaches only the launcher, which then stops the children in order,
/// and a signal to the group reaches what a wrapper (`sh -c`, `uv run`) started; killed
/// if the launcher drops it; SIGTERM when the launcher dies; no inherited descriptor
/// above stderr.
fn supervised(cmd: &mut tokio::process::Command) {
    cmd.process_group(0).kill_on_drop(true);
    // SAFETY: the hook runs in the child between fork and exec and makes two system calls
    // (prctl, close_range), which are async-signal-safe; it allocates nothing and takes no
    // lock. The parent-death setting survives the exec.
    unsafe {
        cmd.pre_exec(ghv_sys::launcher_child_setup);
    }
}

/// Starts every role in order; stops at the first that cannot be started and returns
/// what was started with that error (the caller stops those the usual way, so nothing
/// they opened is left behind).
fn spawn_all(
    opts: &LaunchOptions,
    scenario: &Path,
    log: &std_mpsc::Sender<BusCmd>,
    streams: &mut Vec<tokio::task::JoinHandle<()>>,
) -> (Vec<Proc>, Option<LaunchError>) {
    let mut procs: Vec<Proc> = Vec::new();
    for role in roles(&opts.scenario) {
        match spawn_one(opts, role, scenario, log, streams) {
            Ok(p) => procs.push(p),
            Err(e) => return (procs, Some(e)),
        }
    }
    (procs, None)
}

/// Starts one role and streams its output.
fn spawn_one(
    opts: &LaunchOptions,
    role: Role,
    scenario: &Path,
    log: &std_mpsc::Sender<BusCmd>,
    streams: &mut Vec<tokio::task::JoinHandle<()>>,
) -> Result<Proc, LaunchError> {
    let (mut cmd, what) = node_command(opts, role, scenario);
    let mut child = cmd
        .spawn()
        .map_err(|err| LaunchError::Spawn { bin: what, err })?;
    let pid = child.id().unwrap_or(0);
    match opts.remote.as_ref().filter(|r| r.role == role) {
        Some(r) => say(&format!(
            "started the bridge of the remote {} (pid {pid}) on {}",
            role.label(),
            r.listen
        )),
        None => say(&format!("started {} (pid {pid})", role.name())),
    }
    if let Some(o) = child.stdout.take() {
        streams.push(tokio::spawn(stream(role, o, log.clone())));
    }
    if let Some(e) = child.stderr.take() {
        streams.push(tokio::spawn(stream(role, e, log.clone())));
    }
    Ok(Proc {
        role,
        remote: opts.remote.as_ref().is_some_and(|r| r.role == role),
        pid,
        child,
        status: None,
    })
}

/// The supervisor's state over one run.
struct Supervisor<'a> {
    opts: &'a LaunchOptions,
    /// The resolved scenario file every process reads.
    scenario: PathBuf,
    roles: Vec<Role>,
    procs: Vec<Proc>,
    /// Output streams of every child, restarted ones included.
    streams: Vec<tokio::task::JoinHandle<()>>,
    /// Restarts done per role.
    restarts: BTreeMap<Role, u32>,
    /// Processes that were replaced by a restart (reaped), for the report.
    retired: Vec<Proc>,
    cmd_tx: std_mpsc::Sender<BusCmd>,
    ready: usize,
    ready_roles: Vec<Role>,
    started_at: Option<Instant>,
    wall_s: f64,
    flight_s: Option<f64>,
    faults: Vec<Fault>,
    /// Newest simulated time heard from the plant, ns.
    flown_ns: u64,
    interrupted: bool,
    start_error: Option<String>,
    any_killed: bool,
    // Deadlines of the start and of the shutdown sequence: SIGINT the stragglers, then
    // SIGKILL them.
    ready_deadline: Option<Instant>,
    int_deadline: Option<Instant>,
    kill_deadline: Option<Instant>,
}

impl Supervisor<'_> {
    fn running(&self) -> usize {
        self.procs.iter().filter(|p| p.status.is_none()).count()
    }

    fn next_deadline(&self) -> Instant {
        [self.ready_deadline, self.int_deadline, self.kill_deadline]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or_else(|| Instant::now() + Duration::from_secs(3600))
    }

    fn stop_all(&mut self) {
        for p in &self.procs {
            p.signal(Sig::Interrupt);
        }
        if self.kill_deadline.is_none() {
            self.kill_deadline = Some(Instant::now() + Duration::from_secs(5));
        }
    }

    fn on_bus(&mut self, ev: BusEvent) {
        match ev {
            BusEvent::Ready(h) => {
                let r = h.role;
                if h.schema_version != u64::from(SCHEMA_VERSION) && self.start_error.is_none() {
                    let e = format!(
                        "{} (pid {}) speaks bus schema version {}; this runtime speaks {SCHEMA_VERSION}",
                        role::name(r),
                        h.pid,
                        h.schema_version
                    );
                    say(&e);
                    self.start_error = Some(e);
                    self.stop_all();
                    return;
                }
                // Only this run's processes count: a child or what it started (its
                // process group).
                // A remote role's heartbeats come through its bridge, which carries that
                // role's only (its pid is on the other host).
                let remote = self
                    .opts
                    .remote
                    .as_ref()
                    .is_some_and(|x| x.role.code() == r);
                let ours = remote
                    || ghv_sys::process_group_of(h.pid as u32)
                        .is_some_and(|g| self.procs.iter().any(|p| p.pid == g));
                if !ours {
                    say(&format!(
                        "ignoring a RUNNING heartbeat of a {} (pid {}) that this run did not start",
                        role::name(r),
                        h.pid
                    ));
                    return;
                }
                if let Some(x) = Role::from_code(r).filter(|x| self.roles.contains(x)) {
                    self.ready += 1;
                    self.ready_roles.push(x);
                    say(&format!("{} connected", x.label()));
                }
                if self.ready == self.roles.len() && self.started_at.is_none() {
                    let _ = self.cmd_tx.send(BusCmd::Start);
                    self.started_at = Some(Instant::now());
                    self.ready_deadline = None;
                    say(&format!(
                        "all {} nodes connected; clock started ({}, prefix {})",
                        self.roles.len(),
                        self.opts.scenario.mode.name(),
                        self.opts.prefix
                    ));
                }
            }
            BusEvent::Fault(f) => {
                let who = role::name(f.role).to_string();
                say(&format!(
                    "fault from {who} (pid {}) at tick {}: {}",
                    f.pid,
                    f.seq,
                    f.text()
                ));
                self.faults.push(f);
            }
            BusEvent::Stopping(r, sim_ns) if r == role::PLANT && self.flight_s.is_none() => {
                self.flight_s = self.started_at.map(|t| t.elapsed().as_secs_f64());
                self.flown_ns = self.flown_ns.max(sim_ns);
            }
            BusEvent::Stopping(..) => {}
            BusEvent::Cleaned(r) => report_cleanup(&r, "after a process died"),
            BusEvent::Failed(e) => say(&format!("supervisor bus failed: {e}")),
        }
    }

    /// Reaps every child that ended and reacts: the recorder is stopped once nothing flies,
    /// a death before the start ends the run, the plant's end starts the shutdown.
    fn reap(&mut self) {
        for i in 0..self.procs.len() {
            let Some(st) = self.procs[i].reap() else {
                continue;
            };
            let o = self.procs[i].outcome().expect("reaped");
            say(&o.describe());
            let stopping = self.int_deadline.is_some() || self.kill_deadline.is_some();
            // While stopping, a wrapper that exited may have left its program finishing
            // its own shutdown (the kill deadline ends it); one killed by a signal relays
            // nothing, whenever it died.
            if (!stopping || st.signal().is_some()) && self.procs[i].alive() {
                // A wrapper died under its program: what it started must not fly on
                // unsupervised.
                say(&format!(
                    "{} (pid {}) left processes behind; killing its process group",
                    self.procs[i].role.label(),
                    self.procs[i].pid
                ));
                self.procs[i].signal(Sig::Kill);
            }
            if st.signal().is_some() {
                // Now, not after the run: cleaning a dead node's resources tells its
                // subscribers at once (event 3) that their publisher is gone.
                self.any_killed = true;
                let _ = self.cmd_tx.send(BusCmd::Cleanup);
            }
            let role = self.procs[i].role;
            if role == Role::Plant {
                if let Some(t) = self.started_at {
                    self.wall_s = t.elapsed().as_secs_f64();
                }
            }
            self.death_fault(i, st);
            // Once plant, controller and guidance are gone, nothing more will be
            // published: let the recorder drain its queues and finalize the log.
            let flying = self
                .procs
                .iter()
                .filter(|p| p.role != Role::Recorder && p.status.is_none())
                .count();
            if flying == 0 {
                for p in self.procs.iter().filter(|p| p.role == Role::Recorder) {
                    p.signal(Sig::Terminate);
                }
            }
            let stopping = self.int_deadline.is_some() || self.kill_deadline.is_some();
            if self.restart(i, st, stopping) {
                continue;
            }
            if self.started_at.is_none() && !stopping {
                // A node died before the start: the others would wait for it in vain.
                self.start_error = Some(format!("{} before every node connected", o.describe()));
                self.stop_all();
            } else if role == Role::Plant && !stopping {
                // The plant owns the clock; its peers finish within a period of it.
                self.int_deadline = Some(Instant::now() + Duration::from_secs(3));
            }
        }
    }

    /// A plant or recorder that died during the flight is a fault of the flight, which the
    /// launcher raises (on the bus, so the log has it when the recorder lives).
    fn death_fault(&mut self, i: usize, st: ExitStatus) {
        let p = &self.procs[i];
        let during_flight = self.started_at.is_some() && !self.interrupted;
        let stopping = self.int_deadline.is_some() || self.kill_deadline.is_some();
        if st.success()
            || !during_flight
            || stopping
            || st.code() == Some(i32::from(EXIT_INTERRUPTED))
        {
            return;
        }
        let how = p.outcome().map_or_else(String::new, |o| o.describe());
        let (code, text) = match p.role {
            Role::Plant => (
                bus_schema::fault_code::PLANT_DIED,
                format!("{how}; the flight ended early"),
            ),
            Role::Recorder => (
                bus_schema::fault_code::RECORDER_DIED,
                format!("{how}; the flight goes on unrecorded"),
            ),
            _ => return,
        };
        say(&format!("fault: {text}"));
        let _ = self.cmd_tx.send(BusCmd::Fault(code, text));
    }

    /// Restarts the crashed controller of `procs[i]` under the scenario's policy; true if
    /// it did. The new process rejoins as the standby (the plant switched away from it).
    fn restart(&mut self, i: usize, st: ExitStatus, stopping: bool) -> bool {
        let role = self.procs[i].role;
        let sw = &self.opts.scenario.switching;
        let plant_flies = self
            .procs
            .iter()
            .any(|p| p.role == Role::Plant && p.status.is_none());
        if !role.is_controller()
            || sw.restart != ghv_flight::scenario::RestartPolicy::OnFailure
            || st.success()
            || self.started_at.is_none()
            || stopping
            || self.interrupted
            || !plant_flies
        {
            return false;
        }
        let n = self.restarts.entry(role).or_insert(0);
        if *n >= sw.restart_limit {
            say(&format!(
                "{} crashed again; restart limit {} reached, it stays down",
                role.label(),
                sw.restart_limit
            ));
            return false;
        }
        *n += 1;
        let n = *n;
        // What the crashed process started must not outlive it.
        self.procs[i].signal(Sig::Kill);
        match spawn_one(
            self.opts,
            role,
            &self.scenario,
            &self.cmd_tx,
            &mut self.streams,
        ) {
            Ok(p) => {
                say(&format!(
                    "restarted {} (restart {n} of {}); it rejoins as the standby",
                    role.label(),
                    sw.restart_limit
                ));
                let old = std::mem::replace(&mut self.procs[i], p);
                self.retired.push(old);
                true
            }
            Err(e) => {
                say(&format!("cannot restart {}: {e}", role.label()));
                false
            }
        }
    }

    fn on_deadline(&mut self) {
        let now = Instant::now();
        if self.ready_deadline.is_some_and(|d| now >= d) {
            self.ready_deadline = None;
            let missing: Vec<&str> = self
                .roles
                .iter()
                .filter(|r| !self.ready_roles.contains(r))
                .map(|r| r.label())
                .collect();
            let e = format!(
                "not every node connected within {:.0} s ({} of {}): no RUNNING heartbeat from {}",
                self.opts.ready_timeout.as_secs_f64(),
                self.ready,
                self.roles.len(),
                missing.join(", ")
            );
            say(&e);
            self.start_error = Some(e);
            self.stop_all();
        }
        if self.int_deadline.is_some_and(|d| now >= d) {
            self.int_deadline = None;
            say("the plant has ended; stopping the remaining processes");
            self.stop_all();
        }
        if self.kill_deadline.is_some_and(|d| now >= d) {
            self.kill_deadline = None;
            for p in self.procs.iter().filter(|p| p.alive()) {
                say(&format!(
                    "{} (pid {}) did not stop; killing it{}",
                    p.role.label(),
                    p.pid,
                    if p.status.is_some() {
                        " (what it started is still running)"
                    } else {
                        ""
                    }
                ));
                p.signal(Sig::Kill);
            }
        }
    }

    fn on_stop_request(&mut self) {
        if !self.interrupted {
            say("interrupted: stopping the process set");
            self.interrupted = true;
            self.stop_all();
        }
    }
}

/// Refuses a prefix another flight is using: its heartbeats would start our clock and
/// our log lines would land in its log.
fn check_prefix_free(prefix: &str) -> Result<(), LaunchError> {
    let live = bus_transport::live_nodes_of_run(bus_transport::bus_config(), prefix)
        .map_err(|e| LaunchError::Bus(e.to_string()))?;
    if live.is_empty() {
        return Ok(());
    }
    Err(LaunchError::PrefixInUse {
        prefix: prefix.to_string(),
        who: live
            .iter()
            .map(|(n, pid)| format!("{n} pid {pid}"))
            .collect::<Vec<_>>()
            .join(", "),
    })
}

async fn supervise(opts: &LaunchOptions) -> Result<LaunchReport, LaunchError> {
    check_prefix_free(&opts.prefix)?;
    let (ev_tx, mut ev_rx) = mpsc::unbounded_channel();
    let (cmd_tx, cmd_rx) = std_mpsc::channel();
    let prefix = opts.prefix.clone();
    let bus_hz = opts.scenario.rates.bus_hz;
    let bus = std::thread::spawn(move || bus_thread(prefix, bus_hz, ev_tx, cmd_rx));
    // The bus thread cleans dead nodes and subscribes to heartbeats before any child exists,
    // so no RUNNING heartbeat can be missed.
    match ev_rx.recv().await {
        Some(BusEvent::Cleaned(r)) => report_cleanup(&r, "before start"),
        Some(BusEvent::Failed(e)) => return Err(LaunchError::Bus(e)),
        _ => return Err(LaunchError::Bus("supervisor thread ended".into())),
    }
    let mut streams = Vec::new();
    let (scenario, procs, spawn_error) = match write_resolved_scenario(opts) {
        Ok(p) => {
            let (procs, e) = spawn_all(opts, &p, &cmd_tx, &mut streams);
            (p, procs, e)
        }
        Err(e) => (PathBuf::new(), Vec::new(), Some(e)),
    };
    let mut sup = Supervisor {
        opts,
        scenario,
        roles: roles(&opts.scenario),
        streams,
        restarts: BTreeMap::new(),
        retired: Vec::new(),
        procs,
        cmd_tx: cmd_tx.clone(),
        ready: 0,
        ready_roles: Vec::new(),
        started_at: None,
        wall_s: 0.0,
        flight_s: None,
        faults: Vec::new(),
        flown_ns: 0,
        interrupted: false,
        start_error: None,
        any_killed: false,
        ready_deadline: Some(Instant::now() + opts.ready_timeout),
        int_deadline: None,
        kill_deadline: None,
    };
    if let Some(e) = &spawn_error {
        sup.start_error = Some(e.to_string());
        sup.ready_deadline = None;
        sup.stop_all();
    }
    // Exits and the stop flag are polled: 20 ms is fast for a supervisor and keeps the
    // reaping in this one task.
    let mut poll = tokio::time::interval(Duration::from_millis(20));
    while sup.running() > 0 {
        let next = sup.next_deadline();
        tokio::select! {
            Some(ev) = ev_rx.recv() => sup.on_bus(ev),
            _ = poll.tick() => {
                if ghv_sys::stop_requested() {
                    sup.on_stop_request();
                }
                sup.reap();
            }
            _ = tokio::time::sleep_until(next) => sup.on_deadline(),
        }
    }
    stop_leftovers(&sup.procs, &sup.retired).await;
    // Output ends when the last holder of a child's pipe is gone, which is now; a process
    // that left its group to keep the pipe open is not waited for.
    let deadline = Instant::now() + Duration::from_secs(2);
    for s in std::mem::take(&mut sup.streams) {
        let abort = s.abort_handle();
        if tokio::time::timeout_at(deadline, s).await.is_err() {
            abort.abort();
        }
    }
    if sup.any_killed {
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
    if let Some(e) = spawn_error {
        return Err(e);
    }
    let realtime = if opts.scenario.mode == Mode::Realtime {
        collect_realtime(
            &opts.out,
            &roles(&opts.scenario)
                .iter()
                .map(|r| r.name())
                .collect::<Vec<_>>(),
        )
    } else {
        BTreeMap::new()
    };
    Ok(LaunchReport {
        children: sup
            .retired
            .iter()
            .chain(&sup.procs)
            .filter_map(Proc::outcome)
            .collect(),
        faults: sup.faults,
        flown_s: sup.flown_ns as f64 * 1e-9,
        interrupted: sup.interrupted,
        start_error: sup.start_error,
        realtime,
        wall_s: sup.flight_s.unwrap_or(sup.wall_s),
    })
}

/// Ends what the children started and left running after they ended (a wrapper's program,
/// a background job): SIGTERM to each such process group, then SIGKILL after 2 s.
async fn stop_leftovers(procs: &[Proc], retired: &[Proc]) {
    let left: Vec<&Proc> = procs.iter().chain(retired).filter(|p| p.alive()).collect();
    if left.is_empty() {
        return;
    }
    for p in &left {
        say(&format!(
            "{} (pid {}) ended, but what it started still runs; stopping its process group",
            p.role.label(),
            p.pid
        ));
        p.signal(Sig::Terminate);
    }
    let end = Instant::now() + Duration::from_secs(2);
    while Instant::now() < end && left.iter().any(|p| p.alive()) {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    for p in left.iter().filter(|p| p.alive()) {
        say(&format!(
            "the process group of {} (pid {}) did not stop; killing it",
            p.role.label(),
            p.pid
        ));
        p.signal(Sig::Kill);
    }
}

async fn recv_cleaned(rx: &mut mpsc::UnboundedReceiver<BusEvent>) -> Option<BusEvent> {
    while let Some(ev) = rx.recv().await {
        if matches!(ev, BusEvent::Cleaned(_)) {
            return Some(ev);
        }
    }
    None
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ghv-launcher-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn opts(dir: &Path, exe: PathBuf, ready_s: f64) -> LaunchOptions {
        LaunchOptions {
            source: "test".into(),
            scenario: Scenario::resolve(None, None, Some("lqr-point")).unwrap(),
            prefix: format!(
                "ghvlt{}{}",
                std::process::id(),
                dir.file_name().unwrap().to_string_lossy()
            ),
            out: dir.to_path_buf(),
            node_exe: exe,
            ready_timeout: Duration::from_secs_f64(ready_s),
            live: None,
            log_epoch_ns: None,
            remote: None,
        }
    }

    fn script(dir: &Path, body: &str) -> PathBuf {
        let p = dir.join("node.sh");
        std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        p
    }

    #[test]
    fn outcomes_describe_how_a_process_ended() {
        let o = |raw: i32| ChildOutcome {
            role: "controller",
            pid: 12,
            status: ExitStatus::from_raw(raw),
        };
        assert_eq!(o(0).describe(), "controller (pid 12) exited cleanly");
        assert_eq!(
            o(1 << 8).describe(),
            "controller (pid 12) failed with exit code 1"
        );
        assert_eq!(
            o(130 << 8).describe(),
            "controller (pid 12) stopped on request (exit code 130)"
        );
        assert_eq!(
            o(9).describe(),
            "controller (pid 12) was killed by signal 9 (SIGKILL)"
        );
        assert!(o(0).ok() && !o(9).ok());
    }

    #[test]
    fn log_levels_follow_the_tracing_format() {
        assert_eq!(level_of("2026-12-18T01:11:03.5Z  INFO history: x"), 2);
        assert_eq!(level_of("2026-12-18T01:11:03.5Z  WARN fault at tick 3"), 3);
        assert_eq!(level_of("error: scenario.toml: duration_s: bad"), 4);
        assert_eq!(level_of("2026-12-18T01:11:03.5Z DEBUG pinned"), 1);
        assert_eq!(level_of("plain text"), 2);
    }

    #[test]
    fn realtime_summaries_are_collected_into_one_file() {
        let d = tmp("rt");
        let s = LoopSummary {
            name: "controller".into(),
            rate_hz: 100.0,
            iterations: 10,
            overruns: 1,
            work_overruns: 0,
            late_wakeups: 1,
            work_max_us: 5.0,
            jitter_p50_us: 1.0,
            jitter_p99_us: 2.0,
            jitter_max_us: 3.0,
        };
        std::fs::write(
            d.join("realtime_controller.json"),
            serde_json::to_string(&vec![s]).unwrap(),
        )
        .unwrap();
        std::fs::write(d.join("realtime_plant.json"), "not json").unwrap();
        let all = collect_realtime(&d, &["plant", "controller", "guidance"]);
        assert_eq!(all.keys().collect::<Vec<_>>(), ["controller"]);
        assert_eq!(all["controller"][0].overruns, 1);
        assert!(d.join("realtime.json").exists());
    }

    #[test]
    fn a_missing_node_executable_is_a_spawn_error() {
        let d = tmp("missing");
        let e = launch(&opts(&d, d.join("no-such-ghv-node"), 5.0)).unwrap_err();
        assert!(
            e.to_string().starts_with("cannot start ")
                && e.to_string().contains("no-such-ghv-node"),
            "{e}"
        );
    }

    #[test]
    fn a_node_that_dies_before_connecting_ends_the_start() {
        let d = tmp("dies");
        let r = launch(&opts(&d, script(&d, "exit 3"), 20.0)).unwrap();
        let e = r.start_error.as_deref().unwrap();
        assert!(
            e.contains("failed with exit code 3 before every node connected"),
            "{e}"
        );
        assert_eq!(r.children.len(), 4, "every child is reaped");
        assert!(!r.success());
    }

    #[test]
    fn nodes_that_never_connect_are_stopped_at_the_ready_timeout() {
        let d = tmp("silent");
        let t0 = std::time::Instant::now();
        // `exec` so the signal reaches sleep itself.
        let r = launch(&opts(&d, script(&d, "exec sleep 30"), 1.0)).unwrap();
        assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
        let e = r.start_error.as_deref().unwrap();
        assert!(
            e.contains("not every node connected within 1 s (0 of 4)"),
            "{e}"
        );
        assert!(
            r.children.iter().all(|c| c.status.signal() == Some(2)),
            "{:?}",
            r.children
        );
    }
}
