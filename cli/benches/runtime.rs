//! Runtime benchmark: lockstep speed of the process set against the in-process runner on
//! the same scenario, in interleaved rounds (`cargo bench -p ghv --bench runtime -- [SCENARIO]
//! [--rounds N]`; default `configs/scenarios/bench_700s.toml`, 5 rounds). The real-time jitter figure is a plain
//! `ghv run configs/scenarios/realtime_10min.toml` (see docs/bench/runtime.md).

use std::process::Command;
use std::time::Instant;

/// One round: in-process flight, processes flight, in-process command, processes command (s).
type Round = (f64, f64, f64, f64);

fn main() {
    // The first argument that is neither a flag nor a flag's value (`--rounds N`).
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scenario = args
        .iter()
        .enumerate()
        .find(|(i, a)| !a.starts_with('-') && (*i == 0 || args[i - 1] != "--rounds"))
        .map(|(_, a)| a.clone())
        .unwrap_or_else(|| {
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../configs/scenarios/bench_700s.toml"
            )
            .to_string()
        });
    // `cargo bench` runs in the package folder; accept paths from the workspace root too.
    let scenario = if std::path::Path::new(&scenario).exists() {
        scenario
    } else {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../");
        format!("{root}{scenario}")
    };
    let scn = match ghv_flight::scenario::Scenario::load(std::path::Path::new(&scenario)) {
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
    // Interleaved rounds: the machine's load drifts, so each round's ratio compares runs
    // made seconds apart, and the medians summarize.
    let rounds: usize = std::env::args()
        .skip_while(|a| a != "--rounds")
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(5)
        .max(1);
    let sim = scn.duration_s;
    let mut rows = Vec::with_capacity(rounds);
    for r in 0..rounds {
        let (inproc, inproc_flight) = timed(&["--in-process"]);
        let (multi, multi_flight) = timed(&[]);
        println!(
            "round {}: flight only (clock start to end): in-process {inproc_flight:.3} s ({:.0}x), processes {multi_flight:.3} s ({:.0}x), ratio {:.2}; whole command {inproc:.3} s / {multi:.3} s",
            r + 1,
            sim / inproc_flight,
            sim / multi_flight,
            multi_flight / inproc_flight
        );
        rows.push((inproc_flight, multi_flight, inproc, multi));
    }
    let median = |f: &dyn Fn(&Round) -> f64| {
        let mut v: Vec<f64> = rows.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mi, mm) = (median(&|r| r.0), median(&|r| r.1));
    let ratio = median(&|r| r.1 / r.0);
    let (lo, hi) = rows.iter().fold((f64::MAX, 0.0f64), |(lo, hi), r| {
        (lo.min(sim / r.1), hi.max(sim / r.1))
    });
    println!(
        "lockstep {sim:.0} s, {rounds} rounds, medians: in-process {mi:.3} s ({:.0}x), processes {mm:.3} s ({:.0}x, range {lo:.0}-{hi:.0}x), ratio {ratio:.2}",
        sim / mi,
        sim / mm
    );
    println!(
        "whole command (start-up included), medians: in-process {:.3} s, processes {:.3} s",
        median(&|r| r.2),
        median(&|r| r.3)
    );
    let _ = std::fs::remove_dir_all(&out);
}
