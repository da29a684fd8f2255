//! H-infinity norm of a stable continuous-time system.
//!
//! Boyd-Balakrishnan / Bruinsma-Steinbuch: a lower bound from a frequency sweep (poles and a
//! log grid), then Hamiltonian iterations whose imaginary-axis eigenvalues give the
//! frequency intervals where `sigma_max(G(jw))` exceeds the current level.

use super::linalg::{eigenvalues_of, inverse, is_hurwitz_of, sigma_max, state_scaling};
use super::statespace::StateSpace;
use super::{Result, SynthesisError};
use nalgebra::{Complex, DMatrix, SVD};

/// Relative accuracy the iteration aims for.
const NORM_RTOL: f64 = 1e-10;

/// Frequency-response evaluator on a Hessenberg form of A: each `G(jw)` then costs a
/// Hessenberg solve, O(n^2 m), instead of a dense complex LU.
struct FreqEval {
    h: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
}

impl FreqEval {
    fn new(sys: &StateSpace) -> Self {
        let hess = nalgebra::linalg::Hessenberg::new(sys.a.clone());
        let q = hess.q();
        let mut h = hess.h();
        // Clear rounding below the subdiagonal so the solver may assume the structure.
        let n = h.nrows();
        for j in 0..n {
            for i in j + 2..n {
                h[(i, j)] = 0.0;
            }
        }
        Self {
            b: q.transpose() * &sys.b,
            c: &sys.c * &q,
            h,
            d: sys.d.clone(),
        }
    }

    /// `sigma_max(G(j w))`; `None` if `j w` is (numerically) a pole.
    fn sigma(&self, w: f64) -> Option<f64> {
        let n = self.h.nrows();
        let m = self.b.ncols();
        let s = Complex::new(0.0, w);
        // M = s I - H (upper Hessenberg) and the right-hand side, eliminated in place.
        let mut mm = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
            if i > j + 1 {
                Complex::new(0.0, 0.0)
            } else {
                Complex::new(-self.h[(i, j)], 0.0) + if i == j { s } else { Complex::new(0.0, 0.0) }
            }
        });
        let mut x = self.b.map(|v| Complex::new(v, 0.0));
        for k in 0..n.saturating_sub(1) {
            if mm[(k + 1, k)].norm_sqr() > mm[(k, k)].norm_sqr() {
                mm.swap_rows(k, k + 1);
                x.swap_rows(k, k + 1);
            }
            let piv = mm[(k, k)];
            if piv.norm_sqr() == 0.0 {
                return None;
            }
            let l = mm[(k + 1, k)] / piv;
            if l.norm_sqr() != 0.0 {
                for j in k + 1..n {
                    let v = mm[(k, j)];
                    mm[(k + 1, j)] -= l * v;
                }
                for j in 0..m {
                    let v = x[(k, j)];
                    x[(k + 1, j)] -= l * v;
                }
            }
            mm[(k + 1, k)] = Complex::new(0.0, 0.0);
        }
        for j in 0..m {
            for i in (0..n).rev() {
                let mut acc = x[(i, j)];
                for l in i + 1..n {
                    acc -= mm[(i, l)] * x[(l, j)];
                }
                let piv = mm[(i, i)];
                if piv.norm_sqr() == 0.0 {
                    return None;
                }
                x[(i, j)] = acc / piv;
            }
        }
        let g = self.c.map(|v| Complex::new(v, 0.0)) * x + self.d.map(|v| Complex::new(v, 0.0));
        if g.iter().any(|v| !v.re.is_finite() || !v.im.is_finite()) {
            return None;
        }
        Some(SVD::new(g, false, false).singular_values.max())
    }
}

/// `||G||_inf` of a stable system, to relative accuracy about 1e-10.
///
/// Returns [`SynthesisError::Unstable`] for a system with a pole in the closed right half
/// plane (the norm would be that of an unstable operator, not a gain bound).
pub fn hinf_norm(sys: &StateSpace) -> Result<f64> {
    let sys = StateSpace::new(sys.a.clone(), sys.b.clone(), sys.c.clone(), sys.d.clone())?;
    let n = sys.nstates();
    let dnorm = sigma_max(&sys.d);
    if n == 0 || sys.ninputs() == 0 || sys.noutputs() == 0 {
        return Ok(dnorm);
    }
    if !is_hurwitz_of(&sys.a, "the A of the system whose norm is computed")? {
        return Err(SynthesisError::Unstable(
            "H-infinity norm requested for an unstable system".into(),
        ));
    }
    // Scaling the state does not change G(s) but makes the Hamiltonian better conditioned.
    let t = state_scaling(&sys.a, &sys.b, &sys.c);
    let sys = sys.diag_similarity(&t);
    let fe = FreqEval::new(&sys);
    let poles = eigenvalues_of(&sys.a, "the A of the system whose norm is computed")?;
    let mut lb = dnorm;
    let consider = |w: f64, lb: &mut f64| {
        if let Some(s) = fe.sigma(w) {
            if s > *lb {
                *lb = s;
            }
        }
    };
    consider(0.0, &mut lb);
    let mut wmin = f64::INFINITY;
    let mut wmax = 0.0f64;
    for p in &poles {
        let w = p.norm();
        if w > 0.0 {
            wmin = wmin.min(w);
            wmax = wmax.max(w);
        }
        // Lightly damped poles peak near their imaginary part, others near their modulus.
        if p.im != 0.0 {
            consider(p.im.abs(), &mut lb);
        }
        consider(w, &mut lb);
    }
    if wmax > 0.0 {
        let (l0, l1) = ((wmin / 10.0).log10(), (wmax * 10.0).log10());
        let k = 60;
        for i in 0..=k {
            consider(10f64.powf(l0 + (l1 - l0) * i as f64 / k as f64), &mut lb);
        }
    }
    if lb == 0.0 {
        return Ok(0.0);
    }

    let m = sys.ninputs();
    let p = sys.noutputs();
    for _iter in 0..50 {
        let gamma = lb * (1.0 + 2.0 * NORM_RTOL);
        let g2 = gamma * gamma;
        let mut r = -(sys.d.transpose() * &sys.d);
        for i in 0..m {
            r[(i, i)] += g2;
        }
        let mut s = -(&sys.d * sys.d.transpose());
        for i in 0..p {
            s[(i, i)] += g2;
        }
        let rinv = inverse(&r, "gamma^2 I - D^T D")?;
        let sinv = inverse(&s, "gamma^2 I - D D^T")?;
        let a1 = &sys.a + &sys.b * &rinv * sys.d.transpose() * &sys.c;
        let g = (&sys.b * &rinv * sys.b.transpose()) * gamma;
        let q = (sys.c.transpose() * &sinv * &sys.c) * gamma;
        let mut h = DMatrix::zeros(2 * n, 2 * n);
        h.view_mut((0, 0), (n, n)).copy_from(&a1);
        h.view_mut((0, n), (n, n)).copy_from(&g);
        h.view_mut((n, 0), (n, n)).copy_from(&(-&q));
        h.view_mut((n, n), (n, n)).copy_from(&(-a1.transpose()));
        let hn = h.norm();
        let mut ws: Vec<f64> = eigenvalues_of(&h, "the H-infinity norm Hamiltonian")?
            .into_iter()
            .filter(|l| l.re.abs() <= 1e-6 * l.norm() + 1e-14 * hn && l.im >= 0.0)
            .map(|l| l.im)
            .collect();
        if ws.is_empty() {
            return Ok(lb);
        }
        ws.sort_by(|a, b| a.total_cmp(b));
        ws.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs().max(1e-300));
        let mut new_lb = lb;
        for &w in &ws {
            consider(w, &mut new_lb);
        }
        for pair in ws.windows(2) {
            consider(0.5 * (pair[0] + pair[1]), &mut new_lb);
            consider((pair[0] * pair[1]).sqrt(), &mut new_lb);
        }
        if new_lb <= gamma {
            // The level is not exceeded anywhere the Hamiltonian points to: converged.
            return Ok(new_lb.max(lb));
        }
        lb = new_lb;
    }
    Ok(lb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_lowpass() {
        let s = StateSpace::new(
            DMatrix::from_element(1, 1, -2.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 3.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        assert!((hinf_norm(&s).unwrap() - 1.5).abs() < 1e-12);
    }

    #[test]
    fn mimo_norm_bounds_a_dense_sweep() {
        // Two lightly damped modes and a slow one; the norm must dominate every sampled gain
        // and be attained to within the grid resolution.
        let a = DMatrix::from_row_slice(
            5,
            5,
            &[
                -0.02, 3.0, 0.0, 0.0, 0.0, -3.0, -0.02, 0.0, 0.0, 0.0, 0.0, 0.0, -0.1, 7.0, 0.0,
                0.0, 0.0, -7.0, -0.1, 0.0, 0.0, 0.0, 0.0, 0.0, -1e-3,
            ],
        );
        let b =
            DMatrix::from_row_slice(5, 2, &[1.0, 0.3, 0.2, 1.0, 0.5, -0.4, 1.0, 0.1, 0.01, 0.02]);
        let c = DMatrix::from_row_slice(2, 5, &[1.0, 0.0, 0.7, 0.2, 1.0, 0.0, 1.0, -0.3, 1.0, 0.5]);
        let s = StateSpace::new(a, b, c, DMatrix::from_element(2, 2, 0.1)).unwrap();
        let fe = FreqEval::new(&s);
        let mut grid_max = 0.0f64;
        for i in 0..20001 {
            let w = 10f64.powf(-4.0 + 6.0 * i as f64 / 20000.0);
            grid_max = grid_max.max(fe.sigma(w).unwrap());
        }
        let dense = s.freqresp(Complex::new(0.0, 3.0)).unwrap();
        let hess = fe.sigma(3.0).unwrap();
        assert!((SVD::new(dense, false, false).singular_values.max() - hess).abs() < 1e-9 * hess);
        let got = hinf_norm(&s).unwrap();
        assert!(got >= grid_max * (1.0 - 1e-12), "{got} < sweep {grid_max}");
        assert!(got <= grid_max * 1.001, "{got} vs sweep {grid_max}");
    }

    #[test]
    fn unstable_system_is_an_error() {
        let s = StateSpace::new(
            DMatrix::from_element(1, 1, 0.5),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        assert!(matches!(hinf_norm(&s), Err(SynthesisError::Unstable(_))));
    }

    #[test]
    fn resonant_peak() {
        // w0^2 / (s^2 + 2 z w0 s + w0^2): peak 1 / (2 z sqrt(1 - z^2)).
        let (w0, z) = (3.0f64, 0.05f64);
        let s = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w0 * w0, -2.0 * z * w0]),
            DMatrix::from_row_slice(2, 1, &[0.0, w0 * w0]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        let exact = 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
        let got = hinf_norm(&s).unwrap();
        assert!((got - exact).abs() < 1e-8 * exact, "{got} vs {exact}");
    }
}
