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
    /// Eigenvalues of A as `(re, im)`, sorted by real part then imaginary part; an error
    /// when A has a non-finite entry or the iteration does not converge.
    pub fn eigenvalues(&self) -> Result<Vec<(f64, f64)>, String> {
        eigenvalues(&DMatrix::from_fn(N_STATES, N_STATES, |i, j| self.a[(i, j)]))
    }

    /// An error naming the first non-finite entry of A, B or C (an operating point the
    /// model cannot be evaluated at).
    pub fn check_finite(&self) -> Result<(), String> {
        for (name, m) in [
            ("A", self.a.as_slice()),
            ("B", self.b.as_slice()),
            ("C", self.c.as_slice()),
        ] {
            if let Some(v) = m.iter().find(|v| !v.is_finite()) {
                return Err(format!(
                    "the linear model's {name} matrix has a non-finite entry ({v}): the plant cannot be evaluated at this operating point"
                ));
            }
        }
        Ok(())
    }

    /// The square submatrix of A on `idx`.
    pub fn a_sub(&self, idx: &[usize]) -> DMatrix<f64> {
        DMatrix::from_fn(idx.len(), idx.len(), |i, j| self.a[(idx[i], idx[j])])
    }
}

/// Complex eigenvalues of a square matrix by nalgebra's real Schur, bounded: an error (never
/// an endless iteration) when `m` has a non-finite entry or the iteration does not converge
/// within 1,000 sweeps per row.
pub fn complex_eigenvalues(m: &DMatrix<f64>) -> Result<Vec<nalgebra::Complex<f64>>, String> {
    let n = m.nrows();
    if let Some(v) = m.iter().find(|v| !v.is_finite()) {
        return Err(format!(
            "eigenvalues of a {n}x{n} matrix with a non-finite entry ({v})"
        ));
    }
    let schur = nalgebra::Schur::try_new(m.clone(), f64::EPSILON, 1000 * n.max(10))
        .ok_or_else(|| format!("eigenvalues of a {n}x{n} matrix did not converge"))?;
    let ev: Vec<nalgebra::Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    if ev.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(format!("eigenvalues of a {n}x{n} matrix are not finite"));
    }
    Ok(ev)
}

/// Eigenvalues of a square matrix as `(re, im)`, sorted by real part then imaginary part;
/// an error when `m` is not finite or the iteration does not converge.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<(f64, f64)>, String> {
    let ev = complex_eigenvalues(m)?;
    let mut v: Vec<(f64, f64)> = ev.iter().map(|z| (z.re, z.im)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    Ok(v)
}
