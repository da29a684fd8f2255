//! A Rust controller in its own crate, outside the workspace (`examples/rust_controller`,
//! on the `ghv-sdk` crate): built by its own `cargo build`, flown by its shipped scenario
//! through `kind = "process"`. In lockstep its history equals the built-in `lqr-point`'s
//! byte for byte; in real time it passes with the node's real-time statistics; as the hot
//! standby it takes over when the primary is killed.
//!
//! The example is built once per test binary, into the workspace's own target folder
//! (`CARGO_TARGET_DIR`), so it reuses what the suite compiled.

use ghv_e2e::{ghv_cmd, kill_at_sim_time, prefix, text, tmp, workspace, Flight};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The target folder this test binary was built in (`target/<profile>/deps/..`).
fn target_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(d);
    }
    let me = std::env::current_exe().unwrap();
    me.parent()
        .unwrap()
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Builds the example (once) with the same target folder, and sets it for the flights'
/// `cargo run`.
fn build_example() {
    static BUILT: std::sync::OnceLock<()> = std::sync::OnceLock::new();
    BUILT.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let o = Command::new(cargo)
            .args(["build", "--release", "--manifest-path"])
            .arg(workspace().join("examples/rust_controller/Cargo.toml"))
            .env("CARGO_TARGET_DIR", target_dir())
            .output()
            .unwrap();
        assert!(o.status.success(), "building the example: {}", text(&o));
    });
    std::env::set_var("CARGO_TARGET_DIR", target_dir());
}

fn fly(scn: &Path, out: &Path, tag: &str, extra: &[&str]) -> String {
    let o = ghv_cmd()
        .arg("run")
        .arg(scn)
        .args(["--prefix", &prefix(tag), "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    all
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report/summary.json")).unwrap())
        .unwrap()
}

/// The example's scenario with `(from, to)` replacements, written to `dir` (its `cwd`
/// made absolute).
fn example_scenario(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let ex = workspace().join("examples/rust_controller");
    let mut t = std::fs::read_to_string(ex.join("scenario.toml")).unwrap();
    t = t.replace(
        "cwd = \".\"",
        &format!("cwd = {:?}", ex.display().to_string()),
    );
    for (a, b) in edits {
        assert!(t.contains(a), "{a}");
        t = t.replace(a, b);
    }
    let p = dir.join("scenario.toml");
    std::fs::write(&p, t).unwrap();
    p
}

#[test]
fn the_out_of_tree_controller_flies_the_hold_byte_identical_to_the_built_in_law() {
    let _serial = ghv_e2e::serial();
    build_example();
    let d = tmp("rustctl");
    // The shipped scenario as it is, from the repository.
    let scn = workspace().join("examples/rust_controller/scenario.toml");
    let all = fly(&scn, &d.join("ext"), "rcext", &[]);
    assert!(all.contains("pass criteria: PASS"), "{all}");
    assert!(
        all.contains("ready: controller rust_controller (tracking LQR)"),
        "{all}"
    );
    fly(
        &workspace().join("configs/scenarios/hold_m6.toml"),
        &d.join("builtin"),
        "rcbuiltin",
        &["--no-report"],
    );
    let a = std::fs::read(d.join("ext/history.csv")).unwrap();
    let b = std::fs::read(d.join("builtin/history.csv")).unwrap();
    assert!(
        a == b,
        "the external controller's lockstep history differs from the built-in lqr-point's"
    );
}

#[test]
fn the_out_of_tree_controller_flies_in_real_time_with_the_node_statistics() {
    let _serial = ghv_e2e::serial();
    build_example();
    let d = tmp("rustctl-rt");
    let scn = example_scenario(
        &d,
        &[
            ("duration_s = 60.0", "duration_s = 5.0"),
            ("mode = \"lockstep\"", "mode = \"realtime\""),
        ],
    );
    let out = d.join("out");
    let all = fly(&scn, &out, "rcrt", &[]);
    assert_eq!(summary(&out)["pass"], true, "{all}");
    let rt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("realtime.json")).unwrap()).unwrap();
    assert_eq!(rt["controller"][0]["iterations"], 500, "{rt}");
}

#[test]
fn the_out_of_tree_controller_takes_over_as_the_hot_standby() {
    let _serial = ghv_e2e::serial();
    build_example();
    let d = tmp("rustctl-sb");
    // The example in the standby slot, the built-in LQR the primary.
    let scn = example_scenario(
        &d,
        &[
            ("[controller]", "[backup_controller]"),
            (
                "[rates]",
                "[controller]\nkind = \"lqr-point\"\n\n[criteria]\nmax_faults = 2\n\n[rates]",
            ),
        ],
    );
    let pfx = prefix("rcsb");
    let out = d.join("out");
    let mut f = Flight::start(&scn, &pfx, &out, &[]);
    f.wait_line("clock started", Duration::from_secs(60));
    let primary = f.pid_of("controller");
    kill_at_sim_time(&pfx, primary, 20.0, Duration::from_secs(60));
    let (_, all) = f.finish();
    let s = summary(&out);
    assert_eq!(s["pass"], true, "{all}");
    let sw = s["switches"].as_array().unwrap();
    assert_eq!(sw.len(), 1, "{sw:?}");
    assert_eq!(
        (&sw[0]["to"], &sw[0]["cause"]),
        (&"backup".into(), &"lost".into())
    );
    // The same law in both slots: the handover leaves no trace in the history.
    let plain = d.join("plain");
    fly(
        &workspace().join("configs/scenarios/hold_m6.toml"),
        &plain,
        "rcsbplain",
        &["--no-report"],
    );
    assert!(
        std::fs::read(out.join("history.csv")).unwrap()
            == std::fs::read(plain.join("history.csv")).unwrap()
    );
}
