//! `ghv run [SCENARIO.toml] [--mode lockstep|realtime] [--controller NAME] [--out DIR] [--in-process]`.
//!
//! Without `--in-process` the launcher starts the plant, controller and guidance processes.

use anyhow::{anyhow, bail, Context, Result};
use controller::schedule::Grid;
use ghv_report::{summarize, write_report, FlightData, Summary};
use ghv_runtime::history::csv as history_csv;
use ghv_runtime::launcher::{launch, node_exe, LaunchOptions, LaunchReport};
use ghv_runtime::runner::{run_in_process, setup};
use ghv_runtime::scenario::{ControllerSlot, Mode, Scenario};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Arguments of `ghv run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file (default: the embedded configs/scenarios/climb_m5_m7.toml).
    pub scenario: Option<PathBuf>,
    /// Override the scenario's mode.
    #[arg(long)]
    pub mode: Option<Mode>,
    /// Override the scenario's controller.
    #[arg(long)]
    pub controller: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "runs/latest")]
    pub out: PathBuf,
    /// Step plant, controller and guidance in this process, without the bus.
    #[arg(long)]
    pub in_process: bool,
    /// iceoryx2 service prefix of the run (default: `ghv<pid>`, unique per run).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Seconds to wait for every process to connect before giving up.
    #[arg(long, default_value_t = 30.0)]
    pub ready_timeout_s: f64,
    /// Skip the report (summary and plots) after the flight.
    #[arg(long)]
    pub no_report: bool,
    /// Exit non-zero if the report's pass criteria fail.
    #[arg(long)]
    pub require_pass: bool,
    /// Serve the flight live over the Foxglove WebSocket protocol on ADDR while it flies
    /// (default 127.0.0.1:8765, this machine only; 0.0.0.0:PORT for other machines).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = recorder::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// Pin the log's epoch (log time = epoch + simulated time): seconds since 1970 (`0`) or
    /// an RFC 3339 date; default the wall-clock start of the flight.
    #[arg(long, value_name = "SECONDS|DATE", value_parser = recorder::logtime::parse_epoch, allow_hyphen_values = true)]
    pub log_epoch: Option<u64>,
}

/// The same flight without noise or disturbance, flown in-process: the spectra's baseline.
fn nominal_twin(scn: &Scenario) -> Result<Option<FlightData>> {
    if !scn.sensors.is_active() {
        return Ok(None);
    }
    let mut twin = scn.clone();
    twin.sensors = Default::default();
    twin.mode = Mode::Lockstep;
    let mut s = setup(&twin).map_err(|e| anyhow!(e))?;
    Ok(Some(FlightData::from_run(run_in_process(
        &mut s,
        twin.ticks(),
    ))))
}

/// The grid of the gain schedule the flight flew, if any (the report's envelope and
/// scheduling-path figure): as its log recorded it, else from the scenario's controller.
fn schedule_grid(scn: &Scenario, data: &FlightData) -> Result<Option<Grid>> {
    if let Some(g) = data.schedule_grid() {
        return Ok(Some(g));
    }
    match scn.controller() {
        ControllerSlot::Builtin(spec) => spec.schedule_grid().map_err(|e| anyhow!("{e}")),
        ControllerSlot::Process(_) => Ok(None),
    }
}

/// Writes the report of a flight to `dir` and prints the verdict; `wall_s` is the flight's
/// wall time when it was just flown.
pub fn report_to(
    dir: &Path,
    scn: &Scenario,
    data: &FlightData,
    wall_s: Option<f64>,
    realtime: Option<serde_json::Value>,
) -> Result<Summary> {
    let nominal = nominal_twin(scn)?;
    let grid = schedule_grid(scn, data)?;
    let mut sum = summarize(scn, data, grid.as_ref());
    sum.wall_s = wall_s;
    sum.speedup = wall_s.map(|w| sum.simulated_s / w.max(1e-9));
    sum.realtime = realtime;
    let sum =
        write_report(dir, data, nominal.as_ref(), grid.as_ref(), sum).map_err(|e| anyhow!(e))?;
    print_verdict(&sum, dir);
    Ok(sum)
}

fn print_verdict(s: &Summary, dir: &Path) {
    let failed: Vec<&str> = s
        .checks
        .iter()
        .filter(|c| c.evaluated && !c.pass)
        .map(|c| c.name.as_str())
        .collect();
    if failed.is_empty() {
        println!(
            "  pass criteria: PASS ({} checks)",
            s.checks.iter().filter(|c| c.evaluated).count()
        );
    } else {
        println!("  pass criteria: FAIL ({})", failed.join(", "));
    }
    for c in s.checks.iter().filter(|c| !c.pass) {
        println!("    {}: {}", c.name, c.detail);
    }
    println!(
        "  report: {} (summary.md, summary.json, {} plots)",
        dir.display(),
        s.plots.len()
    );
}

fn finish(a: &RunArgs, s: Option<&Summary>) -> Result<()> {
    if let Some(s) = s {
        if a.require_pass && !s.pass {
            bail!(
                "the run failed its pass criteria (see {})",
                a.out.join("report/summary.md").display()
            );
        }
    }
    Ok(())
}

/// Loads the scenario named by the arguments, with overrides applied and validated.
pub fn scenario(a: &RunArgs) -> Result<Scenario> {
    Scenario::resolve(a.scenario.as_deref(), a.mode, a.controller.as_deref())
        .map_err(|e| anyhow!(e))
}

/// Runs `ghv run`.
pub fn run(a: &RunArgs) -> Result<()> {
    let scn = scenario(a)?;
    if !a.in_process {
        return run_processes(a, scn);
    }
    if scn.mode == Mode::Realtime {
        bail!("--in-process runs lockstep only (it has no wall-clock deadlines)");
    }
    if a.live.is_some() {
        bail!("--live serves the bus through the recorder process: it needs the process set, not --in-process");
    }
    if a.log_epoch.is_some() {
        bail!("--log-epoch stamps the recorder's log: --in-process writes no log");
    }
    let mut s = setup(&scn).map_err(|e| anyhow!(e))?;
    let t0 = std::time::Instant::now();
    let out = run_in_process(&mut s, scn.ticks());
    let wall = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(&a.out).with_context(|| format!("{}", a.out.display()))?;
    let hist = a.out.join("history.csv");
    std::fs::write(&hist, history_csv(&out.history))
        .with_context(|| format!("{}", hist.display()))?;
    let first = &out.history[0];
    let last = out.history.last().unwrap_or(first);
    let finite = out
        .history
        .iter()
        .all(|h| h.state_vector().iter().all(|v| v.is_finite()));
    println!(
        "{}: {} ticks in-process, {:.1} s simulated in {:.3} s wall ({:.0}x real time)",
        scn.name,
        scn.ticks(),
        scn.duration_s,
        wall,
        scn.duration_s / wall.max(1e-9)
    );
    println!(
        "  altitude {:.1} -> {:.1} ft, Mach {:.4} -> {:.4}, phi {:.2e} rad, beta {:.2e} rad at the end",
        first.alt_ft, last.alt_ft, first.mach, last.mach, last.phi_rad, last.beta_rad
    );
    println!("  history: {}", hist.display());
    if !finite {
        bail!("the run produced non-finite states; see {}", hist.display());
    }
    if a.no_report {
        return Ok(());
    }
    let data = FlightData::from_run(out);
    let sum = report_to(&a.out.join("report"), &scn, &data, Some(wall), None)?;
    finish(a, Some(&sum))
}

/// Simulated time of the newest plant state in the log (recovering a log its recorder did
/// not finalize into a scratch copy), s.
fn last_recorded_state_s(log: &Path) -> Option<f64> {
    let read = |p: &Path| recorder::tools::read_payloads::<bus_schema::PlantState>(p).ok();
    let states = read(log).or_else(|| {
        let scratch = log.with_file_name("run.flown.partial.mcap");
        let r = recorder::tools::recover(log, &scratch)
            .ok()
            .and_then(|_| read(&scratch));
        let _ = std::fs::remove_file(&scratch);
        r
    })?;
    states
        .iter()
        .map(|s| s.sim_time_ns)
        .max()
        .map(|ns| ns as f64 * 1e-9)
}

/// The log to report from: `run.mcap`, or when its recorder died before finalizing it,
/// what `ghv log recover` makes of it (`run.recovered.mcap`).
fn readable_log(log: &Path) -> Result<PathBuf> {
    if recorder::tools::info(log).is_ok() {
        return Ok(log.to_path_buf());
    }
    let fixed = log.with_file_name("run.recovered.mcap");
    let r = recorder::tools::recover(log, &fixed).map_err(|e| anyhow!(e))?;
    println!(
        "  log: {} was not finalized; recovered {} messages up to {:.3} s into {}{}",
        log.display(),
        r.messages,
        r.last_ns as f64 * 1e-9,
        fixed.display(),
        match r.problems.len() {
            0 => String::new(),
            n => format!(" ({n} problem(s): `ghv log recover` lists them)"),
        }
    );
    Ok(fixed)
}

/// Runs the process set through the launcher and reports how it went.
fn run_processes(a: &RunArgs, scn: Scenario) -> Result<()> {
    if !(a.ready_timeout_s.is_finite() && (0.1..=3600.0).contains(&a.ready_timeout_s)) {
        bail!(
            "--ready-timeout-s {}: must be in [0.1, 3600] s",
            a.ready_timeout_s
        );
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("{}", a.out.display()))?;
    // Stale per-role outputs of an earlier run must not be mistaken for this run's.
    for f in [
        "history.csv",
        "realtime.json",
        "realtime_plant.json",
        "realtime_controller.json",
        "realtime_guidance.json",
        "run.mcap",
    ] {
        let _ = std::fs::remove_file(a.out.join(f));
    }
    // Once here, with a progress bar (e.g. building a missing schedule), so the controller
    // processes only load and the start barrier is not spent synthesizing.
    let plant = plant::build_plant(plant::AeroKind::Ghv, None).map_err(|e| anyhow!("{e}"))?;
    for slot in std::iter::once(scn.controller()).chain(scn.backup()) {
        if let ControllerSlot::Builtin(spec) = slot {
            spec.prepare(&plant).map_err(|e| anyhow!("{e}"))?;
        }
    }
    let prefix = a
        .prefix
        .clone()
        .unwrap_or_else(|| format!("ghv{}", std::process::id()));
    let opts = LaunchOptions {
        scenario_file: a.scenario.clone(),
        scenario: scn.clone(),
        prefix,
        out: a.out.clone(),
        node_exe: node_exe()?,
        controller_override: a.controller.clone(),
        ready_timeout: Duration::from_secs_f64(a.ready_timeout_s),
        live: a.live.clone(),
        log_epoch_ns: a.log_epoch,
    };
    let r = launch(&opts)?;
    print_launch(&scn, &r, &a.out);
    let log = a.out.join("run.mcap");
    let mut sum = None;
    if !a.no_report && log.exists() && r.start_error.is_none() && !r.interrupted {
        sum = Some(report_launch(&a.out, &scn, &r)?);
    }
    if let Some(e) = &r.start_error {
        bail!("the process set did not start: {e}");
    }
    if r.interrupted {
        bail!("interrupted");
    }
    let failed: Vec<String> = r
        .children
        .iter()
        .filter(|c| !c.status.success())
        .map(|c| c.describe())
        .collect();
    if !failed.is_empty() {
        bail!("{}", failed.join("; "));
    }
    finish(a, sum.as_ref())
}

/// Prints what the process set did: how far it flew, each process's end, the faults, the
/// loop statistics and where the outputs are.
fn print_launch(scn: &Scenario, r: &LaunchReport, out: &Path) {
    let mode = match scn.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    if let Some(e) = &r.start_error {
        println!(
            "{}: {mode}, {} processes, did not start: {e}",
            scn.name,
            r.children.len()
        );
    } else if r.interrupted {
        println!(
            "{}: {mode}, {} processes, interrupted after {:.3} s wall",
            scn.name,
            r.children.len(),
            r.wall_s
        );
    } else {
        // What was flown, not what was asked for: a plant that died sent no STOPPING
        // heartbeat, so its last recorded state says how far it got.
        let flown_s = if r.flown_s > 0.0 {
            Some(r.flown_s)
        } else {
            last_recorded_state_s(&out.join("run.mcap"))
        };
        match flown_s {
            Some(flown_s) => println!(
                "{}: {} ticks, {mode}, {} processes: {:.1} s of {:.1} s simulated in {:.3} s wall ({:.1}x real time)",
                scn.name,
                scn.ticks(),
                r.children.len(),
                flown_s,
                scn.duration_s,
                r.wall_s,
                flown_s / r.wall_s.max(1e-9)
            ),
            None => println!(
                "{}: {} ticks, {mode}, {} processes: simulated time flown unknown (no plant end and no readable log) of {:.1} s, {:.3} s wall",
                scn.name,
                scn.ticks(),
                r.children.len(),
                scn.duration_s,
                r.wall_s
            ),
        }
    }
    for c in &r.children {
        println!("  {}", c.describe());
    }
    for f in &r.faults {
        println!(
            "  fault from {}: {}",
            bus_schema::role::name(f.role),
            f.text()
        );
    }
    for (role, loops) in &r.realtime {
        for l in loops {
            println!("  realtime {role}: {l}");
        }
    }
    let hist = out.join("history.csv");
    if hist.exists() {
        println!("  history: {}", hist.display());
    }
    let log = out.join("run.mcap");
    if log.exists() {
        println!(
            "  log: {} (open in Foxglove with configs/foxglove/ghv_flight.json; `ghv log info` lists it)",
            log.display()
        );
    }
    if !r.realtime.is_empty() {
        println!("  realtime stats: {}", out.join("realtime.json").display());
    }
}

/// The report of a process-set flight, from its log plus the launcher's own faults.
fn report_launch(out: &Path, scn: &Scenario, r: &LaunchReport) -> Result<Summary> {
    let log = readable_log(&out.join("run.mcap"))?;
    let mut data = FlightData::from_mcap(&log).map_err(|e| anyhow!(e))?;
    // The launcher's own faults (a dead recorder) may not be in the log.
    for f in r
        .faults
        .iter()
        .filter(|f| f.role == bus_schema::role::SUPERVISOR)
    {
        if !data
            .faults
            .iter()
            .any(|g| g.code == f.code && g.role == f.role)
        {
            data.faults.push(*f);
        }
    }
    let rt = std::fs::read_to_string(out.join("realtime.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    report_to(&out.join("report"), scn, &data, Some(r.wall_s), rt)
}
