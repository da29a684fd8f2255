//! `summary.md`: the summary for a person.

use crate::summary::Summary;
use std::fmt::Write as _;

fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        "n/a".into()
    } else if v == 0.0 || (v.abs() >= 0.01 && v.abs() < 1e6) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

pub(crate) fn markdown(s: &Summary) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# {} — {}\n",
        s.scenario,
        if s.pass { "PASS" } else { "FAIL" }
    );
    let _ = writeln!(
        o,
        "{} run, controller `{}`, guidance `{}`{}; {:.1} s simulated, {} samples; command from {:.0} s to {:.0} s.",
        s.mode,
        s.controller,
        s.guidance,
        if s.disturbed { ", with sensor noise and disturbances" } else { "" },
        s.simulated_s,
        s.samples,
        s.command_window_s[0],
        s.command_window_s[1]
    );
    if let (Some(w), Some(x)) = (s.wall_s, s.speedup) {
        let _ = writeln!(o, "\nWall time {w:.2} s ({x:.1}x real time).");
    }
    if let Some(g) = &s.log_gap {
        let _ = writeln!(o, "\n**Missing from the log:** {}.", g.note);
    }
    let _ = writeln!(o, "\n## Pass criteria\n\n| check | value | limit | result | detail |\n|---|---:|---:|---|---|");
    for c in &s.checks {
        let r = if !c.evaluated {
            "not evaluated"
        } else if c.pass {
            "pass"
        } else {
            "**FAIL**"
        };
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} |",
            c.name,
            fmt_num(c.value),
            fmt_num(c.limit),
            r,
            c.detail.replace('|', "\\|")
        );
    }
    figures(&mut o, s);
    switches(&mut o, s);
    if !s.faults.is_empty() {
        let _ = writeln!(o, "\n## Faults\n");
        for f in &s.faults {
            let _ = writeln!(o, "- {f}");
        }
    }
    if let Some(rt) = &s.realtime {
        let _ = writeln!(
            o,
            "\n## Real-time loops\n\n```json\n{}\n```",
            serde_json::to_string_pretty(rt).unwrap_or_default()
        );
    }
    for l in &s.links {
        links(&mut o, l);
    }
    if !s.spectra.is_empty() {
        let _ = writeln!(o, "\n## Spectral band power (unit^2)\n");
        if let Some(n) = &s.spectra_note {
            let _ = writeln!(o, "Note: {n}.\n");
        }
        let _ = writeln!(o, "| signal | < 0.2 Hz | 0.2-4 Hz | > 4 Hz | nominal < 0.2 Hz | nominal 0.2-4 Hz | nominal > 4 Hz |\n|---|---:|---:|---:|---:|---:|---:|");
        for b in &s.spectra {
            let n =
                b.nominal
                    .map(|n| n.map(fmt_num))
                    .unwrap_or(["-".into(), "-".into(), "-".into()]);
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} | {} | {} | {} |",
                b.signal,
                fmt_num(b.run[0]),
                fmt_num(b.run[1]),
                fmt_num(b.run[2]),
                n[0],
                n[1],
                n[2]
            );
        }
    }
    let _ = writeln!(o, "\n## Plots\n");
    for p in &s.plots {
        let _ = writeln!(o, "![{p}]({p})");
    }
    o
}

/// A remote role's link: its round trips beside each other and its outages.
fn links(o: &mut String, l: &ghv_flight::link::LinkReport) {
    let _ = writeln!(
        o,
        "\n## Link of the remote {}\n\nListened on `{}`, joined by {}; link timeout {:.0} ms; {} messages refused.\n\n| round trip | samples | p50 (us) | p90 (us) | p99 (us) | max (us) |\n|---|---:|---:|---:|---:|---:|",
        l.role,
        l.endpoint,
        l.peer.as_deref().unwrap_or("nobody"),
        l.timeout_ms,
        l.refused_messages
    );
    for (what, q) in [
        ("tick: measurement out, its command back", &l.tick_rtt),
        ("ping: bridge to bridge", &l.ping_rtt),
    ] {
        let _ = writeln!(
            o,
            "| {what} | {} | {:.0} | {:.0} | {:.0} | {:.0} |",
            q.count, q.p50_us, q.p90_us, q.p99_us, q.max_us
        );
    }
    for x in &l.outages {
        let _ = writeln!(
            o,
            "\nNothing came over the link for {:.0} ms from tick {}{}.",
            x.ms,
            x.from_tick,
            if x.recovered { "" } else { " to the end" }
        );
    }
}

/// The table of the flight's figures.
fn figures(o: &mut String, s: &Summary) {
    let m = &s.metrics;
    let _ = writeln!(o, "\n## Figures\n\n| figure | value |\n|---|---:|");
    for (k, v) in [
        ("final Mach", m.final_mach),
        ("final altitude (ft)", m.final_alt_ft),
        ("final weight (lb)", m.final_weight_lb),
        ("Mach settling after command end (s)", m.mach_settling_s),
        ("altitude settling after command end (s)", m.alt_settling_s),
        (
            "max theta tracking error, ref - theta (deg)",
            m.max_abs_theta_tracking_deg,
        ),
        ("fuel burnt (lb)", m.fuel_burnt_lb),
        ("lateral drift, max cross-track (ft)", m.lateral_drift_ft),
        ("final cross-track (ft)", m.final_cross_track_ft),
        ("downrange (ft)", m.downrange_ft),
        ("schedule clamped ticks", m.schedule_clamped_ticks as f64),
    ] {
        let _ = writeln!(o, "| {k} | {} |", fmt_num(v));
    }
}

/// The table of controller switches, if any.
fn switches(o: &mut String, s: &Summary) {
    if !s.switches.is_empty() {
        let _ = writeln!(
            o,
            "\n## Controller switches\n\n| t (s) | tick | from | to | cause | elevator jump (deg) | max altitude error next {0} s (ft) | max theta error next {0} s (deg) |\n|---:|---:|---|---|---|---:|---:|---:|",
            crate::summary::SWITCH_WINDOW_S
        );
        for w in &s.switches {
            let _ = writeln!(
                o,
                "| {:.2} | {} | {} | {} | {} | {:+.4} | {:.1} | {:.4} |",
                w.t_s,
                w.tick,
                w.from,
                w.to,
                w.cause,
                w.elevator_jump_deg,
                w.alt_error_after_ft,
                w.theta_error_after_deg
            );
        }
    }
}
