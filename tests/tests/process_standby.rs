//! Any kind of the slot as the hot standby or the primary, as README and
//! `climb_m5_m7_standby.toml` promise: an external process written against the contract
//! (the pure-Python helper, the native helper, and a peer that reads only the README's
//! variable table) beside a built-in controller, in lockstep and in real time, with
//! scheduled switches there and back (bumpless), and `kill -9` of a process primary handing
//! over to the standby.
//!
//! Every law here is the LQR point design, so a lockstep flight's commands are the built-in
//! ones bit for bit whichever slot flies: its history must equal the plain hold's.
//!
//! Needs Python with `iceoryx2==0.10.0` and `numpy` (`.ci/run` installs them). Without
//! them the tests fail under CI (`CI` set) and say they are skipped otherwise.

use bus_transport::{bus_config, services_under};
use ghv_e2e::{ghv, ghv_cmd, kill_at_sim_time, prefix, text, tmp, workspace, Flight};
use ghv_flight::scenario::HOLD_SCENARIO;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn python_ready() -> bool {
    let probe = Command::new("python3")
        .args(["-c", "import iceoryx2, numpy"])
        .output();
    if !probe.map(|o| o.status.success()).unwrap_or(false) {
        assert!(
            std::env::var_os("CI").is_none(),
            "python3 with iceoryx2 and numpy is needed in CI"
        );
        println!("skipped: python3 with iceoryx2==0.10.0 and numpy not found");
        return false;
    }
    true
}

/// The `ghv_bus_native` extension of this build (see `python_peer.rs`).
fn native_library() -> PathBuf {
    let me = std::env::current_exe().expect("own path");
    let deps = me.parent().expect("target/<profile>/deps");
    [
        deps.join("libghv_bus_native.so"),
        deps.join("../libghv_bus_native.so"),
    ]
    .into_iter()
    .find(|p| p.is_file())
    .expect("libghv_bus_native.so beside the test binaries: build the workspace")
}

/// The three external kinds of controller process.
#[derive(Clone, Copy, Debug)]
enum Peer {
    /// `examples/python_lqr` through the pure-Python helper.
    Python,
    /// The same through the native helper.
    Native,
    /// The contract-only test peer (`tests/peers/contract_peer.py`).
    Contract,
}

/// A `kind = "process"` slot table flying `peer`, with absolute paths.
fn process_table(peer: Peer) -> String {
    let root = workspace();
    let (script, extra) = match peer {
        Peer::Python => (root.join("examples/python_lqr/controller.py"), ""),
        Peer::Native => (
            root.join("examples/python_lqr/controller.py"),
            "\"--native\", ",
        ),
        Peer::Contract => (root.join("tests/peers/contract_peer.py"), ""),
    };
    format!(
        "kind = \"process\"\ncommand = [\"python3\", {:?}, {extra}\"--ghv\", {:?}]\nenv = {{ PYTHONPATH = {:?}, PYTHONDONTWRITEBYTECODE = \"1\" }}\n",
        script.display().to_string(),
        ghv().display().to_string(),
        root.join("bindings/python").display().to_string(),
    )
}

/// hold_m6 with `primary` in `[controller]` and `backup` in `[backup_controller]` (either a
/// process table or `None` for the built-in lqr-point), `mode`, `duration_s` and `extra`.
fn pair(
    dir: &Path,
    primary: Option<Peer>,
    backup: Option<Peer>,
    mode: &str,
    duration_s: f64,
    extra: &str,
) -> PathBuf {
    let table = |p: Option<Peer>| p.map_or("kind = \"lqr-point\"\n".to_string(), process_table);
    let text = HOLD_SCENARIO
        .replace("duration_s = 60.0", &format!("duration_s = {duration_s:?}"))
        .replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""))
        .replace(
            "[controller]\nkind = \"lqr-point\"",
            &format!(
                "[controller]\n{}\n[backup_controller]\n{}",
                table(primary),
                table(backup)
            ),
        );
    assert!(text.contains("[backup_controller]"), "{text}");
    let p = dir.join("pair.toml");
    std::fs::write(&p, format!("{text}\n{extra}")).unwrap();
    p
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report/summary.json")).unwrap())
        .unwrap()
}

/// The plain hold's history (built-in controller alone), flown once per test binary.
fn plain_hold() -> &'static str {
    static H: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    H.get_or_init(|| {
        let d = tmp("pstb-plain");
        let out = d.join("out");
        let o = ghv_cmd()
            .arg("run")
            .arg(workspace().join("configs/scenarios/hold_m6.toml"))
            .args(["--no-report", "--prefix", &prefix("pstbplain"), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        std::fs::read_to_string(out.join("history.csv")).unwrap()
    })
}

/// Largest change of the applied elevator from one tick to the next, deg, over the whole
/// flight but the ticks of `switch_ticks`.
fn largest_tick_change_deg(out: &Path, switch_ticks: &[u64]) -> f64 {
    let h = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let mut lines = h.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = head
        .iter()
        .position(|c| *c == "applied_elevator_deg")
        .unwrap();
    let rows: Vec<(u64, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[col].parse().unwrap())
        })
        .collect();
    rows.windows(2)
        .filter(|w| !switch_ticks.contains(&w[1].0))
        .map(|w| (w[1].1 - w[0].1).abs())
        .fold(0.0, f64::max)
}

/// Flies a scenario through the process set into `out`, with its report.
fn fly(scn: &Path, tag: &str, out: &Path) -> String {
    let o = ghv_cmd()
        .arg("run")
        .arg(scn)
        .args(["--prefix", &prefix(tag), "--out"])
        .arg(out)
        .output()
        .unwrap();
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    assert!(
        services_under(bus_config(), &prefix(tag))
            .unwrap()
            .is_empty(),
        "services left behind"
    );
    all
}

/// Scheduled switches to the process standby and back: bumpless, and (lockstep) the same
/// history as the plain hold.
fn switches_there_and_back(peer: Peer, mode: &str) {
    if !python_ready() {
        return;
    }
    let _serial = ghv_e2e::serial();
    // The native helper's extension of this build, inherited by the launcher's children
    // (GHV_* variables cannot be given in a slot's `env`).
    std::env::set_var("GHV_BUS_NATIVE", native_library());
    let d = tmp(&format!("pstb-{peer:?}-{mode}"));
    let (duration_s, t1, t2) = if mode == "lockstep" {
        (60.0, 20.0, 40.0)
    } else {
        (10.0, 3.0, 6.0)
    };
    let events = format!(
        "[[events]]\nt_s = {t1:?}\nswitch_to = \"backup\"\n\n[[events]]\nt_s = {t2:?}\nswitch_to = \"primary\"\n"
    );
    let scn = pair(&d, None, Some(peer), mode, duration_s, &events);
    let out = d.join("out");
    let all = fly(&scn, &format!("pstb{mode}{peer:?}"), &out);
    if matches!(peer, Peer::Contract) {
        assert!(
            all.contains("every documented variable of a controller (backup slot) is set"),
            "{all}"
        );
    }
    let s = summary(&out);
    assert_eq!(s["pass"], true, "{all}");
    // Nothing but the two switches: no loss, no failsafe, a clean start.
    let faults = s["faults"].as_array().unwrap();
    assert!(
        faults.len() == 2
            && faults
                .iter()
                .all(|f| f.as_str().unwrap().contains("(scheduled)")),
        "{faults:?}"
    );
    let sw = s["switches"].as_array().unwrap();
    assert_eq!(sw.len(), 2, "{sw:?}");
    assert_eq!(sw[0]["to"], "backup");
    assert_eq!(sw[1]["to"], "primary");
    let ticks: Vec<u64> = sw.iter().map(|w| w["tick"].as_u64().unwrap()).collect();
    let usual = largest_tick_change_deg(&out, &ticks);
    for w in sw {
        assert_eq!(w["cause"], "scheduled");
        let j = w["elevator_jump_deg"].as_f64().unwrap().abs();
        assert!(
            j <= usual + 1e-9,
            "jump {j} deg at a switch, larger than the largest per-tick change {usual} deg"
        );
    }
    if mode == "lockstep" {
        let h = std::fs::read_to_string(out.join("history.csv")).unwrap();
        assert!(
            h == plain_hold(),
            "{peer:?} standby: the lockstep history differs from the built-in hold's"
        );
    }
    println!(
        "{peer:?} standby, {mode}: 2 switches, largest per-tick elevator change {usual:.2e} deg"
    );
}

#[test]
fn the_python_helper_is_a_bumpless_standby_in_lockstep() {
    switches_there_and_back(Peer::Python, "lockstep");
}

#[test]
fn the_native_helper_is_a_bumpless_standby_in_lockstep() {
    switches_there_and_back(Peer::Native, "lockstep");
}

#[test]
fn a_contract_only_peer_is_a_bumpless_standby_in_lockstep() {
    switches_there_and_back(Peer::Contract, "lockstep");
}

#[test]
fn the_python_helper_is_a_bumpless_standby_in_real_time() {
    switches_there_and_back(Peer::Python, "realtime");
}

#[test]
fn the_native_helper_is_a_bumpless_standby_in_real_time() {
    switches_there_and_back(Peer::Native, "realtime");
}

#[test]
fn a_contract_only_peer_is_a_bumpless_standby_in_real_time() {
    switches_there_and_back(Peer::Contract, "realtime");
}

/// `kill -9` of a process primary at 20 s of a lockstep hold: the standby (`backup`)
/// takes over at once; the flight passes with that one fault.
fn kill_process_primary(primary: Peer, backup: Option<Peer>) {
    if !python_ready() {
        return;
    }
    let _serial = ghv_e2e::serial();
    std::env::set_var("GHV_BUS_NATIVE", native_library());
    let d = tmp(&format!("pstb-kill-{primary:?}"));
    let scn = pair(
        &d,
        Some(primary),
        backup,
        "lockstep",
        60.0,
        "[criteria]\nmax_faults = 2\n",
    );
    let pfx = prefix(&format!("pstbk{primary:?}"));
    let out = d.join("out");
    let mut f = Flight::start(&scn, &pfx, &out, &[]);
    f.wait_line("clock started", Duration::from_secs(60));
    let pid = f.pid_of("controller");
    let (_, at_s) = kill_at_sim_time(&pfx, pid, 20.0, Duration::from_secs(60));
    // `ghv run` ends with the killed process's status; the flight itself passes.
    let (_, all) = f.finish();
    assert!(all.contains("killed by signal 9"), "{all}");
    let s = summary(&out);
    assert_eq!(s["pass"], true, "{all}");
    let sw = s["switches"].as_array().unwrap();
    assert_eq!(sw.len(), 1, "{sw:?}");
    assert_eq!(
        (&sw[0]["to"], &sw[0]["cause"]),
        (&"backup".into(), &"lost".into())
    );
    let t = sw[0]["t_s"].as_f64().unwrap();
    assert!(
        t >= at_s - 0.02 && t <= at_s + 1.0,
        "switch at {t} s, kill at {at_s} s"
    );
    // The same law in both slots: the handover leaves no trace in the history.
    let h = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert!(
        h == plain_hold(),
        "the history differs from the plain hold's"
    );
    assert!(services_under(bus_config(), &pfx).unwrap().is_empty());
}

#[test]
fn killing_a_python_primary_hands_over_to_the_built_in_standby() {
    kill_process_primary(Peer::Python, None);
}

#[test]
fn killing_a_native_primary_hands_over_to_a_contract_only_standby() {
    kill_process_primary(Peer::Native, Some(Peer::Contract));
}

#[test]
fn the_contract_peer_refuses_to_start_without_a_documented_variable() {
    if !python_ready() {
        return;
    }
    let o = Command::new("python3")
        .arg(workspace().join("tests/peers/contract_peer.py"))
        .env_clear()
        .env("PATH", std::env::var_os("PATH").unwrap_or_default())
        .env("GHV_ROLE", "controller")
        .env("GHV_SLOT", "backup")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("documented variables not set: GHV_ROLE_CODE, GHV_COMMAND_TOPIC"),
        "{e}"
    );
}
