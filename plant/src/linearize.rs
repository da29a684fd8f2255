//! Linearization by central differences with the perturbation 1e-5 (1 + |x|) of eq. 4-11,
//! about a trim point or any operating point.

use crate::eom::{Input, Plant, State, N_INPUTS, N_OUTPUTS, N_STATES};
use nalgebra::{DMatrix, SMatrix};

/// A linear model `dx = A x + B u`, `y = C x + D u` about `(x0, u0)`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// Operating-point state.
    pub x0: State,
    /// Operating-point input.
    pub u0: Input,
    /// State matrix, 13 x 13.
    pub a: SMatrix<f64, N_STATES, N_STATES>,
    /// Input matrix, 13 x 4.
    pub b: SMatrix<f64, N_STATES, N_INPUTS>,
    /// Output matrix for `[phi, theta, beta, mach]`, 4 x 13.
    pub c: SMatrix<f64, N_OUTPUTS, N_STATES>,
    /// Feedthrough, 4 x 4.
    pub d: SMatrix<f64, N_OUTPUTS, N_INPUTS>,
}

/// Perturbation size of eq. 4-11.
#[inline]
pub fn perturbation(v: f64) -> f64 {
    1e-5 * (1.0 + v.abs())
}

/// Linearizes `plant` about `(x0, u0)`.
pub fn linearize(plant: &Plant, x0: &State, u0: &Input) -> LinearModel {
    let mut a = SMatrix::<f64, N_STATES, N_STATES>::zeros();
    let mut b = SMatrix::<f64, N_STATES, N_INPUTS>::zeros();
    let mut c = SMatrix::<f64, N_OUTPUTS, N_STATES>::zeros();
    let d = SMatrix::<f64, N_OUTPUTS, N_INPUTS>::zeros();
    for j in 0..N_STATES {
        let h = perturbation(x0[j]);
        let mut xp = *x0;
        let mut xm = *x0;
        xp[j] += h;
        xm[j] -= h;
        // Divide by the realized difference so rounding of x0 + h does not bias the slope.
        let dx = xp[j] - xm[j];
        let (fp, _) = plant.derivative(&xp, u0);
        let (fm, _) = plant.derivative(&xm, u0);
        let (yp, ym) = (plant.outputs(&xp), plant.outputs(&xm));
        for i in 0..N_STATES {
            a[(i, j)] = (fp[i] - fm[i]) / dx;
        }
        for i in 0..N_OUTPUTS {
            c[(i, j)] = (yp[i] - ym[i]) / dx;
        }
    }
    for j in 0..N_INPUTS {
        let h = perturbation(u0[j]);
        let mut up = *u0;
        let mut um = *u0;
        up[j] += h;
        um[j] -= h;
        let du = up[j] - um[j];
        let (fp, _) = plant.derivative(x0, &up);
        let (fm, _) = plant.derivative(x0, &um);
        for i in 0..N_STATES {
            b[(i, j)] = (fp[i] - fm[i]) / du;
        }
    }
    // Outputs depend on the state only, so D is exactly zero.
    LinearModel {
        x0: *x0,
        u0: *u0,
        a,
        b,
        c,
        d,
    }
}

impl LinearModel {
    /// Eigenvalues of A as `(re, im)`, sorted by real part then imaginary part.
    pub fn eigenvalues(&self) -> Vec<(f64, f64)> {
        eigenvalues(&DMatrix::from_fn(N_STATES, N_STATES, |i, j| self.a[(i, j)]))
    }

    /// The square submatrix of A on `idx`.
    pub fn a_sub(&self, idx: &[usize]) -> DMatrix<f64> {
        DMatrix::from_fn(idx.len(), idx.len(), |i, j| self.a[(idx[i], idx[j])])
    }
}

/// Eigenvalues of a square matrix as `(re, im)`, sorted by real part then imaginary part.
pub fn eigenvalues(m: &DMatrix<f64>) -> Vec<(f64, f64)> {
    let ev = m.complex_eigenvalues();
    let mut v: Vec<(f64, f64)> = ev.iter().map(|z| (z.re, z.im)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    v
}
