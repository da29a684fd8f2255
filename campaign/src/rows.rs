//! `rows.csv` (one row per run: every drawn value, every criterion with its limit and
//! verdict, the pass flag, the history digest) and `traces.csv` (the envelope samples),
//! written so that they read back bit for bit (`{:?}` floats): a merge rewrites exactly
//! the bytes of the unsharded campaign.

use crate::fly::{Criterion, Row, Trace};
use crate::spec::Campaign;
use std::collections::BTreeMap;
use std::fmt::Write as _;

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

/// Splits one CSV line (fields may be quoted).
fn split(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut q = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, q) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => q = !q,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Criterion names in order of first appearance over `rows` (sorted by run).
fn criterion_names(rows: &[Row]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for r in rows {
        for c in &r.criteria {
            if !names.contains(&c.name) {
                names.push(c.name.clone());
            }
        }
    }
    names
}

/// `rows.csv` of `rows` (sorted by run index).
pub fn rows_csv(c: &Campaign, rows: &[Row]) -> String {
    let names = criterion_names(rows);
    let mut s = String::from("run,status,pass");
    for d in &c.dispersions {
        let _ = write!(s, ",{}", d.path);
    }
    for n in &names {
        let _ = write!(s, ",{n},{n}.limit,{n}.pass");
    }
    s.push_str(",final_mach,final_alt_ft,history_digest\n");
    for r in rows {
        let _ = write!(s, "{},{},{}", r.run, quote(&r.status), r.pass);
        for v in &r.draws {
            let _ = write!(s, ",{v:?}");
        }
        for n in &names {
            match r.criteria.iter().find(|x| &x.name == n) {
                Some(x) => {
                    let verdict = match (x.evaluated, x.pass) {
                        (false, _) => "n/a",
                        (true, true) => "pass",
                        (true, false) => "fail",
                    };
                    let _ = write!(s, ",{:?},{:?},{verdict}", x.value, x.limit);
                }
                None => s.push_str(",,,"),
            }
        }
        let _ = writeln!(s, ",{:?},{:?},{}", r.final_mach, r.final_alt_ft, r.digest);
    }
    s
}

/// Reads `rows.csv` back (the campaign names the draw columns).
pub fn parse_rows(c: &Campaign, text: &str, file: &str) -> Result<Vec<Row>, String> {
    let mut lines = text.lines();
    let header = split(lines.next().ok_or_else(|| format!("{file}: empty"))?);
    let col = |n: &str| -> Result<usize, String> {
        header
            .iter()
            .position(|h| h == n)
            .ok_or_else(|| format!("{file}: no column `{n}` (not this campaign's rows?)"))
    };
    let (i_run, i_status, i_pass) = (col("run")?, col("status")?, col("pass")?);
    let draw_cols: Vec<usize> = c
        .dispersions
        .iter()
        .map(|d| col(&d.path))
        .collect::<Result<_, _>>()?;
    let names: Vec<String> = header
        .iter()
        .filter_map(|h| h.strip_suffix(".pass").map(str::to_string))
        .collect();
    let crit_cols: Vec<(usize, usize, usize)> = names
        .iter()
        .map(|n| {
            Ok((
                col(n)?,
                col(&format!("{n}.limit"))?,
                col(&format!("{n}.pass"))?,
            ))
        })
        .collect::<Result<_, String>>()?;
    let (i_m, i_a, i_d) = (
        col("final_mach")?,
        col("final_alt_ft")?,
        col("history_digest")?,
    );
    let mut rows = Vec::new();
    for (ln, line) in lines.enumerate() {
        let f = split(line);
        let at = |i: usize| -> Result<&str, String> {
            f.get(i)
                .map(String::as_str)
                .ok_or_else(|| format!("{file}: line {}: too few columns", ln + 2))
        };
        let num = |i: usize| -> Result<f64, String> {
            at(i)?
                .parse::<f64>()
                .map_err(|e| format!("{file}: line {}: column `{}`: {e}", ln + 2, header[i]))
        };
        let mut criteria = Vec::new();
        for (n, &(v, l, p)) in names.iter().zip(&crit_cols) {
            if at(v)?.is_empty() {
                continue;
            }
            let verdict = at(p)?;
            criteria.push(Criterion {
                name: n.clone(),
                value: num(v)?,
                limit: num(l)?,
                evaluated: verdict != "n/a",
                pass: verdict == "pass",
            });
        }
        rows.push(Row {
            run: at(i_run)?
                .parse()
                .map_err(|e| format!("{file}: line {}: run: {e}", ln + 2))?,
            status: at(i_status)?.to_string(),
            pass: at(i_pass)? == "true",
            draws: draw_cols
                .iter()
                .map(|&i| num(i))
                .collect::<Result<_, _>>()?,
            criteria,
            final_mach: num(i_m)?,
            final_alt_ft: num(i_a)?,
            digest: at(i_d)?.to_string(),
        });
    }
    Ok(rows)
}

/// Largest relative difference between the numeric cells of two tables of one shape
/// (`rows.csv`, `traces.csv`), `|a - b| / (max(|a|, |b|) + 1e-3)` (values near zero compare
/// absolutely), and where it is; columns in `skip` are left out, and every other cell that
/// is not a number must be equal. How a campaign at another plant step is held to the
/// 1 kHz one.
pub fn max_relative_difference(a: &str, b: &str, skip: &[&str]) -> Result<(f64, String), String> {
    let (la, lb): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    if la.len() != lb.len() {
        return Err(format!("{} lines against {}", la.len(), lb.len()));
    }
    let (Some(ha), Some(hb)) = (la.first(), lb.first()) else {
        return Ok((0.0, String::new()));
    };
    if ha != hb {
        return Err("the headers differ".into());
    }
    let header = split(ha);
    let mut worst = (0.0f64, String::new());
    for (i, (x, y)) in la.iter().zip(&lb).enumerate().skip(1) {
        let (x, y) = (split(x), split(y));
        for (j, (u, v)) in x.iter().zip(&y).enumerate() {
            let column = header.get(j).map_or("?", String::as_str);
            if skip.contains(&column) {
                continue;
            }
            let at = || format!("line {} column {column}: {u} vs {v}", i + 1);
            match (u.parse::<f64>(), v.parse::<f64>()) {
                (Ok(p), Ok(q)) => {
                    let d = (p - q).abs() / (p.abs().max(q.abs()) + 1e-3);
                    if d > worst.0 {
                        worst = (d, at());
                    }
                }
                _ if u != v => return Err(at()),
                _ => {}
            }
        }
    }
    Ok(worst)
}

/// `traces.csv` of `(run, trace)` pairs (sorted by run).
pub fn traces_csv<'a>(traces: impl Iterator<Item = (u64, &'a Trace)>) -> String {
    let mut s = String::from("run,t_s,mach,alt_ft,theta_deg,elevator_deg\n");
    for (run, t) in traces {
        for i in 0..t.t_s.len() {
            let _ = writeln!(
                s,
                "{run},{:?},{:?},{:?},{:?},{:?}",
                t.t_s[i], t.mach[i], t.alt_ft[i], t.theta_deg[i], t.elevator_deg[i]
            );
        }
    }
    s
}

/// Reads `traces.csv` back, by run.
pub fn parse_traces(text: &str, file: &str) -> Result<BTreeMap<u64, Trace>, String> {
    let mut out: BTreeMap<u64, Trace> = BTreeMap::new();
    for (ln, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 6 {
            return Err(format!("{file}: line {}: expected 6 columns", ln + 1));
        }
        let num = |i: usize| -> Result<f64, String> {
            f[i].parse::<f64>()
                .map_err(|e| format!("{file}: line {}: {e}", ln + 1))
        };
        let run: u64 = f[0]
            .parse()
            .map_err(|e| format!("{file}: line {}: run: {e}", ln + 1))?;
        let t = out.entry(run).or_default();
        t.t_s.push(num(1)?);
        t.mach.push(num(2)?);
        t.alt_ft.push(num(3)?);
        t.theta_deg.push(num(4)?);
        t.elevator_deg.push(num(5)?);
    }
    Ok(out)
}
