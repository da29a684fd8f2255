//! Recorder baseline of issue 5: the same messages written with the mcap crate in-process,
//! no bus: messages per second and bytes per simulated second.
//!
//! Run: `cargo bench -p recorder --bench write`

use bus_schema::{
    ControllerStatus, GuidanceCommand, InnerLoopRef, Measurement, PlantState, SurfaceCommand,
};
use recorder::{McapRecorder, RecorderConfig};
use std::time::Instant;

fn main() {
    let ticks: u64 = 70_000; // 700 s at 100 Hz
    let dir = std::env::temp_dir().join(format!("ghv-recorder-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bench.mcap");
    let mut rec = McapRecorder::create(&path, RecorderConfig::default()).unwrap();
    let t0 = Instant::now();
    for k in 0..ticks {
        let t = k * 10_000_000;
        let s = PlantState {
            seq: k,
            sim_time_ns: t,
            mach: 6.0 + k as f64 * 1e-6,
            alt_ft: 80_000.0 + k as f64 * 0.01,
            u_fps: 5800.0,
            weight_lb: 200_000.0 - k as f64 * 0.2,
            ..Default::default()
        };
        rec.record_plant_state(&s).unwrap();
        let m = Measurement::from_truth(&s);
        rec.record(&m).unwrap();
        rec.record(&InnerLoopRef {
            seq: k,
            sim_time_ns: t,
            theta_ref_rad: 0.03,
            mach_ref: 6.0,
            ..Default::default()
        })
        .unwrap();
        rec.record(&SurfaceCommand::mixed(k, 0.0, -8.8, 0.0, 0.15))
            .unwrap();
        rec.record(&ControllerStatus {
            seq: k,
            sim_time_ns: t,
            ..Default::default()
        })
        .unwrap();
        if k % 10 == 0 {
            rec.record(&GuidanceCommand {
                seq: k,
                sim_time_ns: t,
                mach_cmd: 6.0,
                alt_cmd_ft: 80_000.0,
                ..Default::default()
            })
            .unwrap();
        }
    }
    let counts = rec.finish().unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let msgs: u64 = counts.values().sum();
    let bytes = std::fs::metadata(&path).unwrap().len();
    println!("in-process mcap write, no bus: {ticks} ticks (700 s simulated), {msgs} messages in {wall:.3} s");
    println!(
        "  {:.0} messages/s, {:.1} us/message, {:.0} bytes per simulated second, {:.1}x real time",
        msgs as f64 / wall,
        wall * 1e6 / msgs as f64,
        bytes as f64 / 700.0,
        700.0 / wall
    );
    let _ = std::fs::remove_dir_all(&dir);
}
