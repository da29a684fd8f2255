//! The flight log in the real Foxglove Studio (1.48, headless Chromium, driven by
//! `tests/foxglove/check.mjs`): the first minute of the disturbed climb
//! (`configs/scenarios/climb_m5_m7_disturbed.toml`) flown through the process set, opened
//! with the shipped layout; no entry in Foxglove's Problems list, no console error, the
//! winged cone drawn at the first frame before any seek, the surfaces' pixels different at
//! two moments whose elevon deflections differ, the timeline at the flight's real start
//! date, the plots drawn with no overlapping labels, the map track, screenshots in the
//! report. Independent readers (PyPI `mcap` + `jsonschema`, npm `@mcap/core` + `ajv`)
//! validate every `foxglove.*` message of the same log against `@foxglove/schemas`.
//!
//! The second test watches a real-time flight live: `ghv run --live` serving the Foxglove
//! WebSocket protocol, opened by the same Foxglove Studio with the same layout.
//!
//! Needs Debian's `chromium` and `npm ci --prefix tests/foxglove` (`.ci/run` installs both).
//! Without them the test fails under CI (`CI` set) and says it is skipped otherwise.

use bus_schema::PlantState;
use ghv_e2e::{ensure_schedule, hold_scenario, prefix, run_ghv, text, tmp, workspace, Flight};
use std::path::{Path, PathBuf};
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

/// The gain schedule, shared with the other tests that fly the climb (built once if missing).
fn schedule() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("climb_e2e_schedule.bin")
}

/// The finding of `check` named `name` (the first one), for assertions.
fn finding<'a>(j: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    j["findings"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["check"] == name)
        .unwrap_or_else(|| panic!("no finding {name}: {}", j["findings"]))
}

/// Two moments of the flight, at least 3 s apart inside [5, 55] s, whose left and right
/// elevon deflections both differ most (by the sum of the two differences), from the
/// recorded plant states; with those differences, deg.
fn surface_moments(log: &Path) -> (f64, f64, f64, f64) {
    let states: Vec<PlantState> = recorder::tools::read_payloads(log).unwrap();
    let at: Vec<(f64, [f64; 3])> = states
        .iter()
        .step_by(50)
        .map(|s| {
            let d = recorder::airframe::surface_deflections_deg(
                s.applied_aileron_deg,
                s.applied_elevator_deg,
                s.applied_rudder_deg,
            );
            (s.sim_time_ns as f64 * 1e-9, d)
        })
        .filter(|(t, _)| (5.0..=55.0).contains(t))
        .collect();
    let mut best = (0.0, 0.0, 0.0, 0.0);
    for (i, (t1, a)) in at.iter().enumerate() {
        for (t2, b) in &at[i + 1..] {
            let (dl, dr) = ((a[0] - b[0]).abs(), (a[1] - b[1]).abs());
            if t2 - t1 >= 3.0 && dl.min(dr) >= 2.0 && dl + dr > best.2 + best.3 {
                best = (*t1, *t2, dl, dr);
            }
        }
    }
    best
}

/// Runs both independent validators of every `foxglove.*` message of `log`.
fn validate_independently(root: &Path, log: &Path, scratch: &Path) {
    let schemas = scratch.join("foxglove_schemas");
    let js = Command::new("node")
        .arg(root.join("tests/foxglove/validate_foxglove.mjs"))
        .arg(log)
        .output()
        .unwrap();
    assert!(js.status.success(), "@mcap/core + ajv: {}", text(&js));
    let dump = Command::new("node")
        .arg(root.join("tests/foxglove/validate_foxglove.mjs"))
        .arg("--dump-schemas")
        .arg(&schemas)
        .output()
        .unwrap();
    assert!(dump.status.success(), "{}", text(&dump));
    let py = Command::new("python3")
        .arg(root.join("tests/foxglove/validate_foxglove.py"))
        .arg(log)
        .arg(&schemas)
        .output()
        .unwrap();
    assert!(py.status.success(), "PyPI mcap + jsonschema: {}", text(&py));
    for o in [&js, &py] {
        let v: serde_json::Value =
            serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
        assert_eq!(v["ok"], true, "{v}");
        // Every plant state has its transforms and its fix, and the model is there.
        assert!(v["counts"]["/tf"].as_u64().unwrap() >= 6000, "{v}");
        assert_eq!(v["counts"]["/tf"], v["counts"]["/location"], "{v}");
        assert_eq!(v["counts"]["/vehicle_model"], 1, "{v}");
        println!("{v}");
    }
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
fn a_climb_log_opens_in_foxglove_studio_with_the_winged_cone_at_the_first_frame_and_moving_surfaces(
) {
    let _serial = ghv_e2e::serial();
    let root = workspace();
    if !viewer_here(&root) {
        return;
    }
    ensure_schedule(&schedule());
    let d = tmp("foxglove");
    // The first minute of the disturbed climb: the profile starts at 10 s (a pitch-up), the
    // output disturbances keep the elevons and rudder moving.
    let scn = d.join("climb_disturbed_60s.toml");
    let shipped =
        std::fs::read_to_string(root.join("configs/scenarios/climb_m5_m7_disturbed.toml")).unwrap();
    assert!(shipped.contains("duration_s = 700.0"));
    std::fs::write(
        &scn,
        shipped.replace("duration_s = 700.0", "duration_s = 60.0"),
    )
    .unwrap();
    let out = d.join("out");
    let pfx = prefix("fox");
    let o = ghv_e2e::ghv_cmd()
        .args(["run", scn.to_str().unwrap(), "--prefix", &pfx, "--out"])
        .arg(&out)
        .env(controller::schedule::SCHEDULE_ENV, schedule())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let report = out.join("report");
    let log = out.join("run.mcap");
    validate_independently(&root, &log, &d);
    let (t1, t2, dl, dr) = surface_moments(&log);
    assert!(
        dl >= 2.0 && dr >= 2.0,
        "the flight's elevons never differ by 2 deg: {t1} {t2} {dl} {dr}"
    );
    println!("surfaces compared at {t1:.1} s and {t2:.1} s: left elevon {dl:.1} deg apart, right {dr:.1} deg");
    let epoch_ns = recorder::tools::convention(&log).unwrap().epoch_ns();
    let (ok, all, j) = check(
        &root,
        &[
            "--mcap",
            log.to_str().unwrap(),
            "--timeout-s",
            "300",
            "--surface-times-s",
            &format!("{t1},{t2}"),
            "--expect-start-s",
            &format!("{:.3}", epoch_ns as f64 * 1e-9),
        ],
        &report,
    );
    assert_clean(ok, &all, &j, &report);
    for f in [
        "first frame",
        "start date",
        "surfaces 3D!surfaces",
        "plot labels Plot!weight",
        "plot legend cut Plot!attitude",
    ] {
        assert_eq!(finding(&j, f)["ok"], true, "{f}: {}", finding(&j, f));
    }
    let changed = j["surfaces"]["panels"]["3D!surfaces"]["surface_changed"]
        .as_u64()
        .unwrap();
    assert!(changed >= 60, "{}", j["surfaces"]);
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
    // Live, the timeline starts when the viewer joined: a few seconds into a real-time flight
    // whose log time is its wall-clock start plus simulated time, so about now.
    let now_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let (ok, all, j) = check(
        &root,
        &[
            "--ws",
            &url,
            "--live-s",
            "15",
            "--timeout-s",
            "300",
            "--expect-start-s",
            &format!("{now_s:.3}"),
            "--expect-start-within-s",
            "120",
        ],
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
    for f in ["first frame", "start date"] {
        assert_eq!(finding(&j, f)["ok"], true, "{f}: {}", finding(&j, f));
    }
    // The flight went on under the viewer and its log was finalized when it was stopped.
    assert!(flight.contains("interrupted"), "{flight}");
    let o = run_ghv(&["log", "info", out.join("run.mcap").to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
}
