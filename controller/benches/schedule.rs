//! Gain-schedule timings: per-node design and synthesis (three-block thesis weights and the
//! input-channel default), controller tick (interpolation + Tustin + update), artifact load.
//!
//! The tick and load benches use `$GHV_SCHEDULE` or `runs/schedule/ghv_schedule.bin` when it
//! is a current artifact (the full Table 6 grid), otherwise a 5x5x5 schedule built here.
//! The full-grid build time is measured by `ghv design schedule` (docs/bench/schedule.md).

use bus_schema::{InnerLoopRef, Measurement};
use controller::law::Controller;
use controller::schedule::artifact;
use controller::schedule::design::{
    build_schedule, design_model, gamma_opt, generalized_plant, synthesize_at, BuildOptions,
};
use controller::schedule::weights::{default_weights, thesis_weights};
use controller::schedule::{Grid, HinfSchedule, Interpolator, NodeMatrices};
use controller::synthesis::{hinf_norm, lft_lower};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::SVector;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let plant = plant::build_plant(plant::AeroKind::Ghv, None).expect("plant");
    let node = (6.0, 195_000.0, 80_000.0);
    for (label, w) in [("thesis", thesis_weights()), ("default", default_weights())] {
        let dm = design_model(&plant, node.0, node.1, node.2, &w, None).expect("design model");
        let gp = generalized_plant(&dm.g, &w).expect("plant");
        let g = gamma_opt(&gp, 1e-3).expect("gamma");
        let k = synthesize_at(&gp, 1.05 * g).expect("controller");
        let cl = lft_lower(&gp.p, &k, gp.nmeas, gp.ncon).expect("loop");
        eprintln!(
            "{label}: node M {} / {} lb / {} ft: gamma_opt {g:.6}, ||Tzw|| at 1.05 gamma_opt = {:.6}",
            node.0,
            node.1,
            node.2,
            hinf_norm(&cl).unwrap_or(f64::NAN)
        );
        c.bench_function(&format!("node_trim_linearize_reduce_{label}"), |b| {
            b.iter(|| design_model(&plant, black_box(node.0), node.1, node.2, &w, None).unwrap())
        });
        c.bench_function(&format!("node_gamma_opt_bisection_{label}"), |b| {
            b.iter(|| gamma_opt(black_box(&gp), 1e-3).unwrap())
        });
        c.bench_function(&format!("node_fixed_gamma_controller_{label}"), |b| {
            b.iter(|| synthesize_at(black_box(&gp), 1.05 * g).unwrap())
        });
    }
    let path = std::env::var_os("GHV_SCHEDULE")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| "../runs/schedule/ghv_schedule.bin".into());
    let s = match artifact::load(&path, None) {
        Ok(s) if artifact::is_current(&s) => {
            eprintln!(
                "tick/load benches on {} ({} nodes)",
                path.display(),
                s.nodes.len()
            );
            s
        }
        _ => {
            let g = Grid::from_specs("4.9:7.1:0.55", "160000:230000:17500", "68000:92000:6000")
                .expect("grid");
            eprintln!(
                "{} missing or stale: tick/load benches on a 5x5x5 schedule",
                path.display()
            );
            build_schedule(&plant, &g, &default_weights(), &BuildOptions::default())
                .expect("schedule")
        }
    };
    let bytes = artifact::encode(&s).expect("encode");
    eprintln!(
        "artifact: {} bytes for {} nodes",
        bytes.len(),
        s.nodes.len()
    );
    c.bench_function("artifact_decode", |b| {
        b.iter(|| artifact::decode(black_box(&bytes), "bench").unwrap())
    });
    c.bench_function("artifact_decode_and_splines", |b| {
        b.iter(|| {
            Interpolator::new(&artifact::decode(black_box(&bytes), "bench").unwrap()).unwrap()
        })
    });
    let it = Interpolator::new(&s).expect("splines");
    let mut m = NodeMatrices::default();
    c.bench_function("tick_interpolation_433_splines", |b| {
        b.iter(|| it.eval_into(black_box(6.03), 197_000.0, 81_000.0, &mut m))
    });
    let mut x = SVector::<f64, 17>::zeros();
    let e = SVector::<f64, 4>::new(1e-3, 0.0, 0.0, 0.0);
    c.bench_function("tick_tustin_step", |b| {
        b.iter(|| HinfSchedule::tustin_step(&m.a, &m.b, &m.c, &mut x, black_box(&e), 0.01))
    });
    let mut ctrl = HinfSchedule::new(&s, &plant).expect("controller");
    let t =
        plant::trim::trim(&plant, 6.03, 81_000.0, 197_000.0, &Default::default()).expect("trim");
    let y = plant.outputs(&t.state);
    let meas = Measurement {
        alt_ft: t.state[plant::eom::ix::ALT],
        u_fps: t.state[plant::eom::ix::U],
        w_fps: t.state[plant::eom::ix::W],
        theta_rad: y[1],
        weight_lb: 197_000.0,
        mach: y[3],
        ..Default::default()
    };
    let r = InnerLoopRef {
        theta_ref_rad: y[1] + 1e-3,
        mach_ref: y[3],
        ..Default::default()
    };
    c.bench_function("tick_full_controller_step", |b| {
        b.iter(|| ctrl.step(black_box(&meas), &r, 0.01))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
