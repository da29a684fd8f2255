//! Small dense kernels that nalgebra lacks or that sit in the synthesis hot loop.

use super::{Result, SynthesisError};
use nalgebra::{Cholesky, Complex, DMatrix, Schur, SVD};

/// Reusable buffers for [`invert_in_place`].
#[derive(Debug, Default, Clone)]
pub(crate) struct InvWork {
    perm: Vec<usize>,
    col: Vec<f64>,
    col2: Vec<f64>,
}

/// In-place Gauss-Jordan inverse with partial pivoting of a square matrix; returns ln|det|.
///
/// The sign-function iteration needs the inverse and the determinant every step; one pass of
/// column axpys (contiguous in nalgebra's column-major storage) gives both without the extra
/// triangular solves an LU-then-inverse would cost. On x86-64 with AVX2+FMA a copy compiled
/// for those features is used (detected at run time, so the binary stays portable). Both
/// copies compute the same fused multiply-adds (`f64::mul_add` is correctly rounded with or
/// without an FMA instruction), so every machine gets the same bits; the copies differ only
/// in speed.
#[cfg(test)]
pub(crate) fn invert_in_place(m: &mut DMatrix<f64>, work: &mut InvWork) -> Option<f64> {
    let n = m.nrows();
    debug_assert_eq!(n, m.ncols());
    invert_padded(m.as_mut_slice(), n, n, work)
}

/// [`invert_in_place`] on column-major storage with leading dimension `ld >= n`; rows
/// `n..ld` must be zero and stay zero. A multiple-of-four `ld` keeps the column updates free
/// of scalar remainders, which dominate at the n = 34 of a 17-state Hamiltonian.
pub(crate) fn invert_padded(a: &mut [f64], n: usize, ld: usize, work: &mut InvWork) -> Option<f64> {
    debug_assert!(a.len() >= ld * n);
    work.perm.clear();
    work.perm.resize(n, 0);
    work.col.clear();
    work.col.resize(ld, 0.0);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { gj_avx2(a, n, ld, work) };
        }
    }
    gj_generic(a, n, ld, work)
}

/// One scaled Newton step `W <- h1 W + h2 Winv`; returns `(||dW||_F^2, ||W_new||_F^2)`.
pub(crate) fn sign_step(w: &mut [f64], winv: &[f64], h1: f64, h2: f64) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { sign_step_avx2(w, winv, h1, h2) };
        }
    }
    sign_step_generic(w, winv, h1, h2)
}

// One arithmetic on every machine: the rank-1 and rank-2 column updates are fused
// multiply-adds in both copies of the kernels (on a machine without FMA `mul_add` is computed
// in software, slower but with the same correctly rounded result), and the sign step uses no
// fused operations in either. The run-time dispatch therefore changes speed, never bits.
macro_rules! kernels {
    ($gj:ident, $step:ident) => {
        #[inline(always)]
        fn $step(w: &mut [f64], winv: &[f64], h1: f64, h2: f64) -> (f64, f64) {
            // Four independent accumulators so the reductions vectorize.
            let mut d = [0.0f64; 4];
            let mut s = [0.0f64; 4];
            let mut wc = w.chunks_exact_mut(4);
            let mut ic = winv.chunks_exact(4);
            for (x4, y4) in (&mut wc).zip(&mut ic) {
                for l in 0..4 {
                    let new = h1 * x4[l] + h2 * y4[l];
                    let dd = new - x4[l];
                    d[l] += dd * dd;
                    s[l] += new * new;
                    x4[l] = new;
                }
            }
            for (x, y) in wc.into_remainder().iter_mut().zip(ic.remainder()) {
                let new = h1 * *x + h2 * y;
                let dd = new - *x;
                d[0] += dd * dd;
                s[0] += new * new;
                *x = new;
            }
            (d[0] + d[1] + d[2] + d[3], s[0] + s[1] + s[2] + s[3])
        }

        #[inline(always)]
        fn $gj(a: &mut [f64], n: usize, ld: usize, work: &mut InvWork) -> Option<f64> {
            // Gauss-Jordan two pivots at a time: each column gets one combined rank-2 pass
            // instead of two rank-1 passes, halving the loads and stores that bound the
            // kernel at these sizes.
            #[inline(always)]
            fn pivot(a: &mut [f64], n: usize, ld: usize, k: usize) -> Option<(usize, f64)> {
                let mut p = k;
                let mut best = a[k + k * ld].abs();
                for i in k + 1..n {
                    let v = a[i + k * ld].abs();
                    if v > best {
                        best = v;
                        p = i;
                    }
                }
                if !(best > 0.0 && best.is_finite()) {
                    return None;
                }
                if p != k {
                    for j in 0..n {
                        a.swap(k + j * ld, p + j * ld);
                    }
                }
                Some((p, best))
            }
            #[inline(always)]
            fn axpy(y: &mut [f64], x: &[f64], f: f64) {
                for (yi, xi) in y.iter_mut().zip(x) {
                    *yi = (-xi).mul_add(f, *yi);
                }
            }
            let mut logdet = 0.0;
            // |det| as a product with exponent renormalization: one ln per ~1e100 of range.
            let mut prod = 1.0f64;
            let mut acc = |v: f64| {
                prod *= v;
                if !(1e-100..=1e100).contains(&prod) {
                    logdet += prod.ln();
                    prod = 1.0;
                }
            };
            work.col2.clear();
            work.col2.resize(ld, 0.0);
            let mut k = 0;
            while k < n {
                let (p0, b0) = pivot(a, n, ld, k)?;
                work.perm[k] = p0;
                acc(b0);
                let piv0 = a[k + k * ld];
                let inv0 = 1.0 / piv0;
                work.col.copy_from_slice(&a[k * ld..(k + 1) * ld]);
                work.col[k] = 0.0;
                if k + 1 == n {
                    // Last single pivot.
                    for j in 0..n {
                        if j == k {
                            continue;
                        }
                        let f = a[k + j * ld] * inv0;
                        a[k + j * ld] = f;
                        axpy(&mut a[j * ld..(j + 1) * ld], &work.col, f);
                    }
                    let ck = &mut a[k * ld..(k + 1) * ld];
                    for (x, c) in ck.iter_mut().zip(&work.col) {
                        *x = -c * inv0;
                    }
                    ck[k] = inv0;
                    break;
                }
                let k1 = k + 1;
                // Step k on column k1 only, then choose the second pivot.
                {
                    let f = a[k + k1 * ld] * inv0;
                    a[k + k1 * ld] = f;
                    axpy(&mut a[k1 * ld..(k1 + 1) * ld], &work.col, f);
                }
                let (p1, b1) = pivot(a, n, ld, k1)?;
                work.perm[k1] = p1;
                acc(b1);
                // The pending step-k multipliers follow the row swap.
                work.col.swap(k1, p1);
                let piv1 = a[k1 + k1 * ld];
                let inv1 = 1.0 / piv1;
                work.col2.copy_from_slice(&a[k1 * ld..(k1 + 1) * ld]);
                work.col2[k1] = 0.0;
                let c0k1 = work.col[k1];
                let c1k = work.col2[k];
                {
                    let (c0, c1) = (&work.col[..], &work.col2[..]);
                    for j in 0..n {
                        if j == k || j == k1 {
                            continue;
                        }
                        let f0 = a[k + j * ld] * inv0;
                        let f1 = (a[k1 + j * ld] - c0k1 * f0) * inv1;
                        let y = &mut a[j * ld..(j + 1) * ld];
                        if ld % 4 == 0 {
                            for ((y4, x4), z4) in y
                                .chunks_exact_mut(4)
                                .zip(c0.chunks_exact(4))
                                .zip(c1.chunks_exact(4))
                            {
                                for l in 0..4 {
                                    y4[l] = (-z4[l]).mul_add(f1, (-x4[l]).mul_add(f0, y4[l]));
                                }
                            }
                        } else {
                            for ((yi, xi), zi) in y.iter_mut().zip(c0).zip(c1) {
                                *yi = (-zi).mul_add(f1, (-xi).mul_add(f0, *yi));
                            }
                        }
                        y[k] = f0 - c1k * f1;
                        y[k1] = f1;
                    }
                    // Column k: result of step k, then step k1 applied to it.
                    let f1 = -c0k1 * inv0 * inv1;
                    let ck = &mut a[k * ld..(k + 1) * ld];
                    for ((x, c), z) in ck.iter_mut().zip(c0).zip(c1) {
                        *x = -c * inv0 - z * f1;
                    }
                    ck[k] = inv0 - c1k * f1;
                    ck[k1] = f1;
                    let ck1 = &mut a[k1 * ld..(k1 + 1) * ld];
                    for (x, z) in ck1.iter_mut().zip(c1) {
                        *x = -z * inv1;
                    }
                    ck1[k1] = inv1;
                }
                k += 2;
            }
            logdet += prod.ln();
            for k in (0..n).rev() {
                let p = work.perm[k];
                if p != k {
                    for i in 0..n {
                        a.swap(i + k * ld, i + p * ld);
                    }
                }
            }
            if a.iter().all(|v| v.is_finite()) {
                Some(logdet)
            } else {
                None
            }
        }
    };
}

kernels!(gj_generic_inner, sign_step_generic_inner);

fn gj_generic(a: &mut [f64], n: usize, ld: usize, work: &mut InvWork) -> Option<f64> {
    gj_generic_inner(a, n, ld, work)
}

fn sign_step_generic(w: &mut [f64], winv: &[f64], h1: f64, h2: f64) -> (f64, f64) {
    sign_step_generic_inner(w, winv, h1, h2)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::InvWork;
    kernels!(gj_inner, step_inner);

    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn gj(a: &mut [f64], n: usize, ld: usize, work: &mut InvWork) -> Option<f64> {
        gj_inner(a, n, ld, work)
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn step(w: &mut [f64], winv: &[f64], h1: f64, h2: f64) -> (f64, f64) {
        step_inner(w, winv, h1, h2)
    }
}

#[cfg(target_arch = "x86_64")]
unsafe fn gj_avx2(a: &mut [f64], n: usize, ld: usize, work: &mut InvWork) -> Option<f64> {
    avx2::gj(a, n, ld, work)
}

#[cfg(target_arch = "x86_64")]
unsafe fn sign_step_avx2(w: &mut [f64], winv: &[f64], h1: f64, h2: f64) -> (f64, f64) {
    avx2::step(w, winv, h1, h2)
}

/// Largest singular value (0 for an empty matrix).
pub fn sigma_max(m: &DMatrix<f64>) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    SVD::new(m.clone(), false, false).singular_values.max()
}

/// Power-of-two factor `f` that brings `grow * f` and `shrink / f` within `ratio` of each
/// other (`f` bounded by `limit` either way); `None` unless it cuts their sum by 5 %.
/// The one step shared by every diagonal balancing in this module and the Riccati solver.
pub(crate) fn pow2_balance_factor(
    mut grow: f64,
    mut shrink: f64,
    ratio: f64,
    limit: f64,
) -> Option<f64> {
    let s = grow + shrink;
    let mut f = 1.0f64;
    while grow < shrink / ratio && f < limit {
        grow *= 2.0;
        shrink /= 2.0;
        f *= 2.0;
    }
    while grow >= shrink * ratio && f > 1.0 / limit {
        grow /= 2.0;
        shrink *= 2.0;
        f /= 2.0;
    }
    (f != 1.0 && grow + shrink < 0.95 * s).then_some(f)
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
            if let Some(f) = pow2_balance_factor(c, r, 2.0, 1e300) {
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
            if let Some(f) = pow2_balance_factor(grow, shrink, 4.0, 1e100) {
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

/// Eigenvalues of a real square matrix (balanced first); see [`eigenvalues_of`].
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>> {
    eigenvalues_of(a, "a matrix")
}

/// Eigenvalues of a real square matrix; `what` names it in the error.
///
/// The matrix is balanced (power-of-two diagonal similarity), then reduced to Hessenberg form
/// and real Schur form by faer's LAPACK-style QR: multishift sweeps with aggressive early
/// deflation above 75 rows, `dlahqr`-style double-shift QR with exceptional shifts below,
/// and LAPACK's `30 max(10, n)` iteration limit (that is `dhseqr`'s algorithm; nalgebra's
/// real Schur, used before, has neither the exceptional shifts nor the early deflation and
/// did not converge on issue 18's plant). Should that fail, the same QR on the unbalanced
/// matrix, nalgebra's Schur on the balanced one and a QR of the shifted matrix
/// `A + s I` (`s = ||A||_F / (8 sqrt n)`, which changes the deflation decisions) are tried in
/// turn; only when all fail is [`SynthesisError::Numerical`] returned, naming the matrix, its
/// size and its norms.
pub fn eigenvalues_of(a: &DMatrix<f64>, what: &str) -> Result<Vec<Complex<f64>>> {
    eigenvalues_balanced(a, what).map(|(ev, _)| ev)
}

/// The attempts of [`eigenvalues_of`], in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum EigAttempt {
    /// faer's QR on the balanced matrix.
    Balanced,
    /// faer's QR on the matrix as given.
    Unbalanced,
    /// nalgebra's real Schur on the balanced matrix (the path before issue 18).
    Nalgebra,
    /// faer's QR on the balanced matrix shifted by `s I`, eigenvalues shifted back.
    Shifted,
}

impl EigAttempt {
    pub(crate) const ALL: [EigAttempt; 4] = [
        EigAttempt::Balanced,
        EigAttempt::Unbalanced,
        EigAttempt::Nalgebra,
        EigAttempt::Shifted,
    ];

    /// Runs this attempt; `None` if it did not converge or gave non-finite values.
    pub(crate) fn run(
        self,
        a: &DMatrix<f64>,
        balanced: &DMatrix<f64>,
    ) -> Option<Vec<Complex<f64>>> {
        match self {
            EigAttempt::Balanced => faer_eigenvalues(balanced),
            EigAttempt::Unbalanced => faer_eigenvalues(a),
            EigAttempt::Nalgebra => nalgebra_eigenvalues(balanced),
            EigAttempt::Shifted => {
                let n = balanced.nrows();
                let s = balanced.norm() / (8.0 * (n as f64).sqrt());
                let mut m = balanced.clone();
                for i in 0..n {
                    m[(i, i)] += s;
                }
                let ev = faer_eigenvalues(&m)?;
                Some(
                    ev.into_iter()
                        .map(|l| Complex::new(l.re - s, l.im))
                        .collect(),
                )
            }
        }
    }
}

/// Eigenvalues by faer's real Schur QR (sequential: the callers already run in parallel).
fn faer_eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::{evd_real, evd_scratch, ComputeEigenvectors, EvdParams};
    let n = m.nrows();
    let a = faer::MatRef::from_column_major_slice(m.as_slice(), n, n);
    let mut re = faer::diag::Diag::<f64>::zeros(n);
    let mut im = faer::diag::Diag::<f64>::zeros(n);
    let par = faer::Par::Seq;
    let params: faer::Spec<EvdParams, f64> = Default::default();
    let mut mem = MemBuffer::new(evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::No,
        par,
        params,
    ));
    evd_real(
        a,
        re.as_mut(),
        im.as_mut(),
        None,
        None,
        par,
        MemStack::new(&mut mem),
        params,
    )
    .ok()?;
    let (re, im) = (re.column_vector(), im.column_vector());
    let ev: Vec<Complex<f64>> = (0..n).map(|i| Complex::new(re[i], im[i])).collect();
    ev.iter()
        .all(|l| l.re.is_finite() && l.im.is_finite())
        .then_some(ev)
}

/// nalgebra's real Schur (the eigenvalue path before issue 18), on the matrix as given.
fn nalgebra_eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let schur = Schur::try_new(m.clone(), f64::EPSILON, 100 * m.nrows().max(10))?;
    let ev: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    ev.iter()
        .all(|l| l.re.is_finite() && l.im.is_finite())
        .then_some(ev)
}

/// Today's comparison point for the benchmarks: balancing, then nalgebra's real Schur
/// (`None` where it does not converge). Not used by the synthesis except as a fallback.
pub fn eigenvalues_nalgebra(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if a.nrows() != a.ncols() || a.iter().any(|v| !v.is_finite()) {
        return None;
    }
    nalgebra_eigenvalues(&balance(a).0)
}

fn eig_failure(what: &str, a: &DMatrix<f64>, balanced: &DMatrix<f64>) -> SynthesisError {
    let n = a.nrows();
    SynthesisError::Numerical(format!(
        "eigenvalues of {what} ({n}x{n}, ||A||_F = {:.3e}, balanced {:.3e}) did not converge: \
         the QR iteration failed on the balanced and the unbalanced matrix, nalgebra's real \
         Schur and a shifted retry failed too",
        a.norm(),
        balanced.norm()
    ))
}

/// Eigenvalues and the Frobenius norm of the balanced matrix they were computed from.
fn eigenvalues_balanced(a: &DMatrix<f64>, what: &str) -> Result<(Vec<Complex<f64>>, f64)> {
    if a.nrows() != a.ncols() {
        return Err(SynthesisError::Dimension(format!(
            "eigenvalues of {what}: not square ({}x{})",
            a.nrows(),
            a.ncols()
        )));
    }
    if a.is_empty() {
        return Ok((Vec::new(), 0.0));
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(SynthesisError::NonFinite(format!(
            "{what} ({}x{}) passed to the eigenvalue solver",
            a.nrows(),
            a.ncols()
        )));
    }
    let (m, _) = balance(a);
    let norm = m.norm();
    EigAttempt::ALL
        .iter()
        .find_map(|t| t.run(a, &m))
        .map(|ev| (ev, norm))
        .ok_or_else(|| eig_failure(what, a, &m))
}

/// Stability margin rule of the design notes: `Re l + 1e-6 |l| + 10 eps ||A||_F < 0` for every
/// eigenvalue `l`, with the norm of the balanced A (the one the eigenvalues' rounding scales
/// with); a relative 1e-10 ||A|| rule would reject loops whose slow weight poles sit near
/// -1e-5 beside controller poles near -1e9.
pub fn is_hurwitz(a: &DMatrix<f64>) -> Result<bool> {
    is_hurwitz_of(a, "a matrix")
}

/// [`is_hurwitz`] naming the matrix in errors.
pub fn is_hurwitz_of(a: &DMatrix<f64>, what: &str) -> Result<bool> {
    let (ev, norm) = eigenvalues_balanced(a, what)?;
    Ok(ev
        .iter()
        .all(|l| l.re + 1e-6 * l.norm() + 10.0 * f64::EPSILON * norm < 0.0))
}

/// Eigenvalues and the stability verdict of [`is_hurwitz`] from one decomposition.
pub(crate) fn poles_and_stability(
    a: &DMatrix<f64>,
    what: &str,
) -> Result<(Vec<Complex<f64>>, bool)> {
    let (ev, norm) = eigenvalues_balanced(a, what)?;
    let stable = ev
        .iter()
        .all(|l| l.re + 1e-6 * l.norm() + 10.0 * f64::EPSILON * norm < 0.0);
    Ok((ev, stable))
}

/// Largest real part of the eigenvalues (`-inf` for an empty matrix).
pub(crate) fn spectral_abscissa(a: &DMatrix<f64>, what: &str) -> Result<f64> {
    Ok(eigenvalues_of(a, what)?
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max))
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
    fn padded_inverse_of_odd_and_even_sizes() {
        for n in [1usize, 2, 3, 5, 8, 17, 34] {
            let a = DMatrix::from_fn(n, n, |i, j| {
                ((i * 13 + j * 7) as f64 * 0.61).cos() + if i == j { 0.5 } else { 0.0 }
            });
            let ld = n.div_ceil(4) * 4;
            let mut buf = vec![0.0; ld * n];
            for j in 0..n {
                buf[j * ld..j * ld + n].copy_from_slice(a.column(j).as_slice());
            }
            let mut w = InvWork::default();
            let logdet = invert_padded(&mut buf, n, ld, &mut w).unwrap();
            let inv = DMatrix::from_fn(n, n, |i, j| buf[i + j * ld]);
            let err = (&a * &inv - DMatrix::identity(n, n)).norm();
            assert!(err < 1e-10, "n = {n}: err {err}");
            assert!(
                buf.chunks(ld).all(|c| c[n..].iter().all(|&v| v == 0.0)),
                "padding touched"
            );
            let det = a.clone().lu().determinant();
            assert!((det.abs().ln() - logdet).abs() < 1e-9, "n = {n}");
        }
    }

    #[test]
    fn portable_kernels_match_dispatched_ones_bit_for_bit() {
        // The machine running the tests may take the AVX2+FMA path; the portable copy must give
        // the same bits (one arithmetic everywhere), on odd and padded sizes alike.
        for (n, ld, seed) in [
            (1usize, 1usize, 0.1f64),
            (5, 8, 0.3),
            (17, 17, 0.7),
            (34, 36, 0.29),
            (34, 34, 1.3),
            (67, 68, 0.05),
        ] {
            let a = DMatrix::from_fn(n, n, |i, j| {
                ((i * 5 + j * 11) as f64 * seed).sin() + if i == j { 2.0 } else { 0.0 }
            });
            let mut b1 = vec![0.0; ld * n];
            for j in 0..n {
                b1[j * ld..j * ld + n].copy_from_slice(a.column(j).as_slice());
            }
            let mut b2 = b1.clone();
            let mut w = InvWork::default();
            let l1 = invert_padded(&mut b1, n, ld, &mut w).unwrap();
            w.col2.resize(ld, 0.0);
            let l2 = gj_generic(&mut b2, n, ld, &mut w).unwrap();
            assert_eq!(l1.to_bits(), l2.to_bits(), "n = {n}: log|det|");
            assert!(
                b1.iter().zip(&b2).all(|(x, y)| x.to_bits() == y.to_bits()),
                "n = {n}: inverses differ"
            );
            let mut w1 = b1.clone();
            let mut w2 = b1.clone();
            let r1 = sign_step(&mut w1, &b2, 0.3, 0.7);
            let r2 = sign_step_generic(&mut w2, &b2, 0.3, 0.7);
            assert_eq!(
                (r1.0.to_bits(), r1.1.to_bits()),
                (r2.0.to_bits(), r2.1.to_bits())
            );
            assert!(w1.iter().zip(&w2).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }

    /// Sorted by angle: the spectra compared below lie on circles.
    fn sorted(mut ev: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
        ev.sort_by(|a, b| {
            a.arg()
                .total_cmp(&b.arg())
                .then(a.norm().total_cmp(&b.norm()))
        });
        ev
    }

    #[test]
    fn cyclic_permutations_converge_where_nalgebra_does_not() {
        // The cyclic shift is the textbook matrix on which double-shift QR without exceptional
        // shifts makes no progress (every Francis step maps it to itself); balancing leaves it
        // alone. Its eigenvalues are the n-th roots of unity.
        let mut nalgebra_failed = Vec::new();
        for n in [3usize, 4, 5, 8, 9, 17, 34, 68] {
            let p = DMatrix::from_fn(n, n, |i, j| if i == (j + 1) % n { 1.0 } else { 0.0 });
            let ev = sorted(eigenvalues_of(&p, "the cyclic shift").unwrap());
            let want = sorted(
                (0..n)
                    .map(|k| {
                        Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * k as f64 / n as f64)
                    })
                    .collect(),
            );
            for (a, b) in ev.iter().zip(&want) {
                assert!((a - b).norm() < 1e-12, "n = {n}: {a} vs {b}");
            }
            if eigenvalues_nalgebra(&p).is_none() {
                nalgebra_failed.push(n);
            }
        }
        assert!(
            !nalgebra_failed.is_empty(),
            "nalgebra's Schur now converges on every size"
        );
        eprintln!("nalgebra's Schur fails on the cyclic shift of sizes {nalgebra_failed:?}");
    }

    #[test]
    fn every_attempt_gives_the_same_spectrum() {
        // Stiff and non-normal: poles from -1e-5 to -1e4 and a lightly damped pair, mixed.
        let n = 9;
        let mut d = DMatrix::zeros(n, n);
        for (i, v) in [-1e-5, -1e-3, -0.5, -3.0, -40.0, -1e4, 1.2]
            .iter()
            .enumerate()
        {
            d[(i, i)] = *v;
        }
        d[(7, 7)] = -0.075;
        d[(8, 8)] = -0.075;
        d[(7, 8)] = 1.5;
        d[(8, 7)] = -1.5;
        let t = DMatrix::from_fn(n, n, |i, j| {
            (if i == j { 1.0 } else { 0.0 }) + 0.3 * ((i * 7 + j * 3) as f64).sin()
        });
        let a = &t * d * t.clone().try_inverse().unwrap();
        let (bal, _) = balance(&a);
        let reference = sorted(EigAttempt::Balanced.run(&a, &bal).unwrap());
        for attempt in EigAttempt::ALL {
            let ev = sorted(attempt.run(&a, &bal).unwrap());
            for (x, y) in ev.iter().zip(&reference) {
                assert!(
                    (x - y).norm() <= 1e-9 * (1.0 + y.norm()),
                    "{attempt:?}: {x} vs {y}"
                );
            }
        }
    }

    #[test]
    fn eigenvalue_errors_name_the_matrix_size_and_norm() {
        let a = DMatrix::from_element(3, 3, 2.0);
        let msg = eig_failure("the closed-loop A", &a, &a).to_string();
        assert!(
            msg.contains("the closed-loop A (3x3, ||A||_F = 6.000e0"),
            "{msg}"
        );
        let mut b = a.clone();
        b[(1, 2)] = f64::NAN;
        let msg = eigenvalues_of(&b, "the norm Hamiltonian")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("the norm Hamiltonian (3x3)"), "{msg}");
        let c = DMatrix::zeros(2, 3);
        let msg = eigenvalues_of(&c, "M").unwrap_err().to_string();
        assert!(msg.contains("M: not square (2x3)"), "{msg}");
    }

    #[test]
    fn singular_matrix_is_reported() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let mut w = InvWork::default();
        assert!(invert_in_place(&mut a, &mut w).is_none());
    }
}
