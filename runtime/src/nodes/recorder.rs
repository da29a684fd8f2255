//! The recorder node (`ghv-node recorder`): every bus topic under `--prefix` to an MCAP
//! file that Foxglove opens, finalized on SIGINT/SIGTERM. The bus loop is
//! [`record_loop`](super::record_loop); the MCAP writing is the `recorder` crate's.

use super::record_loop;
use recorder::RecorderConfig;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

/// Records every bus topic to MCAP until SIGINT or SIGTERM.
#[derive(Debug, Clone, clap::Args)]
pub struct RecorderArgs {
    /// Scenario file (checked; its mode and `[cpu]` section place the process).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override the scenario's mode (lockstep | realtime).
    #[arg(long)]
    pub mode: Option<crate::scenario::Mode>,
    /// Override the scenario's controller (recorded in the log's metadata).
    #[arg(long)]
    pub controller: Option<String>,
    /// iceoryx2 service-name prefix of the run to record.
    #[arg(long, default_value = bus_schema::services::DEFAULT_PREFIX)]
    pub prefix: String,
    /// Output MCAP file.
    #[arg(long, default_value = "runs/latest/run.mcap")]
    pub out: PathBuf,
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

/// The recorder's `main`.
pub fn main(a: &RecorderArgs) -> ExitCode {
    crate::node::init_tracing();
    let fail = |m: String| {
        ghv_sys::eprint_line(&format!("error: {m}"));
        ExitCode::FAILURE
    };
    // The scenario (checked, for its CPU placement and the log's metadata; the embedded
    // one without --config).
    let scn = match crate::scenario::Scenario::resolve(
        a.config.as_deref(),
        a.mode,
        a.controller.as_deref(),
    ) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    crate::node::apply_affinity(bus_schema::role::RECORDER, &scn, &a.prefix);
    // The wall-clock start, to the millisecond the metadata prints, is the log's epoch
    // unless one was pinned.
    let wall_ns = ghv_sys::realtime_ns() / 1_000_000 * 1_000_000;
    let metadata = flight_metadata(&scn, a, wall_ns);
    if !(a.origin_lat_deg.abs() < 89.0 && a.origin_lon_deg.abs() <= 180.0) {
        return fail(format!(
            "--origin-lat-deg/--origin-lon-deg: ({}, {}) is not a usable origin",
            a.origin_lat_deg, a.origin_lon_deg
        ));
    }
    if let Some(d) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if let Err(e) = std::fs::create_dir_all(d) {
            return fail(format!("{}: {e}", d.display()));
        }
    }
    if let Err(e) = ghv_sys::install_stop_signals() {
        return fail(format!("installing signal handlers: {e}"));
    }
    let bus = match bus_transport::Bus::new(
        &bus_transport::node_name("ghv-recorder", &a.prefix),
        &a.prefix,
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
        Some(addr) => match recorder::live::LiveServer::bind(addr) {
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
        a.prefix,
        a.out.display()
    ));
    let t0 = std::time::Instant::now();
    match record_loop::record(&bus, &a.out, cfg, &metadata, live, ghv_sys::stop_flag()) {
        Ok(s) => {
            let total: u64 = s.counts.values().sum();
            let missed: u64 = s.missed.values().sum();
            let wall = t0.elapsed().as_secs_f64();
            let cpu = ghv_sys::cpu_seconds();
            let bytes = std::fs::metadata(&a.out).map(|m| m.len()).unwrap_or(0);
            ghv_sys::eprint_line(&format!(
                "recorder: cpu {cpu:.3} s over {wall:.3} s wall ({:.1} % of one core), {bytes} bytes",
                100.0 * cpu / wall.max(1e-9)
            ));
            ghv_sys::eprint_line(&format!(
                "recorder: {total} messages on {} channels to {}, {missed} samples missed",
                s.counts.len(),
                a.out.display()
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
/// flight that the messages do not say.
fn flight_metadata(
    scn: &crate::scenario::Scenario,
    a: &RecorderArgs,
    wall_ns: u64,
) -> BTreeMap<String, String> {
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
    put(
        "scenario_file",
        a.config
            .as_ref()
            .map_or(crate::scenario::DEFAULT_SCENARIO_NAME.to_string(), |p| {
                p.display().to_string()
            }),
    );
    put("mode", format!("{:?}", scn.mode).to_lowercase());
    put("prefix", a.prefix.clone());
    put("controller", scn.controller_name().to_string());
    put("controller_detail", scn.controller().describe());
    put("guidance", scn.guidance.kind.clone());
    if let crate::scenario::ControllerSlot::Builtin(spec) = scn.controller() {
        m.extend(spec.metadata());
    }
    m
}
