//! Riccati, LQR and Kalman properties on seeded random problems.

use controller::synthesis::{care, care_hamiltonian, kalman, lqr, SynthesisError};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random(rng: &mut ChaCha8Rng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.gen_range(-1.0..1.0))
}

fn max_real_eig(m: &DMatrix<f64>) -> f64 {
    m.clone()
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// `||A^T X + X A - X G X + Q||_F / (||Q|| + 2||A|| ||X|| + ||G|| ||X||^2)`.
fn rel_residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    let res = a.transpose() * x + x * a - x * g * x + q;
    let xn = x.norm();
    res.norm() / (q.norm() + 2.0 * a.norm() * xn + g.norm() * xn * xn)
}

#[test]
fn lqr_residual_on_random_17_state_problems() {
    let mut rng = ChaCha8Rng::seed_from_u64(20260517);
    let mut worst = 0.0f64;
    for trial in 0..40 {
        let n = 17;
        let m = 1 + trial % 5;
        // Random A with a spread of time scales and some unstable modes.
        let mut a = random(&mut rng, n, n) * 2.0;
        for i in 0..n {
            a[(i, i)] += rng.gen_range(-3.0..0.5);
        }
        let b = random(&mut rng, n, m);
        let c = random(&mut rng, 3, n);
        let q = c.transpose() * &c + DMatrix::identity(n, n) * 1e-3;
        let rr = random(&mut rng, m, m);
        let r = &rr * rr.transpose() + DMatrix::identity(m, m) * 0.1;
        let (k, x) = lqr(&a, &b, &q, &r, None).expect("stabilizable random problem");
        let g = &b * r.clone().try_inverse().unwrap() * b.transpose();
        let rel = rel_residual(&a, &g, &q, &x);
        worst = worst.max(rel);
        assert!(rel <= 1e-10, "trial {trial}: residual {rel:e}");
        assert!((&x - x.transpose()).norm() <= 1e-12 * x.norm());
        assert!(
            max_real_eig(&(&a - &b * &k)) < 0.0,
            "trial {trial}: A - BK not stable"
        );
        assert!(x.clone().symmetric_eigenvalues().min() >= -1e-9 * x.norm());
    }
    println!("worst relative residual over 40 problems: {worst:e}");
}

#[test]
fn indefinite_hinf_type_riccati_residual() {
    // G = B2 B2^T - B1 B1^T / g^2 is indefinite, as in the H-infinity X equation.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for trial in 0..20 {
        let n = 17;
        let mut a = random(&mut rng, n, n);
        for i in 0..n {
            a[(i, i)] -= 2.0;
        }
        let b1 = random(&mut rng, n, 4);
        let b2 = random(&mut rng, n, 4);
        let c1 = random(&mut rng, 5, n);
        let g = &b2 * b2.transpose() - &b1 * b1.transpose() / 100.0;
        let q = c1.transpose() * &c1;
        let sol = care_hamiltonian(&a, &g, &q).expect("gamma = 10 is comfortably feasible");
        // With the sign of G flipped the Hamiltonian has imaginary-axis eigenvalues: an error,
        // never a matrix.
        assert!(matches!(
            care_hamiltonian(&a, &(-&g), &q),
            Err(SynthesisError::NoStabilizingSolution(_))
        ));
        let rel = rel_residual(&a, &g, &q, &sol.x);
        assert!(rel <= 1e-10, "trial {trial}: residual {rel:e}");
        assert!(max_real_eig(&(&a - &g * &sol.x)) < 0.0);
    }
}

#[test]
fn cross_term_matches_completed_square() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let n = 6;
    let a = random(&mut rng, n, n);
    let b = random(&mut rng, n, 2);
    let s = random(&mut rng, n, 2) * 0.1;
    let q = DMatrix::identity(n, n);
    let r = DMatrix::identity(2, 2);
    let sol = care(&a, &b, &q, &r, Some(&s)).unwrap();
    let x = &sol.x;
    let res = a.transpose() * x + x * &a - (x * &b + &s) * (b.transpose() * x + s.transpose()) + &q;
    assert!(res.norm() <= 1e-10 * (1.0 + x.norm() * x.norm()));
    assert!((&sol.k - (b.transpose() * x + s.transpose())).norm() <= 1e-12 * sol.k.norm());
}

#[test]
fn stable_plant_with_zero_constant_term_gives_exact_zero() {
    let a = DMatrix::from_row_slice(3, 3, &[-1.0, 5.0, 0.0, 0.0, -2.0, 1.0, 0.0, 0.0, -1e-6]);
    let g = DMatrix::identity(3, 3);
    let sol = care_hamiltonian(&a, &g, &DMatrix::zeros(3, 3)).unwrap();
    assert!(sol.x.iter().all(|&v| v == 0.0));
}

#[test]
fn unstable_homogeneous_equation_is_solved() {
    // x' = x: A^T X + X A - X^2 = 0 has stabilizing X = 2.
    let a = DMatrix::from_element(1, 1, 1.0);
    let sol =
        care_hamiltonian(&a, &DMatrix::from_element(1, 1, 1.0), &DMatrix::zeros(1, 1)).unwrap();
    assert!((sol.x[(0, 0)] - 2.0).abs() < 1e-12);
}

#[test]
fn non_stabilizable_lqr_is_an_error() {
    // The unstable mode is not reachable from u.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let err = lqr(
        &a,
        &b,
        &DMatrix::identity(2, 2),
        &DMatrix::identity(1, 1),
        None,
    )
    .unwrap_err();
    assert!(
        matches!(err, SynthesisError::NoStabilizingSolution(_)),
        "{err}"
    );
}

#[test]
fn lqr_rejects_indefinite_r_and_bad_shapes() {
    let a = DMatrix::from_element(1, 1, 1.0);
    let b = DMatrix::from_element(1, 1, 1.0);
    let q = DMatrix::from_element(1, 1, 1.0);
    assert!(lqr(&a, &b, &q, &DMatrix::from_element(1, 1, -1.0), None).is_err());
    assert!(lqr(&a, &b, &q, &DMatrix::identity(2, 2), None).is_err());
    let nan = DMatrix::from_element(1, 1, f64::NAN);
    assert!(lqr(&nan, &b, &q, &DMatrix::identity(1, 1), None).is_err());
}

#[test]
fn kalman_is_the_dual_and_stabilizes_the_estimator() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 9;
    let mut a = random(&mut rng, n, n);
    a[(0, 0)] += 1.5;
    let c = random(&mut rng, 4, n);
    let qn = DMatrix::identity(n, n);
    let rn = DMatrix::identity(4, 4) * 0.01;
    let (l, p) = kalman(&a, &c, &qn, &rn, None).unwrap();
    assert!(max_real_eig(&(&a - &l * &c)) < 0.0);
    let (k, x) = lqr(&a.transpose(), &c.transpose(), &qn, &rn, None).unwrap();
    assert!((&p - &x).norm() <= 1e-12 * x.norm());
    assert!((&l - k.transpose()).norm() <= 1e-12 * k.norm());
    let res = &a * &p + &p * a.transpose()
        - &p * c.transpose() * rn.clone().try_inverse().unwrap() * &c * &p
        + &qn;
    assert!(res.norm() <= 1e-9 * (1.0 + p.norm() * p.norm()));
}
