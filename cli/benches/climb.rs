//! The main job's benchmark (issue 7): wall time of the README's first command (`ghv run`,
//! the embedded climb_m5_m7 scenario, report included; cargo build excluded) without and with
//! the gain schedule already built, and the lockstep speed-up of the 700 s flight, with the
//! in-process runner alongside, all in one run:
//! `cargo bench -p ghv --bench climb`.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

fn flight(summary: &Path) -> (f64, f64, bool) {
    let text = std::fs::read_to_string(summary).expect("summary.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("summary.json parses");
    (
        v["wall_s"].as_f64().unwrap_or(f64::NAN),
        v["speedup"].as_f64().unwrap_or(f64::NAN),
        v["pass"].as_bool().unwrap_or(false),
    )
}

fn main() {
    let ghv = env!("CARGO_BIN_EXE_ghv");
    let dir = std::env::temp_dir().join(format!("ghv-bench-climb-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("bench folder");
    let schedule = dir.join("schedule.bin");
    let timed = |extra: &[&str]| -> f64 {
        let t0 = Instant::now();
        let st = Command::new(ghv)
            .arg("run")
            .args(extra)
            .arg("--out")
            .arg(dir.join("out"))
            .current_dir(&dir)
            .env("GHV_SCHEDULE", &schedule)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .expect("run ghv");
        assert!(st.success(), "ghv run {extra:?} failed");
        t0.elapsed().as_secs_f64()
    };
    let cold = timed(&[]);
    let (cold_flight, _, _) = flight(&dir.join("out/report/summary.json"));
    let warm = timed(&[]);
    let (warm_flight, warm_x, pass) = flight(&dir.join("out/report/summary.json"));
    let inproc = timed(&["--in-process"]);
    let (ip_flight, ip_x, _) = flight(&dir.join("out/report/summary.json"));
    println!("default command (climb_m5_m7, 700 s, lockstep, 4 processes, report), pass = {pass}:");
    println!("  without the schedule: {cold:.2} s wall (flight {cold_flight:.2} s)");
    println!("  with the schedule:    {warm:.2} s wall (flight {warm_flight:.2} s, {warm_x:.1}x real time)");
    println!("  in-process baseline:  {inproc:.2} s wall (flight {ip_flight:.2} s, {ip_x:.1}x real time)");
    println!(
        "  schedule build and check: {:.2} s; report and start-up: {:.2} s; processes / in-process flight: {:.2}",
        cold - warm,
        warm - warm_flight,
        warm_flight / ip_flight
    );
    let _ = std::fs::remove_dir_all(&dir);
}
