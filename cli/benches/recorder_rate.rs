//! Recorder figure of issue 5: the highest sustained message rate the recorder process
//! keeps up with before it misses a sample, with no lockstep gate (a real-time publisher).
//!
//! Run: `cargo bench -p ghv --bench recorder_rate` (starts `ghv-node recorder`).

use bus_schema::{ControllerStatus, InnerLoopRef, Measurement, PlantState, SurfaceCommand};
use bus_transport::Bus;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Publishes 5 topics at `ticks_per_s` for `secs`; returns (messages/s achieved, missed).
fn trial(ticks_per_s: f64, secs: f64) -> (f64, u64) {
    let prefix = format!("ghvrate{}x{}", std::process::id(), ticks_per_s as u64);
    let out = std::env::temp_dir().join(format!("{prefix}.mcap"));
    let mut rec = Command::new(env!("CARGO_BIN_EXE_ghv-node"))
        .args([
            "recorder",
            "--prefix",
            &prefix,
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .expect("ghv-node recorder");
    let mut lines = BufReader::new(rec.stderr.take().unwrap()).lines();
    for l in lines.by_ref() {
        if l.unwrap().contains("recorder ready") {
            break;
        }
    }
    let collected = std::thread::spawn(move || lines.map_while(Result::ok).collect::<Vec<_>>());
    let bus = Bus::new("rate-publisher", &prefix).unwrap();
    let ps = bus.publisher::<PlantState>().unwrap();
    let pm = bus.publisher::<Measurement>().unwrap();
    let pr = bus.publisher::<InnerLoopRef>().unwrap();
    let pc = bus.publisher::<SurfaceCommand>().unwrap();
    let pst = bus.publisher::<ControllerStatus>().unwrap();
    let ticks = (ticks_per_s * secs) as u64;
    let t0 = Instant::now();
    for k in 0..ticks {
        let due = Duration::from_secs_f64(k as f64 / ticks_per_s);
        if let Some(w) = due.checked_sub(t0.elapsed()) {
            std::thread::sleep(w);
        }
        let t = k * 10_000_000;
        let s = PlantState {
            seq: k,
            sim_time_ns: t,
            mach: 6.0,
            alt_ft: 80_000.0 + k as f64 * 1e-3,
            ..Default::default()
        };
        ps.publish(&s).unwrap();
        pm.publish(&Measurement::from_truth(&s)).unwrap();
        pr.publish(&InnerLoopRef {
            seq: k,
            sim_time_ns: t,
            ..Default::default()
        })
        .unwrap();
        pc.publish(&SurfaceCommand::mixed(k, 0.0, -8.0, 0.0, 0.15))
            .unwrap();
        pst.publish(&ControllerStatus {
            seq: k,
            sim_time_ns: t,
            ..Default::default()
        })
        .unwrap();
    }
    let rate = ticks as f64 * 5.0 / t0.elapsed().as_secs_f64();
    // Let it drain, then stop it; samples must not leave with our process before that.
    std::thread::sleep(Duration::from_millis(1500));
    ghv_sys::send_signal(rec.id(), ghv_sys::Sig::Terminate).expect("the recorder runs");
    let _ = rec.wait();
    let lines = collected.join().unwrap();
    let missed = lines
        .iter()
        .find_map(|l| {
            l.split(", ")
                .find(|p| p.ends_with("samples missed"))
                .and_then(|p| p.split(' ').next()?.parse().ok())
        })
        .unwrap_or(u64::MAX);
    let _ = std::fs::remove_file(&out);
    (rate, missed)
}

fn main() {
    let mut best = 0.0;
    for ticks_per_s in [2_000.0, 5_000.0, 10_000.0, 20_000.0, 40_000.0, 80_000.0] {
        let (rate, missed) = trial(ticks_per_s, 4.0);
        println!(
            "{:>8.0} ticks/s -> {:>9.0} messages/s published, {} missed",
            ticks_per_s, rate, missed
        );
        if missed == 0 {
            best = rate;
        } else {
            break;
        }
    }
    println!("highest sustained rate with nothing missed: {best:.0} messages/s (5 topics + 2 derived Foxglove channels per tick)");
}
