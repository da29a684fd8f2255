//! `ghv compare`: flights side by side. The criteria of every run in one table (a column
//! per run), the differences of every figure against the first run, and overlay plots of
//! the outer loop, the inner loop and the surfaces, one colour per run with a legend naming
//! its controller.

use crate::data::{Aligned, FlightData};
use crate::plot::{time_panels, Panel, Series, PALETTE};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One flight to compare: its folder, its summary and its recorded data.
pub struct Run {
    /// The run folder.
    pub dir: PathBuf,
    /// Its label in tables and legends (`folder: controller`).
    pub label: String,
    /// `report/summary.json` of the run.
    pub summary: serde_json::Value,
    /// Its log.
    pub data: FlightData,
}

impl Run {
    /// Reads `DIR/report/summary.json` and `DIR/run.mcap`.
    pub fn load(dir: &Path) -> Result<Self, String> {
        let sp = dir.join("report/summary.json");
        let text = std::fs::read_to_string(&sp).map_err(|e| {
            format!(
                "{}: {e} (a run folder of `ghv run`, with its report)",
                sp.display()
            )
        })?;
        let summary: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", sp.display()))?;
        let log = dir.join("run.mcap");
        if !log.is_file() {
            return Err(format!(
                "{}: no such log (compare needs the log of a process run)",
                log.display()
            ));
        }
        let data = FlightData::from_mcap(&log)?;
        let name = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let controller = summary["controller_detail"]
            .as_str()
            .or(summary["controller"].as_str())
            .unwrap_or("?")
            .to_string();
        Ok(Self {
            dir: dir.to_path_buf(),
            label: format!("{name}: {controller}"),
            summary,
            data,
        })
    }
}

/// One criterion across the runs.
#[derive(Debug, Clone, Serialize)]
pub struct CheckRow {
    /// Criterion name.
    pub name: String,
    /// Its limit (from the first run that evaluated it).
    pub limit: f64,
    /// Per run: value, or `None` when the run did not evaluate it.
    pub values: Vec<Option<f64>>,
    /// Per run: passed (`None`: not evaluated).
    pub pass: Vec<Option<bool>>,
}

/// One figure across the runs, with its difference to the first run.
#[derive(Debug, Clone, Serialize)]
pub struct MetricRow {
    /// Figure name (a key of the summary's `metrics`).
    pub name: String,
    /// Per run.
    pub values: Vec<f64>,
    /// Per run: value minus the first run's.
    pub minus_first: Vec<f64>,
}

/// The comparison's `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// The runs, in order (folder and controller).
    pub runs: Vec<String>,
    /// Per run: the verdict.
    pub pass: Vec<bool>,
    /// Per run: the checks that failed.
    pub failed: Vec<Vec<String>>,
    /// Every criterion, a column per run.
    pub checks: Vec<CheckRow>,
    /// Every scalar figure, with the differences to the first run.
    pub metrics: Vec<MetricRow>,
    /// PNG files written, relative to the output folder.
    pub plots: Vec<String>,
}

/// Compares `runs` into `out` (summary.json, summary.md, overlay PNGs).
pub fn compare(runs: &[Run], out: &Path) -> Result<Comparison, String> {
    if runs.len() < 2 {
        return Err("compare needs at least two runs".into());
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let summaries: Vec<&serde_json::Value> = runs.iter().map(|r| &r.summary).collect();
    let mut c = Comparison {
        runs: runs.iter().map(|r| r.label.clone()).collect(),
        pass: summaries.iter().map(|s| s["pass"] == true).collect(),
        failed: summaries
            .iter()
            .map(|s| {
                s["checks"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter(|c| c["evaluated"] == true && c["pass"] == false)
                    .filter_map(|c| c["name"].as_str().map(String::from))
                    .collect()
            })
            .collect(),
        checks: check_rows(&summaries),
        metrics: metric_rows(&summaries),
        plots: Vec::new(),
    };
    c.plots = overlays(runs, out)?;
    let j = serde_json::to_string_pretty(&c).map_err(|e| e.to_string())?;
    let jp = out.join("summary.json");
    std::fs::write(&jp, j + "\n").map_err(|e| format!("{}: {e}", jp.display()))?;
    let mp = out.join("summary.md");
    std::fs::write(&mp, markdown(&c, runs)).map_err(|e| format!("{}: {e}", mp.display()))?;
    Ok(c)
}

fn check_rows(summaries: &[&serde_json::Value]) -> Vec<CheckRow> {
    let mut names: Vec<String> = Vec::new();
    for s in summaries {
        for ch in s["checks"].as_array().into_iter().flatten() {
            if let Some(n) = ch["name"].as_str() {
                if !names.iter().any(|x| x == n) {
                    names.push(n.to_string());
                }
            }
        }
    }
    names
        .into_iter()
        .map(|name| {
            let find = |s: &serde_json::Value| -> Option<serde_json::Value> {
                s["checks"]
                    .as_array()?
                    .iter()
                    .find(|c| c["name"] == name.as_str())
                    .cloned()
            };
            let cells: Vec<Option<serde_json::Value>> = summaries.iter().map(|s| find(s)).collect();
            let evaluated = |c: &Option<serde_json::Value>| {
                c.as_ref().filter(|c| c["evaluated"] == true).cloned()
            };
            CheckRow {
                limit: cells
                    .iter()
                    .filter_map(evaluated)
                    .find_map(|c| c["limit"].as_f64())
                    .unwrap_or(f64::NAN),
                values: cells
                    .iter()
                    .map(|c| evaluated(c).and_then(|c| c["value"].as_f64()))
                    .collect(),
                pass: cells
                    .iter()
                    .map(|c| evaluated(c).and_then(|c| c["pass"].as_bool()))
                    .collect(),
                name,
            }
        })
        .collect()
}

fn metric_rows(summaries: &[&serde_json::Value]) -> Vec<MetricRow> {
    let Some(first) = summaries[0]["metrics"].as_object() else {
        return Vec::new();
    };
    first
        .iter()
        .filter(|(_, v)| v.is_number())
        .map(|(name, _)| {
            let values: Vec<f64> = summaries
                .iter()
                .map(|s| s["metrics"][name].as_f64().unwrap_or(f64::NAN))
                .collect();
            MetricRow {
                name: name.clone(),
                minus_first: values.iter().map(|v| v - values[0]).collect(),
                values,
            }
        })
        .collect()
}

fn num(v: f64) -> String {
    if !v.is_finite() {
        "n/a".into()
    } else if v == 0.0 || (v.abs() >= 0.01 && v.abs() < 1e6) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

fn markdown(c: &Comparison, runs: &[Run]) -> String {
    let mut o = String::from("# Comparison\n\n");
    for (i, r) in runs.iter().enumerate() {
        let _ = writeln!(
            o,
            "- run {}: `{}` ({}) — {}{}",
            i + 1,
            r.dir.display(),
            r.label,
            if c.pass[i] { "PASS" } else { "**FAIL**" },
            if c.failed[i].is_empty() {
                String::new()
            } else {
                format!(" (failed: {})", c.failed[i].join(", "))
            }
        );
    }
    let cols: String = (1..=runs.len()).map(|i| format!(" run {i} |")).collect();
    let rule: String = (0..runs.len()).map(|_| "---:|").collect();
    let _ = writeln!(
        o,
        "\n## Pass criteria\n\n| check | limit |{cols}\n|---|---:|{rule}"
    );
    for row in &c.checks {
        let cells: String = row
            .values
            .iter()
            .zip(&row.pass)
            .map(|(v, p)| match (v, p) {
                (Some(v), Some(true)) => format!(" {} |", num(*v)),
                (Some(v), Some(false)) => format!(" **{}** FAIL |", num(*v)),
                _ => " not evaluated |".to_string(),
            })
            .collect();
        let _ = writeln!(o, "| {} | {} |{cells}", row.name, num(row.limit));
    }
    let _ = writeln!(
        o,
        "\n## Figures (differences against run 1 in parentheses)\n\n| figure |{cols}\n|---|{rule}"
    );
    for m in &c.metrics {
        let cells: String = m
            .values
            .iter()
            .zip(&m.minus_first)
            .enumerate()
            .map(|(i, (v, d))| {
                if i == 0 {
                    format!(" {} |", num(*v))
                } else {
                    format!(" {} ({:+.3e}) |", num(*v), d)
                }
            })
            .collect();
        let _ = writeln!(o, "| {} |{cells}", m.name);
    }
    let _ = writeln!(o, "\n## Plots\n");
    for p in &c.plots {
        let _ = writeln!(o, "![{p}]({p})");
    }
    o
}

/// One overlaid column of a figure: y-axis label and how to read it from a run.
type Overlay = (&'static str, fn(&Aligned) -> Vec<f64>);

const OUTER: &[Overlay] = &[
    ("Mach", |a| a.col(|x| x.mach)),
    ("altitude (ft)", |a| a.col(|x| x.alt_ft)),
    ("beta (deg)", |a| a.col(|x| x.beta_rad.to_degrees())),
    ("psi (deg)", |a| a.col(|x| x.psi_rad.to_degrees())),
];
const INNER: &[Overlay] = &[
    ("phi (deg)", |a| a.col(|x| x.phi_rad.to_degrees())),
    ("theta (deg)", |a| a.col(|x| x.theta_rad.to_degrees())),
    ("theta ref - theta (deg)", |a| {
        a.refs
            .iter()
            .zip(&a.truth)
            .map(|(r, x)| (r.theta_ref_rad - x.theta_rad).to_degrees())
            .collect()
    }),
    ("alpha (deg)", |a| a.col(|x| x.alpha_rad.to_degrees())),
];
const SURFACES: &[Overlay] = &[
    ("elevator (deg)", |a| {
        a.commands.iter().map(|c| c.elevator_deg).collect()
    }),
    ("aileron (deg)", |a| {
        a.commands.iter().map(|c| c.aileron_deg).collect()
    }),
    ("rudder (deg)", |a| {
        a.commands.iter().map(|c| c.rudder_deg).collect()
    }),
    ("equivalence ratio", |a| {
        a.commands.iter().map(|c| c.equivalence_ratio).collect()
    }),
];

fn overlays(runs: &[Run], out: &Path) -> Result<Vec<String>, String> {
    crate::plot::register_font(None)?;
    let aligned: Vec<Aligned> = runs.iter().map(|r| Aligned::new(&r.data)).collect();
    // Runs of different lengths: plot each on its own time axis, the longest as the frame.
    let longest = aligned
        .iter()
        .max_by(|a, b| a.t_s.len().cmp(&b.t_s.len()))
        .expect("at least two runs");
    let mut files = Vec::new();
    for (file, title, set) in [
        ("compare_outer_loop.png", "outer loop", OUTER),
        ("compare_inner_loop.png", "inner loop", INNER),
        ("compare_surfaces.png", "surface commands", SURFACES),
    ] {
        let cols: Vec<Vec<Vec<f64>>> = set
            .iter()
            .map(|(_, f)| {
                aligned
                    .iter()
                    .map(|a| pad(f(a), longest.t_s.len()))
                    .collect()
            })
            .collect();
        let panels: Vec<Panel> = set
            .iter()
            .zip(&cols)
            .map(|((ylabel, _), ys)| Panel {
                ylabel,
                series: ys
                    .iter()
                    .zip(runs)
                    .enumerate()
                    .map(|(k, (y, r))| Series {
                        label: &r.label,
                        y,
                        color: PALETTE[k % PALETTE.len()],
                        dashed: k > 0 && k % 2 == 0,
                    })
                    .collect(),
            })
            .collect();
        let p = out.join(file);
        time_panels(
            &p,
            &format!("comparison — {title}"),
            &longest.t_s,
            &panels,
            &[],
        )?;
        files.push(file.to_string());
    }
    Ok(files)
}

/// `v` on `n` samples: a shorter run ends early (NaN past its end, which the plots skip).
fn pad(mut v: Vec<f64>, n: usize) -> Vec<f64> {
    v.resize(n, f64::NAN);
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_put_every_run_in_a_column_and_differences_against_the_first() {
        let a = serde_json::json!({"checks": [
            {"name": "finite", "value": 0.0, "limit": 0.0, "evaluated": true, "pass": true},
            {"name": "envelope", "value": 0.0, "limit": 0.0, "evaluated": false, "pass": false}],
            "metrics": {"final_mach": 7.0, "elevator_range_deg": [1.0, 2.0]}});
        let b = serde_json::json!({"checks": [
            {"name": "finite", "value": 1.0, "limit": 0.0, "evaluated": true, "pass": false},
            {"name": "envelope", "value": 3.0, "limit": 0.0, "evaluated": true, "pass": false}],
            "metrics": {"final_mach": 6.5}});
        let rows = check_rows(&[&a, &b]);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].values, [Some(0.0), Some(1.0)]);
        assert_eq!(rows[0].pass, [Some(true), Some(false)]);
        assert_eq!(
            rows[1].values,
            [None, Some(3.0)],
            "not evaluated stays empty"
        );
        let m = metric_rows(&[&a, &b]);
        assert_eq!(m.len(), 1, "scalar figures only");
        assert_eq!(m[0].minus_first, [0.0, -0.5]);
    }
}
