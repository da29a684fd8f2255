//! Real-time benchmark: the process set in real-time mode against the machine's own timer
//! floor, in interleaved rounds (`cargo bench -p ghv --bench realtime -- [--seconds N]
//! [--rounds R]`; defaults 60 s, 2 rounds).
//!
//! The floor is two bare loops in their own processes, at 1 kHz and 100 Hz (the plant's and
//! the bus's rates), that only sleep to absolute deadlines with the same sleep, scheduling
//! (the scenario's SCHED_FIFO priority, 1 ns timer slack) and statistics as the nodes. Whatever late wake-ups the
//! bare loops see, the OS and the host impose on any process on this machine; the nodes'
//! count beyond that is ours.

use ghv_nodes::node::rt::{LoopStats, LoopSummary};
use std::process::Command;

fn arg(name: &str) -> Option<String> {
    std::env::args().skip_while(|a| a != name).nth(1)
}

/// The bare loop, run in a child process: `--bare-hz HZ --seconds N --priority P`; prints
/// its summary.
fn bare(rate_hz: u32, seconds: f64, priority: i32) {
    ghv_sys::set_min_timer_slack();
    if priority > 0 {
        if let Err(e) = ghv_sys::set_fifo_priority(priority) {
            eprintln!("warning: SCHED_FIFO refused ({e}); bare loop at normal priority");
        }
    }
    let period_ns = 1_000_000_000 / u64::from(rate_hz);
    let n = (seconds * f64::from(rate_hz)) as u64;
    let mut stats = LoopStats::new("bare", f64::from(rate_hz), n as usize);
    let epoch = ghv_sys::monotonic_ns() + 2_000_000;
    for j in 0..n {
        let deadline = epoch + j * period_ns;
        ghv_sys::sleep_until_ns(deadline);
        stats.woke(deadline, ghv_sys::monotonic_ns());
        stats.finished(deadline + period_ns, ghv_sys::monotonic_ns());
    }
    println!(
        "{}",
        serde_json::to_string(&stats.summary()).expect("summary serializes")
    );
}

fn line(who: &str, s: &LoopSummary) {
    println!(
        "  {who:<28} {:>5} Hz  overruns {:>6} (own work {:>4}, late wake-ups {:>6})  jitter p50 {:>7.1} us  p99 {:>8.1} us  max {:>9.1} us",
        s.rate_hz, s.overruns, s.work_overruns, s.late_wakeups, s.jitter_p50_us, s.jitter_p99_us, s.jitter_max_us
    );
}

fn main() {
    let seconds: f64 = arg("--seconds")
        .and_then(|v| v.parse().ok())
        .unwrap_or(60.0_f64)
        .max(1.0);
    if let Some(hz) = arg("--bare-hz").and_then(|v| v.parse().ok()) {
        let priority = arg("--priority").and_then(|v| v.parse().ok()).unwrap_or(0);
        bare(hz, seconds, priority);
        return;
    }
    let rounds: usize = arg("--rounds")
        .and_then(|v| v.parse().ok())
        .unwrap_or(2)
        .max(1);
    let base = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/scenarios/realtime_10min.toml"
    );
    let text = std::fs::read_to_string(base).expect("read the real-time scenario");
    let mut doc: toml::Table = text.parse().expect("the shipped scenario parses");
    doc.insert("duration_s".into(), toml::Value::Float(seconds));
    doc.insert("name".into(), toml::Value::String("realtime_bench".into()));
    let dir = std::env::temp_dir().join(format!("ghv-rt-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scn = dir.join("realtime_bench.toml");
    std::fs::write(&scn, toml::to_string(&doc).expect("toml")).expect("write scenario");
    // The bare loops run at the nodes' priority, read from the scenario as they read it.
    let priority = ghv_flight::scenario::Scenario::load(&scn)
        .expect("the bench scenario loads")
        .cpu
        .realtime_priority
        .to_string();
    let me = std::env::current_exe().expect("own path");
    let ghv = env!("CARGO_BIN_EXE_ghv");
    println!("real time, {seconds} s per run, {rounds} rounds (bare floor, then the process set)");
    for r in 0..rounds {
        println!("round {}:", r + 1);
        let children: Vec<_> = [1000u32, 100]
            .iter()
            .map(|hz| {
                Command::new(&me)
                    .args([
                        "--bare-hz",
                        &hz.to_string(),
                        "--seconds",
                        &seconds.to_string(),
                        "--priority",
                        &priority,
                    ])
                    .stdout(std::process::Stdio::piped())
                    .spawn()
                    .expect("spawn the bare loop")
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().expect("bare loop");
            let s: LoopSummary =
                serde_json::from_slice(&o.stdout).expect("bare loop prints its summary");
            line("bare loop (machine floor)", &s);
        }
        let out = dir.join(format!("run{r}"));
        let o = Command::new(ghv)
            .args([
                "run",
                scn.to_str().expect("utf-8 path"),
                "--no-report",
                "--out",
            ])
            .arg(&out)
            .stderr(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .status()
            .expect("run ghv");
        assert!(o.success(), "ghv run failed");
        for role in ["plant", "controller", "guidance"] {
            let p = out.join(format!("realtime_{role}.json"));
            let text = std::fs::read_to_string(&p).expect("realtime summary written");
            let loops: Vec<LoopSummary> = serde_json::from_str(&text).expect("summary parses");
            for s in &loops {
                line(&format!("{role} ({})", s.name), s);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
