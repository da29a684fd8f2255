//! The recorder node (`ghv-node recorder`): every bus topic under `--prefix` to an MCAP
//! file that Foxglove opens, finalized on SIGINT/SIGTERM. The bus loop is
//! [`record_loop`](crate::record_loop); the MCAP writing is the `recorder` crate's.

use crate::record_loop;
use bus_schema::process::Role;
use ghv_flight::scenario::Scenario;
use recorder::RecorderConfig;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

/// Records every bus topic to MCAP until SIGINT or SIGTERM. Started by the launcher, it
/// reads the process contract (`GHV_PREFIX`, `GHV_OUT`, `GHV_SCENARIO`); started by hand
/// (no `GHV_ROLE`), `--prefix`, `--out` and `--config` say what to record.
#[derive(Debug, Clone, clap::Args)]
pub struct RecorderArgs {
    /// By hand only: a scenario file, for the log's metadata and the CPU placement.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// By hand only: the iceoryx2 service-name prefix of the run to record (default `ghv`).
    #[arg(long)]
    pub prefix: Option<String>,
    /// By hand only: the output MCAP file (default `runs/latest/run.mcap`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Latitude of the north/east origin for the Map panel, deg.
    #[arg(long, default_value_t = RecorderConfig::default().origin_deg.0, allow_negative_numbers = true)]
    pub origin_lat_deg: f64,
    /// Longitude of the north/east origin for the Map panel, deg.
    #[arg(long, default_value_t = RecorderConfig::default().origin_deg.1, allow_negative_numbers = true)]
    pub origin_lon_deg: f64,
    /// Also serve every channel live over the Foxglove WebSocket protocol on ADDR
    /// (default 127.0.0.1:8765; give 0.0.0.0:PORT to let other machines watch).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = recorder::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// Log time of simulated time 0: seconds since 1970 (`0`) or an RFC 3339 date; default
    /// the wall-clock start of the flight. Pinned, two lockstep flights' logs have the same
    /// log times and the same `foxglove.*` messages.
    #[arg(long, value_name = "SECONDS|DATE", value_parser = recorder::logtime::parse_epoch, allow_hyphen_values = true)]
    pub log_epoch: Option<u64>,
}

/// What the recorder records: the prefix, the file and the scenario (with its file name
/// and resolved text for the metadata).
struct Target {
    prefix: String,
    out: PathBuf,
    scn: Scenario,
    scenario_file: String,
}

/// The recorder's target: the launcher's contract, or the flags of a recorder started by
/// hand (never both).
fn target(a: &RecorderArgs) -> Result<Target, String> {
    if std::env::var_os("GHV_ROLE").is_none() {
        let scn = Scenario::resolve(a.config.as_deref(), None, None).map_err(|e| e.to_string())?;
        return Ok(Target {
            prefix: a
                .prefix
                .clone()
                .unwrap_or_else(|| bus_schema::services::DEFAULT_PREFIX.to_string()),
            out: a
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs/latest/run.mcap")),
            scn,
            scenario_file: a.config.as_ref().map_or(
                ghv_flight::scenario::DEFAULT_SCENARIO_NAME.to_string(),
                |p| p.display().to_string(),
            ),
        });
    }
    for (flag, given) in [
        ("--config", a.config.is_some()),
        ("--prefix", a.prefix.is_some()),
        ("--out", a.out.is_some()),
    ] {
        if given {
            return Err(format!(
                "{flag}: this recorder was started by the launcher, whose contract (GHV_*) says what to record"
            ));
        }
    }
    let args = crate::node::NodeArgs::from_env(&[Role::Recorder], false, false, 30.0)
        .map_err(|e| e.to_string())?;
    let scn = args.scenario().map_err(|e| e.to_string())?;
    Ok(Target {
        prefix: args.env.prefix.clone(),
        out: args.env.out.join("run.mcap"),
        scenario_file: args.env.scenario.display().to_string(),
        scn,
    })
}

/// The recorder's `main`.
pub fn main(a: &RecorderArgs) -> ExitCode {
    crate::node::init_tracing();
    let fail = |m: String| {
        ghv_sys::eprint_line(&format!("error: {m}"));
        ExitCode::FAILURE
    };
    let t = match target(a) {
        Ok(t) => t,
        Err(e) => return fail(e),
    };
    let scn = &t.scn;
    crate::node::apply_affinity(bus_schema::role::RECORDER, scn, &t.prefix);
    // The wall-clock start, to the millisecond the metadata prints, is the log's epoch
    // unless one was pinned.
    let wall_ns = ghv_sys::realtime_ns() / 1_000_000 * 1_000_000;
    let metadata = flight_metadata(scn, &t, wall_ns);
    if !(a.origin_lat_deg.abs() < 89.0 && a.origin_lon_deg.abs() <= 180.0) {
        return fail(format!(
            "--origin-lat-deg/--origin-lon-deg: ({}, {}) is not a usable origin",
            a.origin_lat_deg, a.origin_lon_deg
        ));
    }
    if let Some(d) = t.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if let Err(e) = std::fs::create_dir_all(d) {
            return fail(format!("{}: {e}", d.display()));
        }
    }
    if let Err(e) = ghv_sys::install_stop_signals() {
        return fail(format!("installing signal handlers: {e}"));
    }
    let bus = match bus_transport::Bus::new(
        &bus_transport::node_name("ghv-recorder", &t.prefix),
        &t.prefix,
    ) {
        Ok(b) => b,
        Err(e) => return fail(e.to_string()),
    };
    let cfg = RecorderConfig {
        origin_deg: (a.origin_lat_deg, a.origin_lon_deg),
        log_epoch_ns: a.log_epoch.unwrap_or(wall_ns),
        ..Default::default()
    };
    let live = match &a.live {
        None => None,
        Some(addr) => match recorder::live::LiveServer::bind(addr, cfg.log_epoch_ns) {
            Ok(l) => {
                ghv_sys::eprint_line(&format!(
                    "recorder live view: ws://{} (Foxglove: Open connection, Foxglove WebSocket)",
                    l.local_addr()
                ));
                Some(l)
            }
            Err(e) => return fail(format!("--live: {e}")),
        },
    };
    // Readiness line: tests and the launcher wait for it before publishing.
    ghv_sys::eprint_line(&format!(
        "recorder ready: prefix {}, writing {}",
        t.prefix,
        t.out.display()
    ));
    let t0 = std::time::Instant::now();
    match record_loop::record(&bus, &t.out, cfg, &metadata, live, ghv_sys::stop_flag()) {
        Ok(s) => {
            let total: u64 = s.counts.values().sum();
            let missed: u64 = s.missed.values().sum();
            let wall = t0.elapsed().as_secs_f64();
            let cpu = ghv_sys::cpu_seconds();
            let bytes = std::fs::metadata(&t.out).map(|m| m.len()).unwrap_or(0);
            ghv_sys::eprint_line(&format!(
                "recorder: cpu {cpu:.3} s over {wall:.3} s wall ({:.1} % of one core), {bytes} bytes",
                100.0 * cpu / wall.max(1e-9)
            ));
            ghv_sys::eprint_line(&format!(
                "recorder: {total} messages on {} channels to {}, {missed} samples missed",
                s.counts.len(),
                t.out.display()
            ));
            for (t, n) in &s.counts {
                ghv_sys::eprint_line(&format!("  {t}: {n}"));
            }
            if a.live.is_some() {
                ghv_sys::eprint_line(&format!(
                    "recorder live view: {} messages dropped from its queue, {} frames dropped by viewers that did not keep up (never from the log)",
                    s.live_dropped.0, s.live_dropped.1
                ));
            }
            if missed > 0 {
                return fail(format!(
                    "{missed} samples were lost to full queues: {:?}",
                    s.missed
                ));
            }
            ExitCode::SUCCESS
        }
        Err(e) => fail(e.to_string()),
    }
}

/// The log's `ghv.flight` metadata: what a viewer or `ghv report` needs to know about the
/// flight that the messages do not say, the resolved scenario's text included.
fn flight_metadata(scn: &Scenario, t: &Target, wall_ns: u64) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        m.insert(k.to_string(), v);
    };
    let wall = std::time::UNIX_EPOCH + std::time::Duration::from_nanos(wall_ns);
    put(
        "wall_clock_start",
        humantime::format_rfc3339_millis(wall).to_string(),
    );
    put("program", format!("ghv {}", env!("CARGO_PKG_VERSION")));
    put("schema_version", bus_schema::SCHEMA_VERSION.to_string());
    put("scenario", scn.name.clone());
    put("scenario_file", t.scenario_file.clone());
    put(ghv_flight::scenario::SCENARIO_TOML_KEY, scn.resolved_toml());
    put("mode", scn.mode.name().to_string());
    put("prefix", t.prefix.clone());
    put("controller", scn.controller_name().to_string());
    put("controller_detail", scn.controller().describe());
    put("guidance", scn.guidance().kind().to_string());
    if let Some(b) = scn.backup() {
        put("backup_controller", b.describe());
    }
    if let ghv_flight::scenario::ControllerSlot::Builtin(spec) = scn.controller() {
        m.extend(spec.metadata());
    }
    m
}
