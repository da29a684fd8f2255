//! Element-wise 3-D interpolation of the schedule (thesis section 6.1, Figure 30): one
//! not-a-knot tensor-product cubic spline ([`plant::spline::Spline3`], the workspace spline)
//! per entry of `A_k` (289), `B_k` (68) and `C_k` (68), plus the trim inputs and outputs
//! (8). The basis weights are computed once per axis and shared by all 433 splines, and
//! the splines are evaluated together as one [`SplineBundle`] (one pass over contiguous
//! coefficients instead of 433 scattered tables; the same values bit for bit). Entries that
//! are zero at every node (64 of `A_k` in the shipped schedule: the weight filters' rows)
//! are not evaluated: their spline is +0.0 everywhere, which is what they get.

use super::artifact::Schedule;
use super::grid::Grid;
use super::{ScheduleError, NIO, NK};
use nalgebra::SMatrix;
use plant::spline::{Axis, AxisWeights, Spline3, SplineBundle};

/// Splines per schedule: `A_k`, `B_k`, `C_k`, trim inputs and trim outputs, in that order.
const ENTRIES: usize = NK * NK + 2 * NK * NIO + 8;

/// Entry `e` of a node, in [`ENTRIES`] order.
fn entry(n: &super::ScheduleNode, e: usize) -> f64 {
    let (a, b, c) = (NK * NK, NK * NIO, NIO * NK);
    if e < a {
        n.ak[e]
    } else if e < a + b {
        n.bk[e - a]
    } else if e < a + b + c {
        n.ck[e - a - b]
    } else if e < a + b + c + 4 {
        n.trim_u[e - a - b - c]
    } else {
        n.trim_y[e - a - b - c - 4]
    }
}

/// Interpolated controller and trim values at one point (scaled units, like the nodes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeMatrices {
    /// `A_k`.
    pub a: SMatrix<f64, NK, NK>,
    /// `B_k`.
    pub b: SMatrix<f64, NK, NIO>,
    /// `C_k`.
    pub c: SMatrix<f64, NIO, NK>,
    /// Trim input.
    pub trim_u: [f64; 4],
    /// Trim outputs.
    pub trim_y: [f64; 4],
}

impl Default for NodeMatrices {
    fn default() -> Self {
        Self {
            a: SMatrix::zeros(),
            b: SMatrix::zeros(),
            c: SMatrix::zeros(),
            trim_u: [0.0; 4],
            trim_y: [0.0; 4],
        }
    }
}

/// The evaluated entries of one point, in the interpolator's order (its live entries
/// first, the rest +0.0): what [`Interpolator::unpack`] turns into matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedEntries([f64; ENTRIES]);

impl Default for PackedEntries {
    fn default() -> Self {
        Self([0.0; ENTRIES])
    }
}

impl PackedEntries {
    /// The first-order prediction `cur + f (cur - prev)` of every entry: `f` is the time
    /// since `cur` was evaluated over the time from `prev` to `cur`.
    pub fn extrapolate(&mut self, cur: &Self, prev: &Self, f: f64) {
        for ((o, &c), &p) in self.0.iter_mut().zip(&cur.0).zip(&prev.0) {
            *o = c + (c - p) * f;
        }
    }
}

/// Where an evaluation happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SchedulePoint {
    /// The point used (clamped into the envelope): `[mach, weight_lb, alt_ft]`.
    pub at: [f64; 3],
    /// True if the requested point was outside the envelope.
    pub clamped: bool,
    /// Flat index of the nearest node.
    pub nearest: usize,
}

/// The 433 splines of a schedule.
#[derive(Debug, Clone)]
pub struct Interpolator {
    grid: Grid,
    axes: [Axis; 3],
    /// The [`ENTRIES`] index of each evaluated spline, in `entries` order.
    live: Vec<usize>,
    entries: Entries,
}

/// The splines in [`ENTRIES`] order: bundled on a grid with at least four points per axis,
/// one by one otherwise (a smaller grid's axes are not cubic).
#[derive(Debug, Clone)]
enum Entries {
    Bundle(SplineBundle<3>),
    Singles(Vec<Spline3>),
}

impl Interpolator {
    /// Builds the splines from the nodes.
    pub fn new(s: &Schedule) -> Result<Self, ScheduleError> {
        Self::from_nodes(&s.grid, &s.nodes)
    }

    /// Builds the splines from `nodes` in `g`'s order.
    fn from_nodes(g: &Grid, nodes: &[super::ScheduleNode]) -> Result<Self, ScheduleError> {
        // A spline through zeros has +/-0 coefficients, and every sum of its products
        // starts from +0.0, so it is +0.0 wherever it is evaluated: skipping it changes no
        // bit (the test below compares with all 433 evaluated).
        let live: Vec<usize> = (0..ENTRIES)
            .filter(|&e| nodes.iter().any(|n| entry(n, e) != 0.0))
            .collect();
        let axis = |sites: &[f64], d| {
            Axis::new(sites, d).map_err(|e| ScheduleError::Spline(e.to_string()))
        };
        let axes = [
            axis(&g.mach, 0)?,
            axis(&g.weight_lb, 1)?,
            axis(&g.alt_ft, 2)?,
        ];
        let kept = Self::splines(g, nodes, &live)?;
        let entries = match SplineBundle::new(&kept.iter().collect::<Vec<_>>()) {
            Some(b) => Entries::Bundle(b),
            None => Entries::Singles(kept),
        };
        Ok(Self {
            grid: g.clone(),
            axes,
            live,
            entries,
        })
    }

    /// The splines of `entries` (indices in [`ENTRIES`] order), in that order.
    fn splines(
        g: &Grid,
        nodes: &[super::ScheduleNode],
        entries: &[usize],
    ) -> Result<Vec<Spline3>, ScheduleError> {
        let sites: [&[f64]; 3] = [&g.mach, &g.weight_lb, &g.alt_ft];
        let mut data = vec![0.0; nodes.len()];
        let mut make = |f: &dyn Fn(&super::ScheduleNode) -> f64| -> Result<Spline3, ScheduleError> {
            for (d, n) in data.iter_mut().zip(nodes) {
                *d = f(n);
            }
            Spline3::new(sites, &data).map_err(|e| ScheduleError::Spline(e.to_string()))
        };
        entries.iter().map(|&e| make(&|n| entry(n, e))).collect()
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Evaluates at `(mach, weight_lb, alt_ft)`, clamped into the envelope. No allocation.
    pub fn eval_into(
        &self,
        mach: f64,
        weight_lb: f64,
        alt_ft: f64,
        out: &mut NodeMatrices,
    ) -> SchedulePoint {
        let mut packed = PackedEntries::default();
        let p = self.eval_packed(mach, weight_lb, alt_ft, &mut packed);
        self.unpack(&packed, out);
        p
    }

    /// [`Interpolator::eval_into`] without the unpacking: the evaluated entries, for
    /// [`PackedEntries::extrapolate`] between evaluations.
    pub fn eval_packed(
        &self,
        mach: f64,
        weight_lb: f64,
        alt_ft: f64,
        out: &mut PackedEntries,
    ) -> SchedulePoint {
        let (p, clamped) = self.grid.clamp(mach, weight_lb, alt_ft);
        let w: [AxisWeights; 3] = [
            self.axes[0].weights(p[0]),
            self.axes[1].weights(p[1]),
            self.axes[2].weights(p[2]),
        ];
        match &self.entries {
            Entries::Bundle(b) => b.eval_weights(&w, &mut out.0),
            Entries::Singles(s) => {
                for (v, s) in out.0.iter_mut().zip(s) {
                    *v = s.eval_weights(&w);
                }
            }
        }
        SchedulePoint {
            at: p,
            clamped,
            nearest: self.grid.nearest(p),
        }
    }

    /// The matrices of packed entries (the skipped entries are +0.0).
    pub fn unpack(&self, packed: &PackedEntries, out: &mut NodeMatrices) {
        let mut v = [0.0; ENTRIES];
        for (&e, &x) in self.live.iter().zip(&packed.0) {
            v[e] = x;
        }
        let (a, rest) = v.split_at(NK * NK);
        let (b, rest) = rest.split_at(NK * NIO);
        let (c, trim) = rest.split_at(NIO * NK);
        for i in 0..NK {
            for j in 0..NK {
                out.a[(i, j)] = a[i * NK + j];
            }
            for j in 0..NIO {
                out.b[(i, j)] = b[i * NIO + j];
            }
        }
        for i in 0..NIO {
            for j in 0..NK {
                out.c[(i, j)] = c[i * NK + j];
            }
            out.trim_u[i] = trim[i];
            out.trim_y[i] = trim[4 + i];
        }
    }

    /// Allocating convenience form of [`Interpolator::eval_into`].
    pub fn eval(&self, mach: f64, weight_lb: f64, alt_ft: f64) -> (NodeMatrices, SchedulePoint) {
        let mut m = NodeMatrices::default();
        let p = self.eval_into(mach, weight_lb, alt_ft, &mut m);
        (m, p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_evaluation_equals_spline_by_spline() {
        // 5 x 4 x 4: every axis cubic, so the splines form one bundle. Row 9 of A_k is zero
        // at every node but its diagonal (like the weight filters' rows), and one entry of
        // B_k is zero at all nodes but one: 16 entries are skipped, the rest evaluated.
        let g =
            Grid::from_specs("4.9:7.1:0.55", "160000:220000:20000", "68000:92000:8000").unwrap();
        let mut nodes = Vec::new();
        let mut k = 0.0_f64;
        for &m in &g.mach {
            for &w in &g.weight_lb {
                for &h in &g.alt_ft {
                    k += 1.0;
                    let f = |e: usize| ((e as f64 + 1.0) * 0.37 * k).sin() * (1.0 + e as f64);
                    nodes.push(super::super::ScheduleNode {
                        point: (m, w, h),
                        trim_u: [f(1), f(2), f(3), f(4)],
                        trim_y: [f(5), f(6), f(7), f(8)],
                        trim_alpha_deg: 0.0,
                        ak: (0..NK * NK)
                            .map(|e| {
                                if e / NK == 9 && e % NK != 9 {
                                    0.0
                                } else {
                                    f(e)
                                }
                            })
                            .collect(),
                        bk: (0..NK * NIO)
                            .map(|e| if e == 5 && k != 17.0 { 0.0 } else { f(e + 400) })
                            .collect(),
                        ck: (0..NIO * NK).map(|e| f(e + 500)).collect(),
                        gamma: 1.0,
                        gamma_opt: 1.0,
                    });
                }
            }
        }
        assert_eq!(nodes.len(), 80);
        let bundled = Interpolator::from_nodes(&g, &nodes).unwrap();
        assert!(matches!(bundled.entries, Entries::Bundle(_)));
        let Entries::Bundle(b) = &bundled.entries else {
            unreachable!()
        };
        assert_eq!(b.members(), ENTRIES - 16);
        assert_eq!(bundled.live.len(), ENTRIES - 16);
        let one_by_one = Interpolator {
            grid: g.clone(),
            axes: bundled.axes.clone(),
            live: (0..ENTRIES).collect(),
            entries: Entries::Singles(
                Interpolator::splines(&g, &nodes, &(0..ENTRIES).collect::<Vec<_>>()).unwrap(),
            ),
        };
        for i in 0..200 {
            let t = i as f64 / 199.0;
            let (m, w, h) = (
                4.9 + 2.2 * t,
                220_000.0 - 60_000.0 * (t * 3.0).fract(),
                68_000.0 + 24_000.0 * (t * 7.0).fract(),
            );
            let (x, px) = bundled.eval(m, w, h);
            let (y, py) = one_by_one.eval(m, w, h);
            assert_eq!(px, py);
            // Bit for bit: every element, including the trims.
            assert_eq!(x, y, "at {m} {w} {h}");
        }
    }
}
