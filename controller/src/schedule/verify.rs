//! Verification of a schedule: the linear plant (a fresh trim and linearization at each
//! point, unshifted design model) in closed loop with the *interpolated* controller, at
//! every node and at seeded random points between them.
//!
//! Acceptance at every point: the closed loop is stable; the minimum over frequency of
//! `sigma_min(I + K G)` (loop broken at the actuators) and of `sigma_min(I + G K)` (broken at
//! the sensors) are each at least [`MIN_MARGIN`]; and a gain change of `1 +/- GAIN_CHANGE` on
//! any single actuator channel keeps the loop stable. Loop conventions: `u = K e`,
//! `e = r - y`, so the loop transfer is `K G` with negative feedback.

use super::artifact::Schedule;
use super::design::{design_model, DesignModel};
use super::interp::{Interpolator, NodeMatrices};
use super::{ScheduleError, NG, NIO, NK};
use crate::synthesis::StateSpace;
use nalgebra::{Complex, DMatrix};
use plant::Plant;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Smallest acceptable `min_w sigma_min(I + L)`, both loop-breaking points.
pub const MIN_MARGIN: f64 = 0.4;
/// Single-channel gain change that must keep the loop stable.
pub const GAIN_CHANGE: f64 = 0.2;
/// A closed-loop eigenvalue counts as stable if `Re < -STABILITY_TOL * max(1, |lambda|)`
/// fails only for the uncontrolled altitude mode (`|lambda| < ALT_MODE_RADIUS`), which the
/// inner loop leaves alone by design; its real part is reported separately.
pub const STABILITY_TOL: f64 = 1e-9;
/// Radius around the origin inside which a closed-loop eigenvalue is the altitude mode.
pub const ALT_MODE_RADIUS: f64 = 1e-4;

/// Result at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointReport {
    /// `[mach, weight_lb, alt_ft]`.
    pub at: [f64; 3],
    /// True for a grid node.
    pub on_node: bool,
    /// Largest closed-loop real part, excluding the altitude mode.
    pub abscissa: f64,
    /// Real part of the altitude mode (closest eigenvalue to 0).
    pub alt_mode: f64,
    /// `min_w sigma_min(I + K G)` and the frequency (rad/s).
    pub input_margin: (f64, f64),
    /// `min_w sigma_min(I + G K)` and the frequency (rad/s).
    pub output_margin: (f64, f64),
    /// Largest closed-loop real part (altitude mode excluded) over the eight single-channel
    /// gain changes `1 +/- GAIN_CHANGE`, and the channel (signed: `-1-i` for the decrease).
    pub gain_abscissa: (f64, i32),
    /// Gamma of the nearest node.
    pub gamma: f64,
}

impl PointReport {
    /// Nominal stability.
    pub fn stable(&self) -> bool {
        self.abscissa < 0.0
    }
    /// All acceptance criteria.
    pub fn pass(&self) -> bool {
        self.stable()
            && self.input_margin.0 >= MIN_MARGIN
            && self.output_margin.0 >= MIN_MARGIN
            && self.gain_abscissa.0 < 0.0
    }
}

/// Closed-loop state matrix of the scaled design model `g` (D = 0) with controller `k`,
/// actuator channel `i` multiplied by `gains[i]`; state `[x_G; x_K]`.
pub fn closed_loop(g: &StateSpace, k: &NodeMatrices, gains: &[f64; 4]) -> DMatrix<f64> {
    let n = NG + NK;
    let mut a = DMatrix::zeros(n, n);
    a.view_mut((0, 0), (NG, NG)).copy_from(&g.a);
    for i in 0..NG {
        for j in 0..NK {
            let mut s = 0.0;
            for c in 0..NIO {
                s += g.b[(i, c)] * gains[c] * k.c[(c, j)];
            }
            a[(i, NG + j)] = s;
        }
    }
    for i in 0..NK {
        for j in 0..NG {
            let mut s = 0.0;
            for c in 0..NIO {
                s -= k.b[(i, c)] * g.c[(c, j)];
            }
            a[(NG + i, j)] = s;
        }
        for j in 0..NK {
            a[(NG + i, NG + j)] = k.a[(i, j)];
        }
    }
    a
}

/// `(abscissa excluding the altitude mode, altitude-mode real part)`.
pub fn abscissa(a: &DMatrix<f64>) -> (f64, f64) {
    let Ok(ev) = plant::linearize::complex_eigenvalues(a) else {
        return (f64::INFINITY, f64::INFINITY);
    };
    let (mut alt_i, mut best) = (usize::MAX, f64::INFINITY);
    for (i, z) in ev.iter().enumerate() {
        if z.norm() < best {
            best = z.norm();
            alt_i = i;
        }
    }
    let mut worst = f64::NEG_INFINITY;
    let mut alt = f64::NEG_INFINITY;
    for (i, z) in ev.iter().enumerate() {
        if i == alt_i && best < ALT_MODE_RADIUS {
            alt = z.re;
            continue;
        }
        worst = worst.max(z.re + STABILITY_TOL * z.norm().max(1.0));
    }
    (worst, alt)
}

fn freq(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    w: f64,
) -> Option<DMatrix<Complex<f64>>> {
    let n = a.nrows();
    let m = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(-a[(i, j)], if i == j { w } else { 0.0 })
    });
    let bc = b.map(|v| Complex::new(v, 0.0));
    let x = m.lu().solve(&bc)?;
    Some(c.map(|v| Complex::new(v, 0.0)) * x)
}

fn sigma_min(m: &DMatrix<Complex<f64>>) -> f64 {
    m.clone()
        .singular_values()
        .iter()
        .fold(f64::INFINITY, |a, &b| a.min(b))
}

/// `(min_w sigma_min(I + K G), w)` and `(min_w sigma_min(I + G K), w)` on a log grid
/// 1e-4..1e3 rad/s (141 points) refined by a local 1-D search around the minimum.
pub fn margins(g: &StateSpace, k: &NodeMatrices) -> ((f64, f64), (f64, f64)) {
    let ka = DMatrix::from_fn(NK, NK, |i, j| k.a[(i, j)]);
    let kb = DMatrix::from_fn(NK, NIO, |i, j| k.b[(i, j)]);
    let kc = DMatrix::from_fn(NIO, NK, |i, j| k.c[(i, j)]);
    let eval = |w: f64| -> (f64, f64) {
        match (freq(&g.a, &g.b, &g.c, w), freq(&ka, &kb, &kc, w)) {
            (Some(gw), Some(kw)) => {
                let id = DMatrix::<Complex<f64>>::identity(NIO, NIO);
                (sigma_min(&(&id + &kw * &gw)), sigma_min(&(&id + &gw * &kw)))
            }
            _ => (0.0, 0.0),
        }
    };
    let n = 141;
    let ws: Vec<f64> = (0..n)
        .map(|i| 10f64.powf(-4.0 + 7.0 * i as f64 / (n - 1) as f64))
        .collect();
    let vals: Vec<(f64, f64)> = ws.iter().map(|&w| eval(w)).collect();
    let refine = |pick: &dyn Fn(&(f64, f64)) -> f64| -> (f64, f64) {
        let (mut bi, mut bv) = (0, f64::INFINITY);
        for (i, v) in vals.iter().enumerate() {
            if pick(v) < bv {
                bv = pick(v);
                bi = i;
            }
        }
        let (mut lo, mut hi) = (ws[bi.saturating_sub(1)].ln(), ws[(bi + 1).min(n - 1)].ln());
        let mut best = (bv, ws[bi]);
        for _ in 0..3 {
            let m = 8;
            let mut bj = 0;
            for j in 0..=m {
                let w = (lo + (hi - lo) * j as f64 / m as f64).exp();
                let v = pick(&eval(w));
                if v < best.0 {
                    best = (v, w);
                    bj = j;
                }
            }
            let step = (hi - lo) / m as f64;
            let c = if bj == 0 {
                best.1.ln()
            } else {
                lo + step * bj as f64
            };
            lo = c - step;
            hi = c + step;
        }
        best
    };
    (refine(&|v| v.0), refine(&|v| v.1))
}

/// Checks one point with the interpolated controller `k` and design model `dm`.
pub fn check(
    dm: &DesignModel,
    k: &NodeMatrices,
    at: [f64; 3],
    on_node: bool,
    gamma: f64,
) -> PointReport {
    let g = &dm.g_true;
    let (abs, alt) = abscissa(&closed_loop(g, k, &[1.0; 4]));
    let (im, om) = margins(g, k);
    let mut ga = (f64::NEG_INFINITY, 0);
    for ch in 0..4 {
        for (sgn, f) in [(1, 1.0 + GAIN_CHANGE), (-1, 1.0 - GAIN_CHANGE)] {
            let mut gains = [1.0; 4];
            gains[ch] = f;
            let (a, _) = abscissa(&closed_loop(g, k, &gains));
            if a > ga.0 {
                ga = (
                    a,
                    if sgn > 0 {
                        ch as i32 + 1
                    } else {
                        -(ch as i32) - 1
                    },
                );
            }
        }
    }
    PointReport {
        at,
        on_node,
        abscissa: abs,
        alt_mode: alt,
        input_margin: im,
        output_margin: om,
        gain_abscissa: ga,
        gamma,
    }
}

/// Options of [`verify`].
#[derive(Debug, Clone)]
pub struct VerifyOptions {
    /// Random off-node points.
    pub off_node: usize,
    /// Seed of the off-node points.
    pub seed: u64,
    /// Progress bar.
    pub progress: bool,
    /// Check the nodes too.
    pub nodes: bool,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        Self {
            off_node: 2000,
            seed: 1,
            progress: false,
            nodes: true,
        }
    }
}

/// Seeded uniform random points inside the envelope.
pub fn random_points(s: &Schedule, n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let g = &s.grid;
    let span = |a: &[f64]| (a[0], a[a.len() - 1]);
    let (m, w, h) = (span(&g.mach), span(&g.weight_lb), span(&g.alt_ft));
    (0..n)
        .map(|_| {
            [
                rng.gen_range(m.0..=m.1),
                rng.gen_range(w.0..=w.1),
                rng.gen_range(h.0..=h.1),
            ]
        })
        .collect()
}

/// Verifies a schedule at its nodes and at random off-node points (in parallel).
pub fn verify(
    plant: &Plant,
    s: &Schedule,
    opts: &VerifyOptions,
) -> Result<Vec<PointReport>, ScheduleError> {
    let interp = Interpolator::new(s)?;
    let mut pts: Vec<([f64; 3], bool)> = Vec::new();
    if opts.nodes {
        for i in 0..s.grid.len() {
            let p = s.grid.point(i);
            pts.push(([p.0, p.1, p.2], true));
        }
    }
    for p in random_points(s, opts.off_node, opts.seed) {
        pts.push((p, false));
    }
    let pb = super::design::progress(opts.progress, pts.len(), "verify");
    let out = pts
        .par_iter()
        .map(|&(p, on)| {
            let dm = design_model(plant, p[0], p[1], p[2], &s.weights, None)?;
            let (k, sp) = interp.eval(p[0], p[1], p[2]);
            let r = check(&dm, &k, p, on, s.nodes[sp.nearest].gamma);
            pb.inc(1);
            Ok(r)
        })
        .collect::<Result<Vec<_>, ScheduleError>>();
    pb.finish_and_clear();
    out
}

/// Checks a fixed controller (one node's, not interpolated) at other points: the
/// frozen-controller experiment.
pub fn frozen(
    plant: &Plant,
    s: &Schedule,
    node: usize,
    points: &[[f64; 3]],
) -> Result<Vec<PointReport>, ScheduleError> {
    let n = &s.nodes[node];
    let kss = n.controller();
    let k = NodeMatrices {
        a: nalgebra::SMatrix::from_fn(|i, j| kss.a[(i, j)]),
        b: nalgebra::SMatrix::from_fn(|i, j| kss.b[(i, j)]),
        c: nalgebra::SMatrix::from_fn(|i, j| kss.c[(i, j)]),
        trim_u: n.trim_u,
        trim_y: n.trim_y,
    };
    points
        .par_iter()
        .map(|p| {
            let dm = design_model(plant, p[0], p[1], p[2], &s.weights, None)?;
            Ok(check(&dm, &k, *p, false, n.gamma))
        })
        .collect()
}

/// Worst values of a verification run and where they occur.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Points checked (nodes, off-node).
    pub counts: (usize, usize),
    /// Points failing any criterion (nodes, off-node).
    pub failed: (usize, usize),
    /// Points with an unstable nominal loop (nodes, off-node).
    pub unstable: (usize, usize),
    /// Worst nominal abscissa.
    pub worst_abscissa: PointReport,
    /// Worst input-side margin.
    pub worst_input: PointReport,
    /// Worst output-side margin.
    pub worst_output: PointReport,
    /// Worst single-channel gain-change abscissa.
    pub worst_gain: PointReport,
    /// Largest gamma of the nearest nodes.
    pub worst_gamma: f64,
}

impl Summary {
    /// Summarizes reports; `None` for an empty list.
    pub fn of(r: &[PointReport]) -> Option<Self> {
        let first = *r.first()?;
        let mut s = Self {
            counts: (0, 0),
            failed: (0, 0),
            unstable: (0, 0),
            worst_abscissa: first,
            worst_input: first,
            worst_output: first,
            worst_gain: first,
            worst_gamma: 0.0,
        };
        for p in r {
            let bump = |t: &mut (usize, usize)| {
                if p.on_node {
                    t.0 += 1
                } else {
                    t.1 += 1
                }
            };
            bump(&mut s.counts);
            if !p.pass() {
                bump(&mut s.failed);
            }
            if !p.stable() {
                bump(&mut s.unstable);
            }
            // NaN compares false: a NaN report replaces the worst so it is seen.
            if !(p.abscissa <= s.worst_abscissa.abscissa) {
                s.worst_abscissa = *p;
            }
            if !(p.input_margin.0 >= s.worst_input.input_margin.0) {
                s.worst_input = *p;
            }
            if !(p.output_margin.0 >= s.worst_output.output_margin.0) {
                s.worst_output = *p;
            }
            if !(p.gain_abscissa.0 <= s.worst_gain.gain_abscissa.0) {
                s.worst_gain = *p;
            }
            s.worst_gamma = s.worst_gamma.max(p.gamma);
        }
        Some(s)
    }

    /// True if no point failed.
    pub fn pass(&self) -> bool {
        self.failed == (0, 0)
    }
}

fn at(p: &PointReport) -> String {
    format!(
        "M {:.3}, {:.0} lb, {:.0} ft{}",
        p.at[0],
        p.at[1],
        p.at[2],
        if p.on_node { " (node)" } else { "" }
    )
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let chan = |c: i32| {
            let names = ["aileron", "elevator", "rudder", "ER"];
            let i = (c.unsigned_abs() as usize).saturating_sub(1).min(3);
            format!(
                "{} {}{:.0} %",
                names[i],
                if c > 0 { "+" } else { "-" },
                GAIN_CHANGE * 100.0
            )
        };
        writeln!(
            f,
            "points: {} nodes, {} off-node; failing: {} nodes, {} off-node; nominally unstable: {} nodes, {} off-node",
            self.counts.0, self.counts.1, self.failed.0, self.failed.1, self.unstable.0, self.unstable.1
        )?;
        let w = &self.worst_abscissa;
        writeln!(
            f,
            "worst closed-loop real part: {:.3e} at {}",
            w.abscissa,
            at(w)
        )?;
        let w = &self.worst_input;
        writeln!(
            f,
            "worst input margin min sigma(I + KG): {:.3} at {:.3} rad/s, {} (need {MIN_MARGIN})",
            w.input_margin.0,
            w.input_margin.1,
            at(w)
        )?;
        let w = &self.worst_output;
        writeln!(
            f,
            "worst output margin min sigma(I + GK): {:.3} at {:.3} rad/s, {} (need {MIN_MARGIN})",
            w.output_margin.0,
            w.output_margin.1,
            at(w)
        )?;
        let w = &self.worst_gain;
        writeln!(
            f,
            "worst single-channel gain change: real part {:.3e} with {} at {}",
            w.gain_abscissa.0,
            chan(w.gain_abscissa.1),
            at(w)
        )?;
        write!(f, "worst gamma (nearest node): {:.4}", self.worst_gamma)
    }
}
