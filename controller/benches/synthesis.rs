//! Synthesis timings on the 17-state, 4x4 mixed-sensitivity benchmark plant.

use controller::synthesis::case::aircraft_like_case;
use controller::synthesis::linalg::{eigenvalues, eigenvalues_nalgebra};
use controller::synthesis::{hinf_norm, hinfsyn, hinfsyn_gamma, lft_lower, HinfOptions};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let gp = aircraft_like_case(1).generalized_plant().expect("plant");
    assert_eq!(gp.p.nstates(), 17);
    let opts = HinfOptions::default();
    let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts).expect("synthesis");
    let (lo, hi) = (0.9 * sol.gamma_opt_estimate, 1.1 * sol.gamma_opt_estimate);
    eprintln!(
        "benchmark plant: gamma_opt ~ {:.6}, {} gamma tests cold",
        sol.gamma_opt_estimate, sol.gamma_tests
    );
    c.bench_function("hinfsyn_full_17state_cold", |b| {
        b.iter(|| hinfsyn(black_box(&gp.p), gp.nmeas, gp.ncon, &opts).unwrap())
    });
    let warm = HinfOptions {
        warm_bracket: Some((lo, hi)),
        ..HinfOptions::default()
    };
    c.bench_function("hinfsyn_full_17state_warm10pct", |b| {
        b.iter(|| hinfsyn(black_box(&gp.p), gp.nmeas, gp.ncon, &warm).unwrap())
    });
    let g_fixed = sol.gamma;
    c.bench_function("hinfsyn_fixed_gamma_17state", |b| {
        b.iter(|| hinfsyn_gamma(black_box(&gp.p), gp.nmeas, gp.ncon, g_fixed, &opts).unwrap())
    });
    let cl = lft_lower(&gp.p, &sol.k, gp.nmeas, gp.ncon).unwrap();
    c.bench_function("hinf_norm_closed_loop_34state", |b| {
        b.iter(|| hinf_norm(black_box(&cl)).unwrap())
    });

    // The eigenvalue path (faer's QR after balancing) against the nalgebra Schur it replaced,
    // on the matrices a synthesis decomposes: A - G X (17), the 34 x 34 X Hamiltonian and the
    // closed loop, and the 68 x 68 norm Hamiltonian of the closed loop.
    let (n, m1) = (gp.p.nstates(), gp.p.ninputs() - gp.ncon);
    let p1 = gp.p.noutputs() - gp.nmeas;
    let g = sol.gamma;
    let b1 = gp.p.b.columns(0, m1).into_owned();
    let b2 = gp.p.b.columns(m1, gp.ncon).into_owned();
    let c1 = gp.p.c.rows(0, p1).into_owned();
    let gx = &b2 * b2.transpose() - &b1 * b1.transpose() / (g * g);
    let ham = |a: &DMatrix<f64>, gg: &DMatrix<f64>, q: &DMatrix<f64>| {
        let n = a.nrows();
        let mut h = DMatrix::zeros(2 * n, 2 * n);
        h.view_mut((0, 0), (n, n)).copy_from(a);
        h.view_mut((0, n), (n, n)).copy_from(&-gg);
        h.view_mut((n, 0), (n, n)).copy_from(&-q);
        h.view_mut((n, n), (n, n)).copy_from(&-a.transpose());
        h
    };
    let hx = ham(&gp.p.a, &gx, &(c1.transpose() * &c1));
    let acl_x = &gp.p.a - &gx * &sol.x;
    let gn = 1.01 * hinf_norm(&cl).unwrap();
    let hn = ham(
        &cl.a,
        &(-(&cl.b * cl.b.transpose()) / gn),
        &((cl.c.transpose() * &cl.c) / gn),
    );
    assert_eq!(
        (acl_x.nrows(), hx.nrows(), cl.a.nrows(), hn.nrows()),
        (n, 2 * n, 2 * n, 4 * n)
    );
    for (name, m) in [
        ("a_minus_gx_17", &acl_x),
        ("x_hamiltonian_34", &hx),
        ("closed_loop_34", &cl.a),
        ("norm_hamiltonian_68", &hn),
    ] {
        c.bench_function(&format!("eigenvalues_faer_{name}"), |b| {
            b.iter(|| eigenvalues(black_box(m)).unwrap())
        });
        if eigenvalues_nalgebra(m).is_some() {
            c.bench_function(&format!("eigenvalues_nalgebra_{name}"), |b| {
                b.iter(|| eigenvalues_nalgebra(black_box(m)).unwrap())
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
