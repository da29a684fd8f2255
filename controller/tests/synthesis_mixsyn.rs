//! The eq. 5-5 augmentation against its transfer-matrix definition.

use controller::synthesis::case::HinfCase;
use controller::synthesis::{diag_weight, mixsyn, StateSpace, Tf};
use nalgebra::{Complex, DMatrix};
use std::path::PathBuf;

fn case(name: &str) -> HinfCase {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/hinf-cases"
    ));
    HinfCase::from_path(&dir.join(format!("{name}.json"))).unwrap()
}

#[test]
fn generalized_plant_matches_its_definition() {
    // P = [W1, -W1 G; 0, W2; 0, W3 G; I, -G] (e = w - G u, y = e).
    for name in ["p2_mimo_skogestad", "p5_strictly_proper_w1"] {
        let c = case(name);
        let mut g = c.g.clone();
        g.d = DMatrix::from_fn(g.noutputs(), g.ninputs(), |i, j| 0.1 * (i + 2 * j) as f64);
        let w1 = diag_weight(&c.w1).unwrap();
        let w2 = diag_weight(&c.w2).unwrap();
        let w3 = diag_weight(&c.w3).unwrap();
        let gp = mixsyn(&g, &w1, &w2, &w3).unwrap();
        assert_eq!(
            gp.p.nstates(),
            g.nstates() + w1.nstates() + w2.nstates() + w3.nstates()
        );
        for w in [0.0, 0.03, 0.7, 11.0] {
            let s = Complex::new(0.0, w);
            let (gs, w1s, w2s, w3s) = (
                g.freqresp(s).unwrap(),
                w1.freqresp(s).unwrap(),
                w2.freqresp(s).unwrap(),
                w3.freqresp(s).unwrap(),
            );
            let (ny, nu) = (g.noutputs(), g.ninputs());
            let mut want = DMatrix::<Complex<f64>>::zeros(3 * ny + nu, ny + nu);
            want.view_mut((0, 0), (ny, ny)).copy_from(&w1s);
            want.view_mut((0, ny), (ny, nu)).copy_from(&(-(&w1s * &gs)));
            want.view_mut((ny, ny), (nu, nu)).copy_from(&w2s);
            want.view_mut((ny + nu, ny), (ny, nu))
                .copy_from(&(&w3s * &gs));
            want.view_mut((2 * ny + nu, 0), (ny, ny))
                .fill_with_identity();
            want.view_mut((2 * ny + nu, ny), (ny, nu))
                .copy_from(&(-&gs));
            let got = gp.p.freqresp(s).unwrap();
            let err = (&got - &want).norm() / want.norm();
            assert!(err < 1e-12, "{name} at w = {w}: {err:e}");
        }
    }
}

#[test]
fn first_order_weight_realization_follows_the_case_convention() {
    // (b1 s + b0)/(a1 s + a0): A = -a0/a1, B = 1, C = (b0 - b1 a0/a1)/a1, D = b1/a1.
    let (b1, b0, a1, a0) = (1.0, 50.0, 0.005, 100.0);
    let s = Tf::new(vec![b1, b0], vec![a1, a0]).to_ss().unwrap();
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.abs().max(1.0);
    assert!(close(s.a[(0, 0)], -a0 / a1));
    assert!(close(s.b[(0, 0)], 1.0));
    assert!(close(s.c[(0, 0)], (b0 - b1 * a0 / a1) / a1));
    assert!(close(s.d[(0, 0)], b1 / a1));
    // Static and strictly proper weights, leading zeros, improper and zero denominators.
    assert_eq!(Tf::new(vec![0.2], vec![1.0]).to_ss().unwrap().nstates(), 0);
    assert_eq!(
        Tf::new(vec![0.0, 0.5], vec![1.0, 0.01]).to_ss().unwrap().d[(0, 0)],
        0.0
    );
    assert!(Tf::new(vec![1.0, 0.0, 0.0], vec![1.0, 1.0])
        .to_ss()
        .is_err());
    assert!(Tf::new(vec![1.0], vec![0.0]).to_ss().is_err());
    // Second order: 1/(s^2 + 0.2 s + 1) has |G(j1)| = 5.
    let s2: StateSpace = Tf::new(vec![1.0], vec![1.0, 0.2, 1.0]).to_ss().unwrap();
    let r = s2.freqresp(Complex::new(0.0, 1.0)).unwrap()[(0, 0)];
    assert!((r.norm() - 5.0).abs() < 1e-12);
}
