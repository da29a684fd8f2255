//! A controller written in Python from the bus contract alone (`examples/python_lqr`,
//! through `bindings/python/ghv_bus`) flies the Mach 6 hold in place of the built-in
//! `lqr-point`: in lockstep its history equals the built-in controller's bit for bit.
//!
//! Needs Python with `iceoryx2==0.10.0` and `numpy` (`.ci/run` installs them). Without
//! them the test fails under CI (`CI` set) and says it is skipped otherwise.

use ghv_e2e::{ghv_cmd, prefix, text, tmp, workspace};
use std::process::Command;

#[test]
fn the_python_lqr_controller_flies_the_hold_bit_identical_to_the_built_in_one() {
    let probe = Command::new("python3")
        .args(["-c", "import iceoryx2, numpy"])
        .output();
    if !probe.map(|o| o.status.success()).unwrap_or(false) {
        assert!(
            std::env::var_os("CI").is_none(),
            "python3 with iceoryx2 and numpy is needed in CI"
        );
        println!("skipped: python3 with iceoryx2==0.10.0 and numpy not found");
        return;
    }
    let root = workspace();
    let d = tmp("pypeer");
    let fly = |scn: &str, tag: &str| {
        let out = d.join(tag);
        let o = ghv_cmd()
            .arg("run")
            .arg(root.join(scn))
            .args(["--no-report", "--prefix", &prefix(tag), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{scn}: {}", text(&o));
        (
            std::fs::read_to_string(out.join("history.csv")).unwrap(),
            text(&o),
        )
    };
    let (builtin, _) = fly("configs/scenarios/hold_m6.toml", "pybuiltin");
    let (python, log) = fly("examples/python_lqr/hold_m6_python.toml", "pypython");
    assert!(
        log.contains("[controller]"),
        "the peer's lines reach the log: {log}"
    );
    assert_eq!(builtin.lines().count(), python.lines().count());
    assert!(
        builtin == python,
        "the Python controller's history differs from the built-in lqr-point's"
    );
}
