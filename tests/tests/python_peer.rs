//! A controller written in Python from the bus contract alone (`examples/python_lqr`,
//! through `bindings/python/ghv_bus`) flies the Mach 6 hold in place of the built-in
//! `lqr-point`: in lockstep its history equals the built-in controller's bit for bit, through
//! the pure-Python helper and through the native one (`ghv_bus.native`, the runtime's
//! controller node hosting `step`). A `step` that raises under the native helper ends the
//! controller with one line naming the exception; the plant flies on in its failsafe and
//! nothing is left in shared memory.
//!
//! Needs Python with `iceoryx2==0.10.0` and `numpy` (`.ci/run` installs them). Without
//! them the test fails under CI (`CI` set) and says it is skipped otherwise.

use bus_transport::{bus_config, services_under};
use ghv_e2e::{ghv_cmd, prefix, text, tmp, workspace};
use ghv_flight::scenario::HOLD_SCENARIO;
use std::process::Command;

/// The `ghv_bus_native` extension of this build: every build writes it to `deps/` (`cargo
/// test --workspace` builds the library for its doctests), `cargo build` also links it
/// beside the binaries; `deps/` is the newest.
fn native_library() -> std::path::PathBuf {
    let me = std::env::current_exe().expect("own path");
    let deps = me.parent().expect("target/<profile>/deps");
    let found = [
        deps.join("libghv_bus_native.so"),
        deps.join("../libghv_bus_native.so"),
    ]
    .into_iter()
    .find(|p| p.is_file());
    found.unwrap_or_else(|| {
        panic!(
            "libghv_bus_native.so is in neither {} nor its parent: build the workspace (`cargo build --release`)",
            deps.display()
        )
    })
}

/// Whether python3 with iceoryx2 and numpy is here (required under CI).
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

#[test]
fn the_python_lqr_controller_flies_the_hold_bit_identical_to_the_built_in_one() {
    if !python_ready() {
        return;
    }
    let root = workspace();
    let d = tmp("pypeer");
    let fly = |scn: &str, tag: &str| {
        let out = d.join(tag);
        let o = ghv_cmd()
            .env("GHV_BUS_NATIVE", native_library())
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
    let (native, native_log) = fly("examples/python_lqr/hold_m6_python_native.toml", "pynative");
    assert!(
        native_log.contains("ready: controller python (ghv_bus_native)"),
        "the native helper flew it: {native_log}"
    );
    assert!(
        builtin == native,
        "the native helper's history differs from the built-in lqr-point's"
    );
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

#[test]
fn a_step_that_raises_under_the_native_helper_ends_the_controller_with_one_line() {
    if !python_ready() {
        return;
    }
    let root = workspace();
    let d = tmp("pyraise");
    let script = d.join("raises.py");
    std::fs::write(
        &script,
        "from ghv_bus import native\n\
         def step(m, r):\n    \
             if m.source_seq == 100:\n        raise ValueError('boom at tick 100')\n    \
             return (0.0, -7.0, 0.0, 0.2)\n\
         native.run_controller(step)\n",
    )
    .unwrap();
    let scn = d.join("scenario.toml");
    let table = format!(
        "kind = \"process\"\ncommand = [\"python3\", \"{}\"]\nenv = {{ PYTHONPATH = \"{}\" }}",
        script.display(),
        root.join("bindings/python").display()
    );
    std::fs::write(
        &scn,
        HOLD_SCENARIO
            .replace("duration_s = 60.0", "duration_s = 3.0")
            .replace("kind = \"lqr-point\"", &table),
    )
    .unwrap();
    let pfx = prefix("pyraise");
    let o = ghv_cmd()
        .env("GHV_BUS_NATIVE", native_library())
        .arg("run")
        .arg(&scn)
        .args(["--no-report", "--prefix", &pfx, "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    let all = text(&o);
    assert!(!o.status.success(), "{all}");
    let errors: Vec<&str> = all
        .lines()
        .filter(|l| l.starts_with("[controller] error: "))
        .collect();
    assert_eq!(errors.len(), 1, "{all}");
    assert!(
        errors[0].contains("step raised ValueError: boom at tick 100"),
        "{all}"
    );
    assert!(
        all.contains("controller (pid") && all.contains("failed with exit code 1"),
        "{all}"
    );
    // The plant flew to the end without it (its failsafe), the history is whole.
    let h = std::fs::read_to_string(d.join("out/history.csv")).unwrap();
    assert_eq!(h.lines().count(), 302, "{all}");
    let left = services_under(bus_config(), &pfx).unwrap();
    assert!(left.is_empty(), "left in shared memory: {left:?}");
}
