//! The fault suite: `kill -9` of each process (plant, controller, guidance, recorder,
//! launcher) in lockstep and in real time, each with its expected outcome: who detects it,
//! how fast, which failsafe, the fault in the log, the verdict, the exit status, and that
//! nothing is left in shared memory.

use bus_schema::{fault_code, Fault};
use bus_transport::{bus_config, services_under};
use ghv_e2e::{hold_scenario, prefix, tmp, Flight};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn assert_nothing_left(pfx: &str) {
    // The launcher's cleanup runs before it exits; give a killed launcher's children the
    // time their SIGTERM takes.
    let end = Instant::now() + Duration::from_secs(10);
    loop {
        let left = services_under(bus_config(), pfx).unwrap();
        if left.is_empty() {
            return;
        }
        assert!(Instant::now() < end, "left in shared memory: {left:?}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// A hold of `duration_s` in `mode`, the failsafe `hold-last`.
fn hold(dir: &Path, duration_s: f64, mode: &str) -> PathBuf {
    let p = hold_scenario(dir, duration_s, mode);
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("policy = \"hold-trim\"", "policy = \"hold-last\"");
    std::fs::write(&p, text).unwrap();
    p
}

/// Starts the flight, waits until simulated time `t_s`, kills `role` (or the launcher);
/// returns the flight and the simulated time of the kill.
fn kill_at(scn: &Path, pfx: &str, out: &Path, role: &str, t_s: f64) -> (Flight, f64) {
    let mut f = Flight::start(scn, pfx, out, &[]);
    f.wait_line("clock started", Duration::from_secs(60));
    let pid = if role == "launcher" {
        f.child.id()
    } else {
        f.pid_of(role)
    };
    let (_, t) = ghv_e2e::kill_at_sim_time(pfx, pid, t_s, Duration::from_secs(120));
    (f, t)
}

fn faults_of(out: &Path) -> Vec<Fault> {
    let log = out.join("run.mcap");
    let log = if recorder::tools::info(&log).is_ok() {
        log
    } else {
        out.join("run.recovered.mcap")
    };
    recorder::tools::read_payloads(&log).unwrap()
}

fn verdict(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report/summary.json")).unwrap())
        .unwrap()
}

fn check_named<'a>(s: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    s["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap()
}

#[test]
fn lockstep_a_killed_controller_engages_the_failsafe_at_once_and_fails_the_verdict() {
    let _serial = ghv_e2e::serial();
    let d = tmp("f-ls-ctrl");
    let scn = hold(&d, 400.0, "lockstep");
    let pfx = prefix("flsctrl");
    let out = d.join("out");
    let (f, t_kill) = kill_at(&scn, &pfx, &out, "controller", 100.0);
    let (st, all) = f.finish();
    assert!(!st.success(), "a killed process fails the run: {all}");
    let lost: Vec<Fault> = faults_of(&out)
        .into_iter()
        .filter(|x| x.code == fault_code::CONTROLLER_LOST)
        .collect();
    assert_eq!(lost.len(), 1, "{all}");
    let t = lost[0].sim_time_ns as f64 * 1e-9;
    // Detected through the dead node's cleanup, not a 1 s timeout: within a few ticks.
    assert!(
        t >= t_kill - 0.01 && t < t_kill + 5.0,
        "lost at {t} s, killed at {t_kill} s"
    );
    assert!(lost[0].text().contains("hold-last"), "{}", lost[0].text());
    let s = verdict(&out);
    assert_eq!(s["pass"], false, "faults fail the verdict");
    assert_eq!(check_named(&s, "faults")["pass"], false);
    assert!(check_named(&s, "failsafe_s")["value"].as_f64().unwrap() > 200.0);
    assert_eq!(
        s["simulated_s"].as_f64().unwrap().round(),
        400.0,
        "flown to the end"
    );
    assert_nothing_left(&pfx);
}

#[test]
fn lockstep_a_killed_guidance_is_blamed_on_the_guidance_and_the_flight_goes_on() {
    let _serial = ghv_e2e::serial();
    let d = tmp("f-ls-guid");
    let scn = hold(&d, 400.0, "lockstep");
    let pfx = prefix("flsguid");
    let out = d.join("out");
    let (f, _) = kill_at(&scn, &pfx, &out, "guidance", 100.0);
    let (st, all) = f.finish();
    assert!(!st.success(), "{all}");
    let faults = faults_of(&out);
    assert!(
        faults.iter().any(|x| x.code == fault_code::GUIDANCE_LOST),
        "the controller reports the guidance: {all}"
    );
    assert!(
        !faults.iter().any(|x| x.code == fault_code::CONTROLLER_LOST),
        "the controller is not blamed: {all}"
    );
    let s = verdict(&out);
    assert_eq!(
        check_named(&s, "failsafe_s")["value"],
        0.0,
        "the controller kept flying"
    );
    assert_eq!(s["simulated_s"].as_f64().unwrap().round(), 400.0);
    assert_nothing_left(&pfx);
}

#[test]
fn lockstep_a_killed_plant_is_a_failed_flight_with_the_time_actually_flown() {
    let _serial = ghv_e2e::serial();
    let d = tmp("f-ls-plant");
    let scn = hold(&d, 400.0, "lockstep");
    let pfx = prefix("flsplant");
    let out = d.join("out");
    let (f, t_kill) = kill_at(&scn, &pfx, &out, "plant", 100.0);
    let (st, all) = f.finish();
    assert!(!st.success(), "{all}");
    assert!(
        all.contains("plant (pid ") && all.contains("was killed by signal 9"),
        "{all}"
    );
    let line = all
        .lines()
        .find(|l| l.contains(" of 400.0 s simulated"))
        .unwrap_or_else(|| panic!("no flown-time line: {all}"));
    let flown: f64 = line
        .rsplit(": ")
        .next()
        .and_then(|t| t.split(" s of").next())
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(
        (flown - t_kill).abs() < 5.0,
        "{line} (killed at {t_kill} s)"
    );
    assert!(
        faults_of(&out)
            .iter()
            .any(|x| x.code == fault_code::PLANT_DIED),
        "{all}"
    );
    assert_eq!(verdict(&out)["pass"], false);
    assert_nothing_left(&pfx);
}

#[test]
fn lockstep_a_killed_recorder_is_a_fault_and_the_flight_flies_on_unrecorded() {
    let _serial = ghv_e2e::serial();
    let d = tmp("f-ls-rec");
    let scn = hold(&d, 400.0, "lockstep");
    let pfx = prefix("flsrec");
    let out = d.join("out");
    let (f, _) = kill_at(&scn, &pfx, &out, "recorder", 100.0);
    let (st, all) = f.finish();
    assert!(!st.success(), "{all}");
    assert!(
        all.contains("recorder stopped acknowledging") || all.contains("recorder (pid"),
        "{all}"
    );
    // The history is complete: the plant flew to the end.
    let h = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert_eq!(h.lines().count(), 1 + 40_001);
    // The report judges the whole flight from it and names the span the log misses.
    let v = verdict(&out);
    assert_eq!(v["samples"], 40_001, "{v}");
    assert!(
        (v["simulated_s"].as_f64().unwrap() - 400.0).abs() < 1e-6,
        "{v}"
    );
    assert!((v["metrics"]["final_alt_ft"].as_f64().unwrap() - h_last_alt_ft(&h)).abs() < 1e-9);
    let gap = &v["log_gap"]["missing_s"];
    let (a, b) = (gap[0].as_f64().unwrap(), gap[1].as_f64().unwrap());
    assert!(a > 90.0 && a < 115.0 && b == 400.0, "{v}");
    let md = std::fs::read_to_string(out.join("report/summary.md")).unwrap();
    assert!(
        md.contains("**Missing from the log:** the log misses t = "),
        "{md}"
    );
    assert_nothing_left(&pfx);
}

/// The altitude of the last row of a `history.csv`, ft.
fn h_last_alt_ft(h: &str) -> f64 {
    let head: Vec<&str> = h.lines().next().unwrap().split(',').collect();
    let k = head.iter().position(|c| *c == "alt_ft").unwrap();
    h.lines()
        .last()
        .unwrap()
        .split(',')
        .nth(k)
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn lockstep_a_killed_launcher_stops_its_children_cleanly() {
    let _serial = ghv_e2e::serial();
    let d = tmp("f-ls-launch");
    let scn = hold(&d, 2000.0, "lockstep");
    let pfx = prefix("flslaunch");
    let out = d.join("out");
    let (f, _) = kill_at(&scn, &pfx, &out, "launcher", 100.0);
    drop(f);
    // Every child got SIGTERM: the log is finalized, the history written, nothing left.
    let end = Instant::now() + Duration::from_secs(20);
    while !(out.join("history.csv").exists()
        && recorder::tools::info(&out.join("run.mcap")).is_ok())
    {
        assert!(
            Instant::now() < end,
            "no clean stop after the launcher died"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let info = recorder::tools::info(&out.join("run.mcap")).unwrap();
    assert!(info.has_summary, "the log is finalized");
    assert_nothing_left(&pfx);
}

#[test]
fn real_time_a_killed_guidance_is_held_through_and_a_killed_recorder_is_a_fault() {
    let _serial = ghv_e2e::serial();
    let d = tmp("f-rt-gr");
    let scn = hold(&d, 12.0, "realtime");
    let pfx = prefix("frtgr");
    let out = d.join("out");
    let (f, _) = kill_at(&scn, &pfx, &out, "guidance", 3.0);
    let (_, all) = f.finish();
    assert!(
        all.contains("guidance lost; holding the last references"),
        "{all}"
    );
    assert!(!all.contains("controller lost"), "{all}");
    assert_nothing_left(&pfx);
    let out = d.join("out2");
    let pfx = prefix("frtrec");
    let (f, _) = kill_at(&scn, &pfx, &out, "recorder", 3.0);
    let (st, all) = f.finish();
    assert!(!st.success(), "{all}");
    assert!(
        all.contains("fault from supervisor") && all.contains("recorder (pid"),
        "{all}"
    );
    // The flight went on to its end; the recovered log is reported, with the fault.
    let s = verdict(&out);
    assert_eq!(check_named(&s, "faults")["pass"], false, "{s}");
    assert_nothing_left(&pfx);
}

#[test]
fn real_time_a_killed_plant_ends_the_peers_and_a_killed_launcher_stops_everything() {
    let _serial = ghv_e2e::serial();
    let d = tmp("f-rt-pl");
    let scn = hold(&d, 12.0, "realtime");
    let pfx = prefix("frtplant");
    let out = d.join("out");
    let (f, t_kill) = kill_at(&scn, &pfx, &out, "plant", 3.0);
    let t0 = Instant::now();
    let (st, all) = f.finish();
    assert!(!st.success(), "{all}");
    assert!(
        t0.elapsed() < Duration::from_secs(15),
        "the peers end without the plant"
    );
    assert!(
        all.contains("plant gone") || all.contains("plant lost"),
        "{all}"
    );
    let line = all
        .lines()
        .find(|l| l.contains(" of 12.0 s simulated"))
        .unwrap_or_else(|| panic!("{all}"));
    assert!(line.contains(": "), "{line} (killed at {t_kill} s)");
    assert_nothing_left(&pfx);
    let out = d.join("out2");
    let pfx = prefix("frtlaunch");
    let (f, _) = kill_at(&scn, &pfx, &out, "launcher", 3.0);
    drop(f);
    let end = Instant::now() + Duration::from_secs(20);
    while !(out.join("history.csv").exists()
        && recorder::tools::info(&out.join("run.mcap")).is_ok())
    {
        assert!(
            Instant::now() < end,
            "no clean stop after the launcher died"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    assert_nothing_left(&pfx);
}
