//! LQR and its Kalman-filter dual, from the same Riccati solver as the H-infinity synthesis.

use super::linalg::chol_shifted;
use super::riccati::care;
use super::{Result, SynthesisError};
use nalgebra::DMatrix;

fn check_spd(r: &DMatrix<f64>, what: &str) -> Result<()> {
    let asym = (r - r.transpose()).norm();
    if asym > 1e-12 * r.norm().max(1.0) {
        return Err(SynthesisError::InvalidOption(format!(
            "{what} is not symmetric"
        )));
    }
    if chol_shifted(r, 0.0).is_none() {
        return Err(SynthesisError::InvalidOption(format!(
            "{what} is not positive definite"
        )));
    }
    Ok(())
}

/// Continuous LQR: minimizes `int x^T Q x + u^T R u + 2 x^T N u` for `x' = A x + B u`.
///
/// Returns `(K, X)` with `u = -K x`, `K = R^-1 (B^T X + N^T)` and X the stabilizing Riccati
/// solution; a non-stabilizable `(A, B)` (or a Q that hides an unstable mode on the imaginary
/// axis) is reported as [`SynthesisError::NoStabilizingSolution`].
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    n: Option<&DMatrix<f64>>,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    if r.shape() != (b.ncols(), b.ncols()) {
        return Err(SynthesisError::Dimension(format!(
            "LQR: R is {}x{}, B has {} columns",
            r.nrows(),
            r.ncols(),
            b.ncols()
        )));
    }
    check_spd(r, "LQR R")?;
    let sol = care(a, b, q, r, n)?;
    Ok((sol.k, sol.x))
}

/// Steady-state Kalman filter for `x' = A x + w`, `y = C x + v` with `E[w w^T] = Qn`,
/// `E[v v^T] = Rn`, `E[w v^T] = Nn`.
///
/// Returns `(L, P)` with the estimator `xh' = A xh + L (y - C xh)`, `L = (P C^T + Nn) Rn^-1`
/// and P the stabilizing solution of the dual Riccati equation (`A - L C` Hurwitz).
pub fn kalman(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    qn: &DMatrix<f64>,
    rn: &DMatrix<f64>,
    nn: Option<&DMatrix<f64>>,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let (k, p) = lqr(&a.transpose(), &c.transpose(), qn, rn, nn)?;
    Ok((k.transpose(), p))
}
