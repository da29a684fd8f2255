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
    let timed = |extra: &[&str]| -> f64 {
        let t0 = Instant::now();
        let st = Command::new(ghv)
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
            .status()
            .expect("run ghv");
        assert!(st.success(), "ghv run {extra:?} failed");
        t0.elapsed().as_secs_f64()
    };
    // Wall time of the whole command, process start-up included, for both variants.
    let inproc = timed(&["--in-process"]);
    let multi = timed(&[]);
    let sim = scn.duration_s;
    println!(
        "lockstep {sim:.0} s: in-process {inproc:.3} s wall ({:.0}x), processes {multi:.3} s wall ({:.0}x), ratio {:.2}",
        sim / inproc,
        sim / multi,
        multi / inproc
    );
    let _ = std::fs::remove_dir_all(&out);
}
