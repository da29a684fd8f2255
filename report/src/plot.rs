//! Plot helpers shared by the reports: the font, stacked time-series panels, and
//! log-log spectra. PNG through plotters' bitmap backend, with no system font needed.

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

/// Font family name the plots ask for.
pub const FONT: &str = "sans-serif";

/// DejaVu Sans (configs/fonts, Bitstream Vera licence), so a fresh machine plots text.
static EMBEDDED_FONT: &[u8] = include_bytes!("../../configs/fonts/DejaVuSans.ttf");

/// Registers the font the plots use: `file`, or the embedded DejaVu Sans.
pub fn register_font(file: Option<&Path>) -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    if let Some(path) = file {
        let bytes = std::fs::read(path)
            .map_err(|e| format!("cannot read plot font {}: {e}", path.display()))?;
        // plotters wants 'static bytes; one small file per process.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        return plotters::style::register_font(FONT, FontStyle::Normal, bytes)
            .map_err(|_| format!("{} is not a usable TrueType font", path.display()));
    }
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, EMBEDDED_FONT)
            .map_err(|_| "the embedded plot font is unusable".to_string())
    })
    .clone()
}

/// One line of a panel.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Values, one per time sample.
    pub y: &'a [f64],
    /// Colour.
    pub color: RGBColor,
    /// Dashed (e.g. a command) rather than solid.
    pub dashed: bool,
}

/// One panel of a stacked figure.
pub struct Panel<'a> {
    /// Y-axis label, with its unit.
    pub ylabel: &'a str,
    /// Lines.
    pub series: Vec<Series<'a>>,
}

/// Colours in a fixed order, so the same signal looks the same in every figure.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The legend box every panel uses.
fn draw_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>) -> DrawResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()?;
    Ok(())
}

/// At most `2 * buckets` points that keep each bucket's minimum and maximum, so spikes
/// survive the thinning of a 250,000-sample run.
fn decimate(x: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= 2 * buckets {
        return (0..n).map(|i| (x[i], y[i])).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets + 2);
    let w = n.div_ceil(buckets);
    for b in (0..n).step_by(w) {
        let e = (b + w).min(n);
        let (mut lo, mut hi) = (b, b);
        for i in b..e {
            if y[i] < y[lo] {
                lo = i;
            }
            if y[i] > y[hi] {
                hi = i;
            }
        }
        let (a, c) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((x[a], y[a]));
        if c != a {
            out.push((x[c], y[c]));
        }
    }
    out
}

fn range_of<'a>(vals: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in vals {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 * (lo.abs() + hi.abs()).max(1e-300) {
        0.06 * span
    } else {
        // A constant signal: show a small band around it.
        (lo.abs() * 1e-3).max(1e-6)
    };
    (lo - pad, hi + pad)
}

/// A tick label with as many decimals as the axis span needs (no "0.0, 0.0, 0.0" axes).
fn tick(v: f64, span: f64) -> String {
    if span <= 0.0 || !span.is_finite() {
        return format!("{v}");
    }
    if v.abs() < 1e-9 * span {
        // A tick at zero computed as 1.7e-21.
        return "0".into();
    }
    let mag = v.abs().max(span);
    if span < 1e-3 * mag.max(1e-300) && mag >= 1.0 || span < 1e-4 || mag >= 1e7 {
        return format!("{v:.3e}");
    }
    let decimals = (2.0 - span.log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{v:.decimals$}")
}

/// Stacked time-series panels sharing the time axis `t_s`, written to `path` (PNG), with a
/// vertical marker at each time of `markers` (e.g. controller switches).
pub fn time_panels(
    path: &Path,
    title: &str,
    t_s: &[f64],
    panels: &[Panel],
    markers: &[f64],
) -> Result<(), String> {
    draw_time_panels(path, title, t_s, panels, markers)
        .map_err(|e| format!("cannot draw {}: {e}", path.display()))
}

fn draw_time_panels(
    path: &Path,
    title: &str,
    t_s: &[f64],
    panels: &[Panel],
    markers: &[f64],
) -> DrawResult {
    let h = 70 + 230 * panels.len() as u32;
    let root = BitMapBackend::new(path, (1400, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, (FONT, 26))?;
    let areas = root.split_evenly((panels.len(), 1));
    let (t0, t1) = match (t_s.first(), t_s.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        _ => (0.0, 1.0),
    };
    for (area, p) in areas.iter().zip(panels) {
        let (lo, hi) = range_of(p.series.iter().flat_map(|s| s.y.iter()));
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(110)
            .build_cartesian_2d(t0..t1, lo..hi)?;
        let span = hi - lo;
        let yfmt = move |v: &f64| tick(*v, span);
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(p.ylabel)
            .y_label_formatter(&yfmt)
            .x_label_formatter(&|v: &f64| format!("{v:.0}"))
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()?;
        for s in &p.series {
            // A run shorter than the frame (a comparison) ends in NaN: stop the line there.
            let n = s.y.iter().rposition(|v| v.is_finite()).map_or(0, |i| i + 1);
            let pts = decimate(&t_s[..n.min(t_s.len())], &s.y[..n], 2000);
            let style = s.color.stroke_width(2);
            if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 8, 6, style))?
                    .label(s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))?
                    .label(s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
        for &m in markers.iter().filter(|m| **m >= t0 && **m <= t1) {
            chart.draw_series(DashedLineSeries::new(
                [(m, lo), (m, hi)],
                4,
                4,
                BLACK.mix(0.6).stroke_width(1),
            ))?;
        }
        draw_legend(&mut chart)?;
    }
    root.present()?;
    Ok(())
}

/// One spectrum: frequencies (Hz) and densities (unit^2/Hz), drawn log-log.
pub struct Spectrum<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Frequencies, Hz (the zero bin is skipped).
    pub f_hz: &'a [f64],
    /// Power spectral density.
    pub psd: &'a [f64],
    /// Colour.
    pub color: RGBColor,
}

/// A grid of log-log spectra panels, each `(ylabel, spectra)`, written to `path`.
pub fn spectra_panels(
    path: &Path,
    title: &str,
    panels: &[(String, Vec<Spectrum>)],
) -> Result<(), String> {
    draw_spectra(path, title, panels).map_err(|e| format!("cannot draw {}: {e}", path.display()))
}

fn draw_spectra(path: &Path, title: &str, panels: &[(String, Vec<Spectrum>)]) -> DrawResult {
    let rows = panels.len().div_ceil(2);
    let root = BitMapBackend::new(path, (1400, 70 + 330 * rows as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, (FONT, 26))?;
    let areas = root.split_evenly((rows, 2));
    for (area, (ylabel, specs)) in areas.iter().zip(panels) {
        let pos = |v: &f64| *v > 0.0 && v.is_finite();
        let all_f = specs.iter().flat_map(|s| s.f_hz.iter()).filter(|v| pos(v));
        let (f0, f1) = all_f.fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let all_p = specs.iter().flat_map(|s| s.psd.iter()).filter(|v| pos(v));
        let (p0, p1) = all_p.fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        if !(f0.is_finite() && p0.is_finite() && f1 > f0 && p1 > p0) {
            continue;
        }
        // Twelve decades are plenty; a clean nominal run's tail would stretch to 1e-30.
        let p0 = p0.max(p1 * 1e-12);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(90)
            .build_cartesian_2d((f0..f1).log_scale(), (p0 * 0.5..p1 * 2.0).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("frequency (Hz)")
            .y_desc(ylabel.as_str())
            .x_label_formatter(&|v: &f64| {
                format!("{v:.3}")
                    .trim_end_matches('0')
                    .trim_end_matches('.')
                    .to_string()
            })
            .y_label_formatter(&|v: &f64| format!("{v:.0e}"))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .draw()?;
        for s in specs {
            let style = s.color.stroke_width(2);
            let pts: Vec<(f64, f64)> = s
                .f_hz
                .iter()
                .zip(s.psd)
                .filter(|(f, p)| pos(f) && pos(p))
                .map(|(f, p)| (*f, *p))
                .collect();
            chart
                .draw_series(LineSeries::new(pts, style))?
                .label(s.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        draw_legend(&mut chart)?;
    }
    root.present()?;
    Ok(())
}

/// Scatter panels: grid nodes in grey with a path over them, each `(xlabel, ylabel,
/// nodes, path)`, side by side.
pub type PathPanel = (String, String, Vec<(f64, f64)>, Vec<(f64, f64)>);

/// Draws [`PathPanel`]s in one row to `path`.
pub fn path_panels(path: &Path, title: &str, panels: &[PathPanel]) -> Result<(), String> {
    draw_paths(path, title, panels).map_err(|e| format!("cannot draw {}: {e}", path.display()))
}

fn draw_paths(path: &Path, title: &str, panels: &[PathPanel]) -> DrawResult {
    let root = BitMapBackend::new(path, (600 * panels.len() as u32, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, (FONT, 24))?;
    let areas = root.split_evenly((1, panels.len()));
    for (area, (xl, yl, nodes, trail)) in areas.iter().zip(panels) {
        let (x0, x1) = range_of(nodes.iter().chain(trail).map(|p| &p.0));
        let (y0, y1) = range_of(nodes.iter().chain(trail).map(|p| &p.1));
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let (sx, sy) = (x1 - x0, y1 - y0);
        let (xfmt, yfmt) = (move |v: &f64| tick(*v, sx), move |v: &f64| tick(*v, sy));
        chart
            .configure_mesh()
            .x_desc(xl.as_str())
            .y_desc(yl.as_str())
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .draw()?;
        chart.draw_series(
            nodes
                .iter()
                .map(|&p| Circle::new(p, 2, RGBColor(170, 170, 170).filled())),
        )?;
        let pts = decimate(
            &trail.iter().map(|p| p.0).collect::<Vec<_>>(),
            &trail.iter().map(|p| p.1).collect::<Vec<_>>(),
            3000,
        );
        chart.draw_series(LineSeries::new(pts, PALETTE[1].stroke_width(3)))?;
        if let Some(&s) = trail.first() {
            chart.draw_series(std::iter::once(Circle::new(s, 6, PALETTE[2].filled())))?;
        }
        if let Some(&e) = trail.last() {
            chart.draw_series(std::iter::once(Circle::new(e, 6, PALETTE[0].filled())))?;
        }
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_resolve_the_axis() {
        assert_eq!(tick(0.00012, 0.0005), "0.000120");
        assert_eq!(tick(70_000.0, 20_000.0), "70000");
        assert_eq!(tick(5.25, 2.0), "5.25");
        assert_eq!(tick(90_000.01, 0.02), "9.000e4");
        assert_eq!(tick(1.694e-21, 2e-5), "0");
    }

    #[test]
    fn decimation_keeps_the_extremes() {
        let x: Vec<f64> = (0..100_000).map(|i| i as f64).collect();
        let mut y = vec![0.0; 100_000];
        y[54_321] = 7.0;
        y[12_345] = -3.0;
        let d = decimate(&x, &y, 500);
        assert!(d.len() <= 1000);
        assert!(d.contains(&(54_321.0, 7.0)) && d.contains(&(12_345.0, -3.0)));
    }
}
