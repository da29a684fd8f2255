//! Campaign output folders: flying a campaign (or one shard of it) into one, reading one
//! back, and merging shards into exactly the rows of the unsharded campaign.
//!
//! A folder holds `campaign.toml` and `base_scenario.toml` (the campaign made
//! self-contained: loading them gives the same draws and run scenarios), `shard.json`
//! (which slice, and whether it finished), `rows.csv`, `traces.csv`, `summary.json` and
//! `report/`. `rows.csv` is written last, by rename, so a killed shard never leaves one.

use crate::fly::{Flyer, Row, Trace};
use crate::report::{self, CampaignSummary, Timing};
use crate::rows;
use crate::spec::Campaign;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `shard.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// Shard index (0 for a whole campaign).
    pub index: u64,
    /// Number of shards (1 for a whole campaign).
    pub count: u64,
    /// Runs in this shard.
    pub runs: u64,
    /// Whether the shard finished (its rows are complete).
    pub done: bool,
    /// Wall time of its flights, s.
    pub wall_s: f64,
    /// Threads it flew on.
    pub threads: usize,
}

/// How to fly a campaign into a folder.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Override the campaign's number of runs.
    pub runs: Option<u64>,
    /// `(index, count)`: fly only that slice.
    pub shard: Option<(u64, u64)>,
    /// Threads (0: every core).
    pub threads: usize,
    /// Progress bar on stderr.
    pub progress: bool,
    /// Draw the report's plots (a shard's report has none unless asked).
    pub plots: bool,
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes `text` to `path` through a temporary file and a rename.
fn write_atomic(path: &Path, text: &str) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    write(&tmp, text)?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

fn write_shard(dir: &Path, s: &ShardInfo) -> Result<(), String> {
    let j = serde_json::to_string_pretty(s).map_err(|e| e.to_string())?;
    write_atomic(&dir.join("shard.json"), &(j + "\n"))
}

/// Parses `i/N` (0 <= i < N).
pub fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("--shard {s}: expected INDEX/COUNT, e.g. 0/4"))?;
    let i: u64 = i
        .trim()
        .parse()
        .map_err(|e| format!("--shard {s}: index: {e}"))?;
    let n: u64 = n
        .trim()
        .parse()
        .map_err(|e| format!("--shard {s}: count: {e}"))?;
    if n == 0 || i >= n {
        return Err(format!(
            "--shard {s}: the index must be within 0..{n} (0-based, like SLURM_ARRAY_TASK_ID)"
        ));
    }
    Ok((i, n))
}

/// Writes the self-contained campaign files into `dir`.
pub fn write_campaign(dir: &Path, c: &Campaign) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let (ct, bt) = c.to_files()?;
    write(&dir.join("campaign.toml"), &ct)?;
    write(&dir.join("base_scenario.toml"), &bt)
}

/// What a finished folder holds.
pub struct Output {
    /// The campaign.
    pub campaign: Campaign,
    /// Its slice.
    pub shard: ShardInfo,
    /// Rows, by run.
    pub rows: Vec<Row>,
    /// Traces, by run.
    pub traces: BTreeMap<u64, Trace>,
    /// The summary that was written.
    pub summary: CampaignSummary,
}

/// Flies `c` (or its shard) into `dir`.
pub fn run(c: &mut Campaign, dir: &Path, o: &RunOptions) -> Result<Output, String> {
    if let Some(r) = o.runs {
        if r == 0 || r > crate::spec::MAX_RUNS {
            return Err(format!(
                "--runs {r}: must be within 1..={}",
                crate::spec::MAX_RUNS
            ));
        }
        c.runs = r;
    }
    let (index, count) = o.shard.unwrap_or((0, 1));
    let runs = c.shard_runs(index, count);
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for f in ["rows.csv", "traces.csv", "summary.json", "shard.json"] {
        let _ = std::fs::remove_file(dir.join(f));
    }
    write_campaign(dir, c)?;
    let threads = if o.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        o.threads
    };
    let mut info = ShardInfo {
        index,
        count,
        runs: runs.len() as u64,
        done: false,
        wall_s: 0.0,
        threads,
    };
    write_shard(dir, &info)?;
    let flyer = Flyer::new(c)?;
    let t0 = std::time::Instant::now();
    let results = flyer.fly_all(&runs, threads, o.progress);
    let wall = t0.elapsed().as_secs_f64();
    let mut rows_v = Vec::with_capacity(results.len());
    let mut traces = BTreeMap::new();
    for r in results {
        traces.insert(r.row.run, r.trace);
        rows_v.push(r.row);
    }
    write_atomic(
        &dir.join("traces.csv"),
        &rows::traces_csv(traces.iter().map(|(k, t)| (*k, t))),
    )?;
    write_atomic(&dir.join("rows.csv"), &rows::rows_csv(c, &rows_v))?;
    info.done = true;
    info.wall_s = wall;
    write_shard(dir, &info)?;
    let timing = Timing {
        wall_s: wall,
        threads,
        flights_per_hour: rows_v.len() as f64 * 3600.0 / wall.max(1e-9),
        shards: Vec::new(),
    };
    let shard = o.shard.map(|(i, n)| [i, n]);
    let sum = report::summarize(c, &rows_v, shard, timing);
    let sum = report::write(dir, c, &rows_v, &traces, sum, o.plots || shard.is_none())?;
    Ok(Output {
        campaign: c.clone(),
        shard: info,
        rows: rows_v,
        traces,
        summary: sum,
    })
}

/// A folder's campaign and slice; `rows.csv` is read when present.
pub struct Loaded {
    /// Folder.
    pub dir: PathBuf,
    /// Text of its `campaign.toml` and `base_scenario.toml` (to compare folders).
    pub text: (String, String),
    /// The campaign.
    pub campaign: Campaign,
    /// Its slice.
    pub shard: ShardInfo,
    /// Its rows, if it finished.
    pub rows: Option<Vec<Row>>,
}

/// Reads a campaign output folder.
pub fn load(dir: &Path) -> Result<Loaded, String> {
    let d = dir.display();
    if !dir.is_dir() {
        return Err(format!("{d}: no such folder"));
    }
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).map_err(|e| format!("{d}/{f}: {e}"));
    let ct = read("campaign.toml")?;
    let bt = read("base_scenario.toml")?;
    let campaign = Campaign::load(&dir.join("campaign.toml"))?;
    let shard: ShardInfo =
        serde_json::from_str(&read("shard.json")?).map_err(|e| format!("{d}/shard.json: {e}"))?;
    let rows = match std::fs::read_to_string(dir.join("rows.csv")) {
        Ok(t) => Some(rows::parse_rows(&campaign, &t, &format!("{d}/rows.csv"))?),
        Err(_) => None,
    };
    Ok(Loaded {
        dir: dir.to_path_buf(),
        text: (ct, bt),
        campaign,
        shard,
        rows,
    })
}

fn run_list(runs: &[u64]) -> String {
    let shown: Vec<String> = runs.iter().take(6).map(|r| r.to_string()).collect();
    if runs.len() > 6 {
        format!("{}, ... ({} runs)", shown.join(", "), runs.len())
    } else {
        format!(
            "{} ({} run{})",
            shown.join(", "),
            runs.len(),
            if runs.len() == 1 { "" } else { "s" }
        )
    }
}

/// The shards by index, refusing one of another campaign, of another shard count, or
/// twice.
fn index_shards(loaded: &[Loaded], count: u64) -> Result<BTreeMap<u64, &Loaded>, String> {
    let first = &loaded[0];
    let text0 = &first.text;
    let mut by_index: BTreeMap<u64, &Loaded> = BTreeMap::new();
    for l in loaded {
        let d = l.dir.display();
        if l.text != *text0 {
            return Err(format!(
                "merge: {d} belongs to another campaign (its campaign.toml or base_scenario.toml differs from {}'s)",
                first.dir.display()
            ));
        }
        if l.shard.count != count {
            return Err(format!(
                "merge: {d} is shard {}/{}, but the merge expects {count} shards",
                l.shard.index, l.shard.count
            ));
        }
        if let Some(o) = by_index.insert(l.shard.index, l) {
            return Err(format!(
                "merge: shard {}/{count} appears twice: {} and {d}",
                l.shard.index,
                o.dir.display()
            ));
        }
    }
    Ok(by_index)
}

/// Every shard's rows in shard order, and a line for each shard that is missing or does
/// not hold exactly its runs.
fn collect_rows(
    c0: &Campaign,
    by_index: &BTreeMap<u64, &Loaded>,
    count: u64,
) -> (Vec<Row>, Vec<String>) {
    let mut all: Vec<Row> = Vec::new();
    let mut missing: Vec<String> = Vec::new();
    for i in 0..count {
        let want = c0.shard_runs(i, count);
        match by_index.get(&i) {
            None => missing.push(format!(
                "shard {i}/{count} (runs {}): no folder among the inputs holds it (the task never wrote its output)",
                run_list(&want)
            )),
            Some(l) => match &l.rows {
                None => missing.push(format!(
                    "shard {i}/{count} (runs {}): {} has no rows.csv (the task was killed or failed before finishing)",
                    run_list(&want),
                    l.dir.display()
                )),
                Some(rows) => {
                    let got: Vec<u64> = rows.iter().map(|r| r.run).collect();
                    if got != want {
                        let lost: Vec<u64> =
                            want.iter().copied().filter(|r| !got.contains(r)).collect();
                        missing.push(format!(
                            "shard {i}/{count}: {}/rows.csv does not hold exactly its runs (missing {})",
                            l.dir.display(),
                            run_list(&lost)
                        ));
                    } else {
                        all.extend(rows.iter().cloned());
                    }
                }
            },
        }
    }
    (all, missing)
}

/// Merges shard folders into `out`: exactly the rows of the unsharded campaign, or an
/// error naming every missing or incomplete shard (nothing is written then).
pub fn merge(inputs: &[PathBuf], out: &Path, expect: Option<u64>) -> Result<Output, String> {
    let mut problems: Vec<String> = Vec::new();
    let mut loaded: Vec<Loaded> = Vec::new();
    for dir in inputs {
        match load(dir) {
            Ok(l) => loaded.push(l),
            Err(e) => problems.push(e),
        }
    }
    let Some(first) = loaded.first() else {
        return Err(format!(
            "merge: no readable shard among {} folder(s): {}",
            inputs.len(),
            problems.join("; ")
        ));
    };
    let count = expect.unwrap_or(first.shard.count);
    let c0 = first.campaign.clone();
    let text0 = first.text.clone();
    let by_index = index_shards(&loaded, count)?;
    let (mut all, missing) = collect_rows(&c0, &by_index, count);
    if !missing.is_empty() {
        return Err(format!(
            "merge: {} of {count} shards missing or incomplete, nothing merged: {}{}",
            missing.len(),
            missing.join("; "),
            if problems.is_empty() {
                String::new()
            } else {
                format!("; unreadable inputs: {}", problems.join("; "))
            }
        ));
    }
    all.sort_by_key(|r| r.run);
    let mut traces: BTreeMap<u64, Trace> = BTreeMap::new();
    let mut timing = Timing::default();
    for (i, l) in &by_index {
        let f = l.dir.join("traces.csv");
        let t = std::fs::read_to_string(&f).map_err(|e| format!("{}: {e}", f.display()))?;
        traces.extend(rows::parse_traces(&t, &f.display().to_string())?);
        timing.wall_s += l.shard.wall_s;
        timing.threads = timing.threads.max(l.shard.threads);
        timing.shards.push((*i, l.shard.wall_s, l.shard.threads));
    }
    timing.flights_per_hour = all.len() as f64 * 3600.0 / timing.wall_s.max(1e-9);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    write(&out.join("campaign.toml"), &text0.0)?;
    write(&out.join("base_scenario.toml"), &text0.1)?;
    write_atomic(
        &out.join("traces.csv"),
        &rows::traces_csv(traces.iter().map(|(k, t)| (*k, t))),
    )?;
    write_atomic(&out.join("rows.csv"), &rows::rows_csv(&c0, &all))?;
    let info = ShardInfo {
        index: 0,
        count: 1,
        runs: all.len() as u64,
        done: true,
        wall_s: timing.wall_s,
        threads: timing.threads,
    };
    write_shard(out, &info)?;
    let sum = report::summarize(&c0, &all, None, timing);
    let sum = report::write(out, &c0, &all, &traces, sum, true)?;
    Ok(Output {
        campaign: c0,
        shard: info,
        rows: all,
        traces,
        summary: sum,
    })
}
