//! End-to-end tests of the process set: they start the real `ghv` launcher and `ghv-node`
//! binaries on unique iceoryx2 prefixes.

use bus_schema::SurfaceCommand;
use bus_transport::Bus;
use ghv_e2e::{ghv_cmd, hold_scenario as scenario, prefix, signal, text, tmp, Flight, Sig};
use ghv_flight::scenario::HOLD_SCENARIO;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::Duration;

fn ghv_run(scn: &Path, pfx: &str, out: &Path, extra: &[&str]) -> Output {
    ghv_cmd()
        .arg("run")
        .arg(scn)
        .args(["--prefix", pfx, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn lockstep_is_deterministic_and_equals_the_in_process_runner() {
    let d = tmp("det");
    let scn = scenario(&d, 10.0, "lockstep");
    let mut hist = Vec::new();
    for (i, extra) in [&[][..], &[][..], &["--in-process"][..]].iter().enumerate() {
        let out = d.join(format!("run{i}"));
        let o = ghv_run(&scn, &prefix(&format!("det{i}")), &out, extra);
        assert!(o.status.success(), "{}", text(&o));
        hist.push(std::fs::read_to_string(out.join("history.csv")).unwrap());
    }
    assert_eq!(
        hist[0].lines().count(),
        1 + 1001,
        "header + 1000 ticks + final state"
    );
    assert!(hist[0] == hist[1], "two lockstep runs differ");
    assert!(hist[0] == hist[2], "multi-process differs from in-process");
}

#[test]
fn killing_the_controller_engages_the_failsafe_and_is_reported() {
    let d = tmp("kill");
    let scn = scenario(&d, 4.0, "realtime");
    let out = d.join("out");
    let mut f = Flight::start(&scn, &prefix("kill"), &out, &[]);
    f.wait_line("clock started", Duration::from_secs(20));
    let pid = f.pid_of("controller");
    // Mid-run in wall time: the flight lasts 4 s of real time.
    std::thread::sleep(Duration::from_secs(1));
    signal(pid, Sig::Kill);
    let (st, all) = f.finish();
    assert!(
        !st.success(),
        "a killed controller must fail the run:\n{all}"
    );
    assert!(
        all.contains(&format!(
            "controller (pid {pid}) was killed by signal 9 (SIGKILL)"
        )),
        "{all}"
    );
    assert!(
        all.contains("fault from plant") && all.contains("controller lost (3 periods): hold-trim"),
        "{all}"
    );
    assert!(all.contains("failsafe hold-trim engaged"), "{all}");
    // The plant flew to the end, and after the fault it held the trim input (tick 0's).
    let h = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let rows: Vec<Vec<&str>> = h.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 401);
    fn applied(r: &[&str]) -> String {
        r[r.len() - 4..].join(",")
    }
    assert_eq!(
        applied(&rows[400]),
        applied(&rows[0]),
        "trim held at the end"
    );
    // Detected within 3 periods (+1 integration step) of the last command: the fault tick is
    // at most 4 ticks after the controller's kill, which is before tick 400.
    let fault_tick: u64 = all
        .lines()
        .find_map(|l| l.split("controller lost at tick ").nth(1))
        .and_then(|t| t.split(',').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (50..380).contains(&fault_tick),
        "fault at tick {fault_tick}"
    );
}

#[test]
fn a_stalled_controller_is_declared_lost_then_taken_back_when_it_resumes() {
    let d = tmp("stall");
    let scn = scenario(&d, 4.0, "realtime");
    let out = d.join("out");
    let mut f = Flight::start(&scn, &prefix("stall"), &out, &[]);
    f.wait_line("clock started", Duration::from_secs(20));
    let pid = f.pid_of("controller");
    std::thread::sleep(Duration::from_millis(800));
    // A 300 ms stall, then resume.
    signal(pid, Sig::Stop);
    std::thread::sleep(Duration::from_millis(300));
    signal(pid, Sig::Continue);
    let (st, all) = f.finish();
    assert!(
        st.success(),
        "a resumed controller finishes the flight:\n{all}"
    );
    let lost = all
        .find("controller lost (3 periods): hold-trim")
        .expect(&all);
    let back = all
        .find("controller recovered: on time for 10 periods")
        .expect(&all);
    assert!(lost < back, "{all}");
}

#[test]
fn a_late_controller_in_lockstep_is_lost_then_taken_back_when_it_answers_again() {
    let d = tmp("lstall");
    let text = ghv_flight::scenario::HOLD_SCENARIO
        .replace("duration_s = 60.0", "duration_s = 600.0")
        .replace(
            "deadline_periods = 3",
            "deadline_periods = 3\nlockstep_timeout_ms = 200",
        );
    let scn = d.join("s.toml");
    std::fs::write(&scn, text).unwrap();
    let pfx = prefix("lstall");
    let mut f = Flight::start(&scn, &pfx, &d.join("out"), &["--no-report"]);
    f.wait_line("clock started", Duration::from_secs(20));
    let pid = f.pid_of("controller");
    // Stall the controller past the 200 ms timeout once the flight is under way.
    let bus = bus_transport::Bus::new("test-staller", &pfx).unwrap();
    let states = bus.subscriber::<bus_schema::PlantState>().unwrap();
    let end = std::time::Instant::now() + Duration::from_secs(30);
    loop {
        assert!(
            std::time::Instant::now() < end,
            "the flight never reached 100 s"
        );
        if states
            .latest()
            .unwrap()
            .is_some_and(|s| s.sim_time_ns >= 100_000_000_000)
        {
            break;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    signal(pid, Sig::Stop);
    std::thread::sleep(Duration::from_millis(600));
    signal(pid, Sig::Continue);
    let (st, all) = f.finish();
    assert!(
        st.success(),
        "a late controller finishes the flight:\n{all}"
    );
    let lost = all.find("controller lost: no cmd in 200 ms").expect(&all);
    let back = all
        .find("controller recovered: answered 10 ticks in a row")
        .expect(&all);
    assert!(lost < back, "{all}");
}

#[test]
fn a_second_surface_command_publisher_is_refused() {
    let d = tmp("twopub");
    let scn = scenario(&d, 2.0, "lockstep");
    let pfx = prefix("twopub");
    let bus = Bus::new("intruder", &pfx).unwrap();
    let _first = bus.publisher::<SurfaceCommand>().unwrap();
    let o = ghv_run(&scn, &pfx, &d.join("out"), &[]);
    let all = text(&o);
    assert!(!o.status.success(), "{all}");
    assert!(
        all.contains(&format!(
            "[controller] error: service '{pfx}/surface_cmd' refused another publisher: it allows at most 1 (command service)"
        )),
        "{all}"
    );
    assert!(
        all.contains("controller (pid") && all.contains("failed with exit code 1"),
        "{all}"
    );
}

bus_schema::bus_payload! {
    /// A future surface command with another layout (what an out-of-date peer would meet).
    pub struct SurfaceCommandV2 as "SurfaceCommand", version 3, service bus_schema::services::SURFACE_CMD;
    {
        /// Tick answered.
        pub plant_seq: u64 => "-",
        /// A field v2 does not have.
        pub spoiler_deg: f64 => "deg",
    }
}

#[test]
fn a_schema_version_mismatch_is_refused_with_a_clear_message() {
    let d = tmp("schema");
    let scn = scenario(&d, 2.0, "lockstep");
    let pfx = prefix("schema");
    let bus = Bus::new("future-peer", &pfx).unwrap();
    let _v2 = bus.publisher::<SurfaceCommandV2>().unwrap();
    let o = ghv_run(&scn, &pfx, &d.join("out"), &[]);
    let all = text(&o);
    assert!(!o.status.success(), "{all}");
    let line = all
        .lines()
        .find(|l| l.starts_with("[plant] error: "))
        .unwrap_or_else(|| panic!("{all}"));
    assert!(
        line.contains(&format!(
            "service '{pfx}/surface_cmd' carries ghv.SurfaceCommand v3"
        )) && line.contains("but this peer speaks ghv.SurfaceCommand v2"),
        "{line}"
    );
}

#[test]
fn a_stale_resource_of_a_killed_run_does_not_block_the_next_run() {
    let d = tmp("stale");
    let scn = scenario(&d, 2.0, "lockstep");
    let pfx = prefix("stale");
    // A controller that owns the single surface_cmd publisher slot, then dies by SIGKILL.
    let mut c = ghv_e2e::node_command(
        bus_schema::process::Role::Controller,
        &scn,
        &pfx,
        &d.join("by-hand"),
    )
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let err = c.stderr.take().unwrap();
    let mut lines = BufReader::new(err).lines().map_while(Result::ok);
    assert!(
        lines.any(|l| l.contains("ready:")),
        "controller did not get ready"
    );
    c.kill().unwrap();
    c.wait().unwrap();
    let o = ghv_run(&scn, &pfx, &d.join("out"), &[]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_short_realtime_flight_reports_its_jitter() {
    let d = tmp("rt");
    let scn = scenario(&d, 3.0, "realtime");
    let out = d.join("out");
    let o = ghv_run(&scn, &prefix("rt"), &out, &[]);
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("realtime.json")).unwrap()).unwrap();
    for (role, iters) in [("plant", 3000), ("controller", 300), ("guidance", 300)] {
        let l = &j[role][0];
        assert_eq!(l["iterations"], iters, "{role}: {l}");
        assert!(l["jitter_max_us"].as_f64().unwrap() >= l["jitter_p99_us"].as_f64().unwrap());
        println!("{role}: {l}");
    }
    assert!(
        all.contains("realtime plant: plant integration loop at 1000 Hz"),
        "{all}"
    );
}

#[test]
fn bad_scenario_files_fail_with_one_line_errors() {
    let d = tmp("bad");
    let cases = [
        (
            HOLD_SCENARIO.replace("duration_s = 60.0\n", ""),
            "missing field `duration_s`",
        ),
        (
            HOLD_SCENARIO.replace("mach = 6.0", "mach = nan"),
            "initial.mach = NaN: must be finite",
        ),
        (
            HOLD_SCENARIO.replace("\"lqr-point\"", "\"pid-magic\""),
            "unknown controller `pid-magic`",
        ),
        (
            format!("{HOLD_SCENARIO}\n[guidance]\nlaw = \"autopilot\"\n"),
            "guidance.kind: unknown guidance `autopilot`",
        ),
        (
            format!("{HOLD_SCENARIO}\n[guidance]\ngains = \"no_such_gains.toml\"\n"),
            "guidance.gains: ",
        ),
        (
            format!("{HOLD_SCENARIO}\n[profile]\nstart_s = 10.0\nmach = 7.0\nmach_duration_s = -1.0\nalt_ft = 90000.0\nalt_duration_s = 140.0\n"),
            "profile.mach_duration_s = -1: must be finite and in (0, 100000] s",
        ),
        (
            format!("{HOLD_SCENARIO}\n[sensors.channels.gamma_deg]\nnoise = 0.1\n"),
            "sensors.channels.gamma_deg: unknown channel",
        ),
    ];
    for (i, (body, needle)) in cases.iter().enumerate() {
        let p = d.join(format!("bad{i}.toml"));
        std::fs::write(&p, body).unwrap();
        let o = ghv_run(&p, &prefix("bad"), &d.join("out"), &[]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.starts_with("error: ") && err.contains(needle), "{err}");
    }
}

#[test]
fn ctrl_c_stops_the_process_set_cleanly() {
    let d = tmp("intr");
    let scn = scenario(&d, 30.0, "realtime");
    let mut f = Flight::start(&scn, &prefix("intr"), &d.join("out"), &[]);
    f.wait_line("clock started", Duration::from_secs(20));
    signal(f.child.id(), Sig::Interrupt);
    let (st, all) = f.finish();
    assert!(!st.success(), "{all}");
    for role in ["plant", "controller", "guidance"] {
        assert!(
            all.contains(&format!("[ghv] {role} (pid ")) && all.contains("stopped on request"),
            "{all}"
        );
    }
    assert!(all.contains("error: interrupted"), "{all}");
}
