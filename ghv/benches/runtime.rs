//! Runtime benchmark: lockstep speed of the process set against the in-process runner on
//! the same scenario, in the same run (`cargo bench -p ghv --bench runtime -- [SCENARIO]`,
//! default `configs/scenarios/bench_700s.toml`). The real-time jitter figure is a plain
//! `ghv run configs/scenarios/realtime_10min.toml` (see docs/bench/runtime.md).

use std::process::Command;
use std::time::Instant;

fn main() {
    let scenario = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .unwrap_or_else(|| {
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../configs/scenarios/bench_700s.toml"
            )
            .to_string()
        });
    let scn = match ghv::scenario::Scenario::load(std::path::Path::new(&scenario)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    let ghv = env!("CARGO_BIN_EXE_ghv");
    let out = std::env::temp_dir().join(format!("ghv-bench-{}", std::process::id()));
    // (whole command wall, flight wall from clock start to the end as `ghv run` prints it)
    let timed = |extra: &[&str]| -> (f64, f64) {
        let t0 = Instant::now();
        let o = Command::new(ghv)
            .args([
                "run",
                &scenario,
                "--mode",
                "lockstep",
                "--no-report",
                "--out",
            ])
            .arg(&out)
            .args(extra)
            .stderr(std::process::Stdio::null())
            .output()
            .expect("run ghv");
        let whole = t0.elapsed().as_secs_f64();
        assert!(o.status.success(), "ghv run {extra:?} failed");
        let text = String::from_utf8_lossy(&o.stdout);
        let flight = text
            .split(" s simulated in ")
            .nth(1)
            .and_then(|t| t.split(" s wall").next())
            .and_then(|t| t.trim().parse::<f64>().ok())
            .expect("ghv run prints the flight's wall time");
        (whole, flight)
    };
    let (inproc, inproc_flight) = timed(&["--in-process"]);
    let (multi, multi_flight) = timed(&[]);
    let sim = scn.duration_s;
    println!(
        "lockstep {sim:.0} s, flight only (clock start to end): in-process {inproc_flight:.3} s ({:.0}x), processes {multi_flight:.3} s ({:.0}x), ratio {:.2}",
        sim / inproc_flight,
        sim / multi_flight,
        multi_flight / inproc_flight
    );
    println!(
        "whole command (start-up included): in-process {inproc:.3} s ({:.0}x), processes {multi:.3} s ({:.0}x), ratio {:.2}",
        sim / inproc,
        sim / multi,
        multi / inproc
    );
    let _ = std::fs::remove_dir_all(&out);
}
