//! The node runtime: what every process of the set does the same way, written once.
//!
//! A node is its step plus its wiring: it opens a [`Node`] (scenario, CPU placement, bus
//! endpoint, heartbeat and fault publishers), opens its ports, announces itself RUNNING
//! and hands a [`Step`] to [`Node::run`], which drives it tick by tick in lockstep or on
//! absolute wall-clock deadlines in real time, with the stop flag, loop statistics and the
//! final STOPPING heartbeat. [`Watch`] is the real-time supervision of one peer's input
//! (lost after `failsafe.deadline_periods`, taken back after `failsafe.recover_periods`).
//!
//! Start barrier: every node opens all its ports, then publishes `Heartbeat{state: RUNNING}`
//! every 100 ms. The plant starts the clock once it has seen the controller and the guidance
//! RUNNING (and, with `--wait-start`, the supervisor's RUNNING heartbeat: the launcher sends
//! it after it has seen every node). Because every subscriber exists before its owner's first
//! RUNNING heartbeat, no sample of tick 0 can be missed.

pub mod rt;

use bus_schema::process::{ProcessEnv, Role};
use bus_schema::services::HEARTBEAT_RATE_HZ;
use bus_schema::{hb_state, role, BusPayload, Fault, Heartbeat, SCHEMA_VERSION};
use bus_transport::{Bus, BusError, BusPublisher, BusSubscriber};
use ghv_flight::scenario::{CpuAffinity, Mode, Scenario};
use ghv_sys::monotonic_ns;
use rt::{LoopStats, LoopSummary};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// How long the plant waits each lockstep tick for a lost controller that has a publisher
/// again (a late or restarted process catching up), before flying on without it.
pub const REJOIN_WAIT: Duration = Duration::from_millis(50);

/// Exit code of a node stopped by SIGINT/SIGTERM (128 + SIGINT, the shell convention).
pub const EXIT_INTERRUPTED: u8 = 130;

/// What a plant, controller or guidance node runs with: the process contract the launcher
/// handed it (`bus_schema::process`) and the few flags of its command line.
#[derive(Debug, Clone)]
pub struct NodeArgs {
    /// The contract's variables, read from the environment.
    pub env: ProcessEnv,
    /// Plant only: also wait for the supervisor's start heartbeat (set by the launcher).
    pub wait_start: bool,
    /// Plant only: a recorder is running; in lockstep stay within
    /// `RECORDER_MAX_LAG_TICKS` of its progress so it never loses a sample.
    pub recorder: bool,
    /// Seconds to wait for the peers (or the start signal) before giving up.
    pub start_timeout_s: f64,
}

/// Longest start barrier a node accepts, s (a day).
pub const MAX_START_TIMEOUT_S: f64 = 86_400.0;

/// `ghv-node controller|guidance` flags.
#[derive(Debug, Clone, clap::Args)]
pub struct PeerArgs {
    /// Seconds to wait for the plant's first measurement before giving up.
    #[arg(long, default_value_t = 30.0)]
    pub start_timeout_s: f64,
}

/// `ghv-node plant` flags.
#[derive(Debug, Clone, clap::Args)]
pub struct PlantArgs {
    /// Also wait for the supervisor's start heartbeat (the launcher sets it).
    #[arg(long)]
    pub wait_start: bool,
    /// A recorder is running; in lockstep stay within `RECORDER_MAX_LAG_TICKS` of its
    /// progress so it never loses a sample.
    #[arg(long)]
    pub recorder: bool,
    /// Seconds to wait for the peers (or the start signal) before giving up.
    #[arg(long, default_value_t = 30.0)]
    pub start_timeout_s: f64,
}

impl PeerArgs {
    /// The node's arguments: the contract from the environment, whose role must be one of
    /// `roles`.
    pub fn node_args(&self, roles: &[Role]) -> Result<NodeArgs, NodeError> {
        NodeArgs::from_env(roles, false, false, self.start_timeout_s)
    }
}

impl PlantArgs {
    /// The plant's arguments: the contract from the environment and its flags.
    pub fn node_args(&self, roles: &[Role]) -> Result<NodeArgs, NodeError> {
        NodeArgs::from_env(roles, self.wait_start, self.recorder, self.start_timeout_s)
    }
}

impl NodeArgs {
    /// Reads the process contract from the environment; its role must be one of `roles`.
    pub fn from_env(
        roles: &[Role],
        wait_start: bool,
        recorder: bool,
        start_timeout_s: f64,
    ) -> Result<Self, NodeError> {
        let env = ProcessEnv::from_env().map_err(|e| NodeError::Config(e.to_string()))?;
        Self::new(env, roles, wait_start, recorder, start_timeout_s)
    }

    /// The arguments of a node of `env`'s role, which must be one of `roles`.
    pub fn new(
        env: ProcessEnv,
        roles: &[Role],
        wait_start: bool,
        recorder: bool,
        start_timeout_s: f64,
    ) -> Result<Self, NodeError> {
        if !roles.contains(&env.role) {
            return Err(NodeError::Config(format!(
                "GHV_ROLE: this program is the {}, but the launcher started it as the {}",
                roles
                    .iter()
                    .map(|r| r.label())
                    .collect::<Vec<_>>()
                    .join(" or "),
                env.role.label()
            )));
        }
        if !(start_timeout_s.is_finite() && (0.1..=MAX_START_TIMEOUT_S).contains(&start_timeout_s))
        {
            return Err(NodeError::Config(format!(
                "--start-timeout-s {start_timeout_s}: must be within [0.1, {MAX_START_TIMEOUT_S}] s"
            )));
        }
        Ok(Self {
            env,
            wait_start,
            recorder,
            start_timeout_s,
        })
    }

    /// The role this node fills.
    pub fn role(&self) -> Role {
        self.env.role
    }

    /// The run's service-name prefix.
    pub fn prefix(&self) -> &str {
        &self.env.prefix
    }

    /// The output folder (history.csv, realtime_<role>.json).
    pub fn out(&self) -> &Path {
        &self.env.out
    }

    /// The resolved scenario the contract names, checked against the contract's rates and
    /// mode (a contract and a scenario from two runs must not mix).
    pub fn scenario(&self) -> Result<Scenario, NodeError> {
        let scn =
            Scenario::load(&self.env.scenario).map_err(|e| NodeError::Config(e.to_string()))?;
        check_contract(&scn, &self.env)?;
        Ok(scn)
    }

    /// How long the start barrier may take.
    pub fn start_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.start_timeout_s)
    }
}

/// Refuses a scenario that does not fly what the contract says.
pub fn check_contract(scn: &Scenario, env: &ProcessEnv) -> Result<(), NodeError> {
    let mismatch = |var: &str, env_v: String, scn_v: String| {
        Err(NodeError::Config(format!(
            "{var}={env_v}, but the scenario {} flies {scn_v}: the contract and the scenario are from different runs",
            env.scenario.display()
        )))
    };
    if scn.mode != env.mode {
        return mismatch("GHV_MODE", env.mode.name().into(), scn.mode.name().into());
    }
    if scn.rates.bus_hz != env.bus_hz {
        return mismatch(
            "GHV_BUS_HZ",
            env.bus_hz.to_string(),
            format!("{} Hz", scn.rates.bus_hz),
        );
    }
    if scn.ticks() != env.ticks {
        return mismatch(
            "GHV_TICKS",
            env.ticks.to_string(),
            format!("{} ticks", scn.ticks()),
        );
    }
    Ok(())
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

/// Logs to stderr (the launcher prefixes each line with the process name).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(|| ghv_sys::QuietStderr)
        .with_target(false)
        .with_ansi(false)
        .try_init();
}

/// Common `main` of a node: log, stop flag, run, one-line error and exit code.
pub fn node_main(run: impl FnOnce() -> Result<(), NodeError>) -> ExitCode {
    init_tracing();
    if let Err(e) = ghv_sys::install_stop_signals() {
        ghv_sys::eprint_line(&format!("error: installing signal handlers: {e}"));
        return ExitCode::FAILURE;
    }
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(NodeError::Interrupted) => {
            tracing::info!("stopped by signal");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Err(e) => {
            ghv_sys::eprint_line(&format!("error: {e}"));
            ExitCode::FAILURE
        }
    }
}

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

/// A change of a supervised peer's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// Nothing changed.
    None,
    /// The peer was silent for longer than allowed.
    Lost,
    /// The lost peer was on time long enough to be taken back.
    Recovered,
}

/// Real-time supervision of one peer's input.
#[derive(Debug, Clone, Copy)]
pub struct Watch {
    allowed_ns: u64,
    period_ns: u64,
    recover_periods: u32,
    last_ns: u64,
    lost: bool,
    recovery: Recovery,
}

impl Watch {
    /// A peer expected every `period_ns`, lost after `deadline_periods` periods without a
    /// sample, taken back after `recover_periods` on-time periods; counted from `now_ns`.
    pub fn new(period_ns: u64, deadline_periods: u32, recover_periods: u32, now_ns: u64) -> Self {
        Self {
            allowed_ns: u64::from(deadline_periods) * period_ns,
            period_ns,
            recover_periods,
            last_ns: now_ns,
            lost: false,
            recovery: Recovery::new(recover_periods),
        }
    }

    /// A sample from the peer arrived at `now_ns`.
    pub fn fresh(&mut self, now_ns: u64) {
        self.last_ns = now_ns;
    }

    /// How long the peer may be silent before it is lost, ns.
    pub fn allowed_ns(&self) -> u64 {
        self.allowed_ns
    }

    /// True while the peer is lost.
    pub fn is_lost(&self) -> bool {
        self.lost
    }

    /// Wall time since the last sample, ns.
    pub fn silent_ns(&self, now_ns: u64) -> u64 {
        now_ns.saturating_sub(self.last_ns)
    }

    /// Declares the peer lost once it has been silent for longer than allowed.
    pub fn check_loss(&mut self, now_ns: u64) -> Transition {
        if !self.lost && self.silent_ns(now_ns) > self.allowed_ns {
            self.lost = true;
            self.recovery = Recovery::new(self.recover_periods);
            return Transition::Lost;
        }
        Transition::None
    }

    /// One period's recovery evidence (call once per period while lost): the peer is on
    /// time when its last sample is at most one period old.
    pub fn check_recovery(&mut self, now_ns: u64) -> Transition {
        if self.lost
            && self
                .recovery
                .on_time(self.silent_ns(now_ns) <= self.period_ns)
        {
            self.lost = false;
            return Transition::Recovered;
        }
        Transition::None
    }
}

/// What a step asks of its loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on with the next tick.
    Continue,
    /// The node is done (its last tick, or its peer left for good).
    Stop,
}

/// The timing of a real-time loop: iteration `j` runs at `epoch_ns + j / rate_hz +
/// phase_ns` of CLOCK_MONOTONIC.
#[derive(Debug, Clone, Copy)]
pub struct Cadence {
    /// Loop name in the statistics (e.g. `plant integration`).
    pub name: &'static str,
    /// Iterations per second.
    pub rate_hz: u32,
    /// First iteration.
    pub first: u64,
    /// One past the last iteration.
    pub end: u64,
    /// CLOCK_MONOTONIC of iteration 0, ns.
    pub epoch_ns: u64,
    /// Offset of every wake-up after its slot, ns (peers run after the plant's tick).
    pub phase_ns: u64,
}

impl Cadence {
    /// Period of one iteration, ns.
    pub fn period_ns(&self) -> u64 {
        1_000_000_000 / u64::from(self.rate_hz.max(1))
    }
}

/// One real-time wake-up.
#[derive(Debug, Clone, Copy)]
pub struct Tick {
    /// Iteration number.
    pub j: u64,
    /// The deadline this iteration woke for, ns.
    pub deadline_ns: u64,
    /// When it woke, ns.
    pub now_ns: u64,
}

/// A node's loop body: the step function and its wiring, one tick at a time.
pub trait Step {
    /// Ticks of the lockstep loop.
    fn lockstep_ticks(&self) -> Range<u64>;
    /// One lockstep tick `k`: wait for this tick's inputs, step, publish.
    fn lockstep(&mut self, node: &mut Node, k: u64) -> Result<Flow, NodeError>;
    /// Timing of the real-time loop.
    fn cadence(&self) -> Cadence;
    /// One real-time wake-up: take the newest inputs, supervise, step, publish.
    fn realtime(&mut self, node: &mut Node, t: Tick) -> Result<Flow, NodeError>;
}

/// How a node's loop ended.
#[derive(Debug, Default)]
pub struct Outcome {
    /// SIGINT/SIGTERM stopped the loop.
    pub interrupted: bool,
    /// Real-time loop statistics (empty in lockstep).
    pub loops: Vec<LoopSummary>,
}

/// A running node: its scenario, bus endpoint and heart.
pub struct Node {
    /// Role code (`bus_schema::role::*`).
    pub role: u64,
    /// The scenario flown, overrides applied.
    pub scn: Scenario,
    /// The arguments it was started with.
    pub args: NodeArgs,
    /// Its bus endpoint.
    pub bus: Bus,
    /// Its heartbeat and fault publishers.
    pub heart: Heart,
}

impl Node {
    /// Resolves the scenario, places the process, opens the bus endpoint (after removing
    /// what dead predecessors left) and the heartbeat and fault publishers.
    pub fn open(args: &NodeArgs) -> Result<Self, NodeError> {
        let role = args.role().code();
        let scn = args.scenario()?;
        apply_affinity(role, &scn, args.prefix());
        let name = bus_transport::node_name(&format!("ghv-{}", args.role().name()), args.prefix());
        let bus = Bus::new(&name, args.prefix())?;
        cleanup(&bus);
        let heart = Heart::new(&bus, role)?;
        Ok(Self {
            role,
            scn,
            args: args.clone(),
            bus,
            heart,
        })
    }

    /// Announces RUNNING: every port of this node exists now.
    pub fn ready(&mut self) -> Result<(), NodeError> {
        self.heart.set_state(hb_state::RUNNING, 0)?;
        Ok(())
    }

    /// Waits for a sample accepted by `pred` for at most `timeout`, in slices so heartbeats
    /// go on and a signal is noticed; `Ok(None)` on timeout.
    pub fn wait<T: BusPayload>(
        &mut self,
        sub: &BusSubscriber<T>,
        sim_time_ns: u64,
        timeout: Duration,
        pred: impl FnMut(&T) -> bool,
    ) -> Result<Option<T>, NodeError> {
        wait_sample(sub, &mut self.heart, sim_time_ns, timeout, pred)
    }

    /// The start barrier of a peer of the plant: its first measurement (the plant is the
    /// clock), waited for as long as the start may take.
    pub fn wait_first<T: BusPayload>(&mut self, sub: &BusSubscriber<T>) -> Result<T, NodeError> {
        let timeout = self.args.start_timeout();
        self.wait(sub, 0, timeout, |_| true)?
            .ok_or_else(|| NodeError::StartTimeout {
                secs: timeout.as_secs_f64(),
                what: "the plant's first measurement".to_string(),
            })
    }

    /// The plant's start barrier: waits until every role in `need` advertises RUNNING.
    pub fn wait_roles(
        &mut self,
        hb: &BusSubscriber<Heartbeat>,
        mut need: Vec<u64>,
    ) -> Result<(), NodeError> {
        let timeout = self.args.start_timeout();
        let end = Instant::now() + timeout;
        while !need.is_empty() {
            let left = end.saturating_duration_since(Instant::now());
            match self.wait(hb, 0, left, |h| {
                h.state == hb_state::RUNNING && need.contains(&h.role)
            })? {
                Some(h) => need.retain(|&r| r != h.role),
                None => {
                    let missing: Vec<_> = need.iter().map(|&r| role::name(r)).collect();
                    return Err(NodeError::StartTimeout {
                        secs: timeout.as_secs_f64(),
                        what: missing.join(", "),
                    });
                }
            }
        }
        Ok(())
    }

    /// Publishes a fault and logs it.
    pub fn fault(&self, tick: u64, sim_time_ns: u64, code: u64, text: &str) {
        self.heart.fault(tick, sim_time_ns, code, text);
    }

    /// Drives `step` to its end in the scenario's mode. SIGINT/SIGTERM end the loop
    /// between ticks (or inside a wait) with `interrupted` set; every other error ends the
    /// node.
    pub fn run<S: Step>(&mut self, step: &mut S) -> Result<Outcome, NodeError> {
        let mut out = Outcome::default();
        match self.scn.mode {
            Mode::Lockstep => {
                for k in step.lockstep_ticks() {
                    if ghv_sys::stop_requested() {
                        out.interrupted = true;
                        break;
                    }
                    match step.lockstep(self, k) {
                        Ok(Flow::Continue) => {}
                        Ok(Flow::Stop) => break,
                        Err(NodeError::Interrupted) => {
                            out.interrupted = true;
                            break;
                        }
                        Err(e) => return Err(e),
                    }
                }
            }
            Mode::Realtime => {
                enter_realtime(&self.scn);
                let c = step.cadence();
                let period = c.period_ns();
                let n = c.end.saturating_sub(c.first) as usize;
                let mut stats = LoopStats::new(c.name, f64::from(c.rate_hz), n);
                for j in c.first..c.end {
                    if ghv_sys::stop_requested() {
                        out.interrupted = true;
                        break;
                    }
                    let deadline_ns = c.epoch_ns + j * period + c.phase_ns;
                    ghv_sys::sleep_until_ns(deadline_ns);
                    let now_ns = monotonic_ns();
                    stats.woke(deadline_ns, now_ns);
                    let flow = match step.realtime(
                        self,
                        Tick {
                            j,
                            deadline_ns,
                            now_ns,
                        },
                    ) {
                        Ok(f) => f,
                        Err(NodeError::Interrupted) => {
                            out.interrupted = true;
                            break;
                        }
                        Err(e) => return Err(e),
                    };
                    stats.finished(deadline_ns + period, monotonic_ns());
                    if flow == Flow::Stop {
                        break;
                    }
                }
                out.loops.push(stats.summary());
            }
        }
        Ok(out)
    }

    /// Ends the node: STOPPING heartbeat (the launcher times the flight by the plant's),
    /// and in real time the loop statistics to the log and `realtime_<role>.json`.
    pub fn finish(&mut self, sim_time_ns: u64, out: &Outcome) -> Result<(), NodeError> {
        let _ = self.heart.set_state(hb_state::STOPPING, sim_time_ns);
        if self.scn.mode == Mode::Realtime {
            rt::report(Some(self.args.out()), self.args.role().name(), &out.loops)?;
        }
        Ok(())
    }
}

/// Prepares this thread for its real-time loop: 1 ns timer slack (default 50 us) so
/// absolute-deadline sleeps wake on time, and SCHED_FIFO at `[cpu] realtime_priority` so
/// other processes (builds, a lockstep run next door) cannot delay a wake-up. The loops
/// sleep most of each period, so a fixed priority starves nobody; the kernel's real-time
/// throttling is the backstop.
pub fn enter_realtime(scn: &Scenario) {
    ghv_sys::set_min_timer_slack();
    let prio = scn.cpu.realtime_priority;
    if prio == 0 {
        return;
    }
    match ghv_sys::set_fifo_priority(i32::from(prio)) {
        Ok(()) => tracing::info!("real-time scheduling: SCHED_FIFO priority {prio}"),
        Err(e) => tracing::warn!(
            "real-time scheduling: SCHED_FIFO priority {prio} refused ({e}); running at normal priority, expect more jitter (set [cpu] realtime_priority = 0 to silence)"
        ),
    }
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
    if scn.cpu.affinity == CpuAffinity::None || scn.mode != Mode::Lockstep {
        return;
    }
    let cpus = match ghv_sys::allowed_cpus() {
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
    match ghv_sys::pin_to_cpu(cpu) {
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
            severity: bus_schema::fault_code::severity(code),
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
    let end = Instant::now() + timeout;
    loop {
        let left = end.saturating_duration_since(Instant::now());
        if let Some(s) = sub.wait_for(left.min(SLICE), &mut pred)? {
            return Ok(Some(s));
        }
        if ghv_sys::stop_requested() {
            return Err(NodeError::Interrupted);
        }
        if left <= SLICE {
            return Ok(None);
        }
        heart.beat(sim_time_ns)?;
    }
}

/// Lockstep peers' wait for the plant's measurement of tick `k` (or later); a plant gone
/// or silent for `timeout` is an error the peer cannot work around.
pub fn next_measurement(
    node: &mut Node,
    sub: &BusSubscriber<bus_schema::Measurement>,
    sim_time_ns: u64,
    k: u64,
    timeout: Duration,
) -> Result<bus_schema::Measurement, NodeError> {
    match node.wait(sub, sim_time_ns, timeout, |x| x.seq >= k) {
        Ok(Some(x)) => Ok(x),
        Ok(None) => Err(NodeError::PeerLost(format!(
            "plant lost: no measurement of tick {k} for {} ms",
            timeout.as_millis()
        ))),
        Err(NodeError::Bus(BusError::PublisherGone { how, .. })) => {
            Err(NodeError::PeerLost(format!("plant {how} before tick {k}")))
        }
        Err(e) => Err(e),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_watch_loses_a_silent_peer_and_takes_it_back_after_on_time_periods() {
        let p = 10_000_000;
        let mut w = Watch::new(p, 3, 2, 0);
        assert_eq!(w.check_loss(3 * p), Transition::None, "exactly allowed");
        assert_eq!(w.check_loss(3 * p + 1), Transition::Lost);
        assert!(w.is_lost());
        assert_eq!(w.check_loss(10 * p), Transition::None, "lost once");
        w.fresh(10 * p);
        assert_eq!(
            w.check_recovery(10 * p),
            Transition::None,
            "one on-time period"
        );
        assert_eq!(w.check_recovery(11 * p), Transition::Recovered);
        assert!(!w.is_lost());
        // A late period resets the streak.
        let mut w = Watch::new(p, 1, 2, 0);
        assert_eq!(w.check_loss(2 * p), Transition::Lost);
        w.fresh(2 * p);
        assert_eq!(w.check_recovery(2 * p), Transition::None);
        assert_eq!(
            w.check_recovery(4 * p),
            Transition::None,
            "late: streak reset"
        );
        w.fresh(4 * p);
        assert_eq!(w.check_recovery(4 * p), Transition::None);
        assert_eq!(w.check_recovery(5 * p), Transition::Recovered);
        // recover_periods = 0 latches the loss.
        let mut w = Watch::new(p, 1, 0, 0);
        assert_eq!(w.check_loss(2 * p), Transition::Lost);
        w.fresh(2 * p);
        assert_eq!(w.check_recovery(2 * p), Transition::None);
        assert_eq!(w.check_recovery(3 * p), Transition::None);
    }
}
