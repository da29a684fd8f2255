//! `kind = "process"` controllers that go wrong: a command that does not exist, a peer that
//! exits early, one that never reports RUNNING, one that speaks another schema version, a
//! bad `[controller]` table. Each is a one-line error naming the role and the reason, the
//! run ends cleanly, and nothing of it is left in shared memory. A second flight on a busy
//! prefix is refused up front.

use bus_schema::{hb_state, role, Heartbeat};
use bus_transport::{bus_config, services_under, Bus};
use ghv_e2e::{ghv_cmd, prefix, text, tmp, Flight};
use ghv_flight::scenario::HOLD_SCENARIO;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The LQR hold with the controller slot replaced by `table` (TOML lines after `kind`).
fn scenario_with(dir: &Path, controller: &str) -> PathBuf {
    let text = HOLD_SCENARIO
        .replace("duration_s = 60.0", "duration_s = 5.0")
        .replace("kind = \"lqr-point\"", controller);
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(scn: &Path, pfx: &str, out: &Path, extra: &[&str]) -> (std::process::Output, String) {
    let o = ghv_cmd()
        .arg("run")
        .arg(scn)
        .args(["--prefix", pfx, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let t = text(&o);
    (o, t)
}

/// The one `error: ` line of a failed `ghv run`.
fn error_line(all: &str) -> &str {
    let errs: Vec<&str> = all.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(errs.len(), 1, "one error line expected:\n{all}");
    errs[0]
}

fn assert_nothing_left(pfx: &str) {
    let left = services_under(bus_config(), pfx).unwrap();
    assert!(left.is_empty(), "left in shared memory: {left:?}");
}

#[test]
fn a_command_that_does_not_exist_is_named_with_the_role() {
    let d = tmp("proc-missing");
    let scn = scenario_with(
        &d,
        "kind = \"process\"\ncommand = [\"/no/such/ghv-peer\", \"--fast\"]",
    );
    let pfx = prefix("pmiss");
    let (o, all) = run(&scn, &pfx, &d.join("out"), &[]);
    assert!(!o.status.success(), "{all}");
    assert_eq!(
        error_line(&all),
        "error: cannot start controller command `/no/such/ghv-peer --fast`: No such file or directory (os error 2)"
    );
    assert_nothing_left(&pfx);
}

#[test]
fn a_peer_that_exits_early_ends_the_start_with_its_status_and_its_words() {
    let d = tmp("proc-early");
    let scn = scenario_with(
        &d,
        "kind = \"process\"\ncommand = [\"sh\", \"-c\", \"echo 'peer: no gain file' >&2; exit 7\"]",
    );
    let pfx = prefix("pearly");
    let (o, all) = run(&scn, &pfx, &d.join("out"), &[]);
    assert!(!o.status.success(), "{all}");
    let e = error_line(&all);
    assert!(
        e.starts_with("error: the process set did not start: controller (pid ")
            && e.ends_with("failed with exit code 7 before every node connected"),
        "{e}"
    );
    assert!(all.contains("[controller] peer: no gain file"), "{all}");
    assert_nothing_left(&pfx);
}

#[test]
fn a_peer_that_never_reports_running_is_named_at_the_ready_timeout() {
    let d = tmp("proc-silent");
    let scn = scenario_with(&d, "kind = \"process\"\ncommand = [\"sleep\", \"60\"]");
    let pfx = prefix("psilent");
    let t0 = Instant::now();
    let (o, all) = run(&scn, &pfx, &d.join("out"), &["--ready-timeout-s", "3"]);
    assert!(!o.status.success(), "{all}");
    assert!(t0.elapsed() < Duration::from_secs(20), "{:?}", t0.elapsed());
    let e = error_line(&all);
    assert!(
        e.contains(
            "not every node connected within 3 s (3 of 4): no RUNNING heartbeat from controller"
        ),
        "{e}"
    );
    assert_nothing_left(&pfx);
}

#[test]
fn a_peer_speaking_another_schema_version_is_refused_with_both_versions() {
    let d = tmp("proc-schema");
    let scn = scenario_with(&d, "kind = \"process\"\ncommand = [\"sleep\", \"60\"]");
    let pfx = prefix("pschema");
    let mut f = Flight::start(&scn, &pfx, &d.join("out"), &["--ready-timeout-s", "20"]);
    f.wait_line("started controller (pid ", Duration::from_secs(20));
    let pid = f.pid_of("controller");
    // The peer (here the test, for the sleeping process) announces an old schema, at the
    // heartbeat rate like a real peer (one beat alone can precede the launcher's subscriber
    // under load, and heartbeats keep no history), until the launcher has ended.
    let bus = Bus::new("old-peer", &pfx).unwrap();
    let hb = bus.publisher::<Heartbeat>().unwrap();
    let end = Instant::now() + Duration::from_secs(25);
    while f.child.try_wait().unwrap().is_none() && Instant::now() < end {
        hb.publish(&Heartbeat {
            role: role::CONTROLLER,
            pid: u64::from(pid),
            state: hb_state::RUNNING,
            schema_version: 99,
            ..Default::default()
        })
        .unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    let (st, all) = f.finish();
    drop(hb);
    drop(bus);
    assert!(!st.success(), "{all}");
    assert!(
        all.contains(&format!(
            "error: the process set did not start: controller (pid {pid}) speaks bus schema version 99; this runtime speaks {}",
            bus_schema::SCHEMA_VERSION
        )),
        "{all}"
    );
    assert_nothing_left(&pfx);
}

#[test]
fn bad_controller_tables_are_one_line_errors_naming_the_field() {
    let d = tmp("proc-bad");
    for (table, needle) in [
        ("kind = \"process\"", "controller: missing field `command`"),
        (
            "kind = \"process\"\ncommand = []",
            "controller.command: must name a program",
        ),
        (
            "kind = \"process\"\ncommand = [\"x\"]\nenv = { GHV_PREFIX = \"p\" }",
            "controller.env: `GHV_PREFIX`: GHV_* variables are set by the launcher",
        ),
        (
            "kind = \"process\"\ncommand = [\"x\"]\nrestart = true",
            "controller: unknown field `restart`",
        ),
        (
            "kind = \"lqr-point\"\nmach = 40.0",
            "controller.mach: must be within",
        ),
        ("mach = 6.0", "controller.kind: missing"),
    ] {
        let scn = scenario_with(&d, table);
        let (o, all) = run(&scn, &prefix("pbad"), &d.join("out"), &[]);
        assert!(!o.status.success(), "{table}: {all}");
        let e = error_line(&all);
        assert!(
            e.starts_with(&format!("error: {}: {needle}", scn.display())),
            "{table}: {e}"
        );
    }
}

#[test]
fn a_second_flight_on_a_busy_prefix_is_refused_up_front() {
    let d = tmp("busy");
    let scn = ghv_e2e::hold_scenario(&d, 20.0, "realtime");
    let pfx = prefix("busy");
    let mut first = Flight::start(&scn, &pfx, &d.join("first"), &[]);
    first.wait_line("clock started", Duration::from_secs(30));
    let (o, all) = run(&scn, &pfx, &d.join("second"), &[]);
    assert!(!o.status.success(), "{all}");
    let e = error_line(&all);
    assert!(
        e.starts_with(&format!(
            "error: prefix `{pfx}` is in use by a running flight ("
        )) && e.contains(&format!("ghv-plant@{pfx} pid ")),
        "{e}"
    );
    // The first flight is untouched by the attempt.
    ghv_e2e::signal(first.child.id(), ghv_e2e::Sig::Interrupt);
    let (_, all1) = first.finish();
    assert!(!all1.contains("fault"), "{all1}");
}
