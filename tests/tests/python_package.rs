//! The Python package a user installs: a fresh venv, `pip install ./bindings/python`
//! (maturin builds the native helper's extension from `bindings/python-native` into the
//! package, pip brings `iceoryx2`), and `examples/python_lqr` flown with the venv's own
//! `python`, no `PYTHONPATH`: through the pure-Python helper and the native one, in
//! lockstep (the built-in `lqr-point`'s history byte for byte) and in real time (the
//! Python controller's loop statistics in `realtime.json`).
//!
//! Needs `python3 -m venv` and access to PyPI (maturin, iceoryx2) or a local pip cache;
//! under CI (`CI` set) their absence fails, elsewhere the test says it is skipped.

use ghv_e2e::{ghv, ghv_cmd, prefix, text, tmp, workspace};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The target folder this test binary was built in, for maturin to reuse.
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

/// A fresh venv with the package installed from the repository, or `None` (skipped).
fn venv() -> Option<PathBuf> {
    let v = tmp("pypkg").join("V");
    let made = Command::new("python3")
        .arg("-m")
        .arg("venv")
        .arg(&v)
        .output();
    if !made.as_ref().is_ok_and(|o| o.status.success()) {
        assert!(
            std::env::var_os("CI").is_none(),
            "python3 -m venv fails: {made:?}"
        );
        println!("skipped: python3 -m venv is not available");
        return None;
    }
    let o = Command::new(v.join("bin/pip"))
        .args(["install", "--disable-pip-version-check", "--quiet"])
        .arg(workspace().join("bindings/python"))
        .env("CARGO_TARGET_DIR", target_dir())
        .env_remove("PYTHONPATH")
        .output()
        .unwrap();
    if !o.status.success() {
        let t = text(&o);
        assert!(
            std::env::var_os("CI").is_none(),
            "pip install ./bindings/python: {t}"
        );
        println!("skipped: pip install ./bindings/python failed (no PyPI here?): {t}");
        return None;
    }
    Some(v)
}

/// `examples/python_lqr/hold_m6_python.toml` started by the venv's `python` (and the
/// `--native` flag for the native helper), in `mode`.
fn scenario(dir: &Path, python: &Path, native: bool, mode: &str, duration_s: f64) -> PathBuf {
    let ex = workspace().join("examples/python_lqr");
    let t = std::fs::read_to_string(ex.join("hold_m6_python.toml")).unwrap();
    let cmd = format!(
        "command = [{:?}, \"controller.py\"{}, \"--ghv\", {:?}]",
        python.display().to_string(),
        if native { ", \"--native\"" } else { "" },
        ghv().display().to_string()
    );
    let t = t
        .replace(
            "command = [\"python3\", \"controller.py\", \"--ghv\", \"../../target/release/ghv\"]",
            &cmd,
        )
        .replace(
            "cwd = \".\"",
            &format!("cwd = {:?}", ex.display().to_string()),
        )
        .replace(
            "env = { PYTHONPATH = \"../../bindings/python\", PYTHONDONTWRITEBYTECODE = \"1\" }",
            "env = { PYTHONDONTWRITEBYTECODE = \"1\" }",
        )
        .replace("duration_s = 60.0", &format!("duration_s = {duration_s:?}"))
        .replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""));
    assert!(t.contains(&cmd) && !t.contains("PYTHONPATH"), "{t}");
    let p = dir.join(format!(
        "{}_{mode}.toml",
        if native { "native" } else { "pure" }
    ));
    std::fs::write(&p, t).unwrap();
    p
}

fn fly(scn: &Path, out: &Path, tag: &str, extra: &[&str]) -> String {
    let o = ghv_cmd()
        .arg("run")
        .arg(scn)
        .args(["--prefix", &prefix(tag), "--out"])
        .arg(out)
        .args(extra)
        .env_remove("PYTHONPATH")
        .env_remove("GHV_BUS_NATIVE")
        .output()
        .unwrap();
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    all
}

#[test]
fn the_installed_package_flies_the_example_with_the_venvs_python() {
    let Some(v) = venv() else { return };
    let python = v.join("bin/python");
    let d = tmp("pypkg-fly");
    // Installed, not borrowed from the checkout: the package and its extension are the
    // venv's.
    let o = Command::new(&python)
        .args([
            "-c",
            "import ghv_bus, ghv_bus.ghv_bus_native as n, ghv_bus.native as nat; print(ghv_bus.__file__); print(nat.load().__file__)",
        ])
        .current_dir(&d)
        .env_remove("PYTHONPATH")
        .output()
        .unwrap();
    let where_ = text(&o);
    assert!(o.status.success(), "{where_}");
    assert!(
        where_.lines().all(|l| l.starts_with(v.to_str().unwrap())),
        "{where_}"
    );
    fly(
        &workspace().join("configs/scenarios/hold_m6.toml"),
        &d.join("builtin"),
        "pypkgb",
        &["--no-report"],
    );
    let builtin = std::fs::read(d.join("builtin/history.csv")).unwrap();
    for native in [false, true] {
        let tag = if native { "native" } else { "pure" };
        let out = d.join(tag);
        let all = fly(
            &scenario(&d, &python, native, "lockstep", 60.0),
            &out,
            &format!("pypkg{tag}"),
            &["--no-report"],
        );
        if native {
            assert!(
                all.contains("ready: controller python (ghv_bus_native)"),
                "{all}"
            );
        }
        assert!(
            std::fs::read(out.join("history.csv")).unwrap() == builtin,
            "{tag}: the lockstep history differs from the built-in lqr-point's"
        );
    }
    // Real time: the Python controller's loop statistics land in realtime.json.
    let out = d.join("rt");
    let all = fly(
        &scenario(&d, &python, false, "realtime", 5.0),
        &out,
        "pypkgrt",
        &[],
    );
    let rt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("realtime.json")).unwrap()).unwrap();
    let c = &rt["controller"][0];
    assert_eq!(c["name"], "controller (python)", "{rt}\n{all}");
    assert!(c["iterations"].as_u64().unwrap() >= 450, "{c}");
    assert!(
        all.contains("realtime controller: controller (python) loop at 100 Hz"),
        "{all}"
    );
}
