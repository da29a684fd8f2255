//! The chapter-4 mode analysis as files: eigenvalue and norm tables (CSV) and the plots of
//! eigenvalues against Mach, eigenvector magnitudes and eq. 4-12 norms (PNG).

use crate::plot::FONT;
use plant::modes::{Axis, MachPoint, Mode, ModeKind, ModeSweep};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// A plot's failure, as one line.
pub type Result<T> = std::result::Result<T, String>;

/// All eigenvector component labels, longitudinal then lateral: the CSV magnitude columns.
fn all_components() -> Vec<&'static str> {
    let mut v = Axis::Longitudinal.component_labels().to_vec();
    v.extend_from_slice(Axis::Lateral.component_labels());
    v
}

fn axis_modes(p: &MachPoint, axis: Axis) -> &[Mode] {
    match axis {
        Axis::Longitudinal => &p.longitudinal,
        Axis::Lateral => &p.lateral,
    }
}

/// One row per mode: Mach, axis, index, eigenvalue, wn, zeta, kind, then the scaled
/// eigenvector magnitudes (empty for the other axis' components).
pub fn eigenvalues_csv(sw: &ModeSweep) -> String {
    let comps = all_components();
    let mut s = String::from("mach,axis,index,re_per_s,im_radps,wn_radps,zeta,kind");
    for c in &comps {
        let _ = write!(s, ",mag_{}", c.replace('/', "_"));
    }
    s.push('\n');
    for p in &sw.points {
        for axis in [Axis::Longitudinal, Axis::Lateral] {
            let offset = match axis {
                Axis::Longitudinal => 0,
                Axis::Lateral => Axis::Longitudinal.component_labels().len(),
            };
            for m in axis_modes(p, axis) {
                let _ = write!(
                    s,
                    "{},{},{},{:.10e},{:.10e},{:.10e},{:.10e},{}",
                    p.mach,
                    axis.name(),
                    m.index,
                    m.re,
                    m.im,
                    m.wn_radps,
                    m.zeta,
                    m.kind.name()
                );
                for k in 0..comps.len() {
                    s.push(',');
                    if k >= offset && k < offset + m.magnitudes.len() {
                        let _ = write!(s, "{:.6e}", m.magnitudes[k - offset]);
                    }
                }
                s.push('\n');
            }
        }
    }
    s
}

pub fn norms_csv(sw: &ModeSweep) -> String {
    let mut s = String::from("mach,longitudinal,lateral,cross,cross_over_min\n");
    for p in &sw.points {
        let n = &p.norms;
        let _ = writeln!(
            s,
            "{},{:.10e},{:.10e},{:.10e},{:.6e}",
            p.mach,
            n.longitudinal,
            n.lateral,
            n.cross,
            n.cross / n.longitudinal.min(n.lateral)
        );
    }
    s
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn to_line(r: DrawResult) -> Result<()> {
    r.map_err(|e| e.to_string())
}

/// Mach colour map: blue (low Mach) through green to red (high Mach).
fn mach_color(mach: f64, lo: f64, hi: f64) -> RGBColor {
    let t = if hi > lo {
        ((mach - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let h = (1.0 - t) * 240.0 / 360.0;
    let c = HSLColor(h, 0.9, 0.45).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

/// Colours of the mode kinds, shared by legends and bands.
fn kind_color(k: ModeKind) -> RGBColor {
    match k {
        ModeKind::ShortPeriod => RGBColor(214, 39, 40),
        ModeKind::Phugoid => RGBColor(31, 119, 180),
        ModeKind::Altitude => RGBColor(127, 127, 127),
        ModeKind::Roll => RGBColor(214, 39, 40),
        ModeKind::Spiral => RGBColor(127, 127, 127),
        ModeKind::DutchRoll => RGBColor(31, 119, 180),
        ModeKind::LateralPhugoid => RGBColor(44, 160, 44),
    }
}

fn kinds_of(axis: Axis) -> &'static [ModeKind] {
    match axis {
        Axis::Longitudinal => &[ModeKind::ShortPeriod, ModeKind::Phugoid, ModeKind::Altitude],
        Axis::Lateral => &[
            ModeKind::Roll,
            ModeKind::DutchRoll,
            ModeKind::Spiral,
            ModeKind::LateralPhugoid,
        ],
    }
}

#[derive(Clone, Copy)]
enum Shape {
    Circle,
    Triangle,
    Cross,
    Square,
}

/// Marker shape per kind, so the eigenvalue plots carry both Mach (colour) and class (shape).
fn kind_shape(k: ModeKind) -> Shape {
    match k {
        ModeKind::ShortPeriod | ModeKind::Roll => Shape::Circle,
        ModeKind::Phugoid | ModeKind::DutchRoll => Shape::Triangle,
        ModeKind::Altitude | ModeKind::Spiral => Shape::Cross,
        ModeKind::LateralPhugoid => Shape::Square,
    }
}

/// Draws `pts` (x, y, colour) with `shape` markers and, if `label` is given, a legend entry.
/// A macro because each plotters marker is its own type and the legend closure must be
/// `'static`, which rules out boxing them as `DynElement` over a borrowed backend.
macro_rules! draw_markers {
    ($chart:expr, $pts:expr, $shape:expr, $label:expr) => {{
        let pts: &[(f64, f64, RGBColor)] = $pts;
        let label: Option<&str> = $label;
        macro_rules! one {
            ($at:ident, $c:ident, $body:expr) => {{
                $chart.draw_series(pts.iter().map(|&(x, y, $c)| {
                    let $at = (x, y);
                    $body
                }))?;
                if let Some(l) = label {
                    $chart
                        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                        .label(l)
                        .legend(move |$at| {
                            let $c = BLACK;
                            $body
                        });
                }
            }};
        }
        match $shape {
            Shape::Circle => one!(at, c, Circle::new(at, 4, c.filled())),
            Shape::Triangle => one!(at, c, TriangleMarker::new(at, 5, c.filled())),
            Shape::Cross => one!(at, c, Cross::new(at, 4, c.stroke_width(2))),
            Shape::Square => one!(
                at,
                c,
                EmptyElement::at(at) + Rectangle::new([(-4, -4), (4, 4)], c.filled())
            ),
        }
    }};
}

/// Root-locus-style plot (Figures 13 and 18): every eigenvalue of the axis block on the
/// complex plane, coloured by Mach and shaped by class; a full view and a zoom on the
/// slow modes, since the fast poles are 1-2 orders of magnitude away from the origin.
pub fn plot_eigenvalues(sw: &ModeSweep, axis: Axis, path: &Path) -> Result<()> {
    to_line(draw_eigenvalues(sw, axis, path))
}

fn draw_eigenvalues(sw: &ModeSweep, axis: Axis, path: &Path) -> DrawResult {
    let (lo, hi) = mach_range(sw);
    let modes: Vec<(f64, &Mode)> = sw
        .points
        .iter()
        .flat_map(|p| axis_modes(p, axis).iter().map(move |m| (p.mach, m)))
        .collect();
    let max_abs = modes
        .iter()
        .map(|(_, m)| m.wn_radps)
        .fold(0.0_f64, f64::max)
        .max(1e-6);
    // The zoom covers the modes that are small against the fastest one.
    let slow = modes
        .iter()
        .map(|(_, m)| m.wn_radps)
        .filter(|&w| w < 0.1 * max_abs)
        .fold(0.0_f64, f64::max)
        .max(1e-3 * max_abs);
    let root = BitMapBackend::new(path, (1600, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let (main, bar) = root.split_horizontally(1480);
    let title = format!(
        "{} eigenvalues vs Mach ({} ft, {} lb)",
        match axis {
            Axis::Longitudinal => "Longitudinal",
            Axis::Lateral => "Lateral-directional",
        },
        sw.options.alt_ft,
        sw.options.weight_lb
    );
    let main = main.titled(&title, (FONT, 26))?;
    let panels = main.split_evenly((1, 2));
    for (pi, area) in panels.iter().enumerate() {
        let r = if pi == 0 { 1.1 * max_abs } else { 1.15 * slow };
        let mut chart = ChartBuilder::on(area)
            .caption(
                if pi == 0 {
                    "all modes".to_string()
                } else {
                    format!("zoom |lambda| < {:.3}", 1.15 * slow)
                },
                (FONT, 18),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(-r..r, -r..r)?;
        chart
            .configure_mesh()
            .x_desc("real part, 1/s")
            .y_desc("imaginary part, rad/s")
            .label_style((FONT, 14))
            .draw()?;
        chart.draw_series(LineSeries::new([(-r, 0.0), (r, 0.0)], BLACK.mix(0.4)))?;
        chart.draw_series(LineSeries::new([(0.0, -r), (0.0, r)], BLACK.mix(0.4)))?;
        for &kind in kinds_of(axis) {
            let pts: Vec<(f64, f64, RGBColor)> = modes
                .iter()
                .filter(|(_, m)| m.kind == kind && m.re.abs() <= r && m.im.abs() <= r)
                .map(|&(mach, m)| (m.re, m.im, mach_color(mach, lo, hi)))
                .collect();
            let label = (pi == 0).then_some(kind.name());
            draw_markers!(chart, &pts, kind_shape(kind), label);
        }
        if pi == 0 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FONT, 15))
                .draw()?;
        }
    }
    draw_mach_bar(&bar, lo, hi)?;
    root.present()?;
    Ok(())
}

/// Vertical colour bar for the Mach colour map.
fn draw_mach_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, lo: f64, hi: f64) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(60)
        .margin_right(10)
        .y_label_area_size(50)
        .caption("Mach", (FONT, 18))
        .build_cartesian_2d(0.0..1.0, lo..hi.max(lo + 1e-9))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .disable_x_axis()
        .disable_y_mesh()
        .label_style((FONT, 14))
        .draw()?;
    let n = 200;
    chart.draw_series((0..n).map(|i| {
        let a = lo + (hi - lo) * i as f64 / n as f64;
        let b = lo + (hi - lo) * (i + 1) as f64 / n as f64;
        Rectangle::new([(0.0, a), (1.0, b)], mach_color(a, lo, hi).filled())
    }))?;
    Ok(())
}

fn mach_range(sw: &ModeSweep) -> (f64, f64) {
    let lo = sw.points.first().map_or(0.0, |p| p.mach);
    let hi = sw.points.last().map_or(1.0, |p| p.mach);
    (lo, hi)
}

/// Splits a Mach-ordered series where skipped points leave a gap, so lines do not bridge it.
fn split_gaps(pts: Vec<(f64, f64)>, step: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    for p in pts {
        match out.last_mut() {
            Some(seg) if seg.last().is_some_and(|q| p.0 - q.0 <= 1.5 * step) => seg.push(p),
            _ => out.push(vec![p]),
        }
    }
    out
}

/// Line colours of the eigenvector components.
const COMPONENT_COLORS: [RGBColor; 5] = [
    RGBColor(127, 127, 127),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
];

/// Eigenvector magnitudes vs Mach (Figures 14 and 19): one panel per mode index, one
/// line per scaled state; a band at the top shows the class at each Mach and dashed
/// vertical lines mark where the mode turns from complex to real or back.
pub fn plot_eigenvectors(sw: &ModeSweep, axis: Axis, path: &Path) -> Result<()> {
    to_line(draw_eigenvectors(sw, axis, path))
}

fn draw_eigenvectors(sw: &ModeSweep, axis: Axis, path: &Path) -> DrawResult {
    let labels = axis.component_labels();
    // Lateral components are v, phi, p, r: reuse colours so v/U0 is not grey.
    let colors: Vec<RGBColor> = match axis {
        Axis::Longitudinal => COMPONENT_COLORS.to_vec(),
        Axis::Lateral => COMPONENT_COLORS[1..].to_vec(),
    };
    let n_modes = axis.states().len();
    let (lo, hi) = mach_range(sw);
    let step = sw.options.mach_step;
    let root = BitMapBackend::new(path, (1400, 260 * n_modes as u32 + 90)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!(
        "{} unit eigenvector magnitudes vs Mach (velocities / U0, altitude g h / U0^2)",
        match axis {
            Axis::Longitudinal => "Longitudinal",
            Axis::Lateral => "Lateral-directional",
        }
    );
    let root = root.titled(&title, (FONT, 24))?;
    let (legend, body) = root.split_vertically(34);
    draw_eigenvector_legend(&legend, axis, labels, &colors)?;
    let panels = body.split_evenly((n_modes, 1));
    for (k, area) in panels.iter().enumerate() {
        let series: Vec<(f64, &Mode)> = sw
            .points
            .iter()
            .filter_map(|p| axis_modes(p, axis).get(k).map(|m| (p.mach, m)))
            .collect();
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .margin_right(20)
            .x_label_area_size(if k + 1 == n_modes { 40 } else { 20 })
            .y_label_area_size(55)
            .build_cartesian_2d(lo..hi.max(lo + 1e-9), 0.0..1.18)?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(format!("mode {}", k + 1))
            .label_style((FONT, 13))
            .y_labels(6);
        if k + 1 == n_modes {
            mesh.x_desc("Mach");
        }
        mesh.draw()?;
        for (c, &color) in colors.iter().enumerate().take(labels.len()) {
            let pts: Vec<(f64, f64)> = series
                .iter()
                .map(|(m, md)| (*m, md.magnitudes[c]))
                .collect();
            for seg in split_gaps(pts, step) {
                chart.draw_series(LineSeries::new(seg, color.stroke_width(2)))?;
            }
        }
        // Class band: one coloured cell per Mach point.
        chart.draw_series(series.iter().map(|&(mach, m)| {
            Rectangle::new(
                [(mach - 0.5 * step, 1.06), (mach + 0.5 * step, 1.16)],
                kind_color(m.kind).filled(),
            )
        }))?;
        // Complex/real transitions.
        for w in series.windows(2) {
            if (w[0].1.im != 0.0) != (w[1].1.im != 0.0) {
                let x = 0.5 * (w[0].0 + w[1].0);
                chart.draw_series(DashedLineSeries::new(
                    [(x, 0.0), (x, 1.05)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))?;
            }
        }
    }
    root.present()?;
    Ok(())
}

/// The shared legend strip of the eigenvector figure: component lines, then class colours.
fn draw_eigenvector_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    axis: Axis,
    labels: &[&str],
    colors: &[RGBColor],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let y = 17;
    let mut x = 70;
    for (label, &color) in labels.iter().zip(colors) {
        area.draw(&PathElement::new(
            [(x, y), (x + 28, y)],
            color.stroke_width(3),
        ))?;
        area.draw(&Text::new(label.to_string(), (x + 34, y - 9), (FONT, 16)))?;
        x += 115;
    }
    x += 30;
    area.draw(&Text::new("class band:", (x, y - 9), (FONT, 16)))?;
    x += 95;
    for &kind in kinds_of(axis) {
        area.draw(&Rectangle::new(
            [(x, y - 7), (x + 14, y + 7)],
            kind_color(kind).filled(),
        ))?;
        area.draw(&Text::new(kind.name(), (x + 20, y - 9), (FONT, 16)))?;
        x += 20 + 9 * kind.name().len() as i32 + 20;
    }
    x += 10;
    area.draw(&PathElement::new(
        [(x, y - 8), (x, y + 8)],
        BLACK.stroke_width(1),
    ))?;
    area.draw(&Text::new(
        "complex/real switch",
        (x + 8, y - 9),
        (FONT, 16),
    ))?;
    Ok(())
}

/// Frobenius norms of the longitudinal, lateral and cross-axis blocks vs Mach (Figure 20),
/// on a log scale because the cross-axis part is orders of magnitude smaller.
pub fn plot_norms(sw: &ModeSweep, path: &Path) -> Result<()> {
    to_line(draw_norms(sw, path))
}

fn draw_norms(sw: &ModeSweep, path: &Path) -> DrawResult {
    let (lo, hi) = mach_range(sw);
    // Floor for the log axis: an exactly zero cross block would otherwise vanish.
    let floor = 1e-30;
    let get = |f: &dyn Fn(&MachPoint) -> f64| -> Vec<(f64, f64)> {
        sw.points
            .iter()
            .map(|p| (p.mach, f(p).max(floor)))
            .collect()
    };
    let series = [
        (
            "longitudinal",
            get(&|p| p.norms.longitudinal),
            RGBColor(31, 119, 180),
        ),
        (
            "lateral-directional",
            get(&|p| p.norms.lateral),
            RGBColor(255, 127, 14),
        ),
        ("cross axis", get(&|p| p.norms.cross), RGBColor(44, 160, 44)),
    ];
    let ymin = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .fold(f64::INFINITY, f64::min);
    let ymax = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .fold(0.0_f64, f64::max);
    let root = BitMapBackend::new(path, (1200, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Frobenius norms of the A-matrix blocks (raw state units) vs Mach",
            (FONT, 24),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(lo..hi.max(lo + 1e-9), (ymin / 3.0..ymax * 3.0).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("Mach")
        .y_desc("||A_block||_F")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 14))
        .draw()?;
    let step = sw.options.mach_step;
    for (name, pts, color) in series {
        let mut first = true;
        for seg in split_gaps(pts, step) {
            let s = chart.draw_series(LineSeries::new(seg, color.stroke_width(2)))?;
            if first {
                s.label(name).legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
                first = false;
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::MiddleRight)
        .background_style(WHITE)
        .border_style(BLACK)
        .label_font((FONT, 15))
        .draw()?;
    root.present()?;
    Ok(())
}
