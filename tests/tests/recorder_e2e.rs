//! The recorder process against real bus traffic: every sample of a 700 s flight lands in
//! a file an independent reader (PyPI `mcap`) decodes; a SIGKILLed recorder's file is
//! recovered with at most one second lost; the log tools refuse bad files cleanly; log time
//! is the wall-clock start plus simulated time, pinned with `--log-epoch` the tick-driven
//! channels repeat byte for byte, and a log written before that convention (the fixture
//! `tests/fixtures/pre_issue28_hold_1s.mcap`) still opens in every log tool.

use bus_schema::{
    ControllerStatus, Fault, Heartbeat, InnerLoopRef, Measurement, PlantState, SurfaceCommand,
};
use bus_transport::Bus;
use ghv_e2e::{ghv_cmd, ghv_node, signal, Sig};
use ghv_flight::runner::setup;
use ghv_flight::scenario::{Scenario, HOLD_SCENARIO};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    ghv_e2e::scratch("recorder", name)
}

/// Kills the recorder if a test panics before stopping it.
struct Recorder(Child);

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start_recorder(prefix: &str, out: &Path) -> Recorder {
    let mut child = Command::new(ghv_node())
        .args([
            "recorder",
            "--prefix",
            prefix,
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .expect("start ghv-node recorder");
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let mut seen = Vec::new();
    loop {
        let line = lines
            .next()
            .unwrap_or_else(|| panic!("recorder exited before it was ready: {seen:?}"))
            .unwrap();
        if line.contains("recorder ready") {
            break;
        }
        seen.push(line);
    }
    // Keep draining its stderr so it never blocks on a full pipe.
    std::thread::spawn(move || {
        for l in lines.map_while(Result::ok) {
            eprintln!("[recorder] {l}");
        }
    });
    Recorder(child)
}

/// Publishes `secs` of a real flight (in-process plant + LQR) tick by tick; returns counts.
fn publish_flight(prefix: &str, secs: f64) -> Vec<(&'static str, u64)> {
    let bus = Bus::new("test-publisher", prefix).unwrap();
    let p_state = bus.publisher::<PlantState>().unwrap();
    let p_meas = bus.publisher::<Measurement>().unwrap();
    let p_ref = bus.publisher::<InnerLoopRef>().unwrap();
    let p_cmd = bus.publisher::<SurfaceCommand>().unwrap();
    let p_stat = bus.publisher::<ControllerStatus>().unwrap();
    let p_hb = bus.publisher::<Heartbeat>().unwrap();
    let p_fault = bus.publisher::<Fault>().unwrap();
    let scn = Scenario::from_toml(HOLD_SCENARIO, "hold_m6.toml").unwrap();
    let mut s = setup(&scn).unwrap();
    let ticks = (secs * 100.0) as u64;
    p_hb.publish(&Heartbeat {
        state: bus_schema::hb_state::RUNNING,
        role: bus_schema::role::PLANT,
        pid: 1,
        ..Default::default()
    })
    .unwrap();
    // Lockstep publishers respect the recorder's progress, as the plant process does.
    let mut gate = bus_transport::RecorderGate::new(&bus).unwrap();
    for _ in 0..ticks {
        assert!(
            gate.wait_room(s.plant.seq(), Duration::from_secs(10))
                .unwrap(),
            "recorder stopped acknowledging"
        );
        let truth = s.plant.truth();
        let meas = Measurement::from_truth(&truth);
        let (_, r) = s.guidance.step(&meas, 0.01);
        let c = s.controller.step(&meas, &r, 0.01);
        p_state.publish(&truth).unwrap();
        p_meas.publish(&meas).unwrap();
        p_ref.publish(&r).unwrap();
        p_cmd.publish(&c).unwrap();
        p_stat.publish(&s.controller.status()).unwrap();
        s.plant.advance(&c);
    }
    let mut f = Fault {
        severity: bus_schema::severity::WARNING,
        role: bus_schema::role::PLANT,
        sim_time_ns: s.plant.sim_time_ns(),
        ..Default::default()
    };
    f.set_text("end of test flight");
    p_fault.publish(&f).unwrap();
    vec![
        ("/plant_state", ticks),
        ("/measurement", ticks),
        ("/inner_ref", ticks),
        ("/surface_cmd", ticks),
        ("/controller_status", ticks),
        // Heartbeats are not counted: the recorder's own beats (10 Hz, recorded too)
        // depend on how long the run took; the test checks ours arrived.
        ("/fault", 1),
        ("/tf", ticks),
        ("/location", ticks),
        ("/vehicle_model", 1),
        // A trail point each simulated second (the first at 0 s), a message every second one.
        ("/vehicle_trail", ((ticks - 1) / 100 + 2) / 2),
    ]
}

fn wait_until_file_settles(p: &Path) {
    let mut last = 0;
    let mut stable_since = Instant::now();
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline {
        let n = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        if n != last {
            last = n;
            stable_since = Instant::now();
        } else if stable_since.elapsed() > Duration::from_millis(700) {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn python_check(log: &Path, expected: &[(&str, u64)]) -> String {
    // Beside the log: tests run in parallel, and a shared file let one test check
    // another's expectations.
    let exp = log.with_extension("expected.json");
    let map: serde_json::Map<String, serde_json::Value> = expected
        .iter()
        .map(|(k, v)| (k.to_string(), (*v).into()))
        .collect();
    std::fs::write(&exp, serde_json::Value::Object(map).to_string()).unwrap();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../recorder/tests/check_mcap.py"
    );
    let out = Command::new("python3")
        .args([script, log.to_str().unwrap(), exp.to_str().unwrap()])
        .output()
        .expect("python3");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "independent reader rejected the log: {stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn a_700_s_flight_is_recorded_completely_and_decodes_independently() {
    let prefix = format!("ghvrecA{}", std::process::id());
    let log = tmp("flight.mcap");
    let mut rec = start_recorder(&prefix, &log);
    let expected = publish_flight(&prefix, 700.0);
    wait_until_file_settles(&log);
    signal(rec.0.id(), Sig::Terminate);
    let status = rec.0.wait().unwrap();
    assert!(
        status.success(),
        "recorder reported lost samples or failed: {status:?}"
    );
    let report = python_check(&log, &expected);
    assert!(report.contains("\"ok\": true"), "{report}");
    // Our own tools agree.
    let info = recorder::tools::info(&log).unwrap();
    assert!(info.has_summary);
    assert!(
        (info.duration_s - 699.99).abs() < 0.02,
        "duration {}",
        info.duration_s
    );
    let ps = info
        .channels
        .iter()
        .find(|c| c.topic == "/plant_state")
        .unwrap();
    assert_eq!((ps.count, ps.gaps), (70_000, 0));
    let hb = info.channels.iter().find(|c| c.topic == "/heartbeat");
    assert!(hb.is_some_and(|c| c.count >= 2), "heartbeats: {hb:?}");
    let csv = recorder::tools::export_csv(&log, &tmp("csv")).unwrap();
    assert!(csv
        .iter()
        .any(|(f, n)| f.ends_with("plant_state.csv") && *n == 70_000));
}

#[test]
fn a_killed_recorder_loses_at_most_one_second() {
    let prefix = format!("ghvrecB{}", std::process::id());
    let log = tmp("killed.mcap");
    let mut rec = start_recorder(&prefix, &log);
    publish_flight(&prefix, 20.0);
    wait_until_file_settles(&log);
    signal(rec.0.id(), Sig::Kill);
    rec.0.wait().unwrap();
    // The file has no summary: info refuses it with a hint, recover rewrites it.
    let e = recorder::tools::info(&log).unwrap_err().to_string();
    assert!(
        e.contains("ghv log recover") && e.lines().count() == 1,
        "{e}"
    );
    let fixed = tmp("recovered.mcap");
    let out = ghv_cmd()
        .args([
            "log",
            "recover",
            log.to_str().unwrap(),
            fixed.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let info = recorder::tools::info(&fixed).unwrap();
    let ps = info
        .channels
        .iter()
        .find(|c| c.topic == "/plant_state")
        .unwrap();
    let last_s = ps.last_ns as f64 * 1e-9;
    assert!(last_s >= 19.99 - 1.0, "only {last_s} s of 19.99 s survived");
    assert_eq!(
        ps.count,
        (ps.last_ns / 10_000_000) + 1,
        "no sample missing before the cut"
    );
}

#[test]
fn log_tools_refuse_malformed_input_with_one_line() {
    let garbage = tmp("garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    let missing = tmp("does-not-exist.mcap");
    for args in [
        vec!["log", "info", garbage.to_str().unwrap()],
        vec!["log", "info", missing.to_str().unwrap()],
        vec![
            "log",
            "export",
            garbage.to_str().unwrap(),
            "--csv",
            tmp("x").to_str().unwrap(),
        ],
        vec![
            "log",
            "recover",
            garbage.to_str().unwrap(),
            tmp("y.mcap").to_str().unwrap(),
        ],
    ] {
        let out = ghv_cmd().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(
            err.trim().lines().count() == 1 && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn ghv_run_records_every_sample_of_a_700_s_lockstep_flight() {
    let out = tmp("run700");
    let scn = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/scenarios/bench_700s.toml"
    );
    let prefix = format!("ghvrecC{}", std::process::id());
    let o = ghv_cmd()
        .args([
            "run",
            scn,
            "--prefix",
            &prefix,
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let all = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{all}");
    assert!(all.contains("0 samples missed"), "{all}");
    // What the processes published: the plant 70,000 answered ticks plus the final state,
    // the others one sample per tick, guidance commands every tenth tick.
    let expected = [
        ("/plant_state", 70_001),
        ("/measurement", 70_000),
        ("/inner_ref", 70_000),
        ("/surface_cmd", 70_000),
        ("/controller_status", 70_000),
        ("/guidance_cmd", 7_000),
        ("/tf", 70_001),
        ("/location", 70_001),
        ("/vehicle_model", 1),
        // The trail: a point each simulated second, a message every second point.
        ("/vehicle_trail", 351),
    ];
    let report = python_check(&out.join("run.mcap"), &expected);
    assert!(report.contains("\"ok\": true"), "{report}");
    // The processes' output lines reach the Log panel.
    let csv = recorder::tools::export_csv(&out.join("run.mcap"), &out.join("csv")).unwrap();
    let log = csv
        .iter()
        .find(|(f, _)| f.ends_with("log.csv"))
        .expect("a /log channel");
    let text = std::fs::read_to_string(&log.0).unwrap();
    assert!(
        text.contains("controller") && text.contains("ready"),
        "{text}"
    );
    // Each process stops at the end of the flight, not at its start.
    let stopping: Vec<u64> = text
        .lines()
        .filter(|l| l.contains(" stopping"))
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    // The plant, controller and guidance each say so (the recorder stops after them).
    assert!(stopping.len() >= 3, "{text}");
    for t_ns in stopping {
        assert!(
            t_ns >= 699_000_000_000,
            "a STOPPING line at {t_ns} ns: {text}"
        );
    }
}

#[test]
fn replay_republishes_the_recorded_measurements_on_the_recorded_clock() {
    let out = tmp("replay_src");
    let scn = tmp("short.toml");
    std::fs::write(
        &scn,
        HOLD_SCENARIO.replace("duration_s = 60.0", "duration_s = 5.0"),
    )
    .unwrap();
    let o = ghv_cmd()
        .args([
            "run",
            scn.to_str().unwrap(),
            "--prefix",
            &format!("ghvrecD{}", std::process::id()),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = out.join("run.mcap");
    let recorded = recorder::tools::read_payloads::<Measurement>(&log).unwrap();
    assert_eq!(recorded.len(), 500);
    let prefix = format!("ghvrecE{}", std::process::id());
    let bus = Bus::new("replay-listener", &prefix).unwrap();
    let sub = bus
        .subscriber_with_buffer::<Measurement>(bus_schema::services::RECORDER_BUFFER)
        .unwrap();
    let t0 = Instant::now();
    let mut child = ghv_cmd()
        .args([
            "replay",
            log.to_str().unwrap(),
            "--speed",
            "10",
            "--prefix",
            &prefix,
        ])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // Receive while the replay runs: a sample leaves with its publisher's process.
    let mut got = Vec::new();
    let status = loop {
        while let Some(mut m) = sub.try_recv().unwrap() {
            m.mono_ns = 0;
            got.push(m);
        }
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        let _ = sub.wait_event(Duration::from_millis(20));
    };
    let wall = t0.elapsed().as_secs_f64();
    assert!(status.success());
    let recorded: Vec<Measurement> = recorded
        .into_iter()
        .map(|mut m| {
            m.mono_ns = 0;
            m
        })
        .collect();
    assert_eq!(got.len(), 500, "every recorded measurement republished");
    assert_eq!(got, recorded, "republished bit for bit (wall stamps aside)");
    // 4.99 s of flight at 10x takes about half a second.
    assert!(wall >= 0.45, "replayed too fast: {wall} s");
    let bad = ghv_cmd()
        .args(["replay", log.to_str().unwrap(), "--speed", "0"])
        .output()
        .unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("--speed"));
}

/// What Foxglove showed wrong before (issue 17), on a real process-set flight: the log
/// names its flight (wall-clock start, scenario, controller, mode, program, schema) in a
/// metadata record that `ghv log info` prints, and holds no iceoryx2 start-up noise.
#[test]
fn a_flight_log_names_its_flight_and_holds_no_transport_noise() {
    let d = ghv_e2e::tmp("recorder-metadata");
    let out = ghv_e2e::fly_hold(&d, 5.0, &ghv_e2e::prefix("meta"));
    let log = out.join("run.mcap");
    let o = ghv_e2e::run_ghv(&["log", "info", log.to_str().unwrap()]);
    assert!(o.status.success(), "{}", ghv_e2e::text(&o));
    let info = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(info.contains("metadata ghv.flight:"), "{info}");
    for key in [
        "wall_clock_start: 20",
        "scenario: hold_m6",
        "controller: lqr-point",
        "program: ghv ",
        "schema_version: ",
        "mode: lockstep",
    ] {
        assert!(
            info.contains(key),
            "`{key}` missing from `ghv log info`:\n{info}"
        );
    }
    // Log time is the wall-clock start plus simulated time: the epoch is the metadata's
    // wall-clock start, and `ghv log info` says so.
    let md = recorder::tools::metadata(&log).unwrap();
    let start = &md[recorder::tools::FLIGHT_METADATA]["wall_clock_start"];
    let epoch_ns = recorder::tools::convention(&log).unwrap().epoch_ns();
    assert_eq!(&recorder::logtime::format_rfc3339(epoch_ns), start);
    assert!(
        info.contains(&format!("log time: epoch + simulated time, epoch {start}")),
        "{info}"
    );
    let now_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    assert!(
        epoch_ns < now_ns && now_ns - epoch_ns < 600_000_000_000,
        "{start}"
    );
    // Heartbeats without a tick (the launcher's) sit where the flight was when they came,
    // not all at the start: they span the flight.
    let hb = recorder::tools::info(&log)
        .unwrap()
        .channels
        .into_iter()
        .find(|c| c.topic == "/heartbeat")
        .unwrap();
    assert!(hb.last_ns >= 4_000_000_000, "{hb:?}");
    let csv = d.join("csv");
    let o = ghv_e2e::run_ghv(&[
        "log",
        "export",
        log.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", ghv_e2e::text(&o));
    let lines = std::fs::read_to_string(csv.join("log.csv")).unwrap();
    assert!(lines.lines().count() > 3, "{lines}");
    assert!(
        !lines.to_lowercase().contains("config file"),
        "iceoryx2's config warning reached the log:\n{lines}"
    );
}

/// Per tick-driven topic, its messages in file order: (log time, data). Heartbeats are paced
/// by the wall clock and the Log lines name process ids, so neither repeats run to run; the
/// order of topics in the file follows the recorder's drains and does not either.
fn tick_channels(log: &Path) -> std::collections::BTreeMap<String, Vec<(u64, Vec<u8>)>> {
    let (channels, msgs) = recorder::tools::messages(log).unwrap();
    let topic: std::collections::BTreeMap<u16, String> =
        channels.into_iter().map(|c| (c.id, c.topic)).collect();
    let mut out: std::collections::BTreeMap<String, Vec<(u64, Vec<u8>)>> = Default::default();
    for (t, ch, d) in msgs {
        let name = &topic[&ch];
        if name != "/heartbeat" && name != "/log" {
            out.entry(name.clone()).or_default().push((t, d));
        }
    }
    out
}

/// The bus payloads of a log with the publishers' wall-clock stamps (`mono_ns`) cleared: the
/// only field of these lockstep payloads that changes run to run (the controller's status is
/// left out: its `loop_time_ns` is a wall-clock measurement).
fn payloads_without_wall_stamps(log: &Path) -> Vec<String> {
    fn clear<T: bus_schema::BusPayload + std::fmt::Debug>(log: &Path) -> Vec<String> {
        recorder::tools::read_payloads::<T>(log)
            .unwrap()
            .into_iter()
            .map(|mut p| {
                p.set_mono_ns(0);
                format!("{p:?}")
            })
            .collect()
    }
    let mut v = clear::<PlantState>(log);
    v.extend(clear::<Measurement>(log));
    v.extend(clear::<InnerLoopRef>(log));
    v.extend(clear::<SurfaceCommand>(log));
    v.extend(clear::<bus_schema::GuidanceCommand>(log));
    v
}

#[test]
fn a_pinned_log_epoch_repeats_the_log_times_and_the_foxglove_channels_byte_for_byte() {
    let d = ghv_e2e::tmp("recorder-epoch");
    let scn = ghv_e2e::hold_scenario(&d, 5.0, "lockstep");
    let fly = |tag: &str, epoch: &str| {
        let out = d.join(tag);
        let o = ghv_e2e::run_ghv(&[
            "run",
            scn.to_str().unwrap(),
            "--no-report",
            "--out",
            out.to_str().unwrap(),
            "--prefix",
            &ghv_e2e::prefix(tag),
            "--log-epoch",
            epoch,
        ]);
        assert!(o.status.success(), "{}", ghv_e2e::text(&o));
        out.join("run.mcap")
    };
    let (a, b) = (fly("epocha", "0"), fly("epochb", "0"));
    let (ma, mb) = (tick_channels(&a), tick_channels(&b));
    assert_eq!(ma.keys().collect::<Vec<_>>(), mb.keys().collect::<Vec<_>>());
    let json = ["/tf", "/location", "/vehicle_model", "/vehicle_trail"];
    for (topic, xs) in &ma {
        let ys = &mb[topic];
        let times = |v: &Vec<(u64, Vec<u8>)>| v.iter().map(|m| m.0).collect::<Vec<_>>();
        assert_eq!(times(xs), times(ys), "{topic}: log times");
        if json.contains(&topic.as_str()) {
            assert!(xs == ys, "{topic}: the foxglove.* messages differ");
        }
    }
    assert_eq!(ma["/plant_state"].len(), 501);
    let same = |x: &Path, y: &Path| {
        let (px, py) = (
            payloads_without_wall_stamps(x),
            payloads_without_wall_stamps(y),
        );
        assert_eq!(px.len(), py.len());
        if let Some((p, q)) = px.iter().zip(&py).find(|(p, q)| p != q) {
            panic!("payloads differ:\n{p}\n{q}");
        }
    };
    same(&a, &b);
    // Log time is the simulated time on top of the pinned epoch: the first state at 0.
    assert_eq!(ma["/plant_state"][0].0, 0);
    assert_eq!(ma["/plant_state"][500].0, 5_000_000_000);
    let c = recorder::tools::convention(&a).unwrap();
    assert_eq!(
        c,
        recorder::logtime::Convention::EpochPlusSim { epoch_ns: 0 }
    );
    let o = ghv_e2e::run_ghv(&["log", "info", a.to_str().unwrap()]);
    let info = ghv_e2e::text(&o);
    assert!(
        info.contains("log time: epoch + simulated time, epoch 1970-01-01T00:00:00.000Z"),
        "{info}"
    );
    // A date: the same payloads, every log time shifted by it.
    let c2026 = fly("epochc", "2026-01-01T00:00:00Z");
    let mc = tick_channels(&c2026);
    let shift = 1_767_225_600_000_000_000u64;
    for (topic, xs) in &ma {
        let shifted: Vec<u64> = xs.iter().map(|m| m.0 + shift).collect();
        let got: Vec<u64> = mc[topic].iter().map(|m| m.0).collect();
        assert_eq!(shifted, got, "{topic}");
    }
    same(&a, &c2026);
    // Bad epochs and a log-less run are refused with one line, before anything flies.
    for bad in [
        vec!["run", "--log-epoch", "yesterday"],
        vec!["run", "--log-epoch", "-5"],
        vec!["run", "--in-process", "--log-epoch", "0"],
    ] {
        let o = ghv_e2e::run_ghv(&bad);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!o.status.success(), "{bad:?}");
        assert!(
            err.lines().next().unwrap_or("").contains("--log-epoch"),
            "{bad:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn a_log_written_before_issue_28_still_opens_in_every_log_tool() {
    let fixture = ghv_e2e::workspace().join("tests/fixtures/pre_issue28_hold_1s.mcap");
    let f = fixture.to_str().unwrap();
    let d = ghv_e2e::tmp("recorder-old-log");
    assert_eq!(
        recorder::tools::convention(&fixture).unwrap(),
        recorder::logtime::Convention::SimulatedTime
    );
    let o = ghv_e2e::run_ghv(&["log", "info", f]);
    let info = ghv_e2e::text(&o);
    assert!(o.status.success(), "{info}");
    assert!(info.contains("log time: simulated time from 0"), "{info}");
    assert!(info.contains("starts 1970-01-01T00:00:00.000Z"), "{info}");
    let ps = info
        .lines()
        .find(|l| l.trim_start().starts_with("/plant_state"))
        .unwrap_or_else(|| panic!("{info}"));
    assert!(ps.contains("0.000 ..      1.000 s"), "{ps}");
    let csv = d.join("csv");
    let o = ghv_e2e::run_ghv(&["log", "export", f, "--csv", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", ghv_e2e::text(&o));
    let states = std::fs::read_to_string(csv.join("plant_state.csv")).unwrap();
    assert_eq!(states.lines().count(), 1 + 101);
    assert!(states.lines().nth(1).unwrap().starts_with("0,"), "{states}");
    let fixed = d.join("recovered.mcap");
    let o = ghv_e2e::run_ghv(&["log", "recover", f, fixed.to_str().unwrap()]);
    let text = ghv_e2e::text(&o);
    assert!(
        o.status.success() && text.contains("from 0.000 s to 1.000 s"),
        "{text}"
    );
    assert_eq!(
        recorder::tools::convention(&fixed).unwrap(),
        recorder::logtime::Convention::SimulatedTime
    );
    let report = d.join("report");
    let o = ghv_e2e::run_ghv(&[
        "report",
        f,
        "--scenario",
        ghv_e2e::workspace()
            .join("configs/scenarios/hold_m6.toml")
            .to_str()
            .unwrap(),
        "--out",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", ghv_e2e::text(&o));
    assert!(report.join("summary.json").is_file());
    // Replayed, live too, on its recorded clock: 1 s at 4x.
    let t0 = Instant::now();
    let o = ghv_e2e::run_ghv(&[
        "replay",
        f,
        "--speed",
        "4",
        "--prefix",
        &ghv_e2e::prefix("oldreplay"),
        "--live",
        "127.0.0.1:0",
    ]);
    let wall = t0.elapsed().as_secs_f64();
    let text = ghv_e2e::text(&o);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("replayed 100 measurements"), "{text}");
    assert!((0.2..20.0).contains(&wall), "replayed in {wall:.2} s");
}
