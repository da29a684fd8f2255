//! Continuous-time state-space systems and the few operations the synthesis needs.

use super::linalg::{eigenvalues_of, is_hurwitz_of};
use super::{Result, SynthesisError};
use nalgebra::{Complex, DMatrix};

/// A continuous-time LTI system `x' = A x + B u`, `y = C x + D u`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix (n x n).
    pub a: DMatrix<f64>,
    /// Input matrix (n x m).
    pub b: DMatrix<f64>,
    /// Output matrix (p x n).
    pub c: DMatrix<f64>,
    /// Feedthrough matrix (p x m).
    pub d: DMatrix<f64>,
}

impl StateSpace {
    /// Builds a system after checking that the four matrices fit together and are finite.
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>, c: DMatrix<f64>, d: DMatrix<f64>) -> Result<Self> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(SynthesisError::Dimension(format!(
                "A must be square, got {}x{}",
                a.nrows(),
                a.ncols()
            )));
        }
        if b.nrows() != n {
            return Err(SynthesisError::Dimension(format!(
                "B has {} rows, A has {n}",
                b.nrows()
            )));
        }
        if c.ncols() != n {
            return Err(SynthesisError::Dimension(format!(
                "C has {} columns, A has {n}",
                c.ncols()
            )));
        }
        if d.nrows() != c.nrows() || d.ncols() != b.ncols() {
            return Err(SynthesisError::Dimension(format!(
                "D is {}x{}, expected {}x{}",
                d.nrows(),
                d.ncols(),
                c.nrows(),
                b.ncols()
            )));
        }
        for (name, m) in [("A", &a), ("B", &b), ("C", &c), ("D", &d)] {
            if m.iter().any(|v| !v.is_finite()) {
                return Err(SynthesisError::NonFinite(name.to_string()));
            }
        }
        Ok(Self { a, b, c, d })
    }

    /// A static gain `y = D u` (no states).
    pub fn static_gain(d: DMatrix<f64>) -> Self {
        let (p, m) = d.shape();
        Self {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, m),
            c: DMatrix::zeros(p, 0),
            d,
        }
    }

    /// Number of states.
    pub fn nstates(&self) -> usize {
        self.a.nrows()
    }

    /// Number of inputs.
    pub fn ninputs(&self) -> usize {
        self.b.ncols()
    }

    /// Number of outputs.
    pub fn noutputs(&self) -> usize {
        self.c.nrows()
    }

    /// Eigenvalues of A.
    pub fn poles(&self) -> Result<Vec<Complex<f64>>> {
        eigenvalues_of(&self.a, "the state matrix")
    }

    /// Whether every pole is in the open left half plane, with the stiffness-aware tolerance of
    /// the design notes (near-optimal loops mix poles near -1e9 with weight poles near -1e-5).
    pub fn is_stable(&self) -> Result<bool> {
        is_hurwitz_of(&self.a, "the state matrix")
    }

    /// Frequency response `C (sI - A)^-1 B + D` at a complex point `s`.
    pub fn freqresp(&self, s: Complex<f64>) -> Result<DMatrix<Complex<f64>>> {
        let n = self.nstates();
        let dc = self.d.map(|v| Complex::new(v, 0.0));
        if n == 0 {
            return Ok(dc);
        }
        let mut m: DMatrix<Complex<f64>> = self.a.map(|v| Complex::new(-v, 0.0));
        for i in 0..n {
            m[(i, i)] += s;
        }
        let bc = self.b.map(|v| Complex::new(v, 0.0));
        let x = m
            .lu()
            .solve(&bc)
            .ok_or_else(|| SynthesisError::Numerical(format!("s = {s} is a pole of the system")))?;
        Ok(self.c.map(|v| Complex::new(v, 0.0)) * x + dc)
    }

    /// Applies the state transformation `x = T z` with a diagonal `T = diag(t)`.
    pub fn diag_similarity(&self, t: &[f64]) -> Self {
        let mut s = self.clone();
        let n = self.nstates();
        for j in 0..n {
            for i in 0..n {
                s.a[(i, j)] *= t[j] / t[i];
            }
        }
        for i in 0..n {
            for j in 0..s.b.ncols() {
                s.b[(i, j)] /= t[i];
            }
            for r in 0..s.c.nrows() {
                s.c[(r, i)] *= t[i];
            }
        }
        s
    }

    /// Block-diagonal (parallel, unconnected) append of two systems.
    pub fn append(&self, other: &StateSpace) -> Self {
        Self {
            a: block_diag(&self.a, &other.a),
            b: block_diag(&self.b, &other.b),
            c: block_diag(&self.c, &other.c),
            d: block_diag(&self.d, &other.d),
        }
    }
}

/// Block-diagonal matrix `[a 0; 0 b]`.
pub fn block_diag(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(a.nrows() + b.nrows(), a.ncols() + b.ncols());
    m.view_mut((0, 0), a.shape()).copy_from(a);
    m.view_mut((a.nrows(), a.ncols()), b.shape()).copy_from(b);
    m
}

/// Lower linear fractional transformation: the closed loop of a generalized plant `p`
/// (last `nmeas` outputs measured, last `ncon` inputs controlled) with controller `k`.
///
/// The state is `[x_p; x_k]`.
pub fn lft_lower(p: &StateSpace, k: &StateSpace, nmeas: usize, ncon: usize) -> Result<StateSpace> {
    let n = p.nstates();
    let nk = k.nstates();
    let (ptot, mtot) = (p.noutputs(), p.ninputs());
    if nmeas > ptot || ncon > mtot || nmeas == 0 || ncon == 0 {
        return Err(SynthesisError::Dimension(format!(
            "nmeas = {nmeas}, ncon = {ncon} do not fit a plant with {ptot} outputs, {mtot} inputs"
        )));
    }
    if k.ninputs() != nmeas || k.noutputs() != ncon {
        return Err(SynthesisError::Dimension(format!(
            "controller is {}x{}, expected {ncon}x{nmeas}",
            k.noutputs(),
            k.ninputs()
        )));
    }
    let (p1, m1) = (ptot - nmeas, mtot - ncon);
    let b1 = p.b.columns(0, m1);
    let b2 = p.b.columns(m1, ncon);
    let c1 = p.c.rows(0, p1);
    let c2 = p.c.rows(p1, nmeas);
    let d11 = p.d.view((0, 0), (p1, m1));
    let d12 = p.d.view((0, m1), (p1, ncon));
    let d21 = p.d.view((p1, 0), (nmeas, m1));
    let d22 = p.d.view((p1, m1), (nmeas, ncon));
    // y = C2 x + D21 w + D22 u, u = Ck xk + Dk y  =>  y = M (C2 x + D22 Ck xk + D21 w)
    let i_minus = DMatrix::identity(nmeas, nmeas) - d22 * &k.d;
    let m = i_minus.lu().try_inverse().ok_or_else(|| {
        SynthesisError::Numerical("I - D22 Dk is singular: the loop is ill-posed".into())
    })?;
    let yx = &m * c2;
    let yxk = &m * d22 * &k.c;
    let yw = &m * d21;
    let ux = &k.d * &yx;
    let uxk = &k.c + &k.d * &yxk;
    let uw = &k.d * &yw;
    let nt = n + nk;
    let mut a = DMatrix::zeros(nt, nt);
    a.view_mut((0, 0), (n, n)).copy_from(&(&p.a + b2 * &ux));
    a.view_mut((0, n), (n, nk)).copy_from(&(b2 * &uxk));
    a.view_mut((n, 0), (nk, n)).copy_from(&(&k.b * &yx));
    a.view_mut((n, n), (nk, nk))
        .copy_from(&(&k.a + &k.b * &yxk));
    let mut b = DMatrix::zeros(nt, m1);
    b.view_mut((0, 0), (n, m1)).copy_from(&(b1 + b2 * &uw));
    b.view_mut((n, 0), (nk, m1)).copy_from(&(&k.b * &yw));
    let mut c = DMatrix::zeros(p1, nt);
    c.view_mut((0, 0), (p1, n)).copy_from(&(c1 + d12 * &ux));
    c.view_mut((0, n), (p1, nk)).copy_from(&(d12 * &uxk));
    let d = d11 + d12 * &uw;
    Ok(StateSpace { a, b, c, d })
}
