//! Continuous algebraic Riccati equations through the scaled matrix sign function.
//!
//! nalgebra has no ordered real Schur form, so the stable invariant subspace of the
//! Hamiltonian is taken from `sign(H)`: Newton's iteration `W <- (cW + W^-1/c)/2` with
//! determinant scaling, after a symplectic power-of-two balancing `diag(D, D^-1)`.

use super::linalg::{
    invert_padded, pow2_balance_factor, sign_step, spectral_abscissa, symmetrize, InvWork,
};
use super::{Result, SynthesisError};
use nalgebra::DMatrix;

/// Largest number of sign-function steps before the Hamiltonian is declared to have
/// eigenvalues on (or numerically at) the imaginary axis.
const MAX_SIGN_ITERS: usize = 60;

/// Relative residual above which a computed solution is rejected rather than returned.
const RESIDUAL_TOL: f64 = 1e-8;

/// Solution of a Riccati equation with the diagnostics the caller may want.
#[derive(Debug, Clone)]
pub struct CareSolution {
    /// The stabilizing solution (symmetric).
    pub x: DMatrix<f64>,
    /// Gain `R^-1 (B^T X + S^T)` for the `(A, B, Q, R, S)` form; empty for the `(A, G, Q)` form.
    pub k: DMatrix<f64>,
    /// Relative residual `||res||_F / (||Q|| + 2||A|| ||X|| + ||G|| ||X||^2)`.
    pub residual: f64,
    /// Sign-function iterations used (0 when the exact zero solution was recognized).
    pub iterations: usize,
}

/// Solves `A^T X + X A - X G X + Q = 0` (G and Q symmetric, of any inertia) for the
/// stabilizing solution, i.e. the one with `A - G X` Hurwitz.
///
/// Returns [`SynthesisError::NoStabilizingSolution`] when the Hamiltonian has eigenvalues on
/// the imaginary axis, the stable subspace is not a graph (`U1` singular), or the computed
/// matrix fails the residual or closed-loop stability check.
pub fn care_hamiltonian(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<CareSolution> {
    let n = a.nrows();
    for (name, m) in [("A", a), ("G", g), ("Q", q)] {
        if m.nrows() != n || m.ncols() != n {
            return Err(SynthesisError::Dimension(format!(
                "Riccati {name} is {}x{}, expected {n}x{n}",
                m.nrows(),
                m.ncols()
            )));
        }
        if m.iter().any(|v| !v.is_finite()) {
            return Err(SynthesisError::NonFinite(format!("Riccati {name}")));
        }
    }
    let mut g = g.clone();
    let mut q = q.clone();
    symmetrize(&mut g);
    symmetrize(&mut q);
    solve_hamiltonian(a, &g, &q, &mut InvWork::default())
}

/// Solves `A^T X + X A - (X B + S) R^-1 (B^T X + S^T) + Q = 0` for the stabilizing X and
/// returns it with the gain `K = R^-1 (B^T X + S^T)` (so `A - B K` is Hurwitz).
///
/// R only needs to be invertible (the H-infinity equations have an indefinite R).
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: Option<&DMatrix<f64>>,
) -> Result<CareSolution> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n {
        return Err(SynthesisError::Dimension(format!(
            "CARE: A is {}x{}, B is {}x{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    if q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(SynthesisError::Dimension(format!(
            "CARE: Q is {}x{} (want {n}x{n}), R is {}x{} (want {m}x{m})",
            q.nrows(),
            q.ncols(),
            r.nrows(),
            r.ncols()
        )));
    }
    let s = match s {
        Some(s) if s.shape() != (n, m) => {
            return Err(SynthesisError::Dimension(format!(
                "CARE: S is {}x{}, expected {n}x{m}",
                s.nrows(),
                s.ncols()
            )))
        }
        Some(s) => s.clone(),
        None => DMatrix::zeros(n, m),
    };
    for (name, mm) in [("A", a), ("B", b), ("Q", q), ("R", r), ("S", &s)] {
        if mm.iter().any(|v| !v.is_finite()) {
            return Err(SynthesisError::NonFinite(format!("CARE {name}")));
        }
    }
    let rinv = super::linalg::inverse(r, "CARE R")?;
    // Eliminate the cross term: A~ = A - B R^-1 S^T, G = B R^-1 B^T, Q~ = Q - S R^-1 S^T.
    let rinv_bt = &rinv * b.transpose();
    let rinv_st = &rinv * s.transpose();
    let at = a - b * &rinv_st;
    let mut g = b * &rinv_bt;
    let mut qt = q - &s * &rinv_st;
    symmetrize(&mut g);
    symmetrize(&mut qt);
    let mut sol = solve_hamiltonian(&at, &g, &qt, &mut InvWork::default())?;
    sol.k = &rinv_bt * &sol.x + rinv_st;
    Ok(sol)
}

/// Symplectic balancing: power-of-two `d` so that `diag(D^-1, D) H diag(D, D^-1)` has rows
/// and columns of comparable size; returns `(D^-1 A D, D^-1 G D^-1, D Q D, d)`.
fn symplectic_balance(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut a = a.clone();
    let mut g = g.clone();
    let mut q = q.clone();
    let mut d = vec![1.0f64; n];
    for _sweep in 0..50 {
        let mut converged = true;
        for i in 0..n {
            // Entries that grow with d_i (column i of H) and that shrink (row i of H).
            let mut c = 0.0;
            let mut r = 0.0;
            for k in 0..n {
                if k != i {
                    c += a[(k, i)].abs();
                    r += a[(i, k)].abs();
                }
                c += q[(k, i)].abs();
                r += g[(i, k)].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            if let Some(f) = pow2_balance_factor(c, r, 4.0, 1e150) {
                converged = false;
                d[i] *= f;
                let finv = 1.0 / f;
                for k in 0..n {
                    a[(k, i)] *= f;
                    a[(i, k)] *= finv;
                    g[(k, i)] *= finv;
                    g[(i, k)] *= finv;
                    q[(k, i)] *= f;
                    q[(i, k)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    (a, g, q, d)
}

/// Scaled Newton iteration for `sign(w)`, in place; returns the step count.
pub(crate) fn sign_in_place(w: &mut DMatrix<f64>, work: &mut InvWork) -> Result<usize> {
    let nn = w.nrows();
    let ld = nn.div_ceil(4) * 4;
    let mut buf = vec![0.0; ld * nn];
    for j in 0..nn {
        buf[j * ld..j * ld + nn].copy_from_slice(w.column(j).as_slice());
    }
    let mut inv = buf.clone();
    let copy_out = |buf: &[f64], w: &mut DMatrix<f64>| {
        for j in 0..nn {
            w.column_mut(j).copy_from_slice(&buf[j * ld..j * ld + nn]);
        }
    };
    let mut scaling = true;
    let mut prev_diff = f64::INFINITY;
    for it in 1..=MAX_SIGN_ITERS {
        inv.copy_from_slice(&buf);
        let logdet = invert_padded(&mut inv, nn, ld, work).ok_or_else(|| {
            SynthesisError::NoStabilizingSolution(
                "Hamiltonian is singular (eigenvalue at the origin)".into(),
            )
        })?;
        // Determinant scaling; Frobenius-norm scaling took 13 steps instead of 8 on the
        // 17-state benchmark plant.
        let c = if scaling {
            (-logdet / nn as f64).exp()
        } else {
            1.0
        };
        let (d2, s2) = sign_step(&mut buf, &inv, 0.5 * c, 0.5 / c);
        let (diff, wnorm) = (d2.sqrt(), s2.sqrt());
        if !wnorm.is_finite() {
            break;
        }
        // Newton converges quadratically: a step of relative size d leaves an error ~ d^2,
        // so d <= 1e-7 already means the rounding level; the residual check follows anyway.
        if (diff <= 1e-7 * wnorm && !scaling) || diff <= 1e-13 * wnorm {
            copy_out(&buf, w);
            return Ok(it);
        }
        if scaling && diff <= 1e-2 * wnorm {
            scaling = false;
        } else if !scaling && diff <= 1e-5 * wnorm && diff >= 0.5 * prev_diff {
            // Quadratic convergence has stalled at the rounding level of an ill-conditioned H.
            copy_out(&buf, w);
            return Ok(it);
        }
        prev_diff = diff;
    }
    Err(SynthesisError::NoStabilizingSolution(
        "matrix sign iteration did not converge: Hamiltonian eigenvalues on the imaginary axis"
            .into(),
    ))
}

/// The eigenvalue test of `A - G X` that [`solve_hamiltonian_deferred`] leaves to its caller.
#[derive(Debug, Clone)]
pub(crate) struct PendingSpectrum {
    acl: DMatrix<f64>,
    hnorm: f64,
}

impl PendingSpectrum {
    /// The sign function only *chooses* the stable subspace when no eigenvalue sits on the
    /// imaginary axis; with an imaginary pair its iteration can still stall at a small step
    /// and return an X with a small residual. The eigenvalues of A - G X (the stable half of
    /// H's) must keep the design notes' margin |Re l| > 1e-10 ||H||.
    pub(crate) fn check(&self) -> Result<()> {
        let abscissa = spectral_abscissa(&self.acl, "the Riccati closed-loop matrix A - G X")?;
        if !(abscissa < -1e-10 * self.hnorm) {
            return Err(SynthesisError::NoStabilizingSolution(format!(
                "closed-loop matrix A - G X has an eigenvalue with real part {abscissa:.3e} \
                 (Hamiltonian eigenvalues on or at the imaginary axis)"
            )));
        }
        Ok(())
    }
}

/// Core solver for `A^T X + X A - X G X + Q = 0` with symmetric G, Q, fully checked.
pub(crate) fn solve_hamiltonian(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    work: &mut InvWork,
) -> Result<CareSolution> {
    let (sol, pending) = solve_hamiltonian_deferred(a, g, q, work)?;
    pending.check()?;
    Ok(sol)
}

/// [`solve_hamiltonian`] without the eigenvalue test, which the gamma iteration runs only
/// for gammas that pass the cheaper conditions first.
pub(crate) fn solve_hamiltonian_deferred(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    work: &mut InvWork,
) -> Result<(CareSolution, PendingSpectrum)> {
    let n = a.nrows();
    if n == 0 {
        return Ok((
            CareSolution {
                x: DMatrix::zeros(0, 0),
                k: DMatrix::zeros(0, 0),
                residual: 0.0,
                iterations: 0,
            },
            PendingSpectrum {
                acl: DMatrix::zeros(0, 0),
                hnorm: 0.0,
            },
        ));
    }
    // With Q = 0 and A stable the stabilizing solution is exactly 0 (a stable plant's Y);
    // recognizing it avoids returning rounding noise that a semidefiniteness test would trip on.
    if q.iter().all(|&v| v == 0.0) {
        let mut s = a.clone();
        if let Ok(it) = sign_in_place(&mut s, work) {
            let mut dev = 0.0f64;
            for j in 0..n {
                for i in 0..n {
                    let target = if i == j { -1.0 } else { 0.0 };
                    dev = dev.max((s[(i, j)] - target).abs());
                }
            }
            if dev <= 1e-8 {
                let hnorm = (2.0 * a.norm_squared() + g.norm_squared()).sqrt();
                return Ok((
                    CareSolution {
                        x: DMatrix::zeros(n, n),
                        k: DMatrix::zeros(0, 0),
                        residual: 0.0,
                        iterations: it,
                    },
                    PendingSpectrum {
                        acl: a.clone(),
                        hnorm,
                    },
                ));
            }
        }
    }
    let (ab, gb, qb, d) = symplectic_balance(a, g, q);
    let nn = 2 * n;
    let mut w = DMatrix::zeros(nn, nn);
    w.view_mut((0, 0), (n, n)).copy_from(&ab);
    w.view_mut((0, n), (n, n)).copy_from(&(-&gb));
    w.view_mut((n, 0), (n, n)).copy_from(&(-&qb));
    w.view_mut((n, n), (n, n)).copy_from(&(-ab.transpose()));
    let iterations = sign_in_place(&mut w, work)?;

    // Stable subspace = null(W + I): [W12; W22 + I] X = -[W11 + I; W21].
    let mut lhs = w.columns(n, n).into_owned();
    let mut rhs = -w.columns(0, n).into_owned();
    for i in 0..n {
        lhs[(n + i, i)] += 1.0;
        rhs[(i, i)] -= 1.0;
    }
    let qr = lhs.qr();
    qr.q_tr_mul(&mut rhs);
    let r = qr.r();
    let (mut dmin, mut dmax) = (f64::INFINITY, 0.0f64);
    for i in 0..n {
        let v = r[(i, i)].abs();
        dmin = dmin.min(v);
        dmax = dmax.max(v);
    }
    if !(dmin > 1e3 * f64::EPSILON * dmax) {
        return Err(SynthesisError::NoStabilizingSolution(
            "stable invariant subspace is not a graph (U1 singular)".into(),
        ));
    }
    let top = rhs.rows(0, n).into_owned();
    let mut xb = r.solve_upper_triangular(&top).ok_or_else(|| {
        SynthesisError::NoStabilizingSolution("stable subspace basis is singular".into())
    })?;
    symmetrize(&mut xb);

    // Residual on the balanced data: its scale is the well-conditioned one.
    let gx = &gb * &xb;
    let atx = ab.transpose() * &xb;
    let res = &atx + atx.transpose() - &xb * &gx + &qb;
    let xn = xb.norm();
    let denom = qb.norm() + 2.0 * ab.norm() * xn + gb.norm() * xn * xn;
    let residual = if denom > 0.0 { res.norm() / denom } else { 0.0 };
    if !(residual <= RESIDUAL_TOL) {
        return Err(SynthesisError::NoStabilizingSolution(format!(
            "Riccati residual {residual:.2e} too large (no stabilizing solution)"
        )));
    }
    let pending = PendingSpectrum {
        hnorm: (2.0 * ab.norm_squared() + gb.norm_squared() + qb.norm_squared()).sqrt(),
        acl: &ab - &gx,
    };
    // Undo the balancing: X = D^-1 X~ D^-1.
    let mut x = xb;
    for j in 0..n {
        for i in 0..n {
            x[(i, j)] /= d[i] * d[j];
        }
    }
    Ok((
        CareSolution {
            x,
            k: DMatrix::zeros(0, 0),
            residual,
            iterations,
        },
        pending,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_lqr_riccati() {
        // a = 1, g = 1, q = 1: -x^2 + 2x + 1 = 0, stabilizing x = 1 + sqrt(2).
        let a = DMatrix::from_element(1, 1, 1.0);
        let one = DMatrix::from_element(1, 1, 1.0);
        let sol = care_hamiltonian(&a, &one, &one).unwrap();
        assert!((sol.x[(0, 0)] - (1.0 + 2f64.sqrt())).abs() < 1e-12);
    }

    #[test]
    fn exact_zero_solution_accepted() {
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 3.0, 0.0, -2.0]);
        let g = DMatrix::identity(2, 2);
        let q = DMatrix::zeros(2, 2);
        let sol = care_hamiltonian(&a, &g, &q).unwrap();
        assert_eq!(sol.x, DMatrix::zeros(2, 2));
    }

    #[test]
    fn imaginary_axis_is_an_error() {
        // Undamped oscillator, no control authority and no state weight.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        let g = DMatrix::zeros(2, 2);
        let q = DMatrix::identity(2, 2);
        assert!(matches!(
            care_hamiltonian(&a, &g, &q),
            Err(SynthesisError::NoStabilizingSolution(_))
        ));
    }
}

/// Fast path for the homogeneous equation `M^T Y + Y M - Y G Y = 0` with a fixed M and a
/// G that changes (the H-infinity Y equation when D21 is square: then `Q = 0` and
/// `M = (A - B1 D21^-1 C2)^T` does not depend on gamma).
///
/// The stabilizing solution vanishes on the stable invariant subspace `Vs` of M, so
/// `Y = Qu K Qu^T` with `Qu` an orthonormal basis of `Vs^perp`, and `Z = K^-1` solves the
/// small Lyapunov equation `Tu^T Z + Z Tu = Qu^T G Qu` with `Tu = Qu^T M^T Qu` anti-stable.
/// The subspace is computed once; each gamma then costs a few small products.
#[derive(Debug, Clone)]
pub(crate) struct HomogeneousRiccati {
    m: DMatrix<f64>,
    qu: DMatrix<f64>,
    /// Kronecker form `I (x) Tu^T + Tu^T (x) I`, LU-factorized.
    kron: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
}

/// Largest unstable dimension handled by the Kronecker solve of [`HomogeneousRiccati`].
const MAX_HOMOGENEOUS_UNSTABLE: usize = 12;

impl HomogeneousRiccati {
    /// Splits M; `None` if M has eigenvalues on the imaginary axis or too many unstable ones
    /// (the caller then uses the general solver, which reports the problem properly).
    pub(crate) fn new(m: &DMatrix<f64>, work: &mut InvWork) -> Option<Self> {
        let n = m.nrows();
        // Same imaginary-axis margin as the Hamiltonian path: M's eigenvalues are half of H's.
        let (mb, _) = super::linalg::balance(m);
        let margin = 1e-10 * mb.norm();
        if super::linalg::eigenvalues_of(m, "the Y equation's M = (A - B1 D21^-1 C2)^T")
            .ok()?
            .iter()
            .any(|l| !(l.re.abs() > margin))
        {
            return None;
        }
        let mut s = m.clone();
        sign_in_place(&mut s, work).ok()?;
        // (I + S^T)/2 projects onto the unstable invariant subspace of M^T, i.e. Vs^perp.
        let mut p = s.transpose();
        for i in 0..n {
            p[(i, i)] += 1.0;
        }
        p *= 0.5;
        let trace: f64 = (0..n).map(|i| p[(i, i)]).sum();
        let nu_trace = trace.round();
        if (trace - nu_trace).abs() > 1e-6 || nu_trace < 0.0 {
            return None;
        }
        let nu = nu_trace as usize;
        if nu > MAX_HOMOGENEOUS_UNSTABLE {
            return None;
        }
        if nu == 0 {
            return Some(Self {
                m: m.clone(),
                qu: DMatrix::zeros(n, 0),
                kron: None,
            });
        }
        let svd = nalgebra::SVD::new(p, true, false);
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        // Projector singular values are 0 or >= 1.
        if svd.singular_values[idx[nu - 1]] < 0.5 || (nu < n && svd.singular_values[idx[nu]] > 1e-6)
        {
            return None;
        }
        let u = svd.u.as_ref()?;
        let mut basis = DMatrix::zeros(n, n);
        for (k, &i) in idx.iter().enumerate() {
            basis.set_column(k, &u.column(i));
        }
        // The projector's range is only as accurate as sign(M) is conditioned (its norm grows
        // as stable and unstable eigenvalues approach each other); Newton steps on the
        // invariant-subspace equation (Stewart) bring it to the eigenvalue conditioning.
        let mt = m.transpose();
        for _ in 0..3 {
            let (qu, qc) = (basis.columns(0, nu), basis.columns(nu, n - nu));
            let e21 = qc.transpose() * &mt * qu;
            if e21.norm() <= 1e-15 * mt.norm() {
                break;
            }
            let t11 = qu.transpose() * &mt * qu;
            let t22 = qc.transpose() * &mt * qc;
            let nc = n - nu;
            // (I_k (x) T22 - T11^T (x) I) vec P = -vec E21
            let mut sys = DMatrix::zeros(nc * nu, nc * nu);
            for j in 0..nu {
                for i in 0..nc {
                    for l in 0..nc {
                        sys[(j * nc + i, j * nc + l)] += t22[(i, l)];
                    }
                    for l in 0..nu {
                        sys[(j * nc + i, l * nc + i)] -= t11[(l, j)];
                    }
                }
            }
            let rhs = DMatrix::from_column_slice(nc * nu, 1, (-e21).as_slice());
            let pvec = sys.lu().solve(&rhs)?;
            let pm = DMatrix::from_column_slice(nc, nu, pvec.as_slice());
            let mut cand = basis.clone();
            cand.columns_mut(0, nu).copy_from(&(qu + qc * pm));
            basis = cand.qr().q();
        }
        let qu = basis.columns(0, nu).into_owned();
        let tut = qu.transpose() * m * &qu; // = Tu^T
        let nn = nu * nu;
        let mut kron = DMatrix::zeros(nn, nn);
        for j in 0..nu {
            for i in 0..nu {
                for l in 0..nu {
                    // (I (x) Tu^T): block (j, j) is Tu^T.
                    kron[(j * nu + i, j * nu + l)] += tut[(i, l)];
                    // (Tu^T (x) I): block (j, l) is Tu^T[j, l] I.
                    kron[(j * nu + i, l * nu + i)] += tut[(j, l)];
                }
            }
        }
        Some(Self {
            m: m.clone(),
            qu,
            kron: Some(kron.lu()),
        })
    }

    /// Whether `m` is (to rounding) the matrix this split was computed for.
    pub(crate) fn matches(&self, m: &DMatrix<f64>) -> bool {
        (m - &self.m).norm() <= 1e-12 * self.m.norm().max(f64::MIN_POSITIVE)
    }

    /// Stabilizing solution for this G, residual-checked.
    pub(crate) fn solve(&self, g: &DMatrix<f64>) -> Result<DMatrix<f64>> {
        let n = self.m.nrows();
        let Some(kron) = &self.kron else {
            return Ok(DMatrix::zeros(n, n));
        };
        let nu = self.qu.ncols();
        let gu = self.qu.transpose() * g * &self.qu;
        let rhs = DMatrix::from_column_slice(nu * nu, 1, gu.as_slice());
        let z = kron.solve(&rhs).ok_or_else(|| {
            SynthesisError::NoStabilizingSolution("Lyapunov operator singular".into())
        })?;
        let mut z = DMatrix::from_column_slice(nu, nu, z.as_slice());
        symmetrize(&mut z);
        let svd = nalgebra::SVD::new(z.clone(), false, false);
        let (smin, smax) = (svd.singular_values.min(), svd.singular_values.max());
        if !(smin > 1e3 * f64::EPSILON * smax) {
            return Err(SynthesisError::NoStabilizingSolution(
                "stable invariant subspace is not a graph (U1 singular)".into(),
            ));
        }
        let k = super::linalg::inverse(&z, "Z")?;
        let mut y = &self.qu * k * self.qu.transpose();
        symmetrize(&mut y);
        let mty = self.m.transpose() * &y;
        let res = &mty + mty.transpose() - &y * g * &y;
        let yn = y.norm();
        let denom = 2.0 * self.m.norm() * yn + g.norm() * yn * yn;
        if denom > 0.0 && !(res.norm() <= RESIDUAL_TOL * denom) {
            return Err(SynthesisError::NoStabilizingSolution(format!(
                "homogeneous Riccati residual {:.2e} too large",
                res.norm() / denom
            )));
        }
        Ok(y)
    }
}
