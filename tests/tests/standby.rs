//! Hot standby through the real process set: the climb with the gain schedule as primary and
//! a second instance as the standby. A `kill -9` of the primary mid-climb (lockstep and real
//! time), scheduled switches there and back (bit-identical run to run and to the in-process
//! runner), an operator's switch and its refusal, and a restarted primary switched back to.

use bus_schema::Arbitration;
use ghv_e2e::{ghv_cmd, prefix, run_ghv, shipped_scenario, signal, text, tmp, Flight, Sig};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The gain schedule is built once into the target folder (as the climb test does).
fn schedule() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("climb_e2e_schedule.bin")
}

/// The standby climb with `extra` lines appended and `replace` pairs applied.
fn scenario(dir: &Path, name: &str, replace: &[(&str, &str)], extra: &str) -> PathBuf {
    let mut text = std::fs::read_to_string(shipped_scenario("climb_m5_m7_standby.toml")).unwrap();
    for (a, b) in replace {
        assert!(text.contains(a), "{a}");
        text = text.replace(a, b);
    }
    text.push_str(extra);
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn with_schedule(mut c: std::process::Command) -> std::process::Command {
    c.env(controller::schedule::SCHEDULE_ENV, schedule());
    c
}

fn history(out: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(out.join("history.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report/summary.json")).unwrap())
        .unwrap()
}

/// Column of `name` in history.csv.
fn col(name: &str) -> usize {
    let header = "seq,sim_time_ns,north_ft,east_ft,alt_ft";
    header.split(',').position(|c| c == name).unwrap()
}

/// The no-fault flight, in-process (the same steps: the reference for deviations).
fn nominal(dir: &Path) -> Vec<Vec<f64>> {
    let scn = scenario(dir, "nominal.toml", &[], "");
    let out = dir.join("nominal");
    let o = with_schedule(ghv_cmd())
        .args(["run", "--in-process", "--no-report", "--out"])
        .arg(&out)
        .arg(&scn)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    history(&out)
}

/// Kills the primary once the flight reaches `t_s` of simulated time; returns the kill's
/// CLOCK_MONOTONIC stamp and the simulated time it saw.
fn kill_primary_at(f: &mut Flight, pfx: &str, t_s: f64) -> (u64, f64) {
    f.wait_line("clock started", Duration::from_secs(120));
    let pid = f.pid_of("controller");
    ghv_e2e::kill_at_sim_time(pfx, pid, t_s, Duration::from_secs(900))
}

/// Checks a kill of the primary: one switch to the backup, its jump, the altitude against
/// the no-fault flight over the next 10 s; returns the switch's time.
fn check_takeover(out: &Path, nominal: &[Vec<f64>], killed_at_s: f64) -> f64 {
    let s = summary(out);
    let sw = s["switches"].as_array().unwrap();
    assert_eq!(sw.len(), 1, "{sw:?}");
    let w = &sw[0];
    assert_eq!(
        (w["from"].as_str(), w["to"].as_str()),
        (Some("primary"), Some("backup")),
        "{w}"
    );
    assert_eq!(w["cause"], "lost", "{w}");
    let t = w["t_s"].as_f64().unwrap();
    assert!(
        t >= killed_at_s - 0.02 && t < killed_at_s + 2.0,
        "switch at {t} s, kill at {killed_at_s} s"
    );
    let jump = w["elevator_jump_deg"].as_f64().unwrap();
    assert!(jump.abs() <= 0.5, "elevator jump {jump} deg");
    let h = history(out);
    let (ti, ai) = (col("sim_time_ns"), col("alt_ft"));
    let mut worst: f64 = 0.0;
    for (r, n) in h.iter().zip(nominal) {
        let tr = r[ti] * 1e-9;
        if tr >= t && tr <= t + 10.0 {
            worst = worst.max((r[ai] - n[ai]).abs());
        }
    }
    assert!(
        worst <= 50.0,
        "altitude {worst} ft from the no-fault flight in the 10 s after"
    );
    println!("switch at {t:.2} s: elevator jump {jump:+.4} deg, altitude within {worst:.2} ft of the no-fault flight");
    t
}

#[test]
fn killing_the_primary_mid_climb_in_lockstep_hands_over_bumplessly() {
    let _serial = ghv_e2e::serial();
    let d = tmp("sb-lock");
    let nominal = nominal(&d);
    // The primary's loss is the one fault this flight may raise.
    let scn = scenario(&d, "s.toml", &[], "\n[criteria]\nmax_faults = 1\n");
    let pfx = prefix("sblock");
    let out = d.join("out");
    let mut f = {
        // The schedule for the nodes too.
        std::env::set_var(controller::schedule::SCHEDULE_ENV, schedule());
        Flight::start(&scn, &pfx, &out, &[])
    };
    let (kill_ns, at_s) = kill_primary_at(&mut f, &pfx, 120.0);
    let (_, all) = f.finish();
    assert!(all.contains("switch at t = "), "{all}");
    assert!(
        all.contains("pass criteria: PASS"),
        "the flight passes: {all}"
    );
    let t = check_takeover(&out, &nominal, at_s);
    // From the kill to the standby's first command: the arbitration of the switch tick.
    let arbs: Vec<Arbitration> = recorder::tools::read_payloads(&out.join("run.mcap")).unwrap();
    let first = arbs.iter().find(|a| a.switches == 1).unwrap();
    println!(
        "lockstep: kill at {at_s:.2} s simulated, switch at {t:.2} s, {:.1} ms wall from the kill to the standby's first applied command",
        first.mono_ns.saturating_sub(kill_ns) as f64 * 1e-6
    );
}

#[test]
fn killing_the_primary_in_real_time_hands_over_within_the_deadline() {
    let _serial = ghv_e2e::serial();
    let d = tmp("sb-rt");
    let nominal = nominal(&d);
    let scn = scenario(
        &d,
        "s.toml",
        &[
            // Real time costs the suite wall-clock seconds: 30 s of climb, then the kill and
            // 12 s more (the 10 s compared with the no-fault flight).
            ("duration_s = 700.0", "duration_s = 42.0"),
            ("mode = \"lockstep\"", "mode = \"realtime\""),
            // This VM stalls whole for up to ~100 ms now and then (BENCHMARKS.md, issue 4):
            // with a 30 ms deadline such a stall is a "loss" of both controllers and a
            // spurious switch before the kill. The deadline is the scenario's to choose.
            ("deadline_periods = 3", "deadline_periods = 10"),
        ],
        // The kill is the flight's fault: the plant declares the primary lost (after the
        // deadline, during which it holds the last command), the launcher reports the
        // killed process, and the switch is logged. The flight must pass with those.
        "\n[criteria]\nmax_faults = 3\nmax_failsafe_s = 0.2\n",
    );
    let pfx = prefix("sbrt");
    let out = d.join("out");
    std::env::set_var(controller::schedule::SCHEDULE_ENV, schedule());
    let mut f = Flight::start(&scn, &pfx, &out, &[]);
    let (kill_ns, at_s) = kill_primary_at(&mut f, &pfx, 30.0);
    let (_, all) = f.finish();
    assert!(all.contains("switch at t = "), "{all}");
    assert!(
        all.contains("pass criteria: PASS"),
        "the flight passes: {all}"
    );
    check_takeover(&out, &nominal, at_s);
    let arbs: Vec<Arbitration> = recorder::tools::read_payloads(&out.join("run.mcap")).unwrap();
    let first = arbs.iter().find(|a| a.switches == 1).unwrap();
    let ms = first.mono_ns.saturating_sub(kill_ns) as f64 * 1e-6;
    println!("real time: {ms:.1} ms from the kill to the standby's first applied command");
    // The deadline: 10 periods of 10 ms, plus the tick the decision waits for.
    assert!(ms <= 120.0, "{ms} ms");
}

#[test]
fn scheduled_switches_there_and_back_are_bumpless_and_deterministic() {
    let _serial = ghv_e2e::serial();
    let d = tmp("sb-sched");
    let events = "\n[[events]]\nt_s = 200.0\nswitch_to = \"backup\"\n\n[[events]]\nt_s = 400.0\nswitch_to = \"primary\"\n";
    let scn = scenario(&d, "s.toml", &[], events);
    std::env::set_var(controller::schedule::SCHEDULE_ENV, schedule());
    let mut hist = Vec::new();
    for (i, extra) in [&[][..], &[][..], &["--in-process"][..]].iter().enumerate() {
        let out = d.join(format!("run{i}"));
        let o = with_schedule(ghv_cmd())
            .arg("run")
            .arg(&scn)
            .args(["--prefix", &prefix(&format!("sbsch{i}")), "--out"])
            .arg(&out)
            .args(*extra)
            .output()
            .unwrap();
        let all = text(&o);
        assert!(o.status.success(), "{all}");
        let s = summary(&out);
        assert_eq!(s["pass"], true, "{all}");
        let sw = s["switches"].as_array().unwrap();
        assert_eq!(sw.len(), 2, "{sw:?}");
        for w in sw {
            assert_eq!(w["cause"], "scheduled");
            let j = w["elevator_jump_deg"].as_f64().unwrap();
            assert!(j.abs() <= 0.5, "jump {j} deg: {w}");
        }
        assert_eq!(
            (sw[0]["t_s"].as_f64(), sw[1]["t_s"].as_f64()),
            (Some(200.0), Some(400.0))
        );
        hist.push(std::fs::read_to_string(out.join("history.csv")).unwrap());
    }
    assert!(
        hist[0] == hist[1],
        "two lockstep runs with a standby differ"
    );
    assert!(
        hist[0] == hist[2],
        "the process set with a standby differs from the in-process runner"
    );
}

/// A short real-time hold with two LQR controllers, for the operator tests.
fn hold_pair(dir: &Path, duration_s: f64, extra: &str) -> PathBuf {
    let text = ghv_flight::scenario::HOLD_SCENARIO
        .replace("duration_s = 60.0", &format!("duration_s = {duration_s:?}"))
        .replace("mode = \"lockstep\"", "mode = \"realtime\"")
        .replace(
            "[rates]",
            &format!("[backup_controller]\nkind = \"lqr-point\"\n\n{extra}\n[rates]"),
        );
    let p = dir.join("pair.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn ctl(pfx: &str, target: &str) -> (bool, String) {
    let o = run_ghv(&["ctl", "switch", target, "--prefix", pfx]);
    (o.status.success(), text(&o))
}

#[test]
fn an_operator_switches_in_flight_and_is_refused_when_the_target_is_down() {
    let _serial = ghv_e2e::serial();
    let d = tmp("sb-op");
    // The switches happen 3 s and 4 s after the clock starts; 10 s leaves room for a slow
    // start of the checks without flying the suite longer than it needs.
    let scn = hold_pair(&d, 10.0, "");
    let pfx = prefix("sbop");
    let mut f = Flight::start(&scn, &pfx, &d.join("out"), &[]);
    f.wait_line("clock started", Duration::from_secs(30));
    std::thread::sleep(Duration::from_secs(3));
    let (ok, t) = ctl(&pfx, "backup");
    assert!(ok && t.starts_with("switched to backup at tick "), "{t}");
    let backup = f.pid_of("backup");
    signal(backup, Sig::Kill);
    std::thread::sleep(Duration::from_secs(1));
    // The flight went back to the primary; the dead backup is refused with the reason.
    let (ok, t) = ctl(&pfx, "backup");
    assert!(
        !ok && t.contains("error: switch to backup refused at t = ") && t.contains("it is lost"),
        "{t}"
    );
    let (_, all) = f.finish();
    assert!(
        all.contains("(operator)") && all.contains("backup -> primary (lost)"),
        "{all}"
    );
}

#[test]
fn a_restarted_primary_rejoins_as_standby_and_the_restart_limit_holds() {
    let _serial = ghv_e2e::serial();
    let d = tmp("sb-restart");
    let scn = hold_pair(
        &d,
        24.0,
        "[switching]\nrestart = \"on-failure\"\nrestart_limit = 1\n",
    );
    let pfx = prefix("sbrst");
    let mut f = Flight::start(&scn, &pfx, &d.join("out"), &[]);
    f.wait_line("clock started", Duration::from_secs(30));
    std::thread::sleep(Duration::from_secs(2));
    let first = f.pid_of("controller");
    signal(first, Sig::Kill);
    f.wait_line(
        "restarted controller (restart 1 of 1)",
        Duration::from_secs(10),
    );
    f.wait_line(
        "primary controller on time again; it stands by",
        Duration::from_secs(20),
    );
    let (ok, t) = ctl(&pfx, "primary");
    assert!(ok && t.starts_with("switched to primary"), "{t}");
    // The second crash stays down: the limit is one restart.
    let again = f
        .seen
        .iter()
        .rev()
        .find_map(|l| l.split("[ghv] started controller (pid ").nth(1))
        .and_then(|p| p.trim_end_matches(')').parse::<u32>().ok())
        .unwrap();
    assert_ne!(again, first);
    signal(again, Sig::Kill);
    f.wait_line(
        "restart limit 1 reached, it stays down",
        Duration::from_secs(10),
    );
    let (_, all) = f.finish();
    assert!(all.contains("primary -> backup (lost)"), "{all}");
}

#[test]
fn ten_real_time_standby_flights_in_a_row_start_clean() {
    // Issue 26: every real-time flight with a standby started with both controllers "lost"
    // (silence counted from before the start barrier) and flew its first ticks on the
    // failsafe. Nothing injected must mean no fault and no failsafe time, every time.
    let _serial = ghv_e2e::serial();
    let d = tmp("sb-clean");
    let scn = hold_pair(&d, 2.0, "");
    for i in 0..10 {
        let out = d.join(format!("run{i}"));
        let o = ghv_cmd()
            .arg("run")
            .arg(&scn)
            .args(["--prefix", &prefix(&format!("sbclean{i}")), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let all = text(&o);
        assert!(o.status.success(), "run {i}: {all}");
        let s = summary(&out);
        assert_eq!(s["pass"], true, "run {i}: {all}");
        assert!(
            s["faults"].as_array().unwrap().is_empty(),
            "run {i}: {:?}",
            s["faults"]
        );
        assert_eq!(s["metrics"]["failsafe_s"], 0.0, "run {i}");
    }
}

#[test]
fn a_killed_backup_in_lockstep_is_dropped_at_once_not_after_the_lockstep_timeout() {
    // With a 20 s lockstep timeout a flight that waited on the dead backup would stall for
    // 20 s; the launcher sees the death at once and the plant stops waiting for it.
    let _serial = ghv_e2e::serial();
    let d = tmp("sb-ls-backup");
    let scn = hold_pair(&d, 60.0, "")
        .to_str()
        .map(|p| {
            let t = std::fs::read_to_string(p)
                .unwrap()
                .replace("mode = \"realtime\"", "mode = \"lockstep\"")
                .replace("[failsafe]", "[failsafe]\nlockstep_timeout_ms = 20000");
            let q = d.join("pair_lockstep.toml");
            std::fs::write(&q, t).unwrap();
            q
        })
        .unwrap();
    let pfx = prefix("sblsbk");
    let mut f = Flight::start(&scn, &pfx, &d.join("out"), &[]);
    f.wait_line("clock started", Duration::from_secs(120));
    let pid = f.pid_of("backup");
    ghv_e2e::kill_at_sim_time(&pfx, pid, 10.0, Duration::from_secs(300));
    let t0 = std::time::Instant::now();
    let (st, all) = f.finish();
    let after_kill = t0.elapsed();
    // A killed process is an error fault (the verdict fails), but the flight flies on.
    assert!(!st.success(), "{all}");
    assert!(all.contains("60.0 s of 60.0 s simulated"), "{all}");
    assert!(all.contains("backup controller lost"), "{all}");
    assert!(
        after_kill < Duration::from_secs(15),
        "the flight took {after_kill:?} after the backup's death (a stall on the 20 s lockstep timeout): {all}"
    );
    let s = summary(&d.join("out"));
    assert_eq!(s["metrics"]["failsafe_s"], 0.0, "{s}");
}
