//! Monte Carlo campaigns through the real `ghv` binary (issue 19): a short dispersed climb
//! campaign, one of its runs flown again through the process set (bit-identical to its row
//! and trace), rows independent of the thread count, two shards merged into exactly the
//! unsharded rows, bad campaign files, and merges that name a missing, killed or
//! incomplete shard instead of dropping its runs.

use ghv_e2e::{ensure_schedule, ghv_cmd, shipped_campaign, signal, text, tmp, Sig};
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Runs of the test campaign.
const RUNS: u64 = 8;

/// The gain schedule is built once into the target folder (as the climb test does).
fn schedule() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("climb_e2e_schedule.bin")
}

/// `ghv campaign ARGS` with the test's schedule, to its end.
fn campaign(args: &[&str]) -> Output {
    ensure_schedule(&schedule());
    ghv_cmd()
        .arg("campaign")
        .args(args)
        .env(controller::schedule::SCHEDULE_ENV, schedule())
        .output()
        .expect("ghv starts")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// The shipped climb_aero_mass campaign cut to RUNS runs of 60 s, envelopes at 10 Hz.
fn campaign_file(dir: &Path) -> PathBuf {
    shipped_campaign(
        dir,
        "climb_aero_mass.toml",
        "campaign.toml",
        RUNS,
        60.0,
        "trace_hz = 10.0",
    )
}

/// The test campaign flown once, unsharded, on 2 threads: the reference folder.
fn reference() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tmp("reference");
        let file = campaign_file(&dir);
        let out = dir.join("out");
        let o = campaign(&[
            s(&file),
            "--out",
            s(&out),
            "--threads",
            "2",
            "--no-progress",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(
            text(&o).contains(&format!("climb_aero_mass: {RUNS} runs in")),
            "{}",
            text(&o)
        );
        out
    })
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `rows.csv` as (header, cells of each row).
fn rows(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let t = read(&dir.join("rows.csv"));
    let mut l = t.lines();
    let header = l.next().unwrap().split(',').map(str::to_string).collect();
    let rows = l
        .map(|r| r.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn cell<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    &row[i]
}

/// Asserts two `rows.csv` files hold the same rows, naming the first that differs.
fn assert_same_rows(a: &Path, b: &Path) {
    let (ta, tb) = (read(&a.join("rows.csv")), read(&b.join("rows.csv")));
    let (la, lb): (Vec<&str>, Vec<&str>) = (ta.lines().collect(), tb.lines().collect());
    for (i, (x, y)) in la.iter().zip(&lb).enumerate() {
        assert_eq!(
            x,
            y,
            "line {} of {} and {} differ",
            i + 1,
            a.display(),
            b.display()
        );
    }
    assert_eq!(la.len(), lb.len(), "{} vs {}", a.display(), b.display());
    assert_eq!(
        read(&a.join("traces.csv")),
        read(&b.join("traces.csv")),
        "traces.csv of {} and {}",
        a.display(),
        b.display()
    );
}

#[test]
fn the_campaign_writes_one_row_per_run_with_its_draws_criteria_and_report() {
    let dir = reference();
    let (h, r) = rows(dir);
    assert_eq!(r.len() as u64, RUNS);
    for (k, row) in r.iter().enumerate() {
        assert_eq!(cell(&h, row, "run"), k.to_string());
        assert_eq!(cell(&h, row, "status"), "ok", "{row:?}");
        // Every dispersed parameter is a column, drawn inside its bounds.
        let lift: f64 = cell(&h, row, "aero.lift").parse().unwrap();
        assert!((0.85..=1.15).contains(&lift), "{lift}");
        let w: f64 = cell(&h, row, "initial.weight_offset_lb").parse().unwrap();
        assert!((-5000.0..=5000.0).contains(&w), "{w}");
        for c in ["max_abs_beta_deg", "max_abs_beta_deg.limit", "final_mach"] {
            assert!(cell(&h, row, c).parse::<f64>().unwrap().is_finite(), "{c}");
        }
    }
    // The draws differ run to run, and so do the flights.
    let digests: std::collections::BTreeSet<&str> = r
        .iter()
        .map(|row| cell(&h, row, "history_digest"))
        .collect();
    assert_eq!(digests.len() as u64, RUNS, "{digests:?}");
    let sum: serde_json::Value = serde_json::from_str(&read(&dir.join("summary.json"))).unwrap();
    assert_eq!(sum["runs"], RUNS);
    let md = read(&dir.join("report/campaign.md"));
    assert!(md.contains("Pass rate"), "{md}");
    assert!(md.contains("95 % Wilson"), "{md}");
    for png in ["envelopes.png", "hist_max_abs_beta_deg.png"] {
        let b = std::fs::read(dir.join("report").join(png)).unwrap();
        assert!(b.starts_with(b"\x89PNG") && b.len() > 5_000, "{png}");
    }
}

/// Run `k` of the campaign in `dir` flown again through the process set into folder `tag`:
/// checked to say so and, from the files a user has, that its history's digest is the row's.
/// Returns the folder, the history and its digest.
fn rerun(dir: &Path, k: u64, tag: &str) -> (PathBuf, String, String) {
    let out = tmp(tag);
    let o = campaign(&[
        "rerun",
        s(dir),
        "--run",
        &k.to_string(),
        "--out",
        s(&out),
        "--no-report",
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("4 processes"), "not the process set: {t}");
    assert!(
        t.contains(&format!("history identical to the campaign's row {k}")),
        "{t}"
    );
    let hist = read(&out.join("history.csv"));
    let digest = format!("{:016x}", ghv_campaign::history_csv_digest(&hist).unwrap());
    let (h, r) = rows(dir);
    assert_eq!(cell(&h, &r[k as usize], "history_digest"), digest);
    (out, hist, digest)
}

#[test]
fn a_rerun_through_the_process_set_equals_its_campaign_row_and_trace_bit_for_bit() {
    let dir = reference();
    let k = 5u64;
    let (out, hist, digest) = rerun(dir, k, "rerun");
    assert!(out.join("run.mcap").is_file());
    let (h, r) = rows(dir);
    let row = &r[k as usize];
    // From the files a user has (`rerun` checked the digest): its last state is the row's
    // final Mach and altitude, bit for bit ...
    let hh: Vec<&str> = hist.lines().next().unwrap().split(',').collect();
    let col = |n: &str| hh.iter().position(|c| *c == n).unwrap();
    let states: Vec<Vec<&str>> = hist
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let f = |v: &str| v.parse::<f64>().unwrap().to_bits();
    let last = states.last().unwrap();
    assert_eq!(f(last[col("mach")]), f(cell(&h, row, "final_mach")));
    assert_eq!(f(last[col("alt_ft")]), f(cell(&h, row, "final_alt_ft")));
    // ... and every sample of the run's envelope trace is the history's state at that time.
    let traces = read(&dir.join("traces.csv"));
    let mine: Vec<Vec<&str>> = traces
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|c| c[0] == k.to_string())
        .collect();
    assert_eq!(mine.len(), 601, "60 s at 10 Hz, both ends");
    for (i, tr) in mine.iter().enumerate() {
        let st = &states[i * 10];
        let t_s = st[col("sim_time_ns")].parse::<u64>().unwrap() as f64 * 1e-9;
        assert_eq!(t_s.to_bits(), f(tr[1]), "sample {i}");
        assert_eq!(f(st[col("mach")]), f(tr[2]), "mach at {t_s} s");
        assert_eq!(f(st[col("alt_ft")]), f(tr[3]), "alt at {t_s} s");
        let theta_deg = st[col("theta_rad")].parse::<f64>().unwrap().to_degrees();
        assert_eq!(theta_deg.to_bits(), f(tr[4]), "theta at {t_s} s");
        assert_eq!(
            f(st[col("applied_elevator_deg")]),
            f(tr[5]),
            "elevator at {t_s} s"
        );
    }
    // Another run's row is another flight: the check can fail.
    assert_ne!(cell(&h, &r[4], "history_digest"), digest);
}

#[test]
fn rows_do_not_depend_on_the_thread_count() {
    let dir = tmp("threads1");
    let file = campaign_file(&dir);
    let out = dir.join("out");
    let o = campaign(&[
        s(&file),
        "--out",
        s(&out),
        "--threads",
        "1",
        "--no-progress",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("on 1 threads"), "{}", text(&o));
    assert_same_rows(&out, reference());
}

#[test]
fn two_shards_merged_equal_the_unsharded_rows_row_for_row() {
    let dir = tmp("shards");
    let file = campaign_file(&dir);
    let mut shards = Vec::new();
    for i in 0..2 {
        let out = dir.join(format!("shard-{i}"));
        let o = campaign(&[
            s(&file),
            "--shard",
            &format!("{i}/2"),
            "--out",
            s(&out),
            "--threads",
            "1",
            "--no-progress",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        // A shard flies every second run from its index.
        let (h, r) = rows(&out);
        let runs: Vec<String> = r.iter().map(|row| cell(&h, row, "run").into()).collect();
        let want: Vec<String> = (i..RUNS).step_by(2).map(|k| k.to_string()).collect();
        assert_eq!(runs, want);
        shards.push(out);
    }
    // Inputs in any order.
    let merged = dir.join("merged");
    let o = campaign(&["merge", s(&shards[1]), s(&shards[0]), "--out", s(&merged)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!("merged 2 shards, {RUNS} runs")),
        "{}",
        text(&o)
    );
    assert_same_rows(&merged, reference());
    // The merged summary is the unsharded one, apart from the timing.
    let sum = |d: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&read(&d.join("summary.json"))).unwrap();
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    assert_eq!(sum(&merged), sum(reference()));
    assert!(merged.join("report/campaign.md").is_file());
}

/// Exit status and output of `ghv campaign FILE` for a campaign text.
fn bad(dir: &Path, name: &str, body: &str) -> (bool, String, String) {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    let o = campaign(&[s(&p), "--out", s(&dir.join("never")), "--no-progress"]);
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
    )
}

/// The test campaign flown with `[rates] plant_integration_hz = HZ` (set by the campaign).
fn campaign_at(hz: u32) -> PathBuf {
    campaign_with(&format!("plant_{hz}hz"), hz, "")
}

/// The test campaign in folder `name`, at `plant_integration_hz = HZ`, with `controller`
/// lines added to its `[controller]` table.
fn campaign_with(name: &str, hz: u32, controller: &str) -> PathBuf {
    let dir = tmp(name);
    let file = campaign_file(&dir);
    let t = read(&file);
    let t: String = t
        .lines()
        .filter(|l| !l.starts_with("plant_integration_hz"))
        .map(|l| {
            if l == "[controller]" {
                format!("{l}\n{controller}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    std::fs::write(&file, format!("plant_integration_hz = {hz}\n{t}")).unwrap();
    let out = dir.join("out");
    let o = campaign(&[s(&file), "--out", s(&out), "--no-progress"]);
    assert!(o.status.success(), "{}", text(&o));
    out
}

/// Every numeric cell of two `rows.csv` or `traces.csv` tables within `rel` of the larger
/// magnitude (`ghv_campaign::rows::max_relative_difference`); every other cell equal; `skip`
/// columns left out.
fn assert_close_tables(a: &Path, b: &Path, name: &str, rel: f64, skip: &[&str]) {
    let (ta, tb) = (read(&a.join(name)), read(&b.join(name)));
    let (worst, at) = ghv_campaign::rows::max_relative_difference(&ta, &tb, skip)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(
        worst <= rel,
        "{name}: worst relative difference {worst:.3e} at {at}"
    );
}

#[test]
fn a_campaign_at_a_100_hz_plant_flies_the_1_khz_flights_to_1e_6() {
    // The campaign-level rate is the speed lever of BENCHMARKS.md ("Monte Carlo campaigns"):
    // it must not change what the runs say. Same draws, same verdicts, every criterion and
    // every envelope sample within 1e-6.
    let (fine, coarse) = (campaign_at(1000), campaign_at(100));
    assert_close_tables(&fine, &coarse, "rows.csv", 1e-6, &["history_digest"]);
    assert_close_tables(&fine, &coarse, "traces.csv", 1e-6, &[]);
    let (h, r) = rows(&coarse);
    assert!(r.iter().all(|row| cell(&h, row, "status") == "ok"), "{r:?}");
    // And the rate really changed: the flights are not bit-identical.
    let (hf, rf) = rows(&fine);
    assert_ne!(
        cell(&hf, &rf[0], "history_digest"),
        cell(&h, &r[0], "history_digest")
    );
}

#[test]
fn gains_predicted_between_schedule_evaluations_fly_the_1_khz_flights_to_1e_6_and_rerun_bit_for_bit(
) {
    // The second speed lever (BENCHMARKS.md, "Monte Carlo campaigns"): the schedule evaluated
    // every other 100 Hz tick, the gains predicted in between. Same verdicts, every
    // criterion and envelope sample within the 1e-6 of the plant-rate lever ...
    let fine = campaign_at(1000);
    let fast = campaign_with("every2", 100, "schedule_every_ticks = 2");
    assert_close_tables(&fine, &fast, "rows.csv", 1e-6, &["history_digest"]);
    assert_close_tables(&fine, &fast, "traces.csv", 1e-6, &[]);
    let (h, r) = rows(&fast);
    assert!(r.iter().all(|row| cell(&h, row, "status") == "ok"), "{r:?}");
    // The report says how they were flown.
    let md = read(&fast.join("report/campaign.md"));
    assert!(
        md.contains("(controller `hinf-schedule`, schedule_every_ticks = 2, plant step 100 Hz)"),
        "{md}"
    );
    // ... and not the per-tick schedule's flights: the setting took effect ...
    let (h1, r1) = rows(&campaign_at(100));
    assert_ne!(
        cell(&h1, &r1[0], "history_digest"),
        cell(&h, &r[0], "history_digest")
    );
    // ... in the process set too: a run flown again there is its row, bit for bit.
    rerun(&fast, 3, "every2_rerun");
}

#[test]
fn bad_campaign_files_give_one_line_errors_naming_file_and_field() {
    let dir = tmp("bad");
    let head = "name = \"bad\"\nruns = 4\n";
    let cases = [
        ("unknown.toml", "bogus = 1\n", "unknown.toml: bogus: unknown field"),
        (
            "range.toml",
            "[dispersions.aero]\nlift = { dist = \"uniform\", min = 0.0, max = 1.1 }\n",
            "range.toml: dispersions.aero.lift: min: 0 is outside the parameter's range",
        ),
        (
            "delay.toml",
            "[dispersions.actuator]\ndelay_s = { dist = \"uniform\", min = 0.0, max = 5.0 }\n",
            "delay.toml: dispersions.actuator.delay_s: max: 5 is outside",
        ),
        (
            "dist.toml",
            "[dispersions.aero]\nlift = { dist = \"gauss\", mean = 1.0, sigma = 0.1 }\n",
            "dist.toml: dispersions.aero.lift: dist: unknown distribution `gauss`",
        ),
        (
            "sigma.toml",
            "[dispersions.mass]\nixx_scale = { dist = \"normal\", mean = 1.0, sigma = -0.1 }\n",
            "sigma.toml: dispersions.mass.ixx_scale: sigma: must be positive",
        ),
        (
            "param.toml",
            "[dispersions.aero]\nlifft = { dist = \"uniform\", min = 0.9, max = 1.1 }\n",
            "param.toml: dispersions.aero.lifft: unknown parameter",
        ),
        (
            "group.toml",
            "[dispersions.wind]\nspeed = { dist = \"uniform\", min = 0.0, max = 1.0 }\n",
            "group.toml: dispersions.wind: unknown group",
        ),
        (
            "channel.toml",
            "[dispersions.sensors.gps]\nnoise = { dist = \"uniform\", min = 0.0, max = 1.0 }\n",
            "channel.toml: dispersions.sensors.gps: unknown channel",
        ),
        (
            "extra.toml",
            "[dispersions.aero]\nlift = { dist = \"uniform\", min = 0.9, max = 1.1, sigma = 1.0 }\n",
            "extra.toml: dispersions.aero.lift: sigma: unknown field for dist = \"uniform\"",
        ),
        (
            "duration.toml",
            "duration_s = -1.0\n",
            "duration.toml: duration_s: must be a positive number",
        ),
        (
            "hz.toml",
            "plant_integration_hz = 250\n",
            "hz.toml: plant_integration_hz: 250: plant_integration_hz (250) must be a whole multiple of bus_hz (100)",
        ),
        (
            "hz_type.toml",
            "plant_integration_hz = 100.5\n",
            "hz_type.toml: plant_integration_hz: must be a whole number",
        ),
        (
            "scenario.toml",
            "scenario = \"no/such/scenario.toml\"\n",
            "scenario.toml: scenario: ",
        ),
        (
            "controller.toml",
            "[controller]\nkind = \"process\"\ncommand = [\"/bin/true\"]\n",
            "controller.toml: controller: ",
        ),
        (
            "every.toml",
            "[controller]\nkind = \"hinf-schedule\"\nschedule_every_ticks = 0\n",
            "every.toml: controller.schedule_every_ticks: must be within [1, 100] ticks (got 0)",
        ),
        (
            "weights.toml",
            "[controller]\nkind = \"hinf-schedule\"\nweights = 3\n",
            "weights.toml: controller: invalid type",
        ),
    ];
    for (name, body, needle) in cases {
        let (ok, err, out) = bad(&dir, name, &format!("{head}{body}"));
        assert!(!ok, "{name} was accepted: {out}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(needle), "{name}: `{err}` lacks `{needle}`");
    }
    let (ok, err, _) = bad(&dir, "runs.toml", "name = \"bad\"\nruns = 0\n");
    assert!(!ok);
    assert!(
        err.contains("runs.toml: runs: must be within 1..="),
        "{err}"
    );
    // A TOML syntax error names the file and the line.
    let (ok, err, _) = bad(
        &dir,
        "syntax.toml",
        "name = \"bad\"\nruns = 4\n[dispersions\n",
    );
    assert!(!ok);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("syntax.toml: line 3"), "{err}");
    // Nothing was flown for any of them.
    assert!(!dir.join("never/rows.csv").exists());
    // Bad command lines, too.
    let good = campaign_file(&dir);
    for (args, needle) in [
        (
            vec!["--shard", "2/2"],
            "--shard 2/2: the index must be within 0..2",
        ),
        (vec!["--shard", "1"], "--shard 1: expected INDEX/COUNT"),
        (vec!["--runs", "0"], "--runs 0: must be within 1..="),
    ] {
        let mut a = vec![s(&good), "--out", "/nonexistent/never", "--no-progress"];
        a.extend(args);
        let o = campaign(&a);
        assert!(!o.status.success(), "{a:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{a:?}: {err}");
    }
    let o = campaign(&["rerun", s(reference()), "--run", &RUNS.to_string()]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains(&format!("--run {RUNS}: the campaign has runs 0..{RUNS}")),
        "{}",
        text(&o)
    );
}

#[test]
fn a_merge_with_a_missing_or_incomplete_shard_names_it_and_writes_nothing() {
    let dir = tmp("missing");
    let file = campaign_file(&dir);
    let mut shards = Vec::new();
    for i in 0..3 {
        let out = dir.join(format!("shard-{i}"));
        let o = campaign(&[
            s(&file),
            "--shard",
            &format!("{i}/3"),
            "--out",
            s(&out),
            "--threads",
            "1",
            "--no-progress",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        shards.push(out);
    }
    let merged = dir.join("merged");
    // Shard 1 of 3 (runs 1, 4, 7) never arrived.
    let o = campaign(&["merge", s(&shards[0]), s(&shards[2]), "--out", s(&merged)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("1 of 3 shards missing") && err.contains("shard 1/3 (runs 1, 4, 7"),
        "{err}"
    );
    assert!(!merged.join("rows.csv").exists());
    // Told to expect 4 shards: the shards say 3.
    let o = campaign(&[
        "merge",
        s(&shards[0]),
        s(&shards[1]),
        s(&shards[2]),
        "--expect",
        "4",
        "--out",
        s(&merged),
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("the merge expects 4 shards"),
        "{}",
        text(&o)
    );
    // The same shard twice.
    let o = campaign(&[
        "merge",
        s(&shards[0]),
        s(&shards[0]),
        s(&shards[2]),
        "--out",
        s(&merged),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("shard 0/3 appears twice"), "{}", text(&o));
    // A run cut out of a shard's rows is named, not dropped.
    let rows_csv = shards[2].join("rows.csv");
    let t = read(&rows_csv);
    let cut: String = t
        .lines()
        .filter(|l| !l.starts_with("5,"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(cut, t);
    std::fs::write(&rows_csv, cut).unwrap();
    let o = campaign(&[
        "merge",
        s(&shards[0]),
        s(&shards[1]),
        s(&shards[2]),
        "--out",
        s(&merged),
    ]);
    assert!(!o.status.success());
    let err = text(&o);
    assert!(
        err.contains("shard 2/3")
            && err.contains("does not hold exactly its runs (missing 5 (1 run))"),
        "{err}"
    );
    assert!(!merged.join("rows.csv").exists());
    // A shard of another campaign (another seed) is refused.
    std::fs::write(&rows_csv, t).unwrap();
    let other = dir.join("other.toml");
    std::fs::write(&other, read(&file).replace("seed = 19", "seed = 20")).unwrap();
    let o2 = dir.join("other-1");
    let o = campaign(&[
        s(&other),
        "--shard",
        "1/3",
        "--out",
        s(&o2),
        "--no-progress",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = campaign(&[
        "merge",
        s(&shards[0]),
        s(&o2),
        s(&shards[2]),
        "--out",
        s(&merged),
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("belongs to another campaign"),
        "{}",
        text(&o)
    );
    // All three: the unsharded rows.
    let o = campaign(&[
        "merge",
        s(&shards[2]),
        s(&shards[0]),
        s(&shards[1]),
        "--out",
        s(&merged),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_rows(&merged, reference());
}

#[test]
fn a_killed_shard_is_reported_by_the_merge_never_dropped() {
    let dir = tmp("killed");
    // Full-length climbs, so that the shard is still flying when it is killed.
    let file = shipped_campaign(&dir, "climb_aero_mass.toml", "campaign.toml", 4, 700.0, "");
    let s0 = dir.join("shard-0");
    let s1 = dir.join("shard-1");
    ensure_schedule(&schedule());
    let mut child = ghv_cmd()
        .arg("campaign")
        .args([
            s(&file),
            "--shard",
            "1/2",
            "--out",
            s(&s1),
            "--threads",
            "1",
        ])
        .arg("--no-progress")
        .env(controller::schedule::SCHEDULE_ENV, schedule())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // shard.json (not done) is written before the first flight.
    let end = Instant::now() + Duration::from_secs(60);
    while !s1.join("shard.json").is_file() {
        assert!(Instant::now() < end, "the shard never started");
        assert!(child.try_wait().unwrap().is_none(), "the shard ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(child.try_wait().unwrap().is_none(), "the shard ended early");
    signal(child.id(), Sig::Kill);
    let st = child.wait().unwrap();
    assert!(!st.success());
    assert!(!s1.join("rows.csv").exists());
    let info: serde_json::Value = serde_json::from_str(&read(&s1.join("shard.json"))).unwrap();
    assert_eq!(info["done"], false);
    // Shard 0 finishes.
    let o = campaign(&[s(&file), "--shard", "0/2", "--out", s(&s0), "--no-progress"]);
    assert!(o.status.success(), "{}", text(&o));
    let merged = dir.join("merged");
    let o = campaign(&["merge", s(&s0), s(&s1), "--out", s(&merged)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("shard 1/2 (runs 1, 3 (2 runs))")
            && err.contains("has no rows.csv (the task was killed or failed before finishing)"),
        "{err}"
    );
    assert!(!merged.join("rows.csv").exists());
}
