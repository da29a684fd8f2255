//! Bus glue of the process binaries (`ghv-plant`, `ghv-controller`, `ghv-guidance`): one thin
//! module per process that opens its iceoryx2 ports, takes part in the start barrier and
//! calls the very same step functions as the in-process runner ([`crate::runner`]).
//!
//! Start barrier: every node opens all its ports, then publishes `Heartbeat{state: RUNNING}`
//! every 100 ms. The plant starts the clock once it has seen the controller and the guidance
//! RUNNING (and, with `--wait-start`, the supervisor's RUNNING heartbeat: the launcher sends
//! it after it has seen every node). Because every subscriber exists before its owner's first
//! RUNNING heartbeat, no sample of tick 0 can be missed.

pub mod controller;
pub mod guidance;
pub mod plant;
pub mod recorder;
pub mod rt;

use crate::scenario::{Mode, Scenario};
use bus_schema::clock::monotonic_ns;
use bus_schema::services::{DEFAULT_PREFIX, HEARTBEAT_RATE_HZ};
use bus_schema::{hb_state, severity, Bus, BusError, BusPayload, BusPublisher, BusSubscriber};
use bus_schema::{Fault, Heartbeat, SCHEMA_VERSION};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Fault code: the controller stopped publishing surface commands (raised by the plant).
pub const FAULT_CONTROLLER_LOST: u64 = 1;
/// Fault code: the guidance stopped publishing inner-loop references (raised by the controller).
pub const FAULT_GUIDANCE_LOST: u64 = 2;

/// Fault code: the recorder stopped acknowledging its progress (raised by the plant).
pub const FAULT_RECORDER_LOST: u64 = 3;
/// Fault code: a lost controller publishes on time again and is back in the loop (plant).
pub const FAULT_CONTROLLER_RECOVERED: u64 = 4;
/// Fault code: a lost guidance publishes on time again and is back in the loop (controller).
pub const FAULT_GUIDANCE_RECOVERED: u64 = 5;

/// Real time: a lost peer is taken back after `needed` consecutive periods in which it
/// published on time (0: never, the loss latches). A whole-machine stall makes every loop
/// late at once; without this, one 100 ms hiccup of a shared VM would end a flight.
#[derive(Debug, Clone, Copy)]
pub struct Recovery {
    needed: u32,
    streak: u32,
}

impl Recovery {
    /// Takes a peer back after `needed` on-time periods.
    pub fn new(needed: u32) -> Self {
        Self { needed, streak: 0 }
    }

    /// One period's evidence; true once the peer has been on time for `needed` periods.
    pub fn on_time(&mut self, fresh: bool) -> bool {
        self.streak = if fresh { self.streak + 1 } else { 0 };
        self.needed > 0 && self.streak >= self.needed
    }
}

/// Exit code of a node stopped by SIGINT/SIGTERM (128 + SIGINT, the shell convention).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Command-line arguments shared by every node binary.
#[derive(Debug, Clone, clap::Parser)]
#[command(version)]
pub struct NodeArgs {
    /// Scenario file (default: the embedded configs/scenarios/climb_m5_m7.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override the scenario's mode (lockstep | realtime).
    #[arg(long)]
    pub mode: Option<Mode>,
    /// Override the scenario's controller.
    #[arg(long)]
    pub controller: Option<String>,
    /// iceoryx2 service-name prefix; runs with different prefixes never meet.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// Output folder (plant: history.csv; every node in realtime: realtime_<role>.json).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Plant only: also wait for the supervisor's start heartbeat (set by the launcher).
    #[arg(long)]
    pub wait_start: bool,
    /// Plant only: a recorder is running; in lockstep stay within
    /// `RECORDER_MAX_LAG_TICKS` of its progress so it never loses a sample.
    #[arg(long)]
    pub recorder: bool,
    /// Seconds to wait for the peers (or the start signal) before giving up.
    #[arg(long, default_value_t = 30.0)]
    pub start_timeout_s: f64,
}

impl NodeArgs {
    /// The scenario these arguments name, with overrides applied and validated.
    pub fn scenario(&self) -> Result<Scenario, NodeError> {
        Scenario::resolve(
            self.config.as_deref(),
            self.mode,
            self.controller.as_deref(),
        )
        .map_err(NodeError::Config)
    }

    fn start_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.start_timeout_s.clamp(0.1, 86_400.0))
    }
}

/// Why a node stopped with an error; every message is one line.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The scenario or the arguments are unusable.
    #[error("{0}")]
    Config(String),
    /// Building plant, controller or guidance failed.
    #[error("{0}")]
    Setup(String),
    /// A bus operation failed (includes schema mismatch and second-publisher refusals).
    #[error("{0}")]
    Bus(#[from] BusError),
    /// A peer did not show up in time.
    #[error("timed out after {secs:.1} s waiting for {what}")]
    StartTimeout {
        /// Seconds waited.
        secs: f64,
        /// What was missing.
        what: String,
    },
    /// A peer this node cannot run without went away.
    #[error("{0}")]
    PeerLost(String),
    /// Writing an output file failed.
    #[error("{path}: {err}")]
    Io {
        /// File.
        path: String,
        /// OS error.
        err: std::io::Error,
    },
    /// SIGINT/SIGTERM arrived.
    #[error("interrupted")]
    Interrupted,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_sig: libc::c_int) {
    // Only an atomic store: the one thing that is async-signal-safe and all the loops need.
    STOP.store(true, Ordering::SeqCst);
}

/// Installs SIGINT/SIGTERM handlers that ask the loops to stop at their next check.
pub fn install_signal_handlers() {
    let handler: extern "C" fn(libc::c_int) = on_signal;
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            libc::signal(sig, handler as libc::sighandler_t);
        }
    }
}

/// True once SIGINT/SIGTERM arrived.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Prepares this thread for its real-time loop: 1 ns timer slack (default 50 us) so
/// absolute-deadline sleeps wake on time, and SCHED_FIFO at `[cpu] realtime_priority` so
/// other processes (builds, a lockstep run next door) cannot delay a wake-up. The loops
/// sleep most of each period, so a fixed priority starves nobody; the kernel's real-time
/// throttling is the backstop.
pub fn enter_realtime(scn: &Scenario) {
    rt::set_min_timer_slack();
    let prio = scn.cpu.realtime_priority;
    if prio == 0 {
        return;
    }
    match rt::set_fifo_priority(i32::from(prio)) {
        Ok(()) => tracing::info!("real-time scheduling: SCHED_FIFO priority {prio}"),
        Err(e) => tracing::warn!(
            "real-time scheduling: SCHED_FIFO priority {prio} refused ({e}); running at normal priority, expect more jitter (set [cpu] realtime_priority = 0 to silence)"
        ),
    }
}

/// Logs to stderr (the launcher prefixes each line with the process name).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(false)
        .try_init();
}

/// Common `main` of the node binaries: parse, log, run, one-line error and exit code.
pub fn node_main(run: fn(&NodeArgs) -> Result<(), NodeError>) -> ExitCode {
    node_main_from(run, std::env::args_os())
}

/// [`node_main`] on the given command line (the first item is the program name).
pub fn node_main_from(
    run: fn(&NodeArgs) -> Result<(), NodeError>,
    argv: impl IntoIterator<Item = std::ffi::OsString>,
) -> ExitCode {
    use clap::Parser as _;
    let args = NodeArgs::try_parse_from(argv).unwrap_or_else(|e| e.exit());
    init_tracing();
    install_signal_handlers();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(NodeError::Interrupted) => {
            tracing::info!("stopped by signal");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Roles `ghv node ROLE` runs: the launcher starts every process from the `ghv` binary
/// itself, so `cargo run -p ghv` (which builds only that binary) flies the whole set.
pub const ROLES: [&str; 4] = ["plant", "controller", "guidance", "recorder"];

/// Runs the node `role` with the arguments after it; `None` for an unknown role.
pub fn run_role(
    role: &str,
    args: impl IntoIterator<Item = std::ffi::OsString>,
) -> Option<ExitCode> {
    let argv = std::iter::once(std::ffi::OsString::from(format!("ghv-{role}"))).chain(args);
    Some(match role {
        "plant" => node_main_from(plant::run, argv),
        "controller" => node_main_from(controller::run, argv),
        "guidance" => node_main_from(guidance::run, argv),
        "recorder" => recorder::main_from(argv),
        _ => return None,
    })
}

/// Applies the scenario's `[cpu] affinity` to this process (`role` from
/// [`bus_schema::role`]). `auto` in lockstep puts plant, controller and guidance on one CPU
/// and the recorder on another: the lockstep chain is serial, so a shared CPU loses no
/// parallelism, while every hop to another CPU costs an inter-processor wake-up (on a
/// virtual machine, of a halted virtual CPU) that measured slower than the work itself.
/// Which CPU follows from the run's `prefix`, so the processes of one run agree without
/// talking and parallel runs spread out. Real-time loops wake on their own timers and are
/// left to the scheduler. A refusal by the OS is a warning, not an error: the run is
/// only slower.
pub fn apply_affinity(role: u64, scn: &Scenario, prefix: &str) {
    if scn.cpu.affinity == crate::scenario::CpuAffinity::None || scn.mode != Mode::Lockstep {
        return;
    }
    let cpus = match rt::allowed_cpus() {
        Ok(c) if !c.is_empty() => c,
        Ok(_) => return,
        Err(e) => {
            tracing::warn!("cpu affinity: cannot read the allowed CPUs: {e}");
            return;
        }
    };
    // FNV-1a: stable across processes and builds, unlike std's randomized hasher.
    let h = prefix.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    let chain = (h % cpus.len() as u64) as usize;
    let cpu = if role == bus_schema::role::RECORDER {
        cpus[(chain + 1) % cpus.len()]
    } else {
        cpus[chain]
    };
    match rt::pin_to_cpu(cpu) {
        Ok(()) => tracing::debug!("pinned to CPU {cpu}"),
        Err(e) => tracing::warn!("cpu affinity: cannot pin to CPU {cpu}: {e}"),
    }
}

/// Removes resources of dead nodes (a `kill -9`'d predecessor) and says what was removed.
pub fn cleanup(bus: &Bus) {
    match bus.cleanup_dead_nodes() {
        Ok(r) => {
            for n in &r.removed {
                tracing::info!(
                    "cleaned stale resources of dead node {} (pid {})",
                    n.node_name.as_deref().unwrap_or("?"),
                    n.pid.map_or("?".to_string(), |p| p.to_string())
                );
            }
            for (n, why) in &r.failed {
                tracing::warn!(
                    "could not clean dead node {}: {why}",
                    n.node_name.as_deref().unwrap_or("?")
                );
            }
        }
        Err(e) => tracing::warn!("dead-node cleanup failed: {e}"),
    }
}

/// This node's heartbeat and fault publishers.
pub struct Heart {
    hb: BusPublisher<Heartbeat>,
    fault: BusPublisher<Fault>,
    role: u64,
    pid: u64,
    state: u64,
    last_ns: u64,
}

impl Heart {
    /// Opens the heartbeat and fault publishers for `role` (one of `bus_schema::role::*`).
    pub fn new(bus: &Bus, role: u64) -> Result<Self, BusError> {
        Ok(Self {
            hb: bus.publisher::<Heartbeat>()?,
            fault: bus.publisher::<Fault>()?,
            role,
            pid: u64::from(std::process::id()),
            state: hb_state::STARTING,
            last_ns: 0,
        })
    }

    /// Sets the advertised state and publishes a heartbeat now.
    pub fn set_state(&mut self, state: u64, sim_time_ns: u64) -> Result<(), BusError> {
        self.state = state;
        self.send(sim_time_ns)
    }

    /// Publishes a heartbeat if one period has passed since the last one (cheap otherwise).
    pub fn beat(&mut self, sim_time_ns: u64) -> Result<(), BusError> {
        if monotonic_ns().saturating_sub(self.last_ns) >= 1_000_000_000 / HEARTBEAT_RATE_HZ as u64 {
            self.send(sim_time_ns)?;
        }
        Ok(())
    }

    fn send(&mut self, sim_time_ns: u64) -> Result<(), BusError> {
        let p = self.hb.publish(&Heartbeat {
            seq: 0,
            sim_time_ns,
            role: self.role,
            pid: self.pid,
            state: self.state,
            schema_version: u64::from(SCHEMA_VERSION),
            ..Default::default()
        })?;
        self.last_ns = p.mono_ns;
        Ok(())
    }

    /// Publishes a fault and logs it.
    pub fn fault(&self, tick: u64, sim_time_ns: u64, code: u64, text: &str) {
        tracing::warn!("fault at tick {tick}: {text}");
        let mut f = Fault {
            seq: tick,
            sim_time_ns,
            role: self.role,
            pid: self.pid,
            code,
            severity: severity::ERROR,
            ..Default::default()
        };
        f.set_text(text);
        if let Err(e) = self.fault.publish(&f) {
            tracing::warn!("could not publish the fault: {e}");
        }
    }
}

/// Waits for a sample accepted by `pred` for at most `timeout`, in slices so heartbeats go
/// on and a signal is noticed; `Ok(None)` on timeout.
pub fn wait_sample<T: BusPayload>(
    sub: &BusSubscriber<T>,
    heart: &mut Heart,
    sim_time_ns: u64,
    timeout: Duration,
    mut pred: impl FnMut(&T) -> bool,
) -> Result<Option<T>, NodeError> {
    const SLICE: Duration = Duration::from_millis(100);
    let end = std::time::Instant::now() + timeout;
    loop {
        let left = end.saturating_duration_since(std::time::Instant::now());
        if let Some(s) = sub.wait_for(left.min(SLICE), &mut pred)? {
            return Ok(Some(s));
        }
        if stop_requested() {
            return Err(NodeError::Interrupted);
        }
        if left <= SLICE {
            return Ok(None);
        }
        heart.beat(sim_time_ns)?;
    }
}

/// Writes `text` to `dir/name`, creating `dir`.
pub fn write_output(dir: &std::path::Path, name: &str, text: &str) -> Result<PathBuf, NodeError> {
    let io = |p: &std::path::Path, err| NodeError::Io {
        path: p.display().to_string(),
        err,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let p = dir.join(name);
    std::fs::write(&p, text).map_err(|e| io(&p, e))?;
    Ok(p)
}

/// Real-time peers' view of the plant: a late plant (a stall on a loaded machine) is waited
/// out and warned about once; only a plant whose measurement publisher is gone ends the loop.
pub fn check_plant(
    meas_sub: &BusSubscriber<bus_schema::Measurement>,
    late: bool,
    plant_late: &mut bool,
    tick: u64,
    deadline_periods: u32,
) -> Result<(), NodeError> {
    if !late {
        *plant_late = false;
        return Ok(());
    }
    if meas_sub.publisher_count() == 0 {
        return Err(NodeError::PeerLost(format!(
            "plant gone: no measurement publisher at tick {tick}"
        )));
    }
    if !*plant_late {
        *plant_late = true;
        tracing::warn!("plant late: no measurement for {deadline_periods} periods at tick {tick}");
    }
    Ok(())
}
