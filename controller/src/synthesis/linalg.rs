//! Small dense kernels that nalgebra lacks or that sit in the synthesis hot loop.

use super::{Result, SynthesisError};
use nalgebra::{Cholesky, Complex, DMatrix, Schur, SVD};

/// Reusable buffers for [`invert_in_place`].
#[derive(Debug, Default, Clone)]
pub(crate) struct InvWork {
    perm: Vec<usize>,
    col: Vec<f64>,
}

/// In-place Gauss-Jordan inverse with partial pivoting of a square matrix; returns ln|det|.
///
/// The sign-function iteration needs the inverse and the determinant every step; one pass of
/// column axpys (contiguous in nalgebra's column-major storage) gives both without the extra
/// triangular solves an LU-then-inverse would cost.
pub(crate) fn invert_in_place(m: &mut DMatrix<f64>, work: &mut InvWork) -> Option<f64> {
    let n = m.nrows();
    debug_assert_eq!(n, m.ncols());
    work.perm.clear();
    work.perm.resize(n, 0);
    work.col.clear();
    work.col.resize(n, 0.0);
    let a = m.as_mut_slice();
    let mut logdet = 0.0;
    for k in 0..n {
        let mut p = k;
        let mut best = a[k + k * n].abs();
        for i in k + 1..n {
            let v = a[i + k * n].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return None;
        }
        work.perm[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(k + j * n, p + j * n);
            }
        }
        let piv = a[k + k * n];
        logdet += piv.abs().ln();
        let inv = 1.0 / piv;
        work.col.copy_from_slice(&a[k * n..(k + 1) * n]);
        work.col[k] = 0.0;
        let col = &work.col[..];
        for j in 0..n {
            if j == k {
                continue;
            }
            let f = a[k + j * n] * inv;
            a[k + j * n] = f;
            if f != 0.0 {
                axpy_neg(&mut a[j * n..(j + 1) * n], col, f);
            }
        }
        let ck = &mut a[k * n..(k + 1) * n];
        for (x, c) in ck.iter_mut().zip(col) {
            *x = -c * inv;
        }
        ck[k] = inv;
    }
    for k in (0..n).rev() {
        let p = work.perm[k];
        if p != k {
            for i in 0..n {
                a.swap(i + k * n, i + p * n);
            }
        }
    }
    if a.iter().all(|v| v.is_finite()) {
        Some(logdet)
    } else {
        None
    }
}

#[inline]
fn axpy_neg(y: &mut [f64], x: &[f64], f: f64) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi -= xi * f;
    }
}

/// Largest singular value (0 for an empty matrix).
pub fn sigma_max(m: &DMatrix<f64>) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    SVD::new(m.clone(), false, false).singular_values.max()
}

/// Power-of-two diagonal balancing (Parlett-Reinsch with a bounded sweep count); returns
/// the balanced matrix `D^-1 A D` and `D`.
pub(crate) fn balance(a: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut m = a.clone();
    let mut d = vec![1.0; n];
    for _sweep in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for k in 0..n {
                if k != i {
                    c += m[(k, i)].abs();
                    r += m[(i, k)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            while c < r / 2.0 && f < 1e300 {
                c *= 2.0;
                r /= 2.0;
                f *= 2.0;
            }
            while c >= r * 2.0 && f > 1e-300 {
                c /= 2.0;
                r *= 2.0;
                f /= 2.0;
            }
            if c + r < 0.95 * s {
                converged = false;
                d[i] *= f;
                for k in 0..n {
                    m[(k, i)] *= f;
                    m[(i, k)] /= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    (m, d)
}

/// Diagonal power-of-two state scaling that balances `[A B; C 0]` over the state indices.
pub(crate) fn state_scaling(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut t = vec![1.0f64; n];
    let mut a = a.clone();
    let mut b = b.clone();
    let mut c = c.clone();
    for _sweep in 0..50 {
        let mut converged = true;
        for i in 0..n {
            let mut grow = c.column(i).iter().map(|v| v.abs()).sum::<f64>();
            let mut shrink = b.row(i).iter().map(|v| v.abs()).sum::<f64>();
            for k in 0..n {
                if k != i {
                    grow += a[(k, i)].abs();
                    shrink += a[(i, k)].abs();
                }
            }
            if grow == 0.0 || shrink == 0.0 {
                continue;
            }
            let s = grow + shrink;
            let mut f = 1.0f64;
            while grow < shrink / 4.0 && f < 1e100 {
                grow *= 2.0;
                shrink /= 2.0;
                f *= 2.0;
            }
            while grow >= shrink * 4.0 && f > 1e-100 {
                grow /= 2.0;
                shrink *= 2.0;
                f /= 2.0;
            }
            if f != 1.0 && grow + shrink < 0.95 * s {
                converged = false;
                t[i] *= f;
                a.column_mut(i).scale_mut(f);
                a.row_mut(i).scale_mut(1.0 / f);
                c.column_mut(i).scale_mut(f);
                b.row_mut(i).scale_mut(1.0 / f);
            }
        }
        if converged {
            break;
        }
    }
    t
}

/// Eigenvalues of a real square matrix (balanced first).
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>> {
    if a.nrows() != a.ncols() {
        return Err(SynthesisError::Dimension(
            "eigenvalues of a non-square matrix".into(),
        ));
    }
    if a.is_empty() {
        return Ok(Vec::new());
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(SynthesisError::NonFinite(
            "matrix passed to the eigenvalue solver".into(),
        ));
    }
    let (m, _) = balance(a);
    let schur = Schur::try_new(m, f64::EPSILON, 100 * a.nrows().max(10))
        .ok_or_else(|| SynthesisError::Numerical("real Schur iteration did not converge".into()))?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Stability margin rule of the design notes: `Re l + 1e-6 |l| + 10 eps ||A||_F < 0` for every
/// eigenvalue `l`; a relative 1e-10 ||A|| rule would reject loops whose slow weight poles sit
/// near -1e-5 beside controller poles near -1e9.
pub fn is_hurwitz(a: &DMatrix<f64>) -> Result<bool> {
    let norm = a.norm();
    let ev = eigenvalues(a)?;
    Ok(ev
        .iter()
        .all(|l| l.re + 1e-6 * l.norm() + 10.0 * f64::EPSILON * norm < 0.0))
}

/// Symmetric part `(m + m^T)/2`, in place.
pub(crate) fn symmetrize(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for j in 0..n {
        for i in j + 1..n {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

/// Cholesky factor of `m + shift I`, or `None` if that is not positive definite.
pub(crate) fn chol_shifted(m: &DMatrix<f64>, shift: f64) -> Option<DMatrix<f64>> {
    let mut s = m.clone();
    for i in 0..s.nrows() {
        s[(i, i)] += shift;
    }
    Cholesky::new(s).map(|c| c.unpack())
}

/// Inverse through LU, as a typed error when singular.
pub(crate) fn inverse(m: &DMatrix<f64>, what: &str) -> Result<DMatrix<f64>> {
    m.clone()
        .lu()
        .try_inverse()
        .filter(|inv| inv.iter().all(|v| v.is_finite()))
        .ok_or_else(|| SynthesisError::Numerical(format!("{what} is singular")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_jordan_matches_lu_inverse() {
        let a = DMatrix::from_fn(7, 7, |i, j| {
            ((i * 7 + j) as f64 * 0.37).sin() + if i == j { 0.1 } else { 0.0 }
        });
        let mut inv = a.clone();
        let mut w = InvWork::default();
        let logdet = invert_in_place(&mut inv, &mut w).unwrap();
        let err = (&a * &inv - DMatrix::identity(7, 7)).norm();
        assert!(err < 1e-12, "err {err}");
        let det = a.clone().lu().determinant();
        assert!((det.abs().ln() - logdet).abs() < 1e-10);
    }

    #[test]
    fn singular_matrix_is_reported() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let mut w = InvWork::default();
        assert!(invert_in_place(&mut a, &mut w).is_none());
    }
}
