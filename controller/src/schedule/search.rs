//! Monte Carlo weight search (thesis section 5.3, Figure 27).
//!
//! Each candidate draws the seven parameters per channel (W1 gain/zero/pole, W2 gain, W3
//! gain/zero/pole) log-uniformly inside [`SearchBounds`]. On the hard node it is synthesized
//! at `gamma_backoff * gamma_opt`; candidates whose synthesis fails or whose loop is unstable
//! are rejected. The stabilizing ones are scored with eq. 5-30 on the linear closed-loop
//! step responses (each reference channel stepped separately, `T_END` s):
//! `C = sum_ij |mean(y_ij) - y*_ij| c_ij + |t_settle - t*| c_t`, plus (our addition) a margin
//! term `c_m * max(0, 0.4 - min(input margin, output margin))`. The `finalists` best are then
//! synthesized at every node of the grid; the best one that stabilizes every node wins.
//! Candidate `i` uses its own ChaCha8 stream seeded from `(seed, i)`: the result is
//! reproducible and independent of the thread count.

use super::design::{design_model, gamma_opt, generalized_plant, progress, synthesize_at};
use super::grid::Grid;
use super::interp::NodeMatrices;
use super::verify::{abscissa, closed_loop, margins, MIN_MARGIN};
use super::weights::{FirstOrder, Weights};
use super::{ScheduleError, NG, NIO, NK};
use nalgebra::DMatrix;
use plant::Plant;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Log-uniform bounds `(lo, hi)` of the seven parameters (same for every channel).
#[derive(Debug, Clone, Copy)]
pub struct SearchBounds {
    /// W1 high-frequency gain.
    pub w1_gain: (f64, f64),
    /// W1 zero.
    pub w1_zero: (f64, f64),
    /// W1 pole.
    pub w1_pole: (f64, f64),
    /// W2 gain.
    pub w2: (f64, f64),
    /// W3 high-frequency gain.
    pub w3_gain: (f64, f64),
    /// W3 zero.
    pub w3_zero: (f64, f64),
    /// W3 pole.
    pub w3_pole: (f64, f64),
}

impl Default for SearchBounds {
    fn default() -> Self {
        Self {
            w1_gain: (0.2, 0.9),
            w1_zero: (0.2, 5.0),
            w1_pole: (2e-4, 5e-3),
            w2: (0.03, 0.3),
            w3_gain: (0.5, 3.0),
            w3_zero: (2.0, 30.0),
            w3_pole: (60.0, 400.0),
        }
    }
}

/// Options of the search.
#[derive(Debug, Clone)]
pub struct SearchOptions {
    /// Candidates.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// Progress bars.
    pub progress: bool,
    /// Bounds.
    pub bounds: SearchBounds,
    /// The hard node `(mach, weight_lb, alt_ft)`.
    pub hard_node: (f64, f64, f64),
    /// Candidates tested on the whole grid.
    pub finalists: usize,
    /// Cost weights: diagonal, off-diagonal, settling time, margin.
    pub cost: (f64, f64, f64, f64),
    /// Ideal settling time t*, s.
    pub t_star: f64,
}

impl Default for SearchOptions {
    fn default() -> Self {
        Self {
            samples: 200,
            seed: 1,
            progress: false,
            bounds: SearchBounds::default(),
            hard_node: (7.1, 160_000.0, 92_000.0),
            finalists: 5,
            cost: (1.0, 0.5, 0.05, 10.0),
            t_star: 2.0,
        }
    }
}

/// Step-response horizon, s.
pub const T_END: f64 = 20.0;
const DT: f64 = 0.02;

/// One scored candidate.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Index in the draw.
    pub index: usize,
    /// The weights.
    pub weights: Weights,
    /// Eq. 5-30 cost plus the margin term.
    pub cost: f64,
    /// Input and output margins at the hard node.
    pub margins: (f64, f64),
}

/// Search outcome.
#[derive(Debug, Clone)]
pub struct SearchResult {
    /// The winner, if any finalist stabilized every node.
    pub winner: Option<Weights>,
    /// Human-readable summary.
    pub report: String,
}

fn draw(rng: &mut rand_chacha::ChaCha8Rng, b: (f64, f64)) -> f64 {
    let (l, h) = (b.0.ln(), b.1.ln());
    rng.gen_range(l..h).exp()
}

/// Draws candidate `index` from the base weights (reproducible per `(seed, index)`).
pub fn candidate(base: &Weights, b: &SearchBounds, seed: u64, index: usize) -> Weights {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    let mut w = base.clone();
    w.name = format!("search-{seed}-{index}");
    w.description = format!("Monte Carlo weight search, seed {seed}, candidate {index}");
    for c in w.channels.iter_mut() {
        let (mut z1, mut p1) = (draw(&mut rng, b.w1_zero), draw(&mut rng, b.w1_pole));
        if z1 <= p1 {
            std::mem::swap(&mut z1, &mut p1);
        }
        let (mut z3, mut p3) = (draw(&mut rng, b.w3_zero), draw(&mut rng, b.w3_pole));
        if z3 >= p3 {
            std::mem::swap(&mut z3, &mut p3);
        }
        c.w1 = FirstOrder {
            gain: draw(&mut rng, b.w1_gain),
            zero: z1,
            pole: p1,
        };
        c.w2 = draw(&mut rng, b.w2);
        c.w3 = FirstOrder {
            gain: draw(&mut rng, b.w3_gain),
            zero: z3,
            pole: p3,
        };
    }
    w
}

fn to_nm(k: &crate::synthesis::StateSpace) -> NodeMatrices {
    NodeMatrices {
        a: nalgebra::SMatrix::from_fn(|i, j| k.a[(i, j)]),
        b: nalgebra::SMatrix::from_fn(|i, j| k.b[(i, j)]),
        c: nalgebra::SMatrix::from_fn(|i, j| k.c[(i, j)]),
        trim_u: [0.0; 4],
        trim_y: [0.0; 4],
    }
}

/// Eq. 5-30 on the closed loop `r -> y` of the scaled design model with controller `k`.
pub fn step_cost(g: &crate::synthesis::StateSpace, k: &NodeMatrices, o: &SearchOptions) -> f64 {
    let acl = closed_loop(g, k, &[1.0; 4]);
    let n = NG + NK;
    let phi = (&acl * DT).exp();
    // ZOH input matrix by the trapezoid rule on the (stable) loop: adequate for scoring.
    let br = DMatrix::from_fn(n, NIO, |i, j| if i >= NG { k.b[(i - NG, j)] } else { 0.0 });
    let gam = (&phi + DMatrix::identity(n, n)) * &br * (0.5 * DT);
    let steps = (T_END / DT) as usize;
    let mut cost = 0.0;
    let mut t_settle: f64 = 0.0;
    for j in 0..NIO {
        let mut x = nalgebra::DVector::zeros(n);
        let mut mean = [0.0; NIO];
        let mut last_out = 0.0;
        for s in 0..steps {
            x = &phi * &x + gam.column(j);
            for i in 0..NIO {
                let mut y = 0.0;
                for c in 0..NG {
                    y += g.c[(i, c)] * x[c];
                }
                mean[i] += y / steps as f64;
                if i == j && (y - 1.0).abs() > 0.05 {
                    last_out = (s + 1) as f64 * DT;
                }
            }
        }
        for i in 0..NIO {
            let (ideal, c) = if i == j {
                (1.0, o.cost.0)
            } else {
                (0.0, o.cost.1)
            };
            cost += (mean[i] - ideal).abs() * c;
        }
        t_settle = t_settle.max(last_out);
    }
    if !cost.is_finite() {
        return f64::INFINITY;
    }
    cost + (t_settle - o.t_star).abs() * o.cost.2
}

/// Scores one candidate on the hard node; `None` if it does not converge or stabilize.
pub fn score(plant: &Plant, w: &Weights, o: &SearchOptions) -> Option<(f64, (f64, f64))> {
    let (m, wt, h) = o.hard_node;
    let dm = design_model(plant, m, wt, h, w, None).ok()?;
    let gp = generalized_plant(&dm.g, w).ok()?;
    let go = gamma_opt(&gp, 1e-3).ok()?;
    let k = to_nm(&synthesize_at(&gp, go * w.gamma_backoff).ok()?);
    let (abs, _) = abscissa(&closed_loop(&dm.g_true, &k, &[1.0; 4]));
    if !(abs < 0.0) {
        return None;
    }
    let (im, om) = margins(&dm.g_true, &k);
    let mut c = step_cost(&dm.g_true, &k, o);
    c += o.cost.3 * (MIN_MARGIN - im.0.min(om.0)).max(0.0);
    Some((c, (im.0, om.0)))
}

/// True if node-wise synthesis with `w` stabilizes every node of `grid`.
pub fn stabilizes_grid(plant: &Plant, w: &Weights, grid: &Grid) -> Result<usize, ScheduleError> {
    let bad = (0..grid.len())
        .into_par_iter()
        .filter(|&i| {
            let p = grid.point(i);
            let ok = (|| {
                let dm = design_model(plant, p.0, p.1, p.2, w, None).ok()?;
                let gp = generalized_plant(&dm.g, w).ok()?;
                let go = gamma_opt(&gp, 1e-3).ok()?;
                let k = to_nm(&synthesize_at(&gp, go * w.gamma_backoff).ok()?);
                Some(abscissa(&closed_loop(&dm.g_true, &k, &[1.0; 4])).0 < 0.0)
            })();
            ok != Some(true)
        })
        .count();
    Ok(bad)
}

/// Runs the search.
pub fn search_weights(
    plant: &Plant,
    base: &Weights,
    grid: &Grid,
    o: &SearchOptions,
) -> Result<SearchResult, ScheduleError> {
    base.validate("base weights")?;
    let pb = progress(o.progress, o.samples, "candidates");
    let mut scored: Vec<Candidate> = (0..o.samples)
        .into_par_iter()
        .filter_map(|i| {
            let w = candidate(base, &o.bounds, o.seed, i);
            let r = score(plant, &w, o);
            pb.inc(1);
            r.map(|(cost, margins)| Candidate {
                index: i,
                weights: w,
                cost,
                margins,
            })
        })
        .collect();
    pb.finish_and_clear();
    scored.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(a.index.cmp(&b.index)));
    let mut report = format!(
        "{} of {} candidates converged and stabilized the hard node M {} / {} lb / {} ft",
        scored.len(),
        o.samples,
        o.hard_node.0,
        o.hard_node.1,
        o.hard_node.2
    );
    let mut winner = None;
    for c in scored.iter().take(o.finalists) {
        let bad = stabilizes_grid(plant, &c.weights, grid)?;
        report.push_str(&format!(
            "\ncandidate {}: cost {:.4}, margins in {:.3} out {:.3}, unstable nodes {bad} of {}",
            c.index,
            c.cost,
            c.margins.0,
            c.margins.1,
            grid.len()
        ));
        if bad == 0 && winner.is_none() {
            winner = Some(c.weights.clone());
        }
    }
    Ok(SearchResult { winner, report })
}
