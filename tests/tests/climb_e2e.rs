//! The Mach 5 -> 7, 70,000 -> 90,000 ft climb through the real process set: the pass
//! criteria of `summary.json`, the report's files, the disturbed run and the real-time
//! statistics. The gain schedule is built once into the target folder if it is missing.

use ghv_e2e::{ghv_cmd, shipped_scenario as scenario, text, tmp};
use std::path::{Path, PathBuf};
use std::process::Output;

fn schedule() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("climb_e2e_schedule.bin")
}

fn run(scn: &Path, out: &Path, tag: &str, extra: &[&str]) -> (Output, String) {
    let o = ghv_cmd()
        .arg("run")
        .arg(scn)
        .args(["--prefix", &format!("ghvclimb{}{tag}", std::process::id())])
        .arg("--out")
        .arg(out)
        .args(extra)
        .env(controller::schedule::SCHEDULE_ENV, schedule())
        .output()
        .unwrap();
    let t = text(&o);
    (o, t)
}

fn summary(out: &Path) -> serde_json::Value {
    let p = out.join("report/summary.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn check<'a>(s: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    s["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no check {name}"))
}

/// One test, so the schedule is built (if at all) by one process and the flights do not
/// compete for the two cores.
#[test]
fn the_climb_passes_its_criteria_in_lockstep_and_the_report_is_complete() {
    // Nominal climb, 700 s, lockstep, four processes.
    let out = tmp("nominal");
    let (o, text) = run(
        &scenario("climb_m5_m7.toml"),
        &out,
        "n",
        &["--require-pass"],
    );
    assert!(o.status.success(), "{text}");
    assert!(text.contains("pass criteria: PASS"), "{text}");
    assert!(text.contains("report: "), "{text}");
    let s = summary(&out);
    assert_eq!(s["pass"], true, "{s}");
    for c in s["checks"].as_array().unwrap() {
        assert_eq!(c["evaluated"], true, "{c}");
        assert_eq!(c["pass"], true, "{c}");
    }
    // The criteria of the issue, read back as numbers.
    let v = |n: &str| check(&s, n)["value"].as_f64().unwrap();
    assert!(v("alt_overshoot_pct") <= 2.0);
    assert!(v("mach_overshoot_pct") <= 2.0);
    assert!(v("settled_mach_error") < 0.01);
    assert!(v("settled_alt_error_ft") < 100.0);
    assert!(v("max_abs_beta_deg") < 0.1);
    assert!(v("max_abs_phi_deg") < 1.0);
    assert_eq!(v("saturation"), 0.0);
    assert!(v("weight_vs_fuel_flow") < 1.0);
    let m = &s["metrics"];
    assert!((m["final_mach"].as_f64().unwrap() - 7.0).abs() < 0.01);
    assert!((m["final_alt_ft"].as_f64().unwrap() - 90_000.0).abs() < 100.0);
    assert!(m["fuel_burnt_lb"].as_f64().unwrap() > 1000.0);
    assert!(m["lateral_drift_ft"].as_f64().unwrap().is_finite());
    assert_eq!(s["samples"], 70_001);
    assert!(out.join("run.mcap").exists());
    for p in s["plots"].as_array().unwrap() {
        let f = out.join("report").join(p.as_str().unwrap());
        let bytes = std::fs::read(&f).unwrap();
        assert!(
            bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000,
            "{}",
            f.display()
        );
    }
    for name in [
        "outer_loop.png",
        "inner_loop.png",
        "surfaces.png",
        "schedule_path.png",
    ] {
        assert!(
            s["plots"].as_array().unwrap().iter().any(|p| p == name),
            "{name}"
        );
    }
    let md = std::fs::read_to_string(out.join("report/summary.md")).unwrap();
    assert!(md.starts_with("# climb_m5_m7 — PASS"), "{md}");
    // `ghv report` rebuilds the same verdict from the log alone.
    let again = out.join("again");
    let o = ghv_cmd()
        .arg("report")
        .arg(&out)
        .arg("--scenario")
        .arg(scenario("climb_m5_m7.toml"))
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(again.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s2["checks"], s["checks"]);
    assert_eq!(s2["metrics"], s["metrics"]);

    // The disturbed run: stable, inside the envelope, spectra against the nominal twin.
    let out = tmp("disturbed");
    let (o, text) = run(&scenario("climb_m5_m7_disturbed.toml"), &out, "d", &[]);
    assert!(o.status.success(), "{text}");
    let s = summary(&out);
    assert_eq!(s["disturbed"], true);
    assert_eq!(check(&s, "finite")["pass"], true, "{s}");
    assert_eq!(check(&s, "envelope")["pass"], true, "{s}");
    let spectra = s["spectra"].as_array().unwrap();
    let phi = spectra.iter().find(|b| b["signal"] == "phi (deg)").unwrap();
    let run_band = phi["run"][1].as_f64().unwrap();
    let nominal_band = phi["nominal"][1].as_f64().unwrap();
    // The disturbance is what the spectra show: far more 0.2-4 Hz roll than the nominal.
    assert!(run_band > 100.0 * nominal_band, "{phi}");
    // Seeded: the in-process runner draws the same noise and flies the same history.
    let ip = tmp("disturbed_ip");
    let (o, text) = run(
        &scenario("climb_m5_m7_disturbed.toml"),
        &ip,
        "di",
        &["--in-process", "--no-report"],
    );
    assert!(o.status.success(), "{text}");
    assert!(
        std::fs::read(ip.join("history.csv")).unwrap()
            == std::fs::read(out.join("history.csv")).unwrap(),
        "disturbed multi-process and in-process histories differ"
    );

    // Real time: a short climb start, with its loop statistics in the summary.
    let out = tmp("realtime");
    let short = out.join("short.toml");
    let text = std::fs::read_to_string(scenario("climb_m5_m7.toml"))
        .unwrap()
        .replace("duration_s = 700.0", "duration_s = 15.0")
        .replace("start_s = 10.0", "start_s = 2.0");
    std::fs::write(&short, text).unwrap();
    let (o, text) = run(&short, &out, "r", &["--mode", "realtime"]);
    assert!(o.status.success(), "{text}");
    let s = summary(&out);
    assert_eq!(s["mode"], "realtime");
    assert!(s["realtime"].is_object(), "{s}");
    assert_eq!(check(&s, "finite")["pass"], true);
    // 15 s is too short to judge settling: reported, not failed.
    assert_eq!(check(&s, "settled_alt_error_ft")["evaluated"], false);
}
