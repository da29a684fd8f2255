//! Gain schedule: artifact round trip and rejection, interpolation at and between nodes,
//! verification of the default weights on a reduced grid, Tustin stability, the controller.

use bus_schema::{health, InnerLoopRef, Measurement};
use controller::law::Controller;
use controller::registry::ScheduleSpec;
use controller::registry::{build_controller, Spec};
use controller::schedule::artifact::{self, decode, encode};
use controller::schedule::design::{build_schedule, BuildOptions};
use controller::schedule::verify::{verify, Summary, VerifyOptions};
use controller::schedule::weights::{default_weights, thesis_weights, Weights};
use controller::schedule::{Grid, HinfSchedule, Interpolator, Schedule, NK};
use nalgebra::{SMatrix, SVector};
use std::sync::OnceLock;

fn plant() -> &'static plant::Plant {
    static P: OnceLock<plant::Plant> = OnceLock::new();
    P.get_or_init(|| plant::build_plant(plant::AeroKind::Ghv, None).unwrap())
}

/// 3 x 3 x 3 grid over the Table 6 envelope.
fn small_grid() -> Grid {
    Grid::from_specs("4.9:7.1:1.1", "160000:230000:35000", "68000:92000:12000").unwrap()
}

fn schedule() -> &'static Schedule {
    static S: OnceLock<Schedule> = OnceLock::new();
    S.get_or_init(|| {
        build_schedule(
            plant(),
            &small_grid(),
            &default_weights(),
            &BuildOptions::default(),
        )
        .unwrap()
    })
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ghv-schedule-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn table6_has_4485_nodes() {
    let g = Grid::table6();
    assert_eq!(
        (g.mach.len(), g.weight_lb.len(), g.alt_ft.len()),
        (23, 15, 13)
    );
    assert_eq!(g.len(), 4485);
    assert_eq!(g.mach[1], 5.0);
    assert_eq!(*g.alt_ft.last().unwrap(), 92_000.0);
    assert!(Grid::from_specs("5:4:0.1", "1:2:1", "1:2:1")
        .unwrap_err()
        .to_string()
        .contains("--mach"));
}

#[test]
fn artifact_round_trips_and_rejects_bad_files() {
    let s = schedule();
    assert_eq!(s.nodes.len(), 27);
    let bytes = encode(s).unwrap();
    assert_eq!(&decode(&bytes, "x.bin").unwrap(), s);
    let p = tmp("round.bin");
    artifact::save(s, &p).unwrap();
    assert_eq!(&artifact::load(&p, Some(&s.input_hash)).unwrap(), s);
    let one_line = |e: String| {
        assert!(!e.contains('\n'), "{e}");
        assert!(e.contains("ghv design schedule --out"), "{e}");
        e
    };
    // Truncated.
    let e = decode(&bytes[..bytes.len() - 10], "t.bin")
        .unwrap_err()
        .to_string();
    assert!(one_line(e.clone()).contains("truncated"), "{e}");
    let e = decode(&bytes[..20], "t.bin").unwrap_err().to_string();
    assert!(one_line(e.clone()).contains("truncated"), "{e}");
    // Corrupt payload byte.
    let mut c = bytes.clone();
    let k = c.len() / 2;
    c[k] ^= 0x5a;
    let e = decode(&c, "c.bin").unwrap_err().to_string();
    assert!(one_line(e.clone()).contains("checksum"), "{e}");
    // Foreign file, other format version.
    let e = decode(
        b"PK\x03\x04 this is a zip file, not a schedule at all......",
        "z.bin",
    )
    .unwrap_err()
    .to_string();
    // A foreign file gets no `--out` hint: rebuilding over it would destroy someone's file.
    assert!(!e.contains('\n') && e.contains("bad magic"), "{e}");
    assert!(
        !e.contains("--out") && e.contains("ghv design schedule"),
        "{e}"
    );
    let mut v = bytes.clone();
    v[8] = 99;
    let e = decode(&v, "v.bin").unwrap_err().to_string();
    assert!(one_line(e.clone()).contains("format version 99"), "{e}");
    // Built from other inputs.
    let e = artifact::load(&p, Some(&[7u8; 32]))
        .unwrap_err()
        .to_string();
    assert!(one_line(e.clone()).contains("other inputs"), "{e}");
    let mut stale = s.clone();
    stale.input_hash[0] ^= 1;
    let ps = tmp("stale.bin");
    artifact::save(&stale, &ps).unwrap();
    let e = HinfSchedule::load(&ps, plant()).unwrap_err().to_string();
    assert!(one_line(e.clone()).contains("hash mismatch"), "{e}");
    // Missing file.
    let e = artifact::load(&tmp("missing.bin"), None)
        .unwrap_err()
        .to_string();
    assert!(one_line(e.clone()).contains("missing.bin"), "{e}");
    // A consistent payload with a wrong shape is refused too.
    let mut bad = s.clone();
    bad.nodes[3].ak.pop();
    let e = decode(&encode(&bad).unwrap(), "s.bin")
        .unwrap_err()
        .to_string();
    assert!(one_line(e.clone()).contains("node 3"), "{e}");
}

#[test]
fn interpolation_equals_nodes_and_is_smooth_between() {
    let s = schedule();
    let it = Interpolator::new(s).unwrap();
    for (i, n) in s.nodes.iter().enumerate() {
        let (m, p) = it.eval(n.point.0, n.point.1, n.point.2);
        assert_eq!(p.nearest, i);
        assert!(!p.clamped);
        let k = n.controller();
        let scale = k.a.amax().max(k.b.amax()).max(k.c.amax());
        for r in 0..NK {
            for c in 0..NK {
                assert!((m.a[(r, c)] - k.a[(r, c)]).abs() <= 1e-9 * scale);
            }
            for c in 0..4 {
                assert!((m.b[(r, c)] - k.b[(r, c)]).abs() <= 1e-9 * scale);
                assert!((m.c[(c, r)] - k.c[(c, r)]).abs() <= 1e-9 * scale);
            }
        }
        for c in 0..4 {
            assert!((m.trim_u[c] - n.trim_u[c]).abs() < 1e-9);
        }
    }
    // Along a fine Mach line the entries move by small steps (no jumps) and halving the
    // step halves the largest step (continuity, Lipschitz).
    let line = |n: usize| {
        let mut worst: f64 = 0.0;
        let mut prev = it.eval(4.9, 195_000.0, 80_000.0).0;
        for i in 1..=n {
            let m = 4.9 + 2.2 * i as f64 / n as f64;
            let cur = it.eval(m, 195_000.0, 80_000.0).0;
            worst = worst
                .max((cur.a - prev.a).amax())
                .max((cur.c - prev.c).amax());
            prev = cur;
        }
        worst
    };
    let (j1, j2) = (line(200), line(400));
    assert!(j2 < 0.6 * j1 && j2 > 0.4 * j1, "{j1} {j2}");
    // Outside the envelope the point is clamped and flagged.
    let (m, p) = it.eval(8.0, 100_000.0, 50_000.0);
    assert!(p.clamped);
    assert_eq!(p.at, [7.1, 160_000.0, 68_000.0]);
    assert_eq!(m, it.eval(7.1, 160_000.0, 68_000.0).0);
}

#[test]
fn verify_passes_on_the_default_weights() {
    let r = verify(
        plant(),
        schedule(),
        &VerifyOptions {
            off_node: 40,
            seed: 3,
            ..Default::default()
        },
    )
    .unwrap();
    let s = Summary::of(&r).unwrap();
    assert_eq!(s.counts, (27, 40));
    assert!(s.pass(), "{s}");
    assert!(s.worst_input.input_margin.0 >= 0.4 && s.worst_output.output_margin.0 >= 0.4);
}

#[test]
fn thesis_weights_stabilize_but_lack_input_margin() {
    let g = Grid::from_specs("6.0:6.0:0.1", "195000:195000:5000", "80000:80000:2000").unwrap();
    let s = build_schedule(plant(), &g, &thesis_weights(), &BuildOptions::default()).unwrap();
    let r = verify(
        plant(),
        &s,
        &VerifyOptions {
            off_node: 0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(r[0].stable());
    assert!(r[0].input_margin.0 < 0.05, "{:?}", r[0]);
    assert!(!r[0].pass());
}

#[test]
fn tustin_keeps_a_1000_rad_s_pole_stable_at_100_hz() {
    // Poles from -1e-3 to -1e3 rad/s plus a lightly damped pair.
    let mut a = SMatrix::<f64, NK, NK>::zeros();
    for i in 0..15 {
        a[(i, i)] = -(10f64.powf(-3.0 + 6.0 * i as f64 / 14.0));
    }
    a[(15, 15)] = -0.01;
    a[(16, 16)] = -0.01;
    a[(15, 16)] = 50.0;
    a[(16, 15)] = -50.0;
    let b = SMatrix::<f64, NK, 4>::from_fn(|i, j| ((i + j) % 3) as f64 - 1.0);
    let c = SMatrix::<f64, 4, NK>::from_fn(|i, j| ((i * j) % 5) as f64 * 0.1);
    let dt = 0.01;
    // Free response from a unit state decays (forward Euler would grow like 9^k).
    let mut x = SVector::<f64, NK>::repeat(1.0);
    let e = SVector::<f64, 4>::zeros();
    let x14 = |x: &SVector<f64, NK>| x[14].abs();
    for _ in 0..5 {
        HinfSchedule::tustin_step(&a, &b, &c, &mut x, &e, dt).unwrap();
    }
    // The -1000 rad/s mode maps to (1 - 5)/(1 + 5) = -2/3 per step.
    assert!(
        (x14(&x) - (2.0f64 / 3.0).powi(5)).abs() < 1e-12,
        "{}",
        x14(&x)
    );
    for _ in 0..20_000 {
        HinfSchedule::tustin_step(&a, &b, &c, &mut x, &e, dt).unwrap();
    }
    assert!(x.amax() < 1e-6 + 0.82, "{}", x.amax()); // slowest pole -1e-3: e^-0.2
                                                     // Step response converges to the DC gain -C A^-1 B.
    let mut x = SVector::<f64, NK>::zeros();
    let e = SVector::<f64, 4>::new(1.0, 0.0, 0.0, 0.0);
    let fast = {
        let mut a2 = a;
        a2[(15, 15)] = -1.0; // keep the horizon short: slowest pole -1 rad/s after this
        a2[(16, 16)] = -1.0;
        for i in 1..15 {
            a2[(i, i)] = a2[(i, i)].min(-1.0);
        }
        a2
    };
    let mut u = SVector::<f64, 4>::zeros();
    for _ in 0..5000 {
        u = HinfSchedule::tustin_step(&fast, &b, &c, &mut x, &e, dt).unwrap();
    }
    let dc = -(c * fast.try_inverse().unwrap() * b) * e;
    assert!((u - dc).amax() < 1e-6 * (1.0 + dc.amax()), "{u} {dc}");
}

fn trim_measurement(s: &Schedule, node: usize) -> (Measurement, InnerLoopRef) {
    let n = &s.nodes[node];
    let t = plant::trim::trim(
        plant(),
        n.point.0,
        n.point.2,
        n.point.1,
        &Default::default(),
    )
    .unwrap();
    let x = t.state;
    let y = plant().outputs(&x);
    let m = Measurement {
        alt_ft: x[plant::eom::ix::ALT],
        u_fps: x[plant::eom::ix::U],
        w_fps: x[plant::eom::ix::W],
        theta_rad: x[plant::eom::ix::THETA],
        weight_lb: x[plant::eom::ix::WEIGHT],
        phi_rad: y[0],
        beta_rad: y[2],
        mach: y[3],
        ..Default::default()
    };
    let r = InnerLoopRef {
        phi_ref_rad: y[0],
        theta_ref_rad: y[1],
        beta_ref_rad: y[2],
        mach_ref: y[3],
        ..Default::default()
    };
    (m, r)
}

#[test]
fn controller_holds_trim_flags_clamping_and_survives_nan() {
    let s = schedule();
    let p = tmp("ctrl.bin");
    artifact::save(s, &p).unwrap();
    let spec = ScheduleSpec {
        path: p.clone(),
        weights: None,
        every_ticks: 1,
    };
    let mut c = spec.build(plant()).unwrap();
    assert_eq!(c.name(), "hinf-schedule");
    let node = 13; // the centre node
    let (m, r) = trim_measurement(s, node);
    let cmd = c.step(&m, &r, 0.01);
    let n = &s.nodes[node];
    assert!(
        (cmd.elevator_deg - n.trim_u[1]).abs() < 1e-6,
        "{} {}",
        cmd.elevator_deg,
        n.trim_u[1]
    );
    assert!((cmd.equivalence_ratio - n.trim_u[3]).abs() < 1e-6);
    let st = c.status();
    assert_eq!(st.sched_index, node as u64);
    assert_eq!(st.health, health::OK);
    assert!((st.sched_mach - n.point.0).abs() < 1e-9);
    assert_eq!(st.sched_clamped, 0);
    assert!(st.nearest_gamma > 0.0 && st.nearest_gamma.is_finite());
    // A pitch error moves the elevator.
    let mut r2 = r;
    r2.theta_ref_rad += 0.01;
    let mut moved = false;
    for _ in 0..10 {
        let k = c.step(&m, &r2, 0.01);
        moved |= (k.elevator_deg - n.trim_u[1]).abs() > 1e-4;
    }
    assert!(moved);
    // Outside the envelope: clamped, DEGRADED.
    let mut far = m;
    far.mach = 9.0;
    c.step(&far, &r, 0.01);
    let st = c.status();
    assert_eq!(st.health, health::DEGRADED);
    assert_eq!(st.sched_mach, 7.1);
    assert_eq!(st.sched_clamped, 1);
    // NaN measurement: FAILED, finite command within limits.
    let mut bad = m;
    bad.theta_rad = f64::NAN;
    let k = c.step(&bad, &r, 0.01);
    assert_eq!(c.status().health, health::FAILED);
    assert!(k.elevator_deg.is_finite() && k.equivalence_ratio.is_finite());
    // Unknown names still list both controllers.
    let e = build_controller("nope", plant()).err().unwrap().to_string();
    assert!(
        e.contains("hinf-schedule") && e.contains("lqr-point"),
        "{e}"
    );
}

#[test]
fn gains_between_schedule_evaluations_are_predicted_from_the_last_two() {
    let s = schedule();
    let it = Interpolator::new(s).unwrap();
    let mut exact = HinfSchedule::new(s, plant()).unwrap();
    let mut every3 = HinfSchedule::new(s, plant()).unwrap();
    every3.set_schedule_every_ticks(3);
    let (m0, r) = trim_measurement(s, 13);
    // Climbing, accelerating and burning fuel: every entry moves from tick to tick.
    let at = |k: u64| Measurement {
        seq: k,
        mach: m0.mach + 0.004 * k as f64,
        weight_lb: m0.weight_lb - 40.0 * k as f64,
        alt_ft: m0.alt_ft + 30.0 * k as f64,
        ..m0
    };
    let mut evals: Vec<(u64, controller::schedule::NodeMatrices)> = Vec::new();
    let (mut predicted, mut held) = (0.0f64, 0.0f64);
    for k in 0..14 {
        let m = at(k);
        exact.step(&m, &r, 0.01);
        every3.step(&m, &r, 0.01);
        let truth = it.eval(m.mach, m.weight_lb, m.alt_ft).0;
        assert_eq!(
            *exact.gains(),
            truth,
            "every tick flies the schedule itself"
        );
        let g = *every3.gains();
        if k % 3 == 0 {
            assert_eq!(g, truth, "tick {k} evaluates the schedule");
            evals.push((k, truth));
            continue;
        }
        let [.., (p_seq, p), (c_seq, c)] = evals[..] else {
            assert_eq!(g, evals[0].1, "tick {k}: held until a second evaluation");
            continue;
        };
        let f = (k - c_seq) as f64 / (c_seq - p_seq) as f64;
        let line = |c: f64, p: f64| c + (c - p) * f;
        for i in 0..NK {
            for j in 0..NK {
                assert_eq!(g.a[(i, j)], line(c.a[(i, j)], p.a[(i, j)]), "tick {k}");
            }
            for j in 0..4 {
                assert_eq!(g.b[(i, j)], line(c.b[(i, j)], p.b[(i, j)]), "tick {k}");
                assert_eq!(g.c[(j, i)], line(c.c[(j, i)], p.c[(j, i)]), "tick {k}");
            }
        }
        for j in 0..4 {
            assert_eq!(g.trim_u[j], line(c.trim_u[j], p.trim_u[j]), "tick {k}");
        }
        predicted = predicted.max((g.a - truth.a).amax());
        held = held.max((c.a - truth.a).amax());
    }
    // The prediction's error is second order in the update interval, holding's first.
    assert!(
        held > 0.0 && predicted < 0.01 * held,
        "prediction error {predicted:e} against holding's {held:e}"
    );
    // A gap in the sequence (a restarted or late controller) evaluates at once.
    every3.step(&at(20), &r, 0.01);
    let m = at(20);
    assert_eq!(*every3.gains(), it.eval(m.mach, m.weight_lb, m.alt_ft).0);
}

#[test]
fn weights_files_are_valid_and_errors_name_the_field() {
    for f in ["default.toml", "thesis.toml"] {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/weights")
            .join(f);
        Weights::load(&p).unwrap();
    }
    let mut t = controller::schedule::weights::DEFAULT_WEIGHTS_TOML.to_string();
    t = t.replacen("gain = 0.5, zero = 2.0", "gain = 0.5, zero = 0.0001", 1);
    let e = Weights::from_toml(&t, "w.toml").unwrap_err().to_string();
    assert!(e.contains("w.toml") && e.contains("channels[0].w1"), "{e}");
    let t = controller::schedule::weights::DEFAULT_WEIGHTS_TOML
        .replace("input_weight", "#input_weight");
    let e = Weights::from_toml(&t, "w.toml").unwrap_err().to_string();
    assert!(e.contains("input_weight"), "{e}");
    let e = Weights::from_toml("name = 3", "w.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("weights: w.toml:") && !e.contains('\n'),
        "{e}"
    );
}

#[test]
fn weight_search_is_reproducible() {
    use controller::schedule::search::{candidate, SearchBounds};
    let b = SearchBounds::default();
    let base = default_weights();
    let a = candidate(&base, &b, 5, 17);
    assert_eq!(a, candidate(&base, &b, 5, 17));
    assert_ne!(a, candidate(&base, &b, 5, 18));
    a.validate("candidate").unwrap();
}
