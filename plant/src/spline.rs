//! Cubic spline interpolation with not-a-knot end conditions, 1-D to N-D tensor product.
//!
//! This is the workspace's one spline implementation: the aerodynamic tables, the mass
//! model and the controller gain schedule all use it.
//!
//! The interpolant is stored in B-spline form. For `n >= 4` samples on an axis the knot
//! vector is `[x0 x0 x0 x0, x2 .. x(n-3), x(n-1) x(n-1) x(n-1) x(n-1)]`: dropping the
//! knots at `x1` and `x(n-2)` is exactly the not-a-knot condition (the third derivative
//! is continuous there). Fewer samples give the interpolating polynomial of degree
//! `n - 1`. The coefficients are found once, axis by axis (the collocation problem is
//! separable), so an evaluation touches only `4^D` coefficients and costs no allocation.
//! Outside an axis the end polynomial piece is extended; callers decide whether
//! extrapolation is acceptable (see [`Axis::contains`]).

use nalgebra::DMatrix;
use thiserror::Error;

/// Maximum spline order (cubic = 4 coefficients per interval).
const MAX_ORDER: usize = 4;

/// Why a spline could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SplineError {
    /// An axis has no samples.
    #[error("axis {axis} is empty")]
    EmptyAxis {
        /// Axis index.
        axis: usize,
    },
    /// Axis values are not strictly increasing.
    #[error("axis {axis} is not strictly increasing at index {index} ({prev} then {next})")]
    NotIncreasing {
        /// Axis index.
        axis: usize,
        /// First offending sample index.
        index: usize,
        /// Value before.
        prev: f64,
        /// Value at `index`.
        next: f64,
    },
    /// An axis value or a data value is NaN or infinite.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// "axis N" or "data".
        what: String,
        /// Flat index of the value.
        index: usize,
    },
    /// The data length does not match the product of the axis lengths.
    #[error("data has {got} values but the axes need {expected}")]
    ShapeMismatch {
        /// Product of axis lengths.
        expected: usize,
        /// Actual data length.
        got: usize,
    },
    /// The collocation matrix is singular (cannot happen for distinct samples).
    #[error("collocation matrix of axis {axis} is singular")]
    Singular {
        /// Axis index.
        axis: usize,
    },
}

/// One axis of a spline: sample sites, knot vector and order.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    sites: Vec<f64>,
    knots: Vec<f64>,
    order: usize,
}

impl Axis {
    /// Builds the not-a-knot knot vector for strictly increasing, finite `sites`.
    pub fn new(sites: &[f64], axis_index: usize) -> Result<Self, SplineError> {
        if sites.is_empty() {
            return Err(SplineError::EmptyAxis { axis: axis_index });
        }
        for (i, s) in sites.iter().enumerate() {
            if !s.is_finite() {
                return Err(SplineError::NonFinite {
                    what: format!("axis {axis_index}"),
                    index: i,
                });
            }
        }
        for i in 1..sites.len() {
            if sites[i] <= sites[i - 1] {
                return Err(SplineError::NotIncreasing {
                    axis: axis_index,
                    index: i,
                    prev: sites[i - 1],
                    next: sites[i],
                });
            }
        }
        let n = sites.len();
        let order = n.min(MAX_ORDER);
        let mut knots = Vec::with_capacity(n + order);
        knots.extend(std::iter::repeat_n(sites[0], order));
        if n > MAX_ORDER {
            knots.extend_from_slice(&sites[2..n - 2]);
        }
        knots.extend(std::iter::repeat_n(sites[n - 1], order));
        Ok(Self {
            sites: sites.to_vec(),
            knots,
            order,
        })
    }

    /// Sample sites of this axis.
    pub fn sites(&self) -> &[f64] {
        &self.sites
    }

    /// Number of samples (and of B-spline coefficients) on this axis.
    pub fn len(&self) -> usize {
        self.sites.len()
    }

    /// True if the axis has no samples (never true for a built axis).
    pub fn is_empty(&self) -> bool {
        self.sites.is_empty()
    }

    /// True if `x` lies within the sampled range (inclusive).
    pub fn contains(&self, x: f64) -> bool {
        x >= self.sites[0] && x <= self.sites[self.sites.len() - 1]
    }

    /// Interval index `mu` (knots[mu] <= x < knots[mu+1]), clamped to the end pieces.
    fn interval(&self, x: f64) -> usize {
        let k = self.order;
        let n = self.sites.len();
        let (mut lo, mut hi) = (k - 1, n - 1);
        // Binary search for the last valid mu with knots[mu] <= x; NaN lands on `lo`.
        while lo < hi {
            let mid = (lo + hi).div_ceil(2);
            if self.knots[mid] <= x {
                lo = mid;
            } else {
                hi = mid - 1;
            }
        }
        lo
    }

    /// Values (and optionally first derivatives) of the `order` nonzero basis functions
    /// at `x`; returns the index of the first of them.
    #[inline]
    fn basis(
        &self,
        x: f64,
        values: &mut [f64; MAX_ORDER],
        deriv: Option<&mut [f64; MAX_ORDER]>,
    ) -> usize {
        // A fixed order lets the recurrence unroll; a runtime one cost a memmove per call.
        match self.order {
            4 => self.basis_k::<4>(x, values, deriv),
            3 => self.basis_k::<3>(x, values, deriv),
            2 => self.basis_k::<2>(x, values, deriv),
            _ => self.basis_k::<1>(x, values, deriv),
        }
    }

    #[inline]
    fn basis_k<const K: usize>(
        &self,
        x: f64,
        values: &mut [f64; MAX_ORDER],
        deriv: Option<&mut [f64; MAX_ORDER]>,
    ) -> usize {
        let mu = self.interval(x);
        let t = &self.knots;
        let mut left = [0.0; MAX_ORDER];
        let mut right = [0.0; MAX_ORDER];
        values[0] = 1.0;
        // de Boor's BSPLVB recurrence; without the indicator function it yields the
        // polynomial piece of interval mu, which is the extrapolation we want outside.
        let mut lower = [0.0; MAX_ORDER];
        for j in 1..K {
            left[j] = x - t[mu + 1 - j];
            right[j] = t[mu + j] - x;
            let mut saved = 0.0;
            for r in 0..j {
                let temp = values[r] / (right[r + 1] + left[j - r]);
                values[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            values[j] = saved;
            if j + 2 == K {
                lower = *values;
            }
        }
        if let Some(d) = deriv {
            if K == 1 {
                d[0] = 0.0;
            } else {
                if K == 2 {
                    lower[0] = 1.0;
                }
                // dB_{i,k} = (k-1) [B_{i,k-1}/(t_{i+k-1}-t_i) - B_{i+1,k-1}/(t_{i+k}-t_{i+1})]
                let first = mu + 1 - K;
                let km1 = (K - 1) as f64;
                for r in 0..K {
                    let i = first + r;
                    let a = if r >= 1 {
                        lower[r - 1] / (t[i + K - 1] - t[i])
                    } else {
                        0.0
                    };
                    let b = if r < K - 1 {
                        lower[r] / (t[i + K] - t[i + 1])
                    } else {
                        0.0
                    };
                    d[r] = km1 * (a - b);
                }
            }
        }
        mu + 1 - K
    }

    /// Collocation matrix `M[i][j] = B_j(site_i)`.
    fn collocation(&self) -> DMatrix<f64> {
        let n = self.sites.len();
        let mut m = DMatrix::zeros(n, n);
        let mut b = [0.0; MAX_ORDER];
        for (i, &x) in self.sites.iter().enumerate() {
            let first = self.basis(x, &mut b, None);
            for r in 0..self.order {
                m[(i, first + r)] = b[r];
            }
        }
        m
    }
}

/// The nonzero basis weights of one axis at one abscissa, reusable across every spline
/// that shares the axis (the aero tables share their Mach and alpha axes).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AxisWeights {
    first: usize,
    w: [f64; MAX_ORDER],
}

impl Axis {
    /// Basis weights at `x` (extrapolating the end pieces outside the axis).
    #[inline]
    pub fn weights(&self, x: f64) -> AxisWeights {
        let mut w = [0.0; MAX_ORDER];
        let first = self.basis(x, &mut w, None);
        AxisWeights { first, w }
    }

    /// Basis weights and their derivatives with respect to `x`: evaluating a spline with
    /// the second gives its slope.
    #[inline]
    pub fn weights_with_slope(&self, x: f64) -> (AxisWeights, AxisWeights) {
        let mut w = [0.0; MAX_ORDER];
        let mut d = [0.0; MAX_ORDER];
        let first = self.basis(x, &mut w, Some(&mut d));
        (AxisWeights { first, w }, AxisWeights { first, w: d })
    }
}

/// A D-dimensional tensor-product not-a-knot cubic spline interpolant.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorSpline<const D: usize> {
    axes: [Axis; D],
    strides: [usize; D],
    coefs: Vec<f64>,
    /// Every axis is cubic (the unrolled evaluation paths apply).
    cubic: bool,
}

/// 1-D spline.
pub type Spline1 = TensorSpline<1>;
/// 2-D spline.
pub type Spline2 = TensorSpline<2>;
/// 3-D spline.
pub type Spline3 = TensorSpline<3>;

impl<const D: usize> TensorSpline<D> {
    /// Interpolates `data` given on the grid `sites[0] x .. x sites[D-1]`, stored
    /// row-major (the last axis varies fastest).
    pub fn new(sites: [&[f64]; D], data: &[f64]) -> Result<Self, SplineError> {
        let mut axes_vec = Vec::with_capacity(D);
        for (d, s) in sites.iter().enumerate() {
            axes_vec.push(Axis::new(s, d)?);
        }
        let axes: [Axis; D] = axes_vec
            .try_into()
            .unwrap_or_else(|_| unreachable!("exactly D axes were pushed"));
        let expected: usize = axes.iter().map(Axis::len).product();
        if data.len() != expected {
            return Err(SplineError::ShapeMismatch {
                expected,
                got: data.len(),
            });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(SplineError::NonFinite {
                what: "data".into(),
                index: i,
            });
        }
        let mut strides = [1usize; D];
        for d in (0..D.saturating_sub(1)).rev() {
            strides[d] = strides[d + 1] * axes[d + 1].len();
        }
        let mut coefs = data.to_vec();
        for d in 0..D {
            let n = axes[d].len();
            if n == 1 {
                continue;
            }
            let lu = axes[d].collocation().lu();
            if lu.determinant().abs() < f64::MIN_POSITIVE {
                return Err(SplineError::Singular { axis: d });
            }
            let stride = strides[d];
            let block = stride * n;
            let mut line = nalgebra::DVector::zeros(n);
            // Solve along axis d for every line of the grid parallel to it.
            for outer in (0..expected).step_by(block) {
                for inner in 0..stride {
                    let base = outer + inner;
                    for i in 0..n {
                        line[i] = coefs[base + i * stride];
                    }
                    if !lu.solve_mut(&mut line) {
                        return Err(SplineError::Singular { axis: d });
                    }
                    for i in 0..n {
                        coefs[base + i * stride] = line[i];
                    }
                }
            }
        }
        let cubic = axes.iter().all(|a| a.order == MAX_ORDER);
        Ok(Self {
            axes,
            strides,
            coefs,
            cubic,
        })
    }

    /// The axes of this spline.
    pub fn axes(&self) -> &[Axis; D] {
        &self.axes
    }

    /// True if `x` lies inside the sampled box on every axis.
    pub fn contains(&self, x: [f64; D]) -> bool {
        self.axes.iter().zip(x).all(|(a, v)| a.contains(v))
    }

    /// Evaluates the spline at `x` (extrapolating the end pieces outside the grid).
    #[inline]
    pub fn eval(&self, x: [f64; D]) -> f64 {
        let mut basis = [[0.0; MAX_ORDER]; D];
        let mut first = [0usize; D];
        for d in 0..D {
            first[d] = self.axes[d].basis(x[d], &mut basis[d], None);
        }
        self.contract(&basis, &first)
    }

    /// Evaluates with precomputed per-axis weights (from [`Axis::weights`] of axes equal
    /// to this spline's).
    #[inline]
    pub fn eval_weights(&self, w: &[AxisWeights; D]) -> f64 {
        if D == 3 && self.cubic {
            // Unrolled cubic case: 64 multiply-adds over contiguous rows of 4. The 16 row
            // sums are independent (the CPU overlaps them); one bounds check covers the
            // block.
            let (s0, s1) = (self.strides[0], self.strides[1]);
            let base = w[0].first * s0 + w[1].first * s1 + w[2].first;
            let block = &self.coefs[base..base + 3 * s0 + 3 * s1 + 4];
            let a = &w[2].w;
            let mut r = [[0.0; 4]; 4];
            for (i, ri) in r.iter_mut().enumerate() {
                for (j, rij) in ri.iter_mut().enumerate() {
                    let o = i * s0 + j * s1;
                    let row = &block[o..o + 4];
                    *rij = row[0] * a[0] + row[1] * a[1] + row[2] * a[2] + row[3] * a[3];
                }
            }
            let mut sum = 0.0;
            for (i, ri) in r.iter().enumerate() {
                let mut si = 0.0;
                for (j, rij) in ri.iter().enumerate() {
                    si += w[1].w[j] * rij;
                }
                sum += w[0].w[i] * si;
            }
            return sum;
        }
        if D == 1 && self.cubic {
            let c = &self.coefs[w[0].first..w[0].first + 4];
            let v = &w[0].w;
            // Same order of operations as `contract`, so both paths agree bit for bit.
            return 0.0 + v[0] * c[0] + v[1] * c[1] + v[2] * c[2] + v[3] * c[3];
        }
        if D == 2 && self.cubic {
            let s0 = self.strides[0];
            let base = w[0].first * s0 + w[1].first;
            let mut sum = 0.0;
            for i in 0..4 {
                let o = base + i * s0;
                let row = &self.coefs[o..o + 4];
                sum += w[0].w[i]
                    * (row[0] * w[1].w[0]
                        + row[1] * w[1].w[1]
                        + row[2] * w[1].w[2]
                        + row[3] * w[1].w[3]);
            }
            return sum;
        }
        let mut basis = [[0.0; MAX_ORDER]; D];
        let mut first = [0usize; D];
        for d in 0..D {
            basis[d] = w[d].w;
            first[d] = w[d].first;
        }
        self.contract(&basis, &first)
    }

    /// Evaluates the spline and its partial derivative with respect to axis `axis`.
    pub fn eval_with_partial(&self, x: [f64; D], axis: usize) -> (f64, f64) {
        let mut basis = [[0.0; MAX_ORDER]; D];
        let mut dbasis = [0.0; MAX_ORDER];
        let mut first = [0usize; D];
        for d in 0..D {
            first[d] = if d == axis {
                self.axes[d].basis(x[d], &mut basis[d], Some(&mut dbasis))
            } else {
                self.axes[d].basis(x[d], &mut basis[d], None)
            };
        }
        let value = self.contract(&basis, &first);
        basis[axis] = dbasis;
        (value, self.contract(&basis, &first))
    }

    /// Sum of coefficients times products of per-axis basis values.
    #[inline]
    fn contract(&self, basis: &[[f64; MAX_ORDER]; D], first: &[usize; D]) -> f64 {
        let mut count = 1usize;
        let mut orders = [0usize; D];
        for d in 0..D {
            orders[d] = self.axes[d].order;
            count *= orders[d];
        }
        let mut idx = [0usize; D];
        let mut sum = 0.0;
        for _ in 0..count {
            let mut w = 1.0;
            let mut off = 0;
            for d in 0..D {
                w *= basis[d][idx[d]];
                off += (first[d] + idx[d]) * self.strides[d];
            }
            sum += w * self.coefs[off];
            // Odometer over the 4^D local coefficients, last axis fastest.
            for d in (0..D).rev() {
                idx[d] += 1;
                if idx[d] < orders[d] {
                    break;
                }
                idx[d] = 0;
            }
        }
        sum
    }
}

impl TensorSpline<1> {
    /// Convenience constructor for a 1-D spline through `(x, y)`.
    pub fn new_1d(x: &[f64], y: &[f64]) -> Result<Self, SplineError> {
        Self::new([x], y)
    }

    /// Value at `x`.
    pub fn at(&self, x: f64) -> f64 {
        self.eval([x])
    }

    /// Value and first derivative at `x`.
    pub fn at_with_slope(&self, x: f64) -> (f64, f64) {
        self.eval_with_partial([x], 0)
    }

    /// Value from precomputed weights of an axis equal to this spline's (several
    /// splines on one axis then share one basis evaluation).
    #[inline]
    pub fn at_weights(&self, w: &AxisWeights) -> f64 {
        self.eval_weights(&[*w])
    }
}

/// Most members a [`SplineBundle`] evaluates in one pass over its coefficients; more make
/// several blocks (the accumulators live on the stack).
const MAX_BLOCK_LANES: usize = 64;

/// Cubic tensor splines on identical axes with their coefficients interleaved, member
/// innermost: one evaluation streams through contiguous rows and yields every member with
/// vector arithmetic. Members are stored in blocks of 4 to 64 lanes (a power of two).
/// Each lane performs exactly the operations of [`TensorSpline::eval_weights`] in the same
/// order, so results agree bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineBundle<const D: usize> {
    /// Strides in doubles within one block (per-table strides times the lanes).
    strides: [usize; D],
    /// Lanes (members, padded) per block.
    lanes: usize,
    /// Doubles per block.
    block_len: usize,
    members: usize,
    coefs: Vec<f64>,
}

impl<const D: usize> SplineBundle<D> {
    /// Interleaves `splines`; `None` unless there are some, all share the first one's
    /// axes, every axis is cubic, and D is 2 or 3 (the shapes with a vector path).
    pub fn new(splines: &[&TensorSpline<D>]) -> Option<Self> {
        let first = splines.first()?;
        if !(D == 2 || D == 3) || !splines.iter().all(|s| s.cubic && s.axes == first.axes) {
            return None;
        }
        let cells = first.coefs.len();
        // A power of two, so that every width has a compile-time kernel.
        let lanes = splines.len().next_power_of_two().clamp(4, MAX_BLOCK_LANES);
        let blocks = splines.len().div_ceil(lanes);
        let block_len = cells * lanes;
        let mut coefs = vec![0.0; blocks * block_len];
        for (m, s) in splines.iter().enumerate() {
            let (block, lane) = (m / lanes, m % lanes);
            let dst = &mut coefs[block * block_len..(block + 1) * block_len];
            for (cell, &c) in s.coefs.iter().enumerate() {
                dst[cell * lanes + lane] = c;
            }
        }
        let mut strides = first.strides;
        for s in &mut strides {
            *s *= lanes;
        }
        Some(Self {
            strides,
            lanes,
            block_len,
            members: splines.len(),
            coefs,
        })
    }

    /// Number of member splines.
    pub fn members(&self) -> usize {
        self.members
    }

    /// Evaluates every member at precomputed axis weights, writing member `m` to
    /// `out[m]` (`out` holds at least [`Self::members`] values).
    #[inline]
    pub fn eval_weights(&self, w: &[AxisWeights; D], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above). Rust never contracts
                // a multiply and an add into an FMA, so the wider vectors round the same.
                unsafe { self.eval_weights_avx2(w, out) };
                return;
            }
        }
        self.eval_weights_portable(w, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn eval_weights_avx2(&self, w: &[AxisWeights; D], out: &mut [f64]) {
        self.eval_weights_portable(w, out);
    }

    #[inline(always)]
    fn eval_weights_portable(&self, w: &[AxisWeights; D], out: &mut [f64]) {
        let out = &mut out[..self.members];
        let base: usize = w.iter().zip(&self.strides).map(|(w, s)| w.first * s).sum();
        // A compile-time lane count lets the compiler keep the accumulators in registers
        // and unroll (a run-time count was 40 % slower on the aero tables).
        match self.lanes {
            4 => self.eval_blocks::<4>(w, base, out),
            8 => self.eval_blocks::<8>(w, base, out),
            16 => self.eval_blocks::<16>(w, base, out),
            32 => self.eval_blocks::<32>(w, base, out),
            _ => self.eval_blocks::<MAX_BLOCK_LANES>(w, base, out),
        }
    }

    #[inline(always)]
    fn eval_blocks<const L: usize>(&self, w: &[AxisWeights; D], base: usize, out: &mut [f64]) {
        for (block, dst) in out.chunks_mut(L).enumerate() {
            let coefs = &self.coefs[block * self.block_len..(block + 1) * self.block_len];
            let mut sum = [0.0; L];
            if D == 3 {
                let (s0, s1) = (self.strides[0], self.strides[1]);
                let block = &coefs[base..base + 3 * s0 + 3 * s1 + 4 * L];
                for (i, &wi) in w[0].w.iter().enumerate() {
                    let mut si = [0.0; L];
                    for (j, &wj) in w[1].w.iter().enumerate() {
                        let o = i * s0 + j * s1;
                        lanes_add_row(&mut si, wj, &block[o..o + 4 * L], &w[2].w);
                    }
                    for (s, &x) in sum.iter_mut().zip(si.iter()) {
                        *s += wi * x;
                    }
                }
            } else {
                let s0 = self.strides[0];
                let block = &coefs[base..base + 3 * s0 + 4 * L];
                for (i, &wi) in w[0].w.iter().enumerate() {
                    lanes_add_row(&mut sum, wi, &block[i * s0..i * s0 + 4 * L], &w[1].w);
                }
            }
            dst.copy_from_slice(&sum[..dst.len()]);
        }
    }
}

/// `acc[l] += w * (row0[l] a0 + row1[l] a1 + row2[l] a2 + row3[l] a3)` for every lane, with
/// `row` the four cells of the last axis one after another: the innermost step of
/// [`TensorSpline::eval_weights`], in its order of operations.
#[inline(always)]
fn lanes_add_row(acc: &mut [f64], w: f64, row: &[f64], a: &[f64; MAX_ORDER]) {
    let l = acc.len();
    let (r0, rest) = row.split_at(l);
    let (r1, rest) = rest.split_at(l);
    let (r2, r3) = rest.split_at(l);
    for ((((s, &x0), &x1), &x2), &x3) in acc.iter_mut().zip(r0).zip(r1).zip(r2).zip(&r3[..l]) {
        *s += w * (x0 * a[0] + x1 * a[1] + x2 * a[2] + x3 * a[3]);
    }
}

/// Piecewise-linear interpolation through `(x, y)` with linear extrapolation at the ends
/// (the TM-102610 rule for the propulsion and mass tables). `x` must be increasing.
pub fn linear_1d(x: &[f64], y: &[f64], at: f64) -> f64 {
    let n = x.len();
    if n == 1 {
        return y[0];
    }
    let i = match x.iter().position(|&v| v > at) {
        Some(0) => 0,
        Some(i) => i - 1,
        None => n - 2,
    }
    .min(n - 2);
    let t = (at - x[i]) / (x[i + 1] - x[i]);
    y[i] + t * (y[i + 1] - y[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cubic(x: f64) -> f64 {
        0.3 * x * x * x - 1.2 * x * x + 0.7 * x - 2.0
    }

    #[test]
    fn one_d_reproduces_knots_and_is_exact_for_cubics() {
        let x = [0.0, 0.4, 1.1, 1.5, 2.7, 3.0, 4.2];
        let y: Vec<f64> = x.iter().map(|&v| cubic(v)).collect();
        let s = Spline1::new_1d(&x, &y).unwrap();
        for (&xi, &yi) in x.iter().zip(&y) {
            assert!((s.at(xi) - yi).abs() < 1e-12);
        }
        for i in 0..200 {
            let v = -0.5 + 5.0 * i as f64 / 199.0; // includes extrapolation
            let (f, df) = s.at_with_slope(v);
            assert!((f - cubic(v)).abs() < 1e-10, "value at {v}");
            let exact = 0.9 * v * v - 2.4 * v + 0.7;
            assert!((df - exact).abs() < 1e-9, "slope at {v}: {df} vs {exact}");
        }
    }

    #[test]
    fn short_axes_give_the_interpolating_polynomial() {
        for n in 1..=3 {
            let x: Vec<f64> = (0..n).map(|i| i as f64 * 1.5 + 1.0).collect();
            let f = |v: f64| match n {
                1 => 2.0,
                2 => 3.0 * v - 1.0,
                _ => v * v - 2.0 * v + 0.5,
            };
            let y: Vec<f64> = x.iter().map(|&v| f(v)).collect();
            let s = Spline1::new_1d(&x, &y).unwrap();
            for v in [0.0, 1.3, 2.9, 5.0] {
                assert!((s.at(v) - f(v)).abs() < 1e-12, "n={n} v={v}");
            }
        }
    }

    #[test]
    fn not_a_knot_matches_a_hand_computed_case() {
        // Four points: not-a-knot makes the spline the single interpolating cubic.
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 2.0, 0.0, 5.0];
        let s = Spline1::new_1d(&x, &y).unwrap();
        // Lagrange cubic through the points, evaluated at 1.5 and 2.5.
        let lag = |v: f64| {
            let mut sum = 0.0;
            for i in 0..4 {
                let mut l = 1.0;
                for j in 0..4 {
                    if i != j {
                        l *= (v - x[j]) / (x[i] - x[j]);
                    }
                }
                sum += y[i] * l;
            }
            sum
        };
        for v in [0.5, 1.5, 2.5, 3.5] {
            assert!((s.at(v) - lag(v)).abs() < 1e-12);
        }
    }

    #[test]
    fn three_d_is_exact_for_tricubic_products() {
        let a: Vec<f64> = (0..6).map(|i| i as f64 * 0.7 - 1.0).collect();
        let b: Vec<f64> = (0..5).map(|i| (i as f64).powf(1.3)).collect();
        let c: Vec<f64> = (0..7).map(|i| i as f64 * 3.0 - 10.0).collect();
        let f = |x: f64, y: f64, z: f64| cubic(x) * (1.0 + y * y * y - y) * (0.5 * z * z - z + 3.0);
        let mut data = Vec::new();
        for &x in &a {
            for &y in &b {
                for &z in &c {
                    data.push(f(x, y, z));
                }
            }
        }
        let s = Spline3::new([&a, &b, &c], &data).unwrap();
        for &(x, y, z) in &[(0.13, 0.77, -3.3), (2.1, 2.9, 7.7), (-0.99, 0.01, -9.0)] {
            let e = f(x, y, z);
            assert!((s.eval([x, y, z]) - e).abs() < 1e-9 * (1.0 + e.abs()));
            let w = [
                s.axes()[0].weights(x),
                s.axes()[1].weights(y),
                s.axes()[2].weights(z),
            ];
            assert!((s.eval_weights(&w) - s.eval([x, y, z])).abs() < 1e-12 * (1.0 + e.abs()));
        }
        let (_, dz) = s.eval_with_partial([0.3, 1.1, 2.0], 2);
        let exact = cubic(0.3) * (1.0 + 1.1f64.powi(3) - 1.1) * (2.0 - 1.0);
        assert!((dz - exact).abs() < 1e-9);
    }

    #[test]
    fn bundles_agree_with_their_members_bit_for_bit() {
        let a: Vec<f64> = (0..7).map(|i| i as f64 * 0.6 - 1.0).collect();
        let b: Vec<f64> = (0..6).map(|i| (i as f64).powf(1.2)).collect();
        let c: Vec<f64> = (0..9).map(|i| i as f64 * 2.5 - 10.0).collect();
        // Seventy members: a full block of 64 lanes and a partial one (the first five and
        // the first 18 are also bundled alone: one block each, with padded lanes).
        let mut s3 = Vec::new();
        let mut s2 = Vec::new();
        for m in 0..70 {
            let k = m as f64 + 1.0;
            let mut d3 = Vec::new();
            for &x in &a {
                for &y in &b {
                    for &z in &c {
                        d3.push((k * x).sin() * (y - k).cos() + z * z * 1e-2 * k);
                    }
                }
            }
            s3.push(Spline3::new([&a, &b, &c], &d3).unwrap());
            let d2: Vec<f64> = (0..a.len() * b.len())
                .map(|i| (i as f64 * k).sin())
                .collect();
            s2.push(Spline2::new([&a, &b], &d2).unwrap());
        }
        let b3 = SplineBundle::new(&s3.iter().collect::<Vec<_>>()).unwrap();
        let b2 = SplineBundle::new(&s2.iter().collect::<Vec<_>>()).unwrap();
        let b3_five = SplineBundle::new(&s3[..5].iter().collect::<Vec<_>>()).unwrap();
        // 18 members: one block of 32 lanes.
        let b3_18 = SplineBundle::new(&s3[..18].iter().collect::<Vec<_>>()).unwrap();
        assert_eq!(b3.members(), 70);
        for i in 0..300 {
            // Inside and beyond every axis (extrapolated end pieces).
            let t = i as f64 / 299.0;
            let (x, y, z) = (
                -2.0 + 6.0 * t,
                7.0 * (1.0 - t) - 0.5,
                -12.0 + 25.0 * (t * 7.0).fract(),
            );
            let w3 = [
                s3[0].axes()[0].weights(x),
                s3[0].axes()[1].weights(y),
                s3[0].axes()[2].weights(z),
            ];
            let mut out = [0.0; 70];
            b3.eval_weights(&w3, &mut out);
            let mut out_portable = [0.0; 70];
            b3.eval_weights_portable(&w3, &mut out_portable);
            let mut out_five = [0.0; 5];
            b3_five.eval_weights(&w3, &mut out_five);
            assert_eq!(out_five, out[..5]);
            let mut out_18 = [0.0; 18];
            b3_18.eval_weights(&w3, &mut out_18);
            assert_eq!(out_18, out[..18]);
            for m in 0..70 {
                assert_eq!(
                    out[m].to_bits(),
                    s3[m].eval_weights(&w3).to_bits(),
                    "3-D member {m} at {x},{y},{z}"
                );
                assert_eq!(out_portable[m].to_bits(), out[m].to_bits());
            }
            let w2 = [w3[0], w3[1]];
            b2.eval_weights(&w2, &mut out);
            for m in 0..70 {
                assert_eq!(
                    out[m].to_bits(),
                    s2[m].eval_weights(&w2).to_bits(),
                    "2-D member {m}"
                );
            }
        }
        // Different axes, or a non-cubic axis, cannot share a bundle.
        let other = Spline2::new([&a[..6], &b], &vec![1.0; 6 * b.len()]).unwrap();
        assert!(SplineBundle::new(&[&s2[0], &other]).is_none());
        let short = Spline2::new([&a[..3], &b], &vec![1.0; 3 * b.len()]).unwrap();
        assert!(SplineBundle::new(&[&short]).is_none());
    }

    #[test]
    fn linear_interpolation_extrapolates_the_end_segments() {
        let x = [1.0, 2.0, 4.0];
        let y = [0.0, 10.0, 0.0];
        assert_eq!(linear_1d(&x, &y, 1.5), 5.0);
        assert_eq!(linear_1d(&x, &y, 3.0), 5.0);
        assert_eq!(linear_1d(&x, &y, 0.0), -10.0);
        assert_eq!(linear_1d(&x, &y, 5.0), -5.0);
    }

    #[test]
    fn bad_input_is_rejected() {
        assert!(matches!(
            Spline1::new_1d(&[0.0, 1.0, 1.0], &[0.0; 3]),
            Err(SplineError::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            Spline1::new_1d(&[0.0, 1.0], &[0.0; 3]),
            Err(SplineError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            Spline1::new_1d(&[0.0, 1.0], &[0.0, f64::NAN]),
            Err(SplineError::NonFinite { .. })
        ));
        assert!(matches!(
            Spline1::new_1d(&[], &[]),
            Err(SplineError::EmptyAxis { .. })
        ));
    }
}
