//! The campaign report: `summary.json` and `report/campaign.md` with the pass rate and its
//! 95 % Wilson interval, a histogram of each criterion against its limit, percentile
//! envelopes over time of Mach, altitude, theta and elevator, the worst runs, and the rank
//! correlation of every drawn parameter with every criterion (what drives the failures).

use crate::fly::{Row, Trace};
use crate::spec::Campaign;
use crate::stats::{percentile, spearman, wilson, Z95};
use ghv_report::plot::{self, Panel, Series, FONT, PALETTE};
use plotters::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One criterion over the campaign.
#[derive(Debug, Clone, Serialize)]
pub struct CriterionStats {
    /// Name.
    pub name: String,
    /// Its limit.
    pub limit: f64,
    /// Runs judged on it.
    pub evaluated: u64,
    /// Runs that failed it.
    pub failed: u64,
    /// Smallest, median, 95th percentile and largest value over the judged runs.
    pub min: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

/// One of the worst runs.
#[derive(Debug, Clone, Serialize)]
pub struct WorstRun {
    /// Run index.
    pub run: u64,
    /// `ok` or the error.
    pub status: String,
    /// Criteria it failed.
    pub failed: Vec<String>,
    /// The criterion nearest (or furthest past) its limit.
    pub worst_criterion: String,
    /// Its value over its limit.
    pub worst_ratio: f64,
}

/// How strongly a parameter goes with a criterion (or with failing).
#[derive(Debug, Clone, Serialize)]
pub struct Driver {
    /// Drawn parameter.
    pub parameter: String,
    /// Criterion, or `fail` (1 when the run failed).
    pub criterion: String,
    /// Spearman's rank correlation.
    pub spearman: f64,
}

/// Timing of the flights.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Timing {
    /// Wall time of the flights, s (per shard for a merge: their sum).
    pub wall_s: f64,
    /// Threads used.
    pub threads: usize,
    /// Flights per wall-clock hour (for a merge: per hour of summed shard time).
    pub flights_per_hour: f64,
    /// Per shard of a merge: (shard index, wall s, threads).
    pub shards: Vec<(u64, f64, usize)>,
}

/// `summary.json` of a campaign (or of one shard of it).
#[derive(Debug, Clone, Serialize)]
pub struct CampaignSummary {
    /// Campaign name.
    pub name: String,
    /// Runs of the whole campaign.
    pub runs_total: u64,
    /// Runs in this output.
    pub runs: u64,
    /// Seed.
    pub seed: u64,
    /// `[index, count]` of a shard, absent for a whole campaign.
    pub shard: Option<[u64; 2]>,
    /// Runs that passed every evaluated criterion.
    pub passed: u64,
    /// Runs that could not be flown.
    pub errors: u64,
    /// passed / runs.
    pub pass_rate: f64,
    /// 95 % Wilson interval of the pass rate.
    pub pass_rate_wilson95: [f64; 2],
    /// Per criterion.
    pub criteria: Vec<CriterionStats>,
    /// The worst runs, worst first.
    pub worst_runs: Vec<WorstRun>,
    /// Every parameter against failing, strongest first.
    pub failure_drivers: Vec<Driver>,
    /// Every parameter against every criterion.
    pub correlations: Vec<Driver>,
    /// Timing (not part of the rows: it depends on the machine).
    pub timing: Timing,
    /// PNG files in `report/`.
    pub plots: Vec<String>,
}

fn criterion_names(rows: &[Row]) -> Vec<(String, f64)> {
    let mut names: Vec<(String, f64)> = Vec::new();
    for r in rows {
        for c in &r.criteria {
            if !names.iter().any(|n| n.0 == c.name) {
                names.push((c.name.clone(), c.limit));
            }
        }
    }
    names
}

/// The criterion value of `r`, if judged.
fn value(r: &Row, name: &str) -> f64 {
    r.criteria
        .iter()
        .find(|c| c.name == name && c.evaluated)
        .map_or(f64::NAN, |c| c.value)
}

/// Each criterion's statistics over the runs that evaluated it.
fn criterion_stats(rows: &[Row], names: &[(String, f64)]) -> Vec<CriterionStats> {
    names
        .iter()
        .map(|(name, limit)| {
            let mut v: Vec<f64> = rows
                .iter()
                .map(|r| value(r, name))
                .filter(|v| !v.is_nan())
                .collect();
            v.sort_by(f64::total_cmp);
            let failed = rows
                .iter()
                .filter(|r| {
                    r.criteria
                        .iter()
                        .any(|x| &x.name == name && x.evaluated && !x.pass)
                })
                .count() as u64;
            CriterionStats {
                name: name.clone(),
                limit: *limit,
                evaluated: v.len() as u64,
                failed,
                min: v.first().copied().unwrap_or(f64::NAN),
                p50: percentile(&v, 50.0),
                p95: percentile(&v, 95.0),
                max: v.last().copied().unwrap_or(f64::NAN),
            }
        })
        .collect()
}

/// The ten worst runs: errors first, then the most failed criteria, then the largest
/// value/limit ratio.
fn worst_runs(rows: &[Row]) -> Vec<WorstRun> {
    let mut worst: Vec<WorstRun> = rows
        .iter()
        .map(|r| {
            let failed: Vec<String> = r
                .criteria
                .iter()
                .filter(|x| x.evaluated && !x.pass)
                .map(|x| x.name.clone())
                .collect();
            let (wc, wr) = r
                .criteria
                .iter()
                .filter(|x| x.evaluated)
                .map(|x| {
                    let ratio = if x.limit > 0.0 {
                        x.value / x.limit
                    } else if x.pass {
                        0.0
                    } else {
                        f64::INFINITY
                    };
                    (x.name.clone(), ratio)
                })
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or(("-".into(), f64::NAN));
            WorstRun {
                run: r.run,
                status: r.status.clone(),
                failed,
                worst_criterion: wc,
                worst_ratio: wr,
            }
        })
        .collect();
    worst.sort_by(|a, b| {
        (b.status != "ok")
            .cmp(&(a.status != "ok"))
            .then(b.failed.len().cmp(&a.failed.len()))
            .then(b.worst_ratio.total_cmp(&a.worst_ratio))
            .then(a.run.cmp(&b.run))
    });
    worst.truncate(10);
    worst
}

/// Spearman rank correlations of each drawn parameter with failing (sorted by strength)
/// and with each criterion.
fn drivers(c: &Campaign, rows: &[Row], names: &[(String, f64)]) -> (Vec<Driver>, Vec<Driver>) {
    let fail: Vec<f64> = rows
        .iter()
        .map(|r| if r.pass { 0.0 } else { 1.0 })
        .collect();
    let mut failure_drivers = Vec::new();
    let mut correlations = Vec::new();
    for (i, d) in c.dispersions.iter().enumerate() {
        let x: Vec<f64> = rows
            .iter()
            .map(|r| r.draws.get(i).copied().unwrap_or(f64::NAN))
            .collect();
        if let Some(rho) = spearman(&x, &fail) {
            failure_drivers.push(Driver {
                parameter: d.path.clone(),
                criterion: "fail".into(),
                spearman: rho,
            });
        }
        for (name, _) in names {
            let y: Vec<f64> = rows.iter().map(|r| value(r, name)).collect();
            if let Some(rho) = spearman(&x, &y) {
                correlations.push(Driver {
                    parameter: d.path.clone(),
                    criterion: name.clone(),
                    spearman: rho,
                });
            }
        }
    }
    failure_drivers.sort_by(|a, b| b.spearman.abs().total_cmp(&a.spearman.abs()));
    (failure_drivers, correlations)
}

/// Computes the summary of `rows` (sorted by run).
pub fn summarize(
    c: &Campaign,
    rows: &[Row],
    shard: Option<[u64; 2]>,
    timing: Timing,
) -> CampaignSummary {
    let n = rows.len() as u64;
    let passed = rows.iter().filter(|r| r.pass).count() as u64;
    let errors = rows.iter().filter(|r| r.status != "ok").count() as u64;
    let names = criterion_names(rows);
    let criteria = criterion_stats(rows, &names);
    let worst = worst_runs(rows);
    let (failure_drivers, correlations) = drivers(c, rows, &names);
    CampaignSummary {
        name: c.name.clone(),
        runs_total: c.runs,
        runs: n,
        seed: c.seed,
        shard,
        passed,
        errors,
        pass_rate: if n > 0 { passed as f64 / n as f64 } else { 0.0 },
        pass_rate_wilson95: wilson(passed, n, Z95),
        criteria,
        worst_runs: worst,
        failure_drivers,
        correlations,
        timing,
        plots: Vec::new(),
    }
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A histogram of one criterion with its limit as a red line.
fn histogram(path: &Path, s: &CriterionStats, values: &[f64]) -> DrawResult {
    let root = BitMapBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut lo = s.min.min(s.limit);
    let mut hi = s.max.max(s.limit);
    if !(lo.is_finite() && hi.is_finite()) {
        lo = 0.0;
        hi = 1.0;
    }
    if hi - lo <= 1e-12 * (lo.abs() + hi.abs()).max(1e-300) {
        let pad = (lo.abs() * 0.05).max(1e-6);
        lo -= pad;
        hi += pad;
    }
    let pad = 0.04 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    let bins = 30usize;
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for v in values {
        let b = (((v - lo) / w).floor().max(0.0) as usize).min(bins - 1);
        counts[b] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{}: {} runs, {} failed (limit {})",
                s.name, s.evaluated, s.failed, s.limit
            ),
            (FONT, 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(lo..hi, 0u32..(top + top / 8 + 1))?;
    chart
        .configure_mesh()
        .x_desc(s.name.as_str())
        .y_desc("runs")
        .label_style((FONT, 13))
        .draw()?;
    chart.draw_series(counts.iter().enumerate().map(|(i, &c)| {
        let x0 = lo + i as f64 * w;
        Rectangle::new([(x0, 0), (x0 + w, c)], PALETTE[0].mix(0.7).filled())
    }))?;
    chart
        .draw_series(LineSeries::new(
            [(s.limit, 0), (s.limit, top + top / 8 + 1)],
            RED.stroke_width(2),
        ))?
        .label(format!("limit {}", s.limit))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()?;
    root.present()?;
    Ok(())
}

/// A bar chart of each parameter's rank correlation with failing.
fn drivers_chart(path: &Path, d: &[Driver]) -> DrawResult {
    let h = (120 + 28 * d.len()) as u32;
    let root = BitMapBackend::new(path, (760, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = d.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Spearman correlation of each drawn parameter with failing",
            (FONT, 18),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(220)
        .build_cartesian_2d(-1.0f64..1.0f64, 0..n)?;
    let labels: Vec<String> = d.iter().map(|x| x.parameter.clone()).collect();
    chart
        .configure_mesh()
        .y_labels(n)
        .y_label_formatter(&|i| labels.get(*i).cloned().unwrap_or_default())
        .x_desc("rho (1 = larger values fail more)")
        .label_style((FONT, 13))
        .draw()?;
    chart.draw_series(d.iter().enumerate().map(|(i, x)| {
        let c = if x.spearman >= 0.0 {
            PALETTE[1]
        } else {
            PALETTE[0]
        };
        Rectangle::new([(0.0, i), (x.spearman, i + 1)], c.mix(0.75).filled())
    }))?;
    root.present()?;
    Ok(())
}

/// Percentile envelopes over time (min, 5 %, median, 95 %, max) of the four signals.
fn envelopes(path: &Path, title: &str, traces: &BTreeMap<u64, Trace>) -> Result<(), String> {
    let len = traces.values().map(|t| t.t_s.len()).max().unwrap_or(0);
    let full: Vec<&Trace> = traces.values().filter(|t| t.t_s.len() == len).collect();
    let Some(first) = full.first() else {
        return Ok(());
    };
    let t = first.t_s.clone();
    type Get = fn(&Trace) -> &Vec<f64>;
    let sigs: [(&str, Get); 4] = [
        ("Mach", |t| &t.mach),
        ("altitude, ft", |t| &t.alt_ft),
        ("theta, deg", |t| &t.theta_deg),
        ("elevator, deg", |t| &t.elevator_deg),
    ];
    let mut bands: Vec<[Vec<f64>; 5]> = Vec::new();
    for (_, get) in &sigs {
        let mut b: [Vec<f64>; 5] = Default::default();
        for i in 0..len {
            let mut v: Vec<f64> = full.iter().map(|tr| get(tr)[i]).collect();
            v.sort_by(f64::total_cmp);
            for (k, p) in [0.0, 5.0, 50.0, 95.0, 100.0].iter().enumerate() {
                b[k].push(percentile(&v, *p));
            }
        }
        bands.push(b);
    }
    let labels = ["min", "5 %", "median", "95 %", "max"];
    let panels: Vec<Panel> = sigs
        .iter()
        .zip(&bands)
        .map(|((name, _), b)| Panel {
            ylabel: name,
            series: (0..5)
                .map(|k| Series {
                    label: labels[k],
                    y: &b[k],
                    color: [PALETTE[4], PALETTE[0], BLACK_RGB, PALETTE[0], PALETTE[4]][k],
                    dashed: k != 2,
                })
                .collect(),
        })
        .collect();
    plot::time_panels(path, title, &t, &panels, &[])
}

const BLACK_RGB: RGBColor = RGBColor(0, 0, 0);

fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// Writes `report/` (plots and `campaign.md`) and `summary.json` into `dir`.
pub fn write(
    dir: &Path,
    c: &Campaign,
    rows: &[Row],
    traces: &BTreeMap<u64, Trace>,
    mut s: CampaignSummary,
    plots: bool,
) -> Result<CampaignSummary, String> {
    let rdir = dir.join("report");
    std::fs::create_dir_all(&rdir).map_err(|e| format!("{}: {e}", rdir.display()))?;
    if plots {
        plot::register_font(None)?;
        for cs in &s.criteria {
            let v: Vec<f64> = rows
                .iter()
                .map(|r| value(r, &cs.name))
                .filter(|v| v.is_finite())
                .collect();
            let f = format!("hist_{}.png", cs.name);
            histogram(&rdir.join(&f), cs, &v).map_err(|e| format!("{f}: {e}"))?;
            s.plots.push(f);
        }
        if !traces.is_empty() {
            envelopes(
                &rdir.join("envelopes.png"),
                &format!(
                    "{}: percentile envelopes over {} runs",
                    c.name,
                    traces.len()
                ),
                traces,
            )?;
            s.plots.push("envelopes.png".into());
        }
        if !s.failure_drivers.is_empty() {
            drivers_chart(&rdir.join("drivers.png"), &s.failure_drivers)
                .map_err(|e| format!("drivers.png: {e}"))?;
            s.plots.push("drivers.png".into());
        }
    }
    let md = markdown(c, &s, dir);
    std::fs::write(rdir.join("campaign.md"), md).map_err(|e| format!("campaign.md: {e}"))?;
    let json = serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("summary.json"), json + "\n")
        .map_err(|e| format!("summary.json: {e}"))?;
    Ok(s)
}

fn dist_text(d: &crate::draw::Dist) -> String {
    use crate::draw::Dist::*;
    match *d {
        Uniform { min, max } => format!("uniform {min}..{max}"),
        Normal { mean, sigma, .. } => format!("normal, mean {mean}, sigma {sigma}"),
        TruncatedNormal {
            mean,
            sigma,
            min,
            max,
        } => format!("normal, mean {mean}, sigma {sigma}, truncated to {min}..{max}"),
        Fixed { value } => format!("fixed {value}"),
    }
}

fn markdown(c: &Campaign, s: &CampaignSummary, dir: &Path) -> String {
    let mut m = String::new();
    md_header(&mut m, c, s);
    md_criteria(&mut m, c, s);
    md_worst_runs(&mut m, s, dir);
    md_drivers(&mut m, c, s);
    m
}

/// Title, what was flown, the pass rate and the timing.
fn md_header(m: &mut String, c: &Campaign, s: &CampaignSummary) {
    let _ = writeln!(m, "# Campaign `{}`\n", c.name);
    let base = c
        .base
        .get("name")
        .and_then(|v| v.as_str())
        .unwrap_or("?")
        .to_string();
    let ctl = c
        .base
        .get("controller")
        .and_then(|v| v.get("kind").or(Some(v)))
        .and_then(|v| v.as_str())
        .unwrap_or("?")
        .to_string();
    // What else decides the flights: the slot's parameters and the plant step.
    let mut how: Vec<String> = c
        .base
        .get("controller")
        .and_then(|v| v.as_table())
        .map(|t| {
            t.iter()
                .filter(|(k, _)| k.as_str() != "kind")
                .map(|(k, v)| format!("{k} = {v}"))
                .collect()
        })
        .unwrap_or_default();
    if let Some(hz) = c
        .base
        .get("rates")
        .and_then(|r| r.get("plant_integration_hz"))
        .and_then(|v| v.as_integer())
    {
        how.push(format!("plant step {hz} Hz"));
    }
    let how: String = how.iter().map(|h| format!(", {h}")).collect();
    let _ = writeln!(
        m,
        "{} runs of scenario `{base}` (controller `{ctl}`{how}), seed {}{}.\n",
        s.runs,
        s.seed,
        match s.shard {
            Some([i, n]) => format!(", shard {i}/{n} of {} runs", s.runs_total),
            None => String::new(),
        }
    );
    let [lo, hi] = s.pass_rate_wilson95;
    let _ = writeln!(
        m,
        "**Pass rate: {}/{} = {:.1} %** (95 % Wilson interval {:.1}-{:.1} %); {} runs could not be flown.\n",
        s.passed,
        s.runs,
        100.0 * s.pass_rate,
        100.0 * lo,
        100.0 * hi,
        s.errors
    );
    if !s.timing.shards.is_empty() {
        let slowest = s.timing.shards.iter().map(|x| x.1).fold(0.0, f64::max);
        let _ = writeln!(
            m,
            "Merged from {} shards: {:.1} s of flight time summed over the shards (slowest shard {:.1} s, up to {} threads each; {:.0} flights per shard-hour). The campaign's wall time also holds queueing and start-up, which the shards do not see.\n",
            s.timing.shards.len(),
            s.timing.wall_s,
            slowest,
            s.timing.threads,
            s.timing.flights_per_hour
        );
    } else if s.timing.wall_s > 0.0 {
        let _ = writeln!(
            m,
            "Flown in {:.1} s on {} threads ({:.0} flights per hour).\n",
            s.timing.wall_s, s.timing.threads, s.timing.flights_per_hour
        );
    }
}

/// The dispersions, the criteria's statistics, the histograms and the envelopes.
fn md_criteria(m: &mut String, c: &Campaign, s: &CampaignSummary) {
    m.push_str("## Dispersions\n\n| parameter | distribution |\n|---|---|\n");
    for d in &c.dispersions {
        let _ = writeln!(m, "| `{}` | {} |", d.path, dist_text(&d.dist));
    }
    m.push_str("\n## Criteria\n\n| criterion | limit | judged | failed | min | median | 95 % | max |\n|---|---|---|---|---|---|---|---|\n");
    for x in &s.criteria {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            x.name,
            fmt(x.limit),
            x.evaluated,
            x.failed,
            fmt(x.min),
            fmt(x.p50),
            fmt(x.p95),
            fmt(x.max)
        );
    }
    m.push('\n');
    for p in s.plots.iter().filter(|p| p.starts_with("hist_")) {
        let _ = writeln!(m, "![{p}]({p})");
    }
    if s.plots.iter().any(|p| p == "envelopes.png") {
        m.push_str("\n## Envelopes over time\n\nMin, 5 %, median, 95 % and max over the runs at each time.\n\n![envelopes](envelopes.png)\n");
    }
}

/// The worst runs, each with the command that flies it again.
fn md_worst_runs(m: &mut String, s: &CampaignSummary, dir: &Path) {
    m.push_str("\n## Worst runs\n\n| run | status | failed | worst criterion | value / limit | fly it again |\n|---|---|---|---|---|---|\n");
    for w in &s.worst_runs {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | `ghv campaign rerun {} --run {}` |",
            w.run,
            w.status,
            if w.failed.is_empty() {
                "-".into()
            } else {
                w.failed.join(", ")
            },
            w.worst_criterion,
            fmt(w.worst_ratio),
            dir.display(),
            w.run
        );
    }
}

/// The parameters' rank correlations with failing and with each criterion.
fn md_drivers(m: &mut String, c: &Campaign, s: &CampaignSummary) {
    m.push_str("\n## What drives the failures\n\n");
    if s.failure_drivers.is_empty() {
        m.push_str(
            "No parameter varies, or every run has the same verdict: no correlation to show.\n",
        );
    } else {
        m.push_str("Spearman rank correlation of each drawn parameter with failing (1 when a run failed); positive: larger values fail more.\n\n| parameter | rho with fail |\n|---|---|\n");
        for d in &s.failure_drivers {
            let _ = writeln!(m, "| `{}` | {:+.3} |", d.parameter, d.spearman);
        }
        if s.plots.iter().any(|p| p == "drivers.png") {
            m.push_str("\n![drivers](drivers.png)\n");
        }
    }
    if !s.correlations.is_empty() {
        let names: Vec<&str> = s.criteria.iter().map(|c| c.name.as_str()).collect();
        m.push_str(
            "\nSpearman rank correlation of each parameter with each criterion:\n\n| parameter |",
        );
        for n in &names {
            let _ = write!(m, " {n} |");
        }
        m.push_str("\n|---|");
        for _ in &names {
            m.push_str("---|");
        }
        m.push('\n');
        for d in &c.dispersions {
            let _ = write!(m, "| `{}` |", d.path);
            for n in &names {
                match s
                    .correlations
                    .iter()
                    .find(|x| x.parameter == d.path && x.criterion == *n)
                {
                    Some(x) if x.spearman.abs() >= 0.3 => {
                        let _ = write!(m, " **{:+.2}** |", x.spearman);
                    }
                    Some(x) => {
                        let _ = write!(m, " {:+.2} |", x.spearman);
                    }
                    None => m.push_str(" - |"),
                }
            }
            m.push('\n');
        }
    }
}
