//! Plant figures of issue 2: derivative and RK4 step (spline tables vs the raw polynomial
//! fits as baseline), trim and linearization per point.
//!
//! Run: `cargo bench -p plant --bench plant`

use criterion::{criterion_group, criterion_main, Criterion};
use plant::linearize::linearize;
use plant::trim::{trim, TrimOptions};
use plant::{build_plant, AeroKind};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let tables = build_plant(AeroKind::Ghv, None).unwrap();
    let poly = build_plant(AeroKind::GhvPoly, None).unwrap();
    let t = trim(&tables, 6.0, 80_000.0, 200_000.0, &TrimOptions::default()).unwrap();
    let mut x = t.state;
    // Off-trim so no term is trivially zero.
    x[4] = 20.0;
    x[9] = 0.01;
    x[10] = -0.005;
    x[11] = 0.002;
    let u = [1.0, t.input[1], 0.5, t.input[3]];

    let mut g = c.benchmark_group("derivative");
    g.bench_function("spline_tables", |b| {
        b.iter(|| tables.derivative(black_box(&x), black_box(&u)))
    });
    g.bench_function("polynomial_fits_baseline", |b| {
        b.iter(|| poly.derivative(black_box(&x), black_box(&u)))
    });
    g.finish();

    let mut g = c.benchmark_group("rk4_step");
    g.bench_function("spline_tables", |b| {
        b.iter(|| {
            let mut s = x;
            tables.rk4_step(&mut s, black_box(&u), 1e-3);
            s
        })
    });
    g.bench_function("polynomial_fits_baseline", |b| {
        b.iter(|| {
            let mut s = x;
            poly.rk4_step(&mut s, black_box(&u), 1e-3);
            s
        })
    });
    g.finish();

    let mut g = c.benchmark_group("per_point");
    g.bench_function("trim_spline_tables", |b| {
        b.iter(|| {
            trim(
                &tables,
                black_box(6.3),
                84_000.0,
                190_000.0,
                &TrimOptions::default(),
            )
            .unwrap()
        })
    });
    g.bench_function("linearize_spline_tables", |b| {
        b.iter(|| linearize(&tables, black_box(&t.state), &t.input))
    });
    g.finish();
}

criterion_group!(plant_benches, benches);
criterion_main!(plant_benches);
