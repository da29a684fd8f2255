//! The flight log in the real Foxglove Studio (1.48, headless Chromium, driven by
//! `tests/foxglove/check.mjs`): a lockstep hold flown through the process set, opened with
//! the shipped layout; no entry in Foxglove's Problems list, no console error, the plots
//! drawn, the map track, the 3D vehicle and its trail visible, screenshots in the report.
//!
//! The second test watches a real-time flight live: `ghv run --live` serving the Foxglove
//! WebSocket protocol, opened by the same Foxglove Studio with the same layout.
//!
//! Needs Debian's `chromium` and `npm ci --prefix tests/foxglove` (`.ci/run` installs both).
//! Without them the test fails under CI (`CI` set) and says it is skipped otherwise.

use ghv_e2e::{hold_scenario, prefix, run_ghv, text, tmp, workspace, Flight};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What the real-viewer check needs, or why it cannot run here.
fn viewer_missing(root: &Path) -> Option<String> {
    let chromium = ["/usr/bin/chromium", "/usr/bin/chromium-browser"];
    if !chromium.iter().any(|p| Path::new(p).exists()) {
        return Some("no /usr/bin/chromium (apt-get install chromium)".into());
    }
    if Command::new("node").arg("--version").output().is_err() {
        return Some("no node on PATH".into());
    }
    let bundle = root.join("tests/foxglove/node_modules/@foxglove/studio-base/package.json");
    if !bundle.exists() {
        return Some("tests/foxglove/node_modules missing (npm ci --prefix tests/foxglove)".into());
    }
    None
}

/// True when the real-viewer check can run here; otherwise says why it is skipped (and
/// fails under CI, which must have it).
fn viewer_here(root: &Path) -> bool {
    let Some(why) = viewer_missing(root) else {
        return true;
    };
    assert!(
        std::env::var_os("CI").is_none(),
        "real-viewer test cannot run in CI: {why}"
    );
    println!("skipped: {why}");
    false
}

/// Runs `check.mjs ARGS --layout <shipped> --out REPORT` to its end (420 s at most);
/// returns its output and its JSON report.
fn check(root: &Path, args: &[&str], report: &Path) -> (bool, String, serde_json::Value) {
    let mut child = Command::new("node")
        .arg(root.join("tests/foxglove/check.mjs"))
        .args(args)
        .arg("--layout")
        .arg(root.join("configs/foxglove/ghv_flight.json"))
        .arg("--out")
        .arg(report)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The harness has its own watchdog; this one only keeps a wedged browser from hanging
    // the suite.
    let end = Instant::now() + Duration::from_secs(420);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > end {
            let _ = child.kill();
            panic!("check.mjs did not finish in 420 s");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let o = child.wait_with_output().unwrap();
    let all = text(&o);
    println!("{all}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("foxglove_check.json")).unwrap())
            .unwrap();
    (o.status.success(), all, j)
}

/// What both tests require of Foxglove's verdict: passed, no Problems entry, no console
/// error, the vehicle's topics offered, the screenshots written.
fn assert_clean(ok: bool, all: &str, j: &serde_json::Value, report: &Path) {
    let problems = &j["problems"];
    assert_eq!(j["passed"], true, "findings: {all}");
    assert!(ok, "{all}");
    assert_eq!(
        problems["list"].as_array().map(Vec::len),
        Some(0),
        "Problems: {problems}"
    );
    assert_eq!(j["console_errors"].as_array().map(Vec::len), Some(0));
    // The vehicle and the trail are offered to, and enabled in, the 3D panel.
    let topics = j["source"].to_string();
    for t in ["/vehicle_model", "/vehicle_trail", "/tf", "/location"] {
        assert!(topics.contains(t), "{t} not in the data source: {topics}");
    }
    for shot in ["foxglove_full.png", "foxglove_problems.png"] {
        let p = report.join(shot);
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 10_000)
                .unwrap_or(false),
            "{} missing or empty",
            p.display()
        );
    }
    let vehicle = std::fs::read_dir(report)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("foxglove_panel_3D") && !n.contains("without"))
        .count();
    assert!(
        vehicle >= 1,
        "no 3D panel screenshot in {}",
        report.display()
    );
}

#[test]
fn a_flight_log_opens_in_foxglove_studio_with_no_problem_and_the_vehicle_in_3d() {
    let _serial = ghv_e2e::serial();
    let root = workspace();
    if !viewer_here(&root) {
        return;
    }
    let d = tmp("foxglove");
    let scn = hold_scenario(&d, 60.0, "lockstep");
    let out = d.join("out");
    let pfx = prefix("fox");
    let o = run_ghv(&[
        "run",
        scn.to_str().unwrap(),
        "--prefix",
        &pfx,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report = out.join("report");
    let log = out.join("run.mcap");
    let (ok, all, j) = check(
        &root,
        &["--mcap", log.to_str().unwrap(), "--timeout-s", "300"],
        &report,
    );
    assert_clean(ok, &all, &j, &report);
}

#[test]
fn a_live_flight_shows_in_foxglove_studio_over_the_websocket() {
    let _serial = ghv_e2e::serial();
    let root = workspace();
    if !viewer_here(&root) {
        return;
    }
    let d = tmp("foxglove-live");
    // Long enough to outlast the browser's start and the checks; interrupted once they end.
    let scn = hold_scenario(&d, 600.0, "realtime");
    let out = d.join("out");
    let mut f = Flight::start(&scn, &prefix("foxlive"), &out, &["--live", "127.0.0.1:0"]);
    f.wait_line("live view: ws://", Duration::from_secs(60));
    let line = f
        .seen
        .iter()
        .find(|l| l.contains("live view: ws://"))
        .unwrap();
    let url = line[line.find("ws://").unwrap()..]
        .split_whitespace()
        .next()
        .unwrap()
        .to_string();
    let report = out.join("report_live");
    let (ok, all, j) = check(
        &root,
        &["--ws", &url, "--live-s", "15", "--timeout-s", "300"],
        &report,
    );
    ghv_e2e::signal(f.child.id(), ghv_sys::Sig::Interrupt);
    let (_, flight) = f.finish();
    assert_clean(ok, &all, &j, &report);
    assert!(
        j["live"]["advanced_s"].as_f64().unwrap() > 7.5,
        "live: {}",
        j["live"]
    );
    // The flight went on under the viewer and its log was finalized when it was stopped.
    assert!(flight.contains("interrupted"), "{flight}");
    let o = run_ghv(&["log", "info", out.join("run.mcap").to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
}
