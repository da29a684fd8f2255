//! Element-wise 3-D interpolation of the schedule (thesis section 6.1, Figure 30): one
//! not-a-knot tensor-product cubic spline ([`plant::spline::Spline3`], the workspace spline)
//! per entry of `A_k` (289), `B_k` (68) and `C_k` (68), plus the trim inputs and outputs
//! (8). The basis weights are computed once per axis and shared by all 433 splines.

use super::artifact::Schedule;
use super::grid::Grid;
use super::{ScheduleError, NIO, NK};
use nalgebra::SMatrix;
use plant::spline::{AxisWeights, Spline3};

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
    a: Vec<Spline3>,
    b: Vec<Spline3>,
    c: Vec<Spline3>,
    trim_u: Vec<Spline3>,
    trim_y: Vec<Spline3>,
}

impl Interpolator {
    /// Builds the splines from the nodes.
    pub fn new(s: &Schedule) -> Result<Self, ScheduleError> {
        let g = &s.grid;
        let sites: [&[f64]; 3] = [&g.mach, &g.weight_lb, &g.alt_ft];
        let mut data = vec![0.0; s.nodes.len()];
        let mut make = |f: &dyn Fn(&super::ScheduleNode) -> f64| -> Result<Spline3, ScheduleError> {
            for (d, n) in data.iter_mut().zip(&s.nodes) {
                *d = f(n);
            }
            Spline3::new(sites, &data).map_err(|e| ScheduleError::Spline(e.to_string()))
        };
        let mut a = Vec::with_capacity(NK * NK);
        for e in 0..NK * NK {
            a.push(make(&|n| n.ak[e])?);
        }
        let mut b = Vec::with_capacity(NK * NIO);
        for e in 0..NK * NIO {
            b.push(make(&|n| n.bk[e])?);
        }
        let mut c = Vec::with_capacity(NIO * NK);
        for e in 0..NIO * NK {
            c.push(make(&|n| n.ck[e])?);
        }
        let mut trim_u = Vec::with_capacity(4);
        let mut trim_y = Vec::with_capacity(4);
        for e in 0..4 {
            trim_u.push(make(&|n| n.trim_u[e])?);
            trim_y.push(make(&|n| n.trim_y[e])?);
        }
        Ok(Self {
            grid: g.clone(),
            a,
            b,
            c,
            trim_u,
            trim_y,
        })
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
        let (p, clamped) = self.grid.clamp(mach, weight_lb, alt_ft);
        let axes = self.a[0].axes();
        let w: [AxisWeights; 3] = [
            axes[0].weights(p[0]),
            axes[1].weights(p[1]),
            axes[2].weights(p[2]),
        ];
        for i in 0..NK {
            for j in 0..NK {
                out.a[(i, j)] = self.a[i * NK + j].eval_weights(&w);
            }
            for j in 0..NIO {
                out.b[(i, j)] = self.b[i * NIO + j].eval_weights(&w);
            }
        }
        for i in 0..NIO {
            for j in 0..NK {
                out.c[(i, j)] = self.c[i * NK + j].eval_weights(&w);
            }
            out.trim_u[i] = self.trim_u[i].eval_weights(&w);
            out.trim_y[i] = self.trim_y[i].eval_weights(&w);
        }
        SchedulePoint {
            at: p,
            clamped,
            nearest: self.grid.nearest(p),
        }
    }

    /// Allocating convenience form of [`Interpolator::eval_into`].
    pub fn eval(&self, mach: f64, weight_lb: f64, alt_ft: f64) -> (NodeMatrices, SchedulePoint) {
        let mut m = NodeMatrices::default();
        let p = self.eval_into(mach, weight_lb, alt_ft, &mut m);
        (m, p)
    }
}
