//! Campaign throughput (issue 19): flights per hour of the dispersed 700 s climb
//! (configs/campaigns/climb_aero_mass.toml) flown in-process on 1 and on 2 threads, the
//! overhead of flying it as 2 shards plus a merge, and, where `sbatch` answers, as a Slurm
//! job array of 2 and of 4 tasks (submit, tasks, merge job, `sbatch --wait`), all against
//! the same local run: `cargo bench -p ghv --bench campaign` (`GHV_BENCH_RUNS`, default
//! 40 runs; the 1 vs 2 thread figures need an otherwise idle machine). Every variant's
//! rows.csv is checked equal to the local one. Then the same campaign at a 100 Hz plant step
//! (the campaign's `plant_integration_hz`), and at 100 Hz with the schedule evaluated every
//! other tick (`[controller] schedule_every_ticks = 2`), on 2 threads, their rows checked
//! within 1e-6 of the 1 kHz ones.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// `ghv campaign ARGS` to its end; returns its wall time, s.
fn ghv(args: &[&str], schedule: &Path) -> f64 {
    let t0 = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_ghv"))
        .arg("campaign")
        .args(args)
        .env("GHV_SCHEDULE", schedule)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .expect("run ghv");
    assert!(
        o.status.success(),
        "ghv campaign {args:?}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    t0.elapsed().as_secs_f64()
}

/// The flights' own wall time from a folder's summary.json (no start-up, no report).
fn flight_s(dir: &Path) -> f64 {
    let t = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    let v: serde_json::Value = serde_json::from_str(&t).expect("summary.json parses");
    v["timing"]["wall_s"].as_f64().unwrap_or(f64::NAN)
}

fn rows(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("rows.csv")).expect("rows.csv")
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn slurm_answers() -> bool {
    Command::new("sinfo")
        .arg("-h")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn main() {
    let runs: u64 = std::env::var("GHV_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let file = root.join("configs/campaigns/climb_aero_mass.toml");
    let file = file.to_str().expect("a UTF-8 path");
    let dir = std::env::temp_dir().join(format!("ghv-bench-campaign-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("bench folder");
    // The user's schedule when there is one (the artifact checks its own inputs), else one
    // built here by the first campaign.
    let schedule = std::env::var_os("GHV_SCHEDULE")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/ghv/ghv_schedule.bin"))
        })
        .filter(|p| p.is_file())
        .unwrap_or_else(|| dir.join("schedule.bin"));
    let n = runs.to_string();
    let out = |name: &str| dir.join(name);
    let s = |p: &PathBuf| p.to_str().expect("a UTF-8 path").to_string();
    println!(
        "climb_aero_mass: {runs} dispersed 700 s climbs, in-process; load average before: {}",
        loadavg()
    );
    let fph = |secs: f64| runs as f64 * 3600.0 / secs;
    let mut local = 0.0;
    let mut local_dir = PathBuf::new();
    for threads in [1usize, 2] {
        let o = out(&format!("t{threads}"));
        let wall = ghv(
            &[
                file,
                "--runs",
                &n,
                "--out",
                &s(&o),
                "--threads",
                &threads.to_string(),
                "--no-progress",
            ],
            &schedule,
        );
        let fl = flight_s(&o);
        println!(
            "  {threads} thread(s): {wall:.1} s wall ({:.0} flights per hour), flights alone {fl:.1} s ({:.0} per hour, {:.2} s per flight-thread)",
            fph(wall),
            fph(fl),
            fl * threads as f64 / runs as f64
        );
        if threads == 2 {
            local = wall;
            local_dir = o;
        } else {
            println!("    load average: {}", loadavg());
        }
    }
    println!("    load average: {}", loadavg());
    let reference = rows(&local_dir);
    assert_eq!(rows(&out("t1")), reference, "1 and 2 threads differ");

    // Two shards one after the other (2 threads each), then the merge.
    let mut sharded = 0.0;
    for i in 0..2 {
        sharded += ghv(
            &[
                file,
                "--runs",
                &n,
                "--shard",
                &format!("{i}/2"),
                "--out",
                &s(&out(&format!("shard{i}"))),
                "--no-progress",
            ],
            &schedule,
        );
    }
    let merge = ghv(
        &[
            "merge",
            &s(&out("shard0")),
            &s(&out("shard1")),
            "--out",
            &s(&out("merged")),
        ],
        &schedule,
    );
    assert_eq!(rows(&out("merged")), reference, "sharded and merged differ");
    println!(
        "  2 shards in sequence + merge: {:.1} s ({sharded:.1} s shards, {merge:.1} s merge): overhead {:+.1} s ({:+.1} %) over the 2-thread run",
        sharded + merge,
        sharded + merge - local,
        100.0 * (sharded + merge - local) / local
    );

    // The same runs with the speed levers (README, "Monte Carlo campaigns"): a 100 Hz plant
    // step, then also the schedule evaluated every other tick with the gains predicted in
    // between. The campaign file with its base scenario's path made absolute (the copy
    // lives in the bench folder) and the settings added; rows within 1e-6 of 1 kHz.
    let shipped = std::fs::read_to_string(file).expect("the shipped campaign");
    let scenarios = root.join("configs/scenarios");
    let shipped = shipped.replace(
        "scenario = \"../scenarios/",
        &format!("scenario = \"{}/", scenarios.display()),
    );
    for (name, label, controller) in [
        ("hz100", "100 Hz plant step", ""),
        (
            "hz100_every2",
            "100 Hz plant step, schedule every 2 ticks",
            "schedule_every_ticks = 2\n",
        ),
    ] {
        let variant = dir.join(format!("climb_aero_mass_{name}.toml"));
        let body = shipped.replace(
            "kind = \"hinf-schedule\"\n",
            &format!("kind = \"hinf-schedule\"\n{controller}"),
        );
        std::fs::write(&variant, format!("plant_integration_hz = 100\n{body}"))
            .expect("write the variant campaign");
        let o = out(name);
        let wall = ghv(
            &[
                s(&variant).as_str(),
                "--runs",
                &n,
                "--out",
                &s(&o),
                "--no-progress",
            ],
            &schedule,
        );
        let (worst, at) =
            ghv_campaign::rows::max_relative_difference(&reference, &rows(&o), &["history_digest"])
                .unwrap_or_else(|e| panic!("{label}: rows against 1 kHz: {e}"));
        assert!(
            worst <= 1e-6,
            "{label}: rows differ from 1 kHz by {worst:.3e} at {at}"
        );
        let fl = flight_s(&o);
        println!(
            "  {label}, 2 threads: {wall:.1} s wall ({:.0} flights per hour, {:.2}x the 1 kHz run), flights alone {fl:.1} s ({:.0} per hour); rows within {worst:.1e} of 1 kHz",
            fph(wall),
            local / wall,
            fph(fl)
        );
    }

    if !slurm_answers() {
        println!("  Slurm: skipped (sinfo does not answer; as root: scripts/slurm-local.sh start)");
    } else {
        for tasks in [2u64, 4] {
            let o = out(&format!("slurm{tasks}"));
            let wall = ghv(
                &[
                    "slurm",
                    file,
                    "--runs",
                    &n,
                    "--array",
                    &tasks.to_string(),
                    "--out",
                    &s(&o),
                    "--submit",
                    "--wait",
                ],
                &schedule,
            );
            assert_eq!(
                rows(&o),
                reference,
                "Slurm ({tasks} tasks) and local differ"
            );
            let slowest = (0..tasks)
                .map(|i| flight_s(&o.join(format!("shards/{i}"))))
                .fold(0.0, f64::max);
            println!(
                "  Slurm, {tasks} array tasks (1 CPU each) + merge job, sbatch --wait: {wall:.1} s ({:.0} flights per hour): overhead {:+.1} s ({:+.1} %) over the 2-thread run; slowest task's flights {slowest:.1} s",
                fph(wall),
                wall - local,
                100.0 * (wall - local) / local
            );
        }
    }
    println!("  load average after: {}", loadavg());
    let _ = std::fs::remove_dir_all(&dir);
}
