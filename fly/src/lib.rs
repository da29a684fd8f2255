//! A flight as a library: [`fly`] a scenario (in this process, or as the process set
//! through the launcher) and [`report`] what it flew. `ghv run`, `ghv report` and `ghv
//! campaign rerun` are these calls plus parsing and printing; [`open`] finds a recorded
//! run (its log and the resolved scenario it flew) for a report later.
//!
//! A disturbed flight's spectra are compared with its nominal twin: the same scenario
//! without `[sensors]`, flown in lockstep by the same [`fly`] (in this process when every
//! slot is built in, else as the process set, external processes included).

use bus_schema::Fault;
use ghv_config::ConfigError;
use ghv_flight::runner::{run_in_process, setup, SetupError};
use ghv_flight::scenario::{ControllerSlot, Mode, Scenario, SCENARIO_TOML_KEY};
use ghv_launcher::{launch, node_exe, LaunchError, LaunchOptions, LaunchReport};
use ghv_report::{summarize_flight, write_report, Flight, FlightData, Summary};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Why a flight, or its report, could not be made; every message is one line.
#[derive(Debug, thiserror::Error)]
pub enum FlyError {
    /// The scenario (or a file it names) is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The in-process flight could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The launcher failed.
    #[error(transparent)]
    Launch(#[from] LaunchError),
    /// An option does not fit the flight.
    #[error("{0}")]
    Usage(String),
    /// A file could not be read or written.
    #[error("{path}: {err}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        err: std::io::Error,
    },
    /// The log or the report could not be made.
    #[error("{0}")]
    Report(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FlyError + '_ {
    move |err| FlyError::Io {
        path: path.display().to_string(),
        err,
    }
}

/// Where a run's log lives in its folder.
pub const LOG: &str = "run.mcap";
/// Where a run's resolved scenario lives in its folder.
pub const SCENARIO: &str = "scenario.toml";

/// How to fly.
#[derive(Debug, Clone)]
pub struct FlyOptions {
    /// The run folder (history.csv, scenario.toml, run.mcap, realtime.json, report/).
    pub out: PathBuf,
    /// Step plant, controller and guidance in this process, without the bus.
    pub in_process: bool,
    /// iceoryx2 service prefix of the process set (default `ghv<pid>`).
    pub prefix: Option<String>,
    /// How long the process set may take to connect.
    pub ready_timeout: Duration,
    /// Serve the flight live over the Foxglove WebSocket protocol on this address.
    pub live: Option<String>,
    /// The log time of simulated time 0, ns (default: the recorder's wall-clock start).
    pub log_epoch_ns: Option<u64>,
    /// Where the scenario came from (a file, or the embedded default), for the resolved
    /// copy's header.
    pub source: String,
    /// A role that flies on another host (`--remote`), joined over zenoh.
    pub remote: Option<ghv_launcher::Remote>,
}

impl FlyOptions {
    /// Options for a flight into `out`: the process set, the default prefix and timeout.
    pub fn new(out: impl Into<PathBuf>, source: impl Into<String>) -> Self {
        Self {
            out: out.into(),
            in_process: false,
            prefix: None,
            ready_timeout: Duration::from_secs(30),
            live: None,
            log_epoch_ns: None,
            source: source.into(),
            remote: None,
        }
    }
}

/// How a flight was flown.
#[derive(Debug)]
pub enum How {
    /// In this process: what it recorded, and its wall time.
    InProcess {
        /// Every series of the flight.
        data: Box<FlightData>,
        /// Wall time of the loop, s.
        wall_s: f64,
    },
    /// As the process set: the launcher's account (the data is in the log).
    ProcessSet(Box<LaunchReport>),
    /// Recorded earlier (`ghv report RUN`): the data is in the log.
    Recorded,
}

/// A flown (or recorded) flight.
#[derive(Debug)]
pub struct Flown {
    /// The scenario it flew.
    pub scenario: Scenario,
    /// Its run folder.
    pub out: PathBuf,
    /// Its log, if it was flown as the process set or recorded.
    pub log: Option<PathBuf>,
    /// The prefix its process set ran on.
    pub prefix: Option<String>,
    /// How it was flown.
    pub how: How,
    /// Things worth a line to the user (a recovered log, a scenario of another name).
    pub notes: Vec<String>,
}

impl Flown {
    /// Wall time of the flight, s, when it was just flown.
    pub fn wall_s(&self) -> Option<f64> {
        match &self.how {
            How::InProcess { wall_s, .. } => Some(*wall_s),
            How::ProcessSet(r) => Some(r.wall_s),
            How::Recorded => None,
        }
    }

    /// The launcher's account of a process-set flight.
    pub fn launch(&self) -> Option<&LaunchReport> {
        match &self.how {
            How::ProcessSet(r) => Some(r),
            _ => None,
        }
    }

    /// Whether the flight's report can be made: the data is in hand, or the log exists
    /// and the process set started and was not interrupted.
    pub fn reportable(&self) -> bool {
        match &self.how {
            How::InProcess { .. } | How::Recorded => true,
            How::ProcessSet(r) => {
                r.start_error.is_none()
                    && !r.interrupted
                    && self.log.as_ref().is_some_and(|l| l.exists())
            }
        }
    }

    /// Simulated time flown, s: the plant's end, or the newest state in the log (a plant
    /// that died sent no end).
    pub fn flown_s(&self) -> Option<f64> {
        match &self.how {
            How::InProcess { data, .. } => data.truth.last().map(|t| t.sim_time_ns as f64 * 1e-9),
            How::ProcessSet(r) if r.flown_s > 0.0 => Some(r.flown_s),
            _ => self.log.as_deref().and_then(last_recorded_state_s),
        }
    }
}

/// Files of an earlier flight in the run folder that must not pass for this one's.
const STALE: [&str; 11] = [
    "history.csv",
    SCENARIO,
    "realtime.json",
    "realtime_plant.json",
    "realtime_controller.json",
    "realtime_backup.json",
    "realtime_guidance.json",
    "link_controller.json",
    "link_backup.json",
    "link_guidance.json",
    LOG,
];

/// Everything `ghv run` refuses before it flies, checked without flying (what `ghv
/// scenario check` runs): the plant trims at the initial condition (inside the aero data,
/// above the empty weight), and every external process can be started (its working
/// folder exists, its program is found and executable).
pub fn check(scn: &Scenario) -> Result<(), FlyError> {
    ghv_flight::runner::setup_plant(scn)?;
    let slots = [
        ("controller", scn.controller().process()),
        ("backup controller", scn.backup().and_then(|b| b.process())),
        ("guidance", scn.guidance_process()),
    ];
    for (role, p) in slots {
        if let Some(p) = p {
            startable(p).map_err(|err| {
                FlyError::Launch(LaunchError::Spawn {
                    bin: format!("{role} command `{}`", p.command.join(" ")),
                    err,
                })
            })?;
        }
    }
    Ok(())
}

/// Whether the launcher could start `p`: the error `exec` would give, without starting it.
fn startable(p: &ghv_flight::scenario::ProcessSpec) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt as _;
    let not_found = || std::io::Error::from_raw_os_error(2);
    let cwd = match &p.cwd {
        Some(d) if !d.is_dir() => {
            return Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("working folder {}: {}", d.display(), not_found()),
            ))
        }
        Some(d) => d.clone(),
        None => PathBuf::from("."),
    };
    let prog = Path::new(&p.command[0]);
    let candidates: Vec<PathBuf> = if p.command[0].contains('/') {
        vec![cwd.join(prog)]
    } else {
        // The program is looked up in the PATH the process gets (its `env` may set one).
        let path = p
            .env
            .get("PATH")
            .cloned()
            .or_else(|| std::env::var("PATH").ok())
            .unwrap_or_default();
        path.split(':')
            .filter(|d| !d.is_empty())
            .map(|d| cwd.join(d).join(prog))
            .collect()
    };
    let mut denied = false;
    for c in candidates {
        if let Ok(m) = std::fs::metadata(&c) {
            if m.is_file() && m.permissions().mode() & 0o111 != 0 {
                return Ok(());
            }
            denied = true;
        }
    }
    Err(if denied {
        std::io::Error::from_raw_os_error(13)
    } else {
        not_found()
    })
}

/// Flies `scn` as `opts` say: in this process (lockstep, every slot built in) or as the
/// process set. The run folder gets `scenario.toml` (the scenario resolved) and
/// `history.csv`; a process-set flight also `run.mcap` and, in real time, `realtime.json`.
pub fn fly(scn: &Scenario, opts: &FlyOptions) -> Result<Flown, FlyError> {
    if !(opts.ready_timeout.as_secs_f64() >= 0.1 && opts.ready_timeout.as_secs_f64() <= 3600.0) {
        return Err(FlyError::Usage(format!(
            "--ready-timeout-s {}: must be in [0.1, 3600] s",
            opts.ready_timeout.as_secs_f64()
        )));
    }
    if let Some(p) = &opts.prefix {
        bus_schema::services::check_prefix(p)
            .map_err(|e| FlyError::Usage(format!("--prefix {p:?}: {e}")))?;
    }
    if opts.in_process {
        if scn.mode == Mode::Realtime {
            return Err(FlyError::Usage(
                "--in-process runs lockstep only (it has no wall-clock deadlines)".into(),
            ));
        }
        if opts.live.is_some() {
            return Err(FlyError::Usage("--live serves the bus through the recorder process: it needs the process set, not --in-process".into()));
        }
        if opts.log_epoch_ns.is_some() {
            return Err(FlyError::Usage(
                "--log-epoch stamps the recorder's log: --in-process writes no log".into(),
            ));
        }
        if opts.remote.is_some() {
            return Err(FlyError::Usage(
                "--remote flies a role on another host over the bus: it needs the process set, not --in-process".into(),
            ));
        }
    }
    if let Some(r) = &opts.remote {
        if r.role == bus_schema::process::Role::Backup && scn.backup().is_none() {
            return Err(FlyError::Usage(format!(
                "--remote backup: the scenario `{}` has no [backup_controller]",
                scn.name
            )));
        }
        if !r.role.may_be_remote() {
            return Err(FlyError::Usage(format!(
                "--remote {}: only the controllers and the guidance fly on another host",
                r.role.name()
            )));
        }
    }
    check(scn)?;
    std::fs::create_dir_all(&opts.out).map_err(io(&opts.out))?;
    for f in STALE {
        let _ = std::fs::remove_file(opts.out.join(f));
    }
    if opts.in_process {
        fly_in_process(scn, opts)
    } else {
        fly_processes(scn, opts)
    }
}

fn fly_in_process(scn: &Scenario, opts: &FlyOptions) -> Result<Flown, FlyError> {
    let mut s = setup(scn)?;
    let t0 = std::time::Instant::now();
    let out = run_in_process(&mut s, scn.ticks());
    let wall_s = t0.elapsed().as_secs_f64();
    let hist = opts.out.join("history.csv");
    std::fs::write(&hist, ghv_flight::history::csv(&out.history)).map_err(io(&hist))?;
    let sp = opts.out.join(SCENARIO);
    std::fs::write(&sp, scn.resolved_toml()).map_err(io(&sp))?;
    let mut data = FlightData::from_run(out);
    if let ControllerSlot::Builtin(spec) = scn.controller() {
        data.metadata = spec.metadata();
    }
    Ok(Flown {
        scenario: scn.clone(),
        out: opts.out.clone(),
        log: None,
        prefix: None,
        how: How::InProcess {
            data: Box::new(data),
            wall_s,
        },
        notes: Vec::new(),
    })
}

fn fly_processes(scn: &Scenario, opts: &FlyOptions) -> Result<Flown, FlyError> {
    // Once here, with a progress bar (e.g. building a missing schedule), so the controller
    // processes only load and the start barrier is not spent synthesizing.
    let plant = plant::build_plant(plant::AeroKind::Ghv, None)
        .map_err(|e| FlyError::Report(e.to_string()))?;
    for slot in std::iter::once(scn.controller()).chain(scn.backup()) {
        if let ControllerSlot::Builtin(spec) = slot {
            spec.prepare(&plant)
                .map_err(|e| FlyError::Setup(SetupError::Controller(e, false)))?;
        }
    }
    let prefix = opts
        .prefix
        .clone()
        .unwrap_or_else(|| format!("ghv{}", std::process::id()));
    let r = launch(&LaunchOptions {
        source: opts.source.clone(),
        scenario: scn.clone(),
        prefix: prefix.clone(),
        out: opts.out.clone(),
        node_exe: node_exe()?,
        ready_timeout: opts.ready_timeout,
        live: opts.live.clone(),
        log_epoch_ns: opts.log_epoch_ns,
        remote: opts.remote.clone(),
    })?;
    Ok(Flown {
        scenario: scn.clone(),
        out: opts.out.clone(),
        log: Some(opts.out.join(LOG)),
        prefix: Some(prefix),
        how: How::ProcessSet(Box::new(r)),
        notes: Vec::new(),
    })
}

/// A recorded run (a run folder holding `run.mcap`, or the MCAP file itself), judged
/// against the scenario it flew: the resolved scenario its log records (or, for a log
/// written before logs recorded it, its folder's `scenario.toml`). `scenario` overrides
/// it; a scenario of another name than the log's is noted.
pub fn open(run: &Path, scenario: Option<Scenario>) -> Result<Flown, FlyError> {
    let (log, dir) = if run.is_dir() {
        (run.join(LOG), run.to_path_buf())
    } else {
        let parent = run
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from("."));
        (run.to_path_buf(), parent)
    };
    if !log.is_file() {
        return Err(FlyError::Usage(format!(
            "{}: no such log (expected a run folder or an MCAP file)",
            log.display()
        )));
    }
    let meta = recorder::tools::metadata(&log)
        .ok()
        .and_then(|mut m| m.remove(recorder::tools::FLIGHT_METADATA))
        .unwrap_or_default();
    let logged = match meta.get(SCENARIO_TOML_KEY) {
        Some(text) => Some(Scenario::from_toml(
            text,
            &format!("{} (metadata {SCENARIO_TOML_KEY})", log.display()),
        )?),
        None if dir.join(SCENARIO).is_file() => Some(Scenario::load(&dir.join(SCENARIO))?),
        None => None,
    };
    let logged_name = logged
        .as_ref()
        .map(|s| s.name.clone())
        .or_else(|| meta.get("scenario").cloned());
    let mut notes = Vec::new();
    let scenario = match (scenario, logged) {
        (Some(s), _) => {
            if let Some(n) = logged_name.filter(|n| *n != s.name) {
                notes.push(format!(
                    "--scenario flies `{}`, but the log recorded a flight of `{n}`: judged against `{}` as asked",
                    s.name, s.name
                ));
            }
            s
        }
        (None, Some(s)) => s,
        (None, None) => {
            return Err(FlyError::Usage(format!(
                "{}: the run holds no scenario (its log records none and {} has no {SCENARIO}); give the one it flew with --scenario FILE",
                log.display(),
                dir.display()
            )))
        }
    };
    Ok(Flown {
        scenario,
        out: dir,
        log: Some(log),
        prefix: None,
        how: How::Recorded,
        notes,
    })
}

/// How to report.
#[derive(Debug, Clone, Default)]
pub struct ReportOptions {
    /// The report folder (default: the run folder's `report/`).
    pub dir: Option<PathBuf>,
    /// Fly no nominal twin for a disturbed flight's spectra (the report says they have no
    /// noise-free baseline).
    pub no_twin: bool,
}

/// The report of a flown flight: summary, criteria, plots, spectra (against the nominal
/// twin of a disturbed flight), real-time statistics. Notes for the user are appended to
/// `notes` (a recovered log).
pub fn report(
    f: &Flown,
    opts: &ReportOptions,
    notes: &mut Vec<String>,
) -> Result<Summary, FlyError> {
    let dir = opts.dir.clone().unwrap_or_else(|| f.out.join("report"));
    let scn = &f.scenario;
    let data = match &f.how {
        How::InProcess { data, .. } => Flight::from_data(scn, data, builtin_grid(scn), true),
        How::ProcessSet(r) => {
            let mut d = read_log(scn, f.log.as_deref(), true, notes)?;
            // The launcher's own faults (a dead recorder) may not be in the log.
            add_supervisor_faults(&mut d.faults, &r.faults);
            d
        }
        How::Recorded => read_log(scn, f.log.as_deref(), true, notes)?,
    };
    let (nominal, baseline_note) = if !scn.sensors.is_active() {
        (None, None)
    } else if opts.no_twin {
        (
            None,
            Some(
                "the spectra have no noise-free baseline: no nominal twin was flown (--no-twin)"
                    .to_string(),
            ),
        )
    } else {
        (Some(nominal_twin(f)?), None)
    };
    let mut sum = summarize_flight(scn, &data);
    let wall_s = f.wall_s();
    sum.wall_s = wall_s;
    sum.speedup = wall_s.map(|w| sum.simulated_s / w.max(1e-9));
    sum.realtime = std::fs::read_to_string(f.out.join("realtime.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    sum.links = ghv_flight::link::LinkReport::read_all(&f.out);
    sum.spectra_note = baseline_note;
    write_report(&dir, &data, nominal.as_ref(), sum).map_err(FlyError::Report)
}

/// The grid of the built-in controller's gain schedule, when it flies one (a log records
/// the grid it flew; this is for a flight without one).
fn builtin_grid(scn: &Scenario) -> Option<controller::schedule::Grid> {
    match scn.controller() {
        ControllerSlot::Builtin(spec) => FlightData {
            metadata: spec.metadata(),
            ..Default::default()
        }
        .schedule_grid(),
        ControllerSlot::Process(_) => None,
    }
}

fn add_supervisor_faults(into: &mut Vec<Fault>, faults: &[Fault]) {
    for f in faults
        .iter()
        .filter(|f| f.role == bus_schema::role::SUPERVISOR)
    {
        if !into.iter().any(|g| g.code == f.code && g.role == f.role) {
            into.push(*f);
        }
    }
}

/// The same flight without noise or disturbance, in lockstep: the spectra's baseline.
/// Flown in this process when every slot is built in, else as the process set (into the
/// run folder's `nominal/`).
fn nominal_twin(f: &Flown) -> Result<Flight, FlyError> {
    let mut twin = f.scenario.clone();
    twin.sensors = Default::default();
    twin.mode = Mode::Lockstep;
    if !twin.has_process_slot() {
        let mut s = setup(&twin)?;
        let d = FlightData::from_run(run_in_process(&mut s, twin.ticks()));
        return Ok(Flight::from_data(&twin, &d, builtin_grid(&twin), false));
    }
    let mut opts = FlyOptions::new(f.out.join("nominal"), "the nominal twin of the flight");
    opts.prefix = Some(format!(
        "{}n",
        f.prefix
            .clone()
            .unwrap_or_else(|| format!("ghv{}", std::process::id()))
    ));
    let t = fly(&twin, &opts)?;
    let r = t.launch().expect("flown as the process set");
    if let Some(e) = &r.start_error {
        return Err(FlyError::Report(format!(
            "the nominal twin (the flight without [sensors], for the spectra's baseline) did not start: {e}"
        )));
    }
    if let Some(c) = r.children.iter().find(|c| !c.status.success()) {
        return Err(FlyError::Report(format!(
            "the nominal twin (the flight without [sensors], for the spectra's baseline) failed: {}",
            c.describe()
        )));
    }
    read_log(&twin, t.log.as_deref(), false, &mut Vec::new())
}

/// A run's log as flight data: `run.mcap`, or when its recorder died before finalizing it,
/// what `ghv log recover` makes of it (`run.recovered.mcap`, noted).
fn read_log(
    scn: &Scenario,
    log: Option<&Path>,
    plot: bool,
    notes: &mut Vec<String>,
) -> Result<Flight, FlyError> {
    let log = log.ok_or_else(|| FlyError::Report("the flight has no log".into()))?;
    let readable = if recorder::tools::verify(log).is_ok() {
        log.to_path_buf()
    } else {
        let fixed = log.with_file_name("run.recovered.mcap");
        let r =
            recorder::tools::recover(log, &fixed).map_err(|e| FlyError::Report(e.to_string()))?;
        notes.push(format!(
            "log: {} was not finalized; recovered {} messages up to {:.3} s into {}{}",
            log.display(),
            r.messages,
            r.last_ns as f64 * 1e-9,
            fixed.display(),
            match r.problems.len() {
                0 => String::new(),
                n => format!(" ({n} problem(s): `ghv log recover` lists them)"),
            }
        ));
        fixed
    };
    // The plant writes every tick to history.csv: what a dead recorder did not log.
    let history = ["history.csv", "history.csv.partial"]
        .map(|n| log.with_file_name(n))
        .into_iter()
        .find(|p| p.is_file());
    Flight::from_mcap(scn, &readable, builtin_grid(scn), plot, history.as_deref())
        .map_err(FlyError::Report)
}

/// Simulated time of the newest plant state in the log (recovering a log its recorder did
/// not finalize into a scratch copy), s.
fn last_recorded_state_s(log: &Path) -> Option<f64> {
    let newest = |p: &Path| {
        let mut ns: Option<u64> = None;
        recorder::tools::for_each_payload(p, |s: bus_schema::PlantState| {
            ns = Some(ns.map_or(s.sim_time_ns, |n| n.max(s.sim_time_ns)));
        })
        .ok()
        .and(ns)
    };
    let ns = newest(log).or_else(|| {
        let scratch = log.with_file_name("run.flown.partial.mcap");
        let r = recorder::tools::recover(log, &scratch)
            .ok()
            .and_then(|_| newest(&scratch));
        let _ = std::fs::remove_file(&scratch);
        r
    })?;
    Some(ns as f64 * 1e-9)
}
