//! `ghv run [SCENARIO.toml] [--mode lockstep|realtime] [--controller NAME] [--out DIR] [--in-process]`:
//! parses, flies ([`ghv_fly::fly`]), reports ([`ghv_fly::report`]) and prints.

use anyhow::{anyhow, bail, Result};
use ghv_flight::scenario::{Mode, Scenario, DEFAULT_SCENARIO_NAME};
use ghv_fly::{fly, report, Flown, FlyOptions, How, ReportOptions};
use ghv_report::Summary;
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
    /// A disturbed flight's report without its nominal twin (the spectra then have no
    /// noise-free baseline, which the report says).
    #[arg(long)]
    pub no_twin: bool,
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
    /// Fly this role on another host (`controller`, `backup`, `guidance`): a bridge listens
    /// on --zenoh-listen and the run waits (--ready-timeout-s) for `ghv join` there.
    #[arg(long, value_name = "ROLE")]
    pub remote: Option<String>,
    /// The zenoh endpoint the bridge listens on (tcp/ADDR:PORT or quic/ADDR:PORT; default
    /// this machine only). Off loopback it needs credentials (--zenoh-config).
    #[arg(long, value_name = "LOCATOR", requires = "remote")]
    pub zenoh_listen: Option<String>,
    /// zenoh configuration file with the link's credentials (`ghv zenoh keygen DIR` writes
    /// DIR/listen.json5).
    #[arg(long, value_name = "FILE", requires = "remote")]
    pub zenoh_config: Option<PathBuf>,
}

/// The `--remote` of the arguments, checked.
pub fn remote(a: &RunArgs) -> Result<Option<ghv_launcher::Remote>> {
    let Some(r) = &a.remote else {
        return Ok(None);
    };
    let role = bus_schema::process::Role::from_name(r)
        .filter(|x| x.may_be_remote())
        .ok_or_else(|| {
            anyhow!("--remote {r}: only the controller, the backup and the guidance fly on another host (the plant owns the clock, the recorder the log the report reads)")
        })?;
    if let Some(c) = &a.zenoh_config {
        if !c.is_file() {
            bail!("--zenoh-config {}: no such file", c.display());
        }
    }
    let r = ghv_launcher::Remote {
        role,
        listen: a
            .zenoh_listen
            .clone()
            .unwrap_or_else(|| "tcp/127.0.0.1:7447".to_string()),
        config: a.zenoh_config.clone(),
        bridge_exe: ghv_launcher::bridge_exe()?,
    };
    // The endpoint and its credentials are checked before anything starts: a listener
    // off this machine without credentials is refused in one line.
    let mut check = std::process::Command::new(&r.bridge_exe);
    check.args(["check", "--zenoh-listen", &r.listen]);
    if let Some(c) = &r.config {
        check.arg("--zenoh-config").arg(c);
    }
    let o = check
        .output()
        .map_err(|e| anyhow!("cannot start {}: {e}", r.bridge_exe.display()))?;
    if !o.status.success() {
        let e = String::from_utf8_lossy(&o.stderr);
        let line = e.lines().last().unwrap_or("").trim();
        bail!("{}", line.strip_prefix("ghv-bridge: ").unwrap_or(line));
    }
    Ok(Some(r))
}

/// Prints a report's verdict and where it is.
pub fn print_verdict(s: &Summary, dir: &Path) {
    let failed: Vec<&str> = s
        .checks
        .iter()
        .filter(|c| c.evaluated && !c.pass)
        .map(|c| c.name.as_str())
        .collect();
    if failed.is_empty() {
        outln!(
            "  pass criteria: PASS ({} checks)",
            s.checks.iter().filter(|c| c.evaluated).count()
        );
    } else {
        outln!("  pass criteria: FAIL ({})", failed.join(", "));
    }
    for c in s.checks.iter().filter(|c| !c.pass) {
        outln!("    {}: {}", c.name, c.detail);
    }
    if let Some(n) = &s.spectra_note {
        outln!("  spectra: {n}");
    }
    outln!(
        "  report: {} (summary.md, summary.json, {} plots)",
        dir.display(),
        s.plots.len()
    );
}

/// The scenario the arguments name, with their overrides applied and validated.
pub fn scenario(a: &RunArgs) -> Result<Scenario> {
    Ok(Scenario::resolve(
        a.scenario.as_deref(),
        a.mode,
        a.controller.as_deref(),
    )?)
}

/// Where a scenario came from, for the resolved copy's header.
pub fn source(path: Option<&Path>) -> String {
    path.map_or(DEFAULT_SCENARIO_NAME.to_string(), |p| {
        p.display().to_string()
    })
}

/// Runs `ghv run`.
pub fn run(a: &RunArgs) -> Result<()> {
    let scn = scenario(a)?;
    if !(a.ready_timeout_s.is_finite() && (0.1..=3600.0).contains(&a.ready_timeout_s)) {
        bail!(
            "--ready-timeout-s {}: must be in [0.1, 3600] s",
            a.ready_timeout_s
        );
    }
    let opts = FlyOptions {
        out: a.out.clone(),
        in_process: a.in_process,
        prefix: a.prefix.clone(),
        ready_timeout: Duration::from_secs_f64(a.ready_timeout_s),
        live: a.live.clone(),
        log_epoch_ns: a.log_epoch,
        source: source(a.scenario.as_deref()),
        remote: remote(a)?,
    };
    let f = fly(&scn, &opts)?;
    print_flight(&f);
    let mut sum = None;
    if !a.no_report && f.reportable() {
        sum = Some(report_and_print(&f, a.no_twin)?);
    }
    check_flight(&f)?;
    if let Some(s) = sum {
        if a.require_pass && !s.pass {
            bail!(
                "the run failed its pass criteria (see {})",
                a.out.join("report/summary.md").display()
            );
        }
    }
    Ok(())
}

/// Reports a flight and prints its verdict and notes.
pub fn report_and_print(f: &Flown, no_twin: bool) -> Result<Summary> {
    let opts = ReportOptions { dir: None, no_twin };
    let mut notes = Vec::new();
    let r = report(f, &opts, &mut notes);
    for n in &notes {
        outln!("  {n}");
    }
    let s = r?;
    print_verdict(&s, &f.out.join("report"));
    Ok(s)
}

/// Ends with the first thing that went wrong with the flight itself: a start that failed,
/// an interruption, a process that failed, a non-finite state.
pub fn check_flight(f: &Flown) -> Result<()> {
    match &f.how {
        How::InProcess { data, .. } => {
            if data
                .truth
                .iter()
                .any(|h| h.state_vector().iter().any(|v| !v.is_finite()))
            {
                bail!(
                    "the run produced non-finite states; see {}",
                    f.out.join("history.csv").display()
                );
            }
        }
        How::ProcessSet(r) => {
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
                return Err(anyhow!("{}", failed.join("; ")));
            }
        }
        How::Recorded => {}
    }
    Ok(())
}

/// Prints what a flight did: how far it flew, in how long, each process's end, the
/// faults, the loop statistics and where the outputs are.
pub fn print_flight(f: &Flown) {
    let scn = &f.scenario;
    match &f.how {
        How::InProcess { data, wall_s } => {
            let first = &data.truth[0];
            let last = data.truth.last().unwrap_or(first);
            outln!(
                "{}: {} ticks in-process, {:.1} s simulated in {:.3} s wall ({:.0}x real time)",
                scn.name,
                scn.ticks(),
                scn.duration_s,
                wall_s,
                scn.duration_s / wall_s.max(1e-9)
            );
            outln!(
                "  altitude {:.1} -> {:.1} ft, Mach {:.4} -> {:.4}, phi {:.2e} rad, beta {:.2e} rad at the end",
                first.alt_ft, last.alt_ft, first.mach, last.mach, last.phi_rad, last.beta_rad
            );
            outln!("  history: {}", f.out.join("history.csv").display());
        }
        How::ProcessSet(r) => print_launch(f, r),
        How::Recorded => {}
    }
}

fn print_launch(f: &Flown, r: &ghv_launcher::LaunchReport) {
    let scn = &f.scenario;
    let mode = scn.mode.name();
    if let Some(e) = &r.start_error {
        outln!(
            "{}: {mode}, {} processes, did not start: {e}",
            scn.name,
            r.children.len()
        );
    } else if r.interrupted {
        outln!(
            "{}: {mode}, {} processes, interrupted after {:.3} s wall",
            scn.name,
            r.children.len(),
            r.wall_s
        );
    } else {
        match f.flown_s() {
            Some(flown_s) => outln!(
                "{}: {} ticks, {mode}, {} processes: {:.1} s of {:.1} s simulated in {:.3} s wall ({:.1}x real time)",
                scn.name,
                scn.ticks(),
                r.children.len(),
                flown_s,
                scn.duration_s,
                r.wall_s,
                flown_s / r.wall_s.max(1e-9)
            ),
            None => outln!(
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
        outln!("  {}", c.describe());
    }
    for fault in &r.faults {
        outln!(
            "  fault from {}: {}",
            bus_schema::role::name(fault.role),
            fault.text()
        );
    }
    for (role, loops) in &r.realtime {
        for l in loops {
            outln!("  realtime {role}: {l}");
        }
    }
    let hist = f.out.join("history.csv");
    if hist.exists() {
        outln!("  history: {}", hist.display());
    }
    if let Some(log) = f.log.as_ref().filter(|l| l.exists()) {
        outln!(
            "  log: {} (open in Foxglove with configs/foxglove/ghv_flight.json; `ghv log info` lists it)",
            log.display()
        );
    }
    if !r.realtime.is_empty() {
        outln!(
            "  realtime stats: {}",
            f.out.join("realtime.json").display()
        );
    }
}
