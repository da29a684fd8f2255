//! The campaign as a job array on a real Slurm cluster (issue 19): `ghv campaign slurm
//! --array 4 --submit --wait` merges into exactly the rows of the local unsharded
//! campaign, and a task killed by `scancel` makes the merge job fail naming its shard.
//!
//! Needs `sbatch` on PATH and a cluster that answers: on this machine (as root)
//! `scripts/slurm-local.sh start` installs and starts a single-node one on localhost. In CI
//! (`CI=true`) a missing Slurm fails the test; elsewhere it is skipped with a message.

use ghv_e2e::{ensure_schedule, ghv_cmd, shipped_campaign, text, tmp};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The gain schedule is built once into the target folder (as the climb test does).
fn schedule() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("climb_e2e_schedule.bin")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// `ghv campaign ARGS` with the test's schedule (exported to the Slurm jobs too).
fn campaign(args: &[&str]) -> Output {
    ghv_cmd()
        .arg("campaign")
        .args(args)
        .env(controller::schedule::SCHEDULE_ENV, schedule())
        .output()
        .expect("ghv starts")
}

fn on_path(exe: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(exe).is_file()))
}

/// Whether the test runs; panics where Slurm must be there and is not.
fn slurm_ready() -> bool {
    let ci = std::env::var("CI").is_ok_and(|v| v == "true" || v == "1");
    if !on_path("sbatch") {
        assert!(
            !ci,
            "CI=true but sbatch is not on PATH: start the local cluster before the suite (scripts/slurm-local.sh start)"
        );
        eprintln!(
            "skipped: sbatch is not on PATH (as root: scripts/slurm-local.sh start; in CI this test fails instead)"
        );
        return false;
    }
    let o = Command::new("sinfo").arg("-h").output();
    let ok = o.as_ref().is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "sbatch is on PATH but the cluster does not answer `sinfo` ({}): scripts/slurm-local.sh start",
        o.map(|o| text(&o)).unwrap_or_else(|e| e.to_string())
    );
    true
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// One test: the two submissions share the cluster's two cores.
#[test]
fn a_slurm_array_of_4_tasks_merges_into_the_local_rows_and_a_killed_task_is_named() {
    if !slurm_ready() {
        return;
    }
    ensure_schedule(&schedule());
    let dir = tmp("slurm");

    // The local, unsharded campaign: 8 dispersed climbs of 60 s.
    let file = shipped_campaign(
        &dir,
        "climb_aero_mass.toml",
        "campaign.toml",
        8,
        60.0,
        "trace_hz = 10.0",
    );
    let local = dir.join("local");
    let o = campaign(&[s(&file), "--out", s(&local), "--no-progress"]);
    assert!(o.status.success(), "{}", text(&o));

    // The same campaign as 4 array tasks and a merge job.
    let cluster = dir.join("cluster");
    let t0 = Instant::now();
    let o = campaign(&[
        "slurm",
        s(&file),
        "--array",
        "4",
        "--out",
        s(&cluster),
        "--submit",
        "--wait",
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    eprintln!(
        "slurm: 4 tasks and the merge in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert!(t.contains("submitted array job"), "{t}");
    assert!(t.contains("ended with exit code 0"), "{t}");
    assert!(t.contains("merged 4 shards, 8 runs"), "{t}");
    for i in 0..4 {
        let info: serde_json::Value =
            serde_json::from_str(&read(&cluster.join(format!("shards/{i}/shard.json")))).unwrap();
        assert_eq!(info["index"], i, "{info}");
        assert_eq!(info["count"], 4, "{info}");
        assert_eq!(info["done"], true, "{info}");
        assert_eq!(info["runs"], 2, "{info}");
        assert!(cluster.join(format!("slurm/shard-{i}.out")).is_file());
    }
    let (a, b) = (
        read(&local.join("rows.csv")),
        read(&cluster.join("rows.csv")),
    );
    assert_eq!(a.lines().count(), 9);
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        assert_eq!(x, y, "line {} of rows.csv: local vs Slurm", i + 1);
    }
    assert_eq!(a.lines().count(), b.lines().count());
    assert_eq!(
        read(&local.join("traces.csv")),
        read(&cluster.join("traces.csv"))
    );

    // A task cancelled while it flies: the merge job runs anyway (afterany), fails naming
    // the shard, and `ghv campaign slurm --wait` exits non-zero with that line.
    let long = shipped_campaign(&dir, "climb_aero_mass.toml", "long.toml", 8, 700.0, "");
    let killed = dir.join("killed");
    let mut child = ghv_cmd()
        .arg("campaign")
        .args(["slurm", s(&long), "--array", "4", "--out", s(&killed)])
        .args(["--submit", "--wait"])
        .env(controller::schedule::SCHEDULE_ENV, schedule())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut seen = String::new();
    let job = loop {
        let mut l = String::new();
        assert!(out.read_line(&mut l).unwrap() > 0, "no job id: {seen}");
        seen.push_str(&l);
        if let Some(id) = l.trim().strip_prefix("submitted array job ") {
            break id.to_string();
        }
    };
    let started = killed.join("shards/3/shard.json");
    let end = Instant::now() + Duration::from_secs(180);
    while !started.is_file() {
        assert!(Instant::now() < end, "task 3 never started: {seen}");
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = Command::new("scancel")
        .arg(format!("{job}_3"))
        .output()
        .unwrap();
    assert!(o.status.success(), "scancel: {}", text(&o));
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut out, &mut rest).unwrap();
    let st = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(!st.success(), "{seen}{rest}{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("did not merge")
            && err.contains("shard 3/4 (runs 3, 7 (2 runs))")
            && err.contains("killed or failed"),
        "{err}"
    );
    assert!(!killed.join("rows.csv").exists());
    // The three tasks that ran to their end are there, complete.
    for i in 0..3 {
        let info: serde_json::Value =
            serde_json::from_str(&read(&killed.join(format!("shards/{i}/shard.json")))).unwrap();
        assert_eq!(info["done"], true, "shard {i}: {info}");
    }
}
