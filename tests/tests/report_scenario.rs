//! A flight's report judges it against the scenario it flew: a disturbed flight with an
//! external controller gets its report with the spectra's noise-free baseline (its nominal
//! twin flown by the same process set), `ghv report RUN` reads the resolved scenario its
//! log records (`--scenario` overrides it and a scenario of another name is said), and a
//! run that holds no scenario is refused with one line.

use ghv_e2e::{ghv_cmd, prefix, text, tmp, workspace};
use std::path::Path;
use std::process::Command;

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

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// `examples/python_lqr/hold_m6_python.toml` with the `[sensors]` table of
/// `climb_m5_m7_disturbed.toml`, written beside the example (its paths are relative).
fn disturbed_python_hold(name: &str) -> std::path::PathBuf {
    let root = workspace();
    let base =
        std::fs::read_to_string(root.join("examples/python_lqr/hold_m6_python.toml")).unwrap();
    let disturbed =
        std::fs::read_to_string(root.join("configs/scenarios/climb_m5_m7_disturbed.toml")).unwrap();
    // From `[sensors]` up to the next table that is not a sensors table.
    let sensors = disturbed[disturbed.find("[sensors]").expect("a [sensors] table")..]
        .lines()
        .take_while(|l| !l.starts_with('[') || l.starts_with("[sensors"))
        .collect::<Vec<_>>()
        .join("\n");
    let text = base
        .replace("name = \"hold_m6_python\"", &format!("name = \"{name}\""))
        .replace("duration_s = 60.0", "duration_s = 30.0");
    let p = tmp("rscn-src").join(format!("{name}.toml"));
    // The example's paths are relative to its folder: keep them working from elsewhere.
    let ex = root.join("examples/python_lqr");
    let text = text
        .replace(
            "cwd = \".\"",
            &format!("cwd = {:?}", ex.display().to_string()),
        )
        .replace(
            "\"../../target/release/ghv\"",
            &format!("{:?}", ghv_e2e::ghv().display().to_string()),
        )
        .replace(
            "PYTHONPATH = \"../../bindings/python\"",
            &format!(
                "PYTHONPATH = {:?}",
                root.join("bindings/python").display().to_string()
            ),
        );
    std::fs::write(&p, format!("{text}\n{sensors}\n")).unwrap();
    p
}

#[test]
fn a_disturbed_flight_with_a_process_controller_gets_its_report_and_baseline() {
    if !python_ready() {
        return;
    }
    let d = tmp("rscn");
    let scn = disturbed_python_hold("hold_m6_python_disturbed");
    let out = d.join("out");
    let o = ghv_cmd()
        .arg("run")
        .arg(&scn)
        .args(["--prefix", &prefix("rscn"), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    let s = summary(&out.join("report"));
    assert_eq!(s["scenario"], "hold_m6_python_disturbed");
    assert_eq!(s["disturbed"], true);
    assert!(s["spectra_note"].is_null(), "{}", s["spectra_note"]);
    let spectra = s["spectra"].as_array().unwrap();
    assert!(!spectra.is_empty());
    for b in spectra {
        assert!(b["nominal"].is_array(), "no baseline for {b}");
    }
    for png in ["psd_outputs.png", "psd_surfaces.png"] {
        assert!(out.join("report").join(png).is_file(), "{png}: {all}");
    }
    // The twin flew the same external controller, noise-free, as its own process set.
    let twin = ghv_flight::scenario::Scenario::load(&out.join("nominal/scenario.toml")).unwrap();
    assert!(twin.controller().process().is_some() && !twin.sensors.is_active());

    // `ghv report RUN` without --scenario: the scenario the log records.
    std::fs::remove_dir_all(out.join("report")).unwrap();
    let o = ghv_cmd().arg("report").arg(&out).output().unwrap();
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    assert!(all.contains("scenario as the log records it"), "{all}");
    let again = summary(&out.join("report"));
    assert_eq!(again["scenario"], "hold_m6_python_disturbed");
    assert_eq!(again["checks"], s["checks"]);
    assert_eq!(again["spectra"], s["spectra"]);

    // --scenario overrides it, and a scenario of another name is said.
    let o = ghv_cmd()
        .arg("report")
        .arg(&out)
        .arg("--scenario")
        .arg(workspace().join("configs/scenarios/hold_m6.toml"))
        .args(["--out"])
        .arg(d.join("other"))
        .arg("--no-twin")
        .output()
        .unwrap();
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    assert!(
        all.contains("--scenario flies `hold_m6`, but the log recorded a flight of `hold_m6_python_disturbed`"),
        "{all}"
    );
    assert_eq!(summary(&d.join("other"))["scenario"], "hold_m6");
}

#[test]
fn a_run_that_holds_no_scenario_is_refused_with_one_line() {
    let d = tmp("rscn-none");
    let log = d.join("run.mcap");
    let cfg = recorder::RecorderConfig::default();
    let mut r = recorder::McapRecorder::create(&log, cfg).unwrap();
    for k in 0..100u64 {
        let st = bus_schema::PlantState {
            seq: k,
            sim_time_ns: k * 10_000_000,
            mach: 6.0,
            alt_ft: 80_000.0,
            ..Default::default()
        };
        r.record_plant_state(&st).unwrap();
    }
    r.finish().unwrap();
    let o = ghv_cmd().arg("report").arg(&d).output().unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(
        e.starts_with("error: ")
            && e.contains("the run holds no scenario")
            && e.contains("--scenario FILE"),
        "{e}"
    );
}

#[test]
fn a_disturbed_report_without_a_twin_says_why_its_spectra_have_no_baseline() {
    let d = tmp("rscn-notwin");
    let scn = d.join("s.toml");
    let text_ = ghv_flight::scenario::HOLD_SCENARIO
        .replace("duration_s = 60.0", "duration_s = 10.0")
        + "\n[sensors]\nseed = 7\n[sensors.channels.q_dps]\nnoise = 0.01\n";
    std::fs::write(&scn, text_).unwrap();
    let out = d.join("out");
    let o = ghv_cmd()
        .arg("run")
        .arg(&scn)
        .args(["--in-process", "--no-twin", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    assert!(
        all.contains("spectra: the spectra have no noise-free baseline"),
        "{all}"
    );
    let s = summary(&out.join("report"));
    assert!(s["spectra_note"].as_str().unwrap().contains("--no-twin"));
    let md = std::fs::read_to_string(out.join("report/summary.md")).unwrap();
    assert!(md.contains("no noise-free baseline"), "{md}");
}
