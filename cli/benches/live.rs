//! The live view's cost to the control loops (`cargo bench -p ghv --bench live --
//! [--seconds N] [--rounds R]`; defaults 30 s, 2 rounds): the climb (the gain schedule,
//! `configs/scenarios/climb_m5_m7.toml` in real time, its first N s) through the process
//! set, in interleaved runs, without a live view, with `--live` and a viewer subscribed to every
//! topic that keeps up (`tests/live/client.py`), and with a viewer that stops reading after
//! 200 messages; each round starts with the next case. Prints each loop's overruns and
//! jitter, and what the viewers lost.

use ghv_nodes::node::rt::LoopSummary;
use std::process::{Command, Stdio};

fn arg(name: &str) -> Option<String> {
    std::env::args().skip_while(|a| a != name).nth(1)
}

/// The value of `--name`, or `default`; a value that does not parse or is below `min` ends
/// the bench with a one-line error.
fn num<T: std::str::FromStr + PartialOrd + std::fmt::Display + Copy>(
    name: &str,
    default: T,
    min: T,
) -> T {
    let Some(v) = arg(name) else { return default };
    match v.parse::<T>() {
        Ok(x) if x >= min => x,
        _ => {
            eprintln!("live bench: {name}: want a number of at least {min}, got `{v}`");
            std::process::exit(2);
        }
    }
}

const TOPICS: &str = "/plant_state,/tf,/measurement,/surface_cmd,/controller_status,/inner_ref,/guidance_cmd,/location,/log";

fn main() {
    let seconds: f64 = num("--seconds", 30.0, 1.0);
    let rounds: usize = num("--rounds", 2, 1);
    let base = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/scenarios/climb_m5_m7.toml"
    );
    let mut doc: toml::Table = std::fs::read_to_string(base)
        .expect("read the real-time scenario")
        .parse()
        .expect("the shipped scenario parses");
    doc.insert("duration_s".into(), toml::Value::Float(seconds));
    doc.insert("name".into(), toml::Value::String("live_bench".into()));
    doc.insert("mode".into(), toml::Value::String("realtime".into()));
    let dir = std::env::temp_dir().join(format!("ghv-live-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scn = dir.join("live_bench.toml");
    std::fs::write(&scn, toml::to_string(&doc).expect("toml")).expect("write scenario");
    let client = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/live/client.py");
    println!("live view cost, real time, {seconds} s per run, {rounds} rounds");
    for r in 0..rounds {
        println!("round {}:", r + 1);
        // Each round starts with another case, so that no case always runs first (the first
        // run of a round measured worst in two sittings).
        const CASES: [&str; 3] = [
            "no live view",
            "--live, a viewer that keeps up",
            "--live, a viewer that stops reading",
        ];
        for k in (0..CASES.len()).map(|i| (i + r) % CASES.len()) {
            let case = CASES[k];
            let out = dir.join(format!("run{r}-{k}"));
            let addr = format!("127.0.0.1:{}", 18765 + k);
            let mut cmd = Command::new(env!("CARGO_BIN_EXE_ghv"));
            cmd.args(["run", scn.to_str().expect("utf-8"), "--no-report", "--out"])
                .arg(&out)
                .stdout(Stdio::null())
                .stderr(Stdio::piped());
            if k > 0 {
                cmd.args(["--live", &addr]);
            }
            let run = cmd.spawn().expect("run ghv");
            let viewer = (k > 0).then(|| {
                let mut c = Command::new("python3");
                c.arg(client)
                    .arg(format!("ws://{addr}"))
                    .arg(TOPICS)
                    .arg(dir.join(format!("viewer{r}-{k}.json")));
                if k == 2 {
                    c.args(["--stop-after", "200"]);
                }
                c.stderr(Stdio::null()).spawn().expect("python3 starts")
            });
            let o = run.wait_with_output().expect("ghv run");
            assert!(o.status.success(), "ghv run failed");
            if let Some(mut v) = viewer {
                let _ = v.kill();
                let _ = v.wait();
            }
            println!("  {case}:");
            for role in ["plant", "controller", "guidance"] {
                let p = out.join(format!("realtime_{role}.json"));
                let text = std::fs::read_to_string(&p).expect("realtime summary written");
                let loops: Vec<LoopSummary> = serde_json::from_str(&text).expect("summary parses");
                for s in &loops {
                    println!(
                        "    {:<26} overruns {:>5} (own work {:>3}, late wake-ups {:>5})  jitter p50 {:>6.1} us  p99 {:>7.1} us  max {:>8.1} us",
                        format!("{role} ({})", s.name),
                        s.overruns, s.work_overruns, s.late_wakeups, s.jitter_p50_us, s.jitter_p99_us, s.jitter_max_us
                    );
                }
            }
            let err = String::from_utf8_lossy(&o.stderr);
            for l in err
                .lines()
                .filter(|l| l.contains("dropped") && l.contains("live view"))
            {
                println!("    {}", l.trim());
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
