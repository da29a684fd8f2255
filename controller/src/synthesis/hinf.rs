//! H-infinity output-feedback synthesis (Glover-Doyle with general D11 and D22).
//!
//! # Controller state coordinates
//!
//! The returned controller is the central controller in **ZDG textbook coordinates**
//! (Zhou, Doyle & Glover, *Robust and Optimal Control*, ch. 14/17): its state is the
//! worst-case estimate `x_hat` of the generalized plant's state, in the plant's own
//! (unscaled) coordinates:
//!
//! ```text
//! Ak = A + B F - Bk (C2 + F12),   Bk = Z (-L2 + (B2 + L12) D^11),
//! Ck = F2 - D^11 (C2 + F12),      Dk = D^11,          Z = (I - Y X / gamma^2)^-1
//! ```
//!
//! then corrected for D22 and mapped back through the D12/D21 normalization. SLICOT SB10RD's
//! realization is the similar system `x_sb = Z^-1 x_zdg`; the two coincide only when `Y = 0`.
//! Every gain-schedule node therefore uses the same, interpolable, convention.

use super::linalg::{
    chol_shifted, eigenvalues_of, inverse, is_hurwitz_of, poles_and_stability, sigma_max,
    state_scaling, symmetrize, InvWork,
};
use super::riccati::{solve_hamiltonian_deferred, HomogeneousRiccati, PendingSpectrum};
use super::statespace::{lft_lower, StateSpace};
use super::{norm::hinf_norm, Result, SynthesisError};
use nalgebra::{Complex, DMatrix, SVD};

/// Options of [`hinfsyn`].
#[derive(Debug, Clone, PartialEq)]
pub struct HinfOptions {
    /// Relative width of the final gamma bracket: stop when `hi - lo <= rtol * hi`.
    pub rtol: f64,
    /// The controller is built at `backoff * gamma_feasible`; near the optimum the controller
    /// poles grow like `1 / (gamma - gamma_opt)`.
    pub backoff: f64,
    /// A bracket `(lo, hi)` from a neighbouring design (e.g. +-10% around its gamma); it is
    /// checked and widened if wrong, so a bad guess costs tests, not correctness.
    pub warm_bracket: Option<(f64, f64)>,
    /// Give up (as [`SynthesisError::Infeasible`]) when no gamma up to this value passes.
    pub gamma_max: f64,
    /// Balance the plant by a diagonal state similarity before synthesis.
    pub scale_states: bool,
    /// Also form the closed loop and check stability and `||Tzw|| <= gamma (1 + 1e-4)`.
    /// In [`hinfsyn`], a controller that fails the check is rebuilt at 1.01, 1.05 and 1.2
    /// times its gamma (first that passes), since near a badly conditioned optimum the central
    /// controller can miss its gamma by rounding (campaign plant 145: gamma_opt ~ 8.8e6,
    /// achieved 5e-4 above gamma at the 1.001 back-off).
    pub verify: bool,
}

impl Default for HinfOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-3,
            backoff: 1.001,
            warm_bracket: None,
            gamma_max: 1e8,
            scale_states: true,
            verify: false,
        }
    }
}

/// Closed-loop check of a synthesized controller.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopCheck {
    /// Closed-loop poles (eigenvalues of the `[x_p; x_k]` state matrix).
    pub poles: Vec<Complex<f64>>,
    /// Whether the closed loop is stable (stiffness-aware rule, see `is_hurwitz`).
    pub stable: bool,
    /// `||Tzw||_inf` when the loop is stable.
    pub achieved_norm: Option<f64>,
}

/// Result of [`hinfsyn`] or [`hinfsyn_gamma`].
#[derive(Debug, Clone)]
pub struct HinfSolution {
    /// Central controller, `u = K y`, in ZDG coordinates (see the module docs).
    pub k: StateSpace,
    /// The gamma the controller was built for (`backoff * gamma_opt_estimate` for [`hinfsyn`]).
    pub gamma: f64,
    /// Smallest gamma found feasible: an upper bound on the optimum, within `rtol` of it.
    pub gamma_opt_estimate: f64,
    /// Largest gamma shown infeasible (or the D11 bound): a lower bound on the optimum.
    pub gamma_lower: f64,
    /// Number of gamma tests (each: two Riccati equations) spent, including the final one.
    pub gamma_tests: usize,
    /// X Riccati solution at `gamma`, in the plant's state coordinates.
    pub x: DMatrix<f64>,
    /// Y Riccati solution at `gamma`, in the plant's state coordinates.
    pub y: DMatrix<f64>,
    /// Closed-loop check, present when [`HinfOptions::verify`] was set.
    pub check: Option<LoopCheck>,
}

/// Why a gamma failed the feasibility test.
#[derive(Debug, Clone, PartialEq)]
pub enum GammaFailure {
    /// Condition 1: gamma is not above the D11 bound.
    BelowD11Bound,
    /// Condition 2: a Hamiltonian has imaginary-axis eigenvalues or no graph subspace.
    Riccati(&'static str, String),
    /// Condition 3: X or Y is not positive semidefinite.
    NotSemidefinite(&'static str),
    /// Condition 4: `rho(X Y) >= gamma^2`.
    Coupling,
}

/// Plant data after scaling and D12/D21 normalization; independent of gamma.
struct Prepared {
    n: usize,
    m1: usize,
    m2: usize,
    p1: usize,
    p2: usize,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d11: DMatrix<f64>,
    d22: DMatrix<f64>,
    /// State scaling: `x = T x_scaled`.
    t: Vec<f64>,
    ru: DMatrix<f64>,
    ry: DMatrix<f64>,
    dbound: f64,
    // gamma-independent products
    d1dot_t_d1dot: DMatrix<f64>,
    d1dot_t_c1: DMatrix<f64>,
    c1t_c1: DMatrix<f64>,
    ddot1_ddot1_t: DMatrix<f64>,
    ddot1_b1t: DMatrix<f64>,
    b1_b1t: DMatrix<f64>,
    qx_scale: f64,
    qy_scale: f64,
    /// Gamma-independent split for the Y equation when D21 is square (every mixsyn plant).
    y_homog: Option<HomogeneousRiccati>,
}

/// Riccati solutions at one feasible gamma, with the pieces the controller formulas reuse.
struct GammaPoint {
    gamma: f64,
    x: DMatrix<f64>,
    y: DMatrix<f64>,
    rinv: DMatrix<f64>,
    rtinv: DMatrix<f64>,
    /// `A~ - G Y` when Y came from the homogeneous fast path, which has no per-gamma
    /// eigenvalue test; checked once at the returned gamma.
    acl_y_fast: Option<DMatrix<f64>>,
}

fn full_orthonormal_completion(u: &DMatrix<f64>) -> DMatrix<f64> {
    // Householder QR of [U I] spans everything and its first columns are +-U.
    let (p, k) = u.shape();
    let mut aug = DMatrix::zeros(p, k + p);
    aug.columns_mut(0, k).copy_from(u);
    aug.columns_mut(k, p).fill_with_identity();
    let mut q = aug.qr().q();
    q.columns_mut(0, k).copy_from(u);
    q
}

/// PBH test on the closed right half plane: every mode `l` with `Re l >= 0` must satisfy
/// `rank [A - l I, B] = n`.
fn check_stabilizable(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    eigs: &[Complex<f64>],
    what: &str,
) -> Result<()> {
    let n = a.nrows();
    let scale = a.norm() + b.norm();
    for &l in eigs {
        if l.re < -1e-9 * (1.0 + l.norm()) {
            continue;
        }
        let mut m = DMatrix::<Complex<f64>>::zeros(n, n + b.ncols());
        for j in 0..n {
            for i in 0..n {
                m[(i, j)] = Complex::new(a[(i, j)], 0.0);
            }
            m[(j, j)] -= l;
        }
        for j in 0..b.ncols() {
            for i in 0..n {
                m[(i, n + j)] = Complex::new(b[(i, j)], 0.0);
            }
        }
        let smin = SVD::new(m, false, false).singular_values.min();
        if smin <= 1e-10 * scale {
            return Err(SynthesisError::NotStabilizable(format!(
                "{what}: mode {:.6}{:+.6}i is not {}",
                l.re,
                l.im,
                if what.contains("detect") {
                    "observable from the measurements"
                } else {
                    "controllable from the control inputs"
                }
            )));
        }
    }
    Ok(())
}

fn prepare(p: &StateSpace, nmeas: usize, ncon: usize, opts: &HinfOptions) -> Result<Prepared> {
    let n = p.nstates();
    let (ptot, mtot) = (p.noutputs(), p.ninputs());
    if nmeas == 0 || ncon == 0 || nmeas >= ptot || ncon >= mtot {
        return Err(SynthesisError::Dimension(format!(
            "nmeas = {nmeas}, ncon = {ncon} must be positive and leave performance channels \
             in a plant with {ptot} outputs and {mtot} inputs"
        )));
    }
    if n == 0 {
        return Err(SynthesisError::Dimension(
            "the generalized plant has no states".into(),
        ));
    }
    let p = StateSpace::new(p.a.clone(), p.b.clone(), p.c.clone(), p.d.clone())?;
    let (m1, m2, p1, p2) = (mtot - ncon, ncon, ptot - nmeas, nmeas);
    if p1 < m2 {
        return Err(SynthesisError::RankCondition(format!(
            "D12 is {p1}x{m2}: fewer performance outputs than controls, it cannot have full column rank"
        )));
    }
    if m1 < p2 {
        return Err(SynthesisError::RankCondition(format!(
            "D21 is {p2}x{m1}: fewer disturbances than measurements, it cannot have full row rank"
        )));
    }
    let t = if opts.scale_states {
        state_scaling(&p.a, &p.b, &p.c)
    } else {
        vec![1.0; n]
    };
    let ps = p.diag_similarity(&t);
    let b1 = ps.b.columns(0, m1).into_owned();
    let b2 = ps.b.columns(m1, m2).into_owned();
    let c1 = ps.c.rows(0, p1).into_owned();
    let c2 = ps.c.rows(p1, p2).into_owned();
    // A and A^T share eigenvalues: one Schur decomposition serves both PBH tests.
    let eigs = eigenvalues_of(&ps.a, "the generalized plant's A")?;
    check_stabilizable(&ps.a, &b2, &eigs, "(A, B2) is not stabilizable")?;
    check_stabilizable(
        &ps.a.transpose(),
        &c2.transpose(),
        &eigs,
        "(C2, A) is not detectable",
    )?;
    let d11 = ps.d.view((0, 0), (p1, m1)).into_owned();
    let d12 = ps.d.view((0, m1), (p1, m2)).into_owned();
    let d21 = ps.d.view((p1, 0), (p2, m1)).into_owned();
    let d22 = ps.d.view((p1, m1), (p2, m2)).into_owned();

    let svd12 = SVD::new(d12.clone(), true, true);
    let s12 = &svd12.singular_values;
    if !(s12.min() > 1e-12 * s12.max().max(f64::MIN_POSITIVE)) {
        return Err(SynthesisError::RankCondition(
            "D12 does not have full column rank: every control input must be penalized".into(),
        ));
    }
    let u12 = svd12.u.as_ref().expect("computed");
    let v12 = svd12.v_t.as_ref().expect("computed").transpose();
    let ufull = full_orthonormal_completion(u12);
    let mut theta_z = DMatrix::zeros(p1, p1);
    theta_z
        .rows_mut(0, p1 - m2)
        .copy_from(&ufull.columns(m2, p1 - m2).transpose());
    theta_z.rows_mut(p1 - m2, m2).copy_from(&u12.transpose());
    let mut ru = v12.clone();
    for j in 0..m2 {
        ru.column_mut(j).scale_mut(1.0 / s12[j]);
    }

    let svd21 = SVD::new(d21.clone(), true, true);
    let s21 = &svd21.singular_values;
    if !(s21.min() > 1e-12 * s21.max().max(f64::MIN_POSITIVE)) {
        return Err(SynthesisError::RankCondition(
            "D21 does not have full row rank: every measurement must be corrupted by noise".into(),
        ));
    }
    let u21 = svd21.u.as_ref().expect("computed");
    let v21 = svd21.v_t.as_ref().expect("computed").transpose();
    let vfull = full_orthonormal_completion(&v21);
    let mut theta_w = DMatrix::zeros(m1, m1);
    theta_w
        .columns_mut(0, m1 - p2)
        .copy_from(&vfull.columns(p2, m1 - p2));
    theta_w.columns_mut(m1 - p2, p2).copy_from(&v21);
    let mut ry = u21.transpose();
    for i in 0..p2 {
        ry.row_mut(i).scale_mut(1.0 / s21[i]);
    }

    let b1n = &b1 * &theta_w;
    let b2n = &b2 * &ru;
    let c1n = &theta_z * &c1;
    let c2n = &ry * &c2;
    let d11n = &theta_z * &d11 * &theta_w;
    let d22n = &ry * &d22 * &ru;
    let mut b = DMatrix::zeros(n, m1 + m2);
    b.columns_mut(0, m1).copy_from(&b1n);
    b.columns_mut(m1, m2).copy_from(&b2n);
    let mut c = DMatrix::zeros(p1 + p2, n);
    c.rows_mut(0, p1).copy_from(&c1n);
    c.rows_mut(p1, p2).copy_from(&c2n);
    let mut d1dot = DMatrix::zeros(p1, m1 + m2);
    d1dot.columns_mut(0, m1).copy_from(&d11n);
    for i in 0..m2 {
        d1dot[(p1 - m2 + i, m1 + i)] = 1.0;
    }
    let mut ddot1 = DMatrix::zeros(p1 + p2, m1);
    ddot1.rows_mut(0, p1).copy_from(&d11n);
    for i in 0..p2 {
        ddot1[(p1 + i, m1 - p2 + i)] = 1.0;
    }
    let y_homog = if m1 == p2 {
        // D21n = I: the Y equation is homogeneous with M = (A - B1 C2)^T for every gamma.
        let m = (&ps.a - &b1n * &c2n).transpose();
        HomogeneousRiccati::new(&m, &mut InvWork::default())
    } else {
        None
    };
    let dbound = sigma_max(&d11n.rows(0, p1 - m2).into_owned())
        .max(sigma_max(&d11n.columns(0, m1 - p2).into_owned()));
    Ok(Prepared {
        n,
        m1,
        m2,
        p1,
        p2,
        d1dot_t_d1dot: d1dot.transpose() * &d1dot,
        d1dot_t_c1: d1dot.transpose() * &c1n,
        c1t_c1: c1n.transpose() * &c1n,
        ddot1_ddot1_t: &ddot1 * ddot1.transpose(),
        ddot1_b1t: &ddot1 * b1n.transpose(),
        b1_b1t: &b1n * b1n.transpose(),
        qx_scale: c1n.norm_squared(),
        qy_scale: b1n.norm_squared(),
        y_homog,
        a: ps.a,
        b,
        c,
        d11: d11n,
        d22: d22n,
        t,
        ru,
        ry,
        dbound,
    })
}

/// Zeroes a constant term that is rounding noise, so that an exactly-zero solution is found.
fn clean(mut q: DMatrix<f64>, scale: f64) -> DMatrix<f64> {
    symmetrize(&mut q);
    if q.norm() <= 1e-13 * scale {
        q.fill(0.0);
    }
    q
}

/// Semidefiniteness as `lambda_min >= -1e-9 lambda_max`; returns a factor `L` with
/// `L L^T = X + tau I` (None for the exact zero matrix).
fn psd_factor(x: &DMatrix<f64>) -> std::result::Result<Option<DMatrix<f64>>, ()> {
    let nx = x.norm();
    if nx == 0.0 {
        return Ok(None);
    }
    chol_shifted(x, 1e-9 * nx).map(Some).ok_or(())
}

impl Prepared {
    fn test(
        &self,
        gamma: f64,
        work: &mut InvWork,
    ) -> std::result::Result<GammaPoint, GammaFailure> {
        let (n, m1, p1) = (self.n, self.m1, self.p1);
        if !(gamma > self.dbound * (1.0 + 1e-12)) {
            return Err(GammaFailure::BelowD11Bound);
        }
        let g2 = gamma * gamma;
        // X: R = D1.^T D1. - diag(g^2 I, 0)
        let mut r = self.d1dot_t_d1dot.clone();
        for i in 0..m1 {
            r[(i, i)] -= g2;
        }
        let rinv = inverse(&r, "R").map_err(|e| GammaFailure::Riccati("X", e.to_string()))?;
        let rinv_bt = &rinv * self.b.transpose();
        let rinv_dc = &rinv * &self.d1dot_t_c1;
        let ax = &self.a - &self.b * &rinv_dc;
        let mut gx = &self.b * &rinv_bt;
        symmetrize(&mut gx);
        let qx = clean(
            &self.c1t_c1 - self.d1dot_t_c1.transpose() * &rinv_dc,
            self.qx_scale,
        );
        let (xs, x_spectrum) = solve_hamiltonian_deferred(&ax, &gx, &qx, work)
            .map_err(|e| GammaFailure::Riccati("X", e.to_string()))?;
        let x = xs.x;
        let lx = psd_factor(&x).map_err(|_| GammaFailure::NotSemidefinite("X"))?;

        // Y: R~ = D.1 D.1^T - diag(g^2 I, 0)
        let mut rt = self.ddot1_ddot1_t.clone();
        for i in 0..p1 {
            rt[(i, i)] -= g2;
        }
        let rtinv = inverse(&rt, "R~").map_err(|e| GammaFailure::Riccati("Y", e.to_string()))?;
        let rtinv_c = &rtinv * &self.c;
        let rtinv_db = &rtinv * &self.ddot1_b1t;
        let ay = self.a.transpose() - self.c.transpose() * &rtinv_db;
        let mut gy = self.c.transpose() * &rtinv_c;
        symmetrize(&mut gy);
        let qy = clean(
            &self.b1_b1t - self.ddot1_b1t.transpose() * &rtinv_db,
            self.qy_scale,
        );
        let general = |work: &mut InvWork| {
            solve_hamiltonian_deferred(&ay, &gy, &qy, work).map(|(s, p)| (s.x, Some(p)))
        };
        let (y, y_spectrum): (DMatrix<f64>, Option<PendingSpectrum>) = match &self.y_homog {
            // The fast path is exact by construction and checked by its residual; should it
            // ever miss, the general solver decides.
            Some(h) if qy.iter().all(|&v| v == 0.0) && h.matches(&ay) => {
                h.solve(&gy).map(|y| (y, None)).or_else(|_| general(work))
            }
            _ => general(work),
        }
        .map_err(|e| GammaFailure::Riccati("Y", e.to_string()))?;
        psd_factor(&y).map_err(|_| GammaFailure::NotSemidefinite("Y"))?;

        // rho(XY) < g^2  <=>  g^2 (1 - 1e-9) I - L^T Y L > 0 with X = L L^T.
        if let Some(l) = lx {
            if y.norm() > 0.0 {
                let mut m = -(l.transpose() * &y * &l);
                for i in 0..n {
                    m[(i, i)] += g2 * (1.0 - 1e-9);
                }
                if chol_shifted(&m, 0.0).is_none() {
                    return Err(GammaFailure::Coupling);
                }
            }
        }
        // Last, as it is the most expensive test: only gammas passing all else pay for it.
        x_spectrum
            .check()
            .map_err(|e| GammaFailure::Riccati("X", e.to_string()))?;
        let acl_y_fast = match y_spectrum {
            Some(p) => {
                p.check()
                    .map_err(|e| GammaFailure::Riccati("Y", e.to_string()))?;
                None
            }
            None => Some(ay - gy * &y),
        };
        Ok(GammaPoint {
            gamma,
            x,
            y,
            rinv,
            rtinv,
            acl_y_fast,
        })
    }

    /// Central controller at a feasible point, in ZDG coordinates of the original plant.
    fn controller(&self, pt: &GammaPoint) -> Result<(StateSpace, DMatrix<f64>, DMatrix<f64>)> {
        let (n, m1, m2, p1, p2) = (self.n, self.m1, self.m2, self.p1, self.p2);
        let g2 = pt.gamma * pt.gamma;
        let (x, y) = (&pt.x, &pt.y);
        let f = -(&pt.rinv * (&self.d1dot_t_c1 + self.b.transpose() * x));
        let l = -((self.ddot1_b1t.transpose() + y * self.c.transpose()) * &pt.rtinv);
        let f12 = f.rows(m1 - p2, p2);
        let f2 = f.rows(m1, m2);
        let l12 = l.columns(p1 - m2, m2);
        let l2 = l.columns(p1, p2);
        let b2 = self.b.columns(m1, m2);
        let c2 = self.c.rows(p1, p2);
        let (q1, q2) = (p1 - m2, m1 - p2);
        let d1111 = self.d11.view((0, 0), (q1, q2));
        let d1112 = self.d11.view((0, q2), (q1, p2));
        let d1121 = self.d11.view((q1, 0), (m2, q2));
        let d1122 = self.d11.view((q1, q2), (m2, p2));
        let mut dhat = -d1122.into_owned();
        if q1 > 0 && q2 > 0 {
            let mut s = -(d1111 * d1111.transpose());
            for i in 0..q1 {
                s[(i, i)] += g2;
            }
            let sinv = inverse(&s, "gamma^2 I - D1111 D1111^T")?;
            dhat -= d1121 * d1111.transpose() * sinv * d1112;
        }
        let mut zi = -(y * x) / g2;
        for i in 0..n {
            zi[(i, i)] += 1.0;
        }
        let bk_sb = -l2 + (b2 + l12) * &dhat;
        let bk = zi
            .clone()
            .lu()
            .solve(&bk_sb)
            .ok_or_else(|| SynthesisError::Numerical("I - Y X / gamma^2 is singular".into()))?;
        let c2f = c2 + f12;
        let mut ck = f2 - &dhat * &c2f;
        let mut ak = &self.a + &self.b * &f - &bk * &c2f;
        let mut bk = bk;
        let mut dk = dhat;
        if self.d22.iter().any(|&v| v != 0.0) {
            let mut im = &dk * &self.d22;
            for i in 0..m2 {
                im[(i, i)] += 1.0;
            }
            let minv = inverse(&im, "I + Dk D22")?;
            ak -= &bk * &self.d22 * &minv * &ck;
            let mut t = -(&self.d22 * &minv * &dk);
            for i in 0..p2 {
                t[(i, i)] += 1.0;
            }
            bk = &bk * t;
            ck = &minv * ck;
            dk = &minv * dk;
        }
        let bk = bk * &self.ry;
        let ck = &self.ru * ck;
        let dk = &self.ru * dk * &self.ry;
        // Back to unscaled plant coordinates: x = T x_scaled.
        let k = StateSpace {
            a: ak,
            b: bk,
            c: ck,
            d: dk,
        }
        .diag_similarity(&self.t.iter().map(|v| 1.0 / v).collect::<Vec<_>>());
        let mut xo = x.clone();
        let mut yo = y.clone();
        for j in 0..n {
            for i in 0..n {
                xo[(i, j)] /= self.t[i] * self.t[j];
                yo[(i, j)] *= self.t[i] * self.t[j];
            }
        }
        Ok((k, xo, yo))
    }
}

fn validate_opts(opts: &HinfOptions) -> Result<()> {
    if !(opts.rtol > 0.0 && opts.rtol < 1.0) {
        return Err(SynthesisError::InvalidOption(format!(
            "rtol must be in (0, 1), got {}",
            opts.rtol
        )));
    }
    if !(opts.backoff >= 1.0 && opts.backoff.is_finite()) {
        return Err(SynthesisError::InvalidOption(format!(
            "backoff must be >= 1, got {}",
            opts.backoff
        )));
    }
    if !(opts.gamma_max > 0.0) {
        return Err(SynthesisError::InvalidOption(
            "gamma_max must be positive".into(),
        ));
    }
    if let Some((lo, hi)) = opts.warm_bracket {
        if !(lo > 0.0 && hi > lo && hi.is_finite()) {
            return Err(SynthesisError::InvalidOption(format!(
                "warm bracket must satisfy 0 < lo < hi, got ({lo}, {hi})"
            )));
        }
    }
    Ok(())
}

/// Whether `gamma` passes all four conditions of the feasibility test.
pub fn gamma_feasible(
    p: &StateSpace,
    nmeas: usize,
    ncon: usize,
    gamma: f64,
) -> Result<std::result::Result<(), GammaFailure>> {
    let prep = prepare(p, nmeas, ncon, &HinfOptions::default())?;
    Ok(prep.test(gamma, &mut InvWork::default()).map(|_| ()))
}

/// Central H-infinity controller for the plant `p` at a fixed `gamma` (no iteration).
///
/// The last `nmeas` outputs of `p` are measurements and the last `ncon` inputs are controls.
pub fn hinfsyn_gamma(
    p: &StateSpace,
    nmeas: usize,
    ncon: usize,
    gamma: f64,
    opts: &HinfOptions,
) -> Result<HinfSolution> {
    validate_opts(opts)?;
    let prep = prepare(p, nmeas, ncon, opts)?;
    let mut work = InvWork::default();
    let pt = prep
        .test(gamma, &mut work)
        .map_err(|f| SynthesisError::GammaInfeasible {
            gamma,
            reason: format!("{f:?}"),
        })?;
    finish(p, &prep, &pt, gamma, prep.dbound, 1, nmeas, ncon, opts)
}

#[allow(clippy::too_many_arguments)]
fn finish(
    p: &StateSpace,
    prep: &Prepared,
    pt: &GammaPoint,
    gamma_opt_estimate: f64,
    gamma_lower: f64,
    gamma_tests: usize,
    nmeas: usize,
    ncon: usize,
    opts: &HinfOptions,
) -> Result<HinfSolution> {
    // Every gamma test already required |Re l| > 1e-10 ||H|| for A - G X (and for a Y from
    // the Hamiltonian solver); a fast-path Y gets its eigenvalue check here, once.
    if let Some(acl) = &pt.acl_y_fast {
        if !is_hurwitz_of(acl, "the Y Riccati closed-loop matrix A~ - G Y")? {
            return Err(SynthesisError::NoStabilizingSolution(format!(
                "the Y Riccati closed-loop matrix is not stable at gamma = {}",
                pt.gamma
            )));
        }
    }
    let (k, x, y) = prep.controller(pt)?;
    let check = if opts.verify {
        Some(check_loop(p, &k, nmeas, ncon)?)
    } else {
        None
    };
    Ok(HinfSolution {
        k,
        gamma: pt.gamma,
        gamma_opt_estimate,
        gamma_lower,
        gamma_tests,
        x,
        y,
        check,
    })
}

/// Closes the loop of `p` with `k` and reports poles, stability and the achieved norm.
pub fn check_loop(p: &StateSpace, k: &StateSpace, nmeas: usize, ncon: usize) -> Result<LoopCheck> {
    let cl = lft_lower(p, k, nmeas, ncon)?;
    let (poles, stable) = poles_and_stability(&cl.a, "the closed-loop A")?;
    let achieved_norm = if stable { Some(hinf_norm(&cl)?) } else { None };
    Ok(LoopCheck {
        poles,
        stable,
        achieved_norm,
    })
}

/// Optimal H-infinity synthesis: gamma bisection to `opts.rtol`, then the central controller
/// at `opts.backoff` times the best feasible gamma.
///
/// The feasibility test checks all four Glover-Doyle conditions (gamma above the D11 bound,
/// no imaginary-axis Hamiltonian eigenvalues, `X >= 0` and `Y >= 0`, `rho(XY) < gamma^2`).
pub fn hinfsyn(
    p: &StateSpace,
    nmeas: usize,
    ncon: usize,
    opts: &HinfOptions,
) -> Result<HinfSolution> {
    validate_opts(opts)?;
    let prep = prepare(p, nmeas, ncon, opts)?;
    let mut work = InvWork::default();
    let mut tests = 0usize;
    let mut feasible = |g: f64, tests: &mut usize| {
        *tests += 1;
        prep.test(g, &mut work).is_ok()
    };
    let mut lo = prep.dbound;
    let mut hi;
    let expand_up = |mut lo: f64,
                     mut hi: f64,
                     tests: &mut usize,
                     feasible: &mut dyn FnMut(f64, &mut usize) -> bool| {
        while !feasible(hi, tests) {
            lo = hi;
            hi *= 4.0;
            if hi > opts.gamma_max * 4.0 {
                return Err(SynthesisError::Infeasible {
                    gamma_max: opts.gamma_max,
                });
            }
            if hi > opts.gamma_max {
                hi = opts.gamma_max;
                if !feasible(hi, tests) {
                    return Err(SynthesisError::Infeasible {
                        gamma_max: opts.gamma_max,
                    });
                }
                break;
            }
        }
        Ok((lo, hi))
    };
    match opts.warm_bracket {
        Some((a, b)) => {
            let a = a.max(lo);
            if b <= a {
                let start = if lo < 0.5 { 1.0 } else { 2.0 * lo };
                (lo, hi) = expand_up(lo, start, &mut tests, &mut feasible)?;
            } else if feasible(b, &mut tests) {
                hi = b;
                if a > lo {
                    if feasible(a, &mut tests) {
                        hi = a;
                    } else {
                        lo = a;
                    }
                }
            } else {
                (lo, hi) = expand_up(b, 4.0 * b, &mut tests, &mut feasible)?;
            }
        }
        None => {
            let start = if lo < 0.5 { 1.0 } else { 2.0 * lo };
            (lo, hi) = expand_up(lo, start, &mut tests, &mut feasible)?;
        }
    }
    while hi - lo > opts.rtol * hi {
        let mid = 0.5 * (lo + hi);
        if feasible(mid, &mut tests) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let gamma = hi * opts.backoff;
    tests += 1;
    let pt = prep
        .test(gamma, &mut work)
        .map_err(|f| SynthesisError::GammaInfeasible {
            gamma,
            reason: format!("{f:?} at the backed-off gamma"),
        })?;
    let mut sol = finish(p, &prep, &pt, hi, lo, tests, nmeas, ncon, opts)?;
    for factor in [1.01, 1.05, 1.2] {
        if sol.check.as_ref().is_none_or(check_passes(sol.gamma)) {
            break;
        }
        let g = gamma * factor;
        tests += 1;
        let Ok(pt) = prep.test(g, &mut work) else {
            continue;
        };
        let next = finish(p, &prep, &pt, hi, lo, tests, nmeas, ncon, opts)?;
        if next.check.as_ref().is_some_and(check_passes(next.gamma)) {
            sol = next;
        }
    }
    Ok(sol)
}

/// The closed-loop acceptance of [`HinfOptions::verify`]: stable, `||Tzw|| <= gamma (1 + 1e-4)`.
fn check_passes(gamma: f64) -> impl Fn(&LoopCheck) -> bool {
    move |c| c.stable && c.achieved_norm.is_some_and(|n| n <= gamma * (1.0 + 1e-4))
}
