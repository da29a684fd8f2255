//! Synthesis timings on the 17-state, 4x4 mixed-sensitivity benchmark plant.

use controller::synthesis::case::aircraft_like_case;
use controller::synthesis::{hinf_norm, hinfsyn, hinfsyn_gamma, lft_lower, HinfOptions};
use criterion::{criterion_group, criterion_main, Criterion};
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
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
