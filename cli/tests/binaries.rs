//! The two executables of this package as a user first meets them: their versions, their
//! refusal of a bad command line, and the shipped scenarios passing `ghv scenario check`.
//!
//! Being integration tests of this package, these also make `cargo test --workspace`
//! build `target/<profile>/ghv` and `ghv-node` before any test runs, which the end-to-end
//! suite (`tests/`, another package) starts by path.

use std::path::Path;
use std::process::Command;

fn ghv() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ghv"))
}

fn ghv_node() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ghv-node"))
}

#[test]
fn both_binaries_report_the_workspace_version() {
    for (name, mut cmd) in [("ghv", ghv()), ("ghv-node", ghv_node())] {
        let out = cmd.arg("--version").output().expect("starts");
        assert!(out.status.success(), "{name} --version failed");
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            text.trim(),
            format!("{name} {}", env!("CARGO_PKG_VERSION")),
            "{name} --version"
        );
    }
}

#[test]
fn an_unknown_subcommand_or_role_is_refused_with_exit_status_2() {
    for (name, mut cmd, arg) in [
        ("ghv", ghv(), "fly-me-to-the-moon"),
        ("ghv-node", ghv_node(), "autopilot"),
    ] {
        let out = cmd.arg(arg).output().expect("starts");
        assert_eq!(out.status.code(), Some(2), "{name} {arg}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.lines().next().is_some_and(|l| l.contains(arg)),
            "{name} {arg}: the first stderr line names the argument: {err}"
        );
    }
}

#[test]
fn every_shipped_scenario_passes_scenario_check() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("configs/scenarios")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "shipped scenarios: {files:?}");
    let out = ghv()
        .arg("scenario")
        .arg("check")
        .args(&files)
        .output()
        .expect("starts");
    assert!(
        out.status.success(),
        "ghv scenario check: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}
