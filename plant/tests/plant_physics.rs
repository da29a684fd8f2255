//! Behaviour of the plant that users and the controller design rely on.

use plant::aero::poly::AeroPolynomials;
use plant::aero::tables::{AeroTables, TableGrid};
use plant::aero::{AeroInput, Coef, Surface};
use plant::eom::{body_to_ned, ix, PlantOptions};
use plant::linearize::{eigenvalues, linearize};
use plant::model::DEFAULT_POLYNOMIALS_JSON;
use plant::trim::{trim, TrimOptions};
use plant::units::G0_FTPS2;
use plant::{build_plant, AeroKind, Plant, State};

fn ghv() -> Plant {
    build_plant(AeroKind::Ghv, None).unwrap()
}

fn polys() -> AeroPolynomials {
    AeroPolynomials::from_json(DEFAULT_POLYNOMIALS_JSON, "aero_polynomials.json").unwrap()
}

#[test]
fn frame_transforms_are_orthonormal_rotations() {
    for &(phi, theta, psi) in &[
        (0.3, -0.2, 1.1),
        (-2.0, 1.2, -3.0),
        (0.0, 0.0, 0.0),
        (1.5, -1.4, 2.5),
    ] {
        let c = body_to_ned(phi, theta, psi);
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| c[i][k] * c[j][k]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-14, "rows {i},{j}: {dot}");
            }
        }
        let det = c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1])
            - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
            + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0]);
        assert!((det - 1.0).abs() < 1e-14);
    }
}

fn unpowered_unaerodynamic() -> Plant {
    let mut p = ghv();
    p.options = PlantOptions {
        aero: false,
        propulsion: false,
    };
    p
}

fn tumbling_state() -> State {
    let mut x = [0.0; 13];
    x[ix::ALT] = 80_000.0;
    x[ix::U] = 5_000.0;
    x[ix::V] = 300.0;
    x[ix::W] = -200.0;
    x[ix::PHI] = 0.2;
    x[ix::THETA] = 0.1;
    x[ix::PSI] = -0.4;
    x[ix::P] = 0.3;
    x[ix::Q] = -0.2;
    x[ix::R] = 0.25;
    x[ix::WEIGHT] = 200_000.0;
    x
}

#[test]
fn mechanical_energy_is_conserved_without_aero_and_thrust() {
    let p = unpowered_unaerodynamic();
    let mut x = tumbling_state();
    let energy = |x: &State| {
        let m = x[ix::WEIGHT] / G0_FTPS2;
        let mp = p.mass_properties(x[ix::WEIGHT]);
        0.5 * m * (x[ix::U].powi(2) + x[ix::V].powi(2) + x[ix::W].powi(2))
            + 0.5
                * (mp.ixx_slug_ft2 * x[ix::P].powi(2)
                    + mp.iyy_slug_ft2 * x[ix::Q].powi(2)
                    + mp.izz_slug_ft2 * x[ix::R].powi(2))
            + m * G0_FTPS2 * x[ix::ALT]
    };
    let e0 = energy(&x);
    let u = [0.0; 4];
    // 60 s at the plant's 1 kHz integration rate.
    for _ in 0..60_000 {
        p.rk4_step(&mut x, &u, 1e-3);
    }
    let rel = (energy(&x) - e0).abs() / e0;
    assert!(rel < 1e-9, "relative energy drift {rel:e} over 60 s");
    assert_eq!(
        x[ix::WEIGHT],
        200_000.0,
        "no fuel burnt with propulsion off"
    );
}

#[test]
fn torque_free_rigid_body_conserves_angular_momentum() {
    let p = unpowered_unaerodynamic();
    let mut x = tumbling_state();
    let h_inertial = |x: &State| {
        let mp = p.mass_properties(x[ix::WEIGHT]);
        let hb = [
            mp.ixx_slug_ft2 * x[ix::P],
            mp.iyy_slug_ft2 * x[ix::Q],
            mp.izz_slug_ft2 * x[ix::R],
        ];
        let c = body_to_ned(x[ix::PHI], x[ix::THETA], x[ix::PSI]);
        [0, 1, 2].map(|i| (0..3).map(|k| c[i][k] * hb[k]).sum::<f64>())
    };
    let h0 = h_inertial(&x);
    let n0 = h0.iter().map(|v| v * v).sum::<f64>().sqrt();
    for _ in 0..20_000 {
        p.rk4_step(&mut x, &[0.0; 4], 1e-3);
    }
    let h1 = h_inertial(&x);
    let err = (0..3).map(|i| (h1[i] - h0[i]).powi(2)).sum::<f64>().sqrt() / n0;
    assert!(err < 1e-8, "angular momentum drift {err:e}");
}

#[test]
fn spline_tables_match_the_polynomial_fits_off_grid() {
    let p = polys();
    let t = AeroTables::from_polynomials(&p, &TableGrid::default_grid()).unwrap();
    let mut worst: (f64, &str, f64, f64, f64) = (0.0, "", 0.0, 0.0, 0.0);
    // Off-grid points inside the fits' validity box, away from the M 3.9-4.1 regime blend
    // (a kink there by construction of the blend), over the Mach range the product flies.
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..3000 {
        let mach = 4.3 + rnd() * (12.0 - 4.3);
        let alpha = rnd() * 12.0;
        let delta = -20.0 + rnd() * 40.0;
        let inp = AeroInput {
            mach,
            alpha_deg: alpha,
            left_elevon_deg: delta,
            right_elevon_deg: delta,
            rudder_data_deg: delta,
            ..Default::default()
        };
        let exact = p.components(&inp);
        for c in Coef::ALL {
            let spline = t.component(c, &inp);
            // Relative to the coefficient's magnitude at this Mach over the box, so that
            // coefficients crossing zero are judged on their scale, not on the crossing.
            let scale = coefficient_scale(&p, c, mach);
            let rel = (spline - exact[c.index()]).abs() / scale;
            if rel > worst.0 {
                worst = (rel, c.name(), mach, alpha, delta);
            }
            if rel > 1e-4 && std::env::var("SPLINE_DEBUG").is_ok() {
                eprintln!(
                    "{} M{mach:.2} a{alpha:.2} d{delta:.1} rel {rel:.2e}",
                    c.name()
                );
            }
        }
    }
    assert!(worst.0 < 1e-3, "worst relative spline error {:?}", worst);
}

fn coefficient_scale(p: &AeroPolynomials, c: Coef, mach: f64) -> f64 {
    let mut s: f64 = 0.0;
    for a in [0.0, 3.0, 6.0, 9.0, 12.0] {
        for d in [-20.0, -10.0, 0.0, 10.0, 20.0] {
            let d = if c.surface() == Surface::None { 0.0 } else { d };
            s = s.max(p.component(c, mach, a, d).abs());
        }
    }
    s.max(1e-12)
}

#[test]
fn shipped_csv_tables_equal_the_sampled_fits() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/vehicle/ghv/aero");
    for (name, text) in AeroTables::csv_from_polynomials(&polys(), &TableGrid::default_grid()) {
        let on_disk = std::fs::read_to_string(format!("{dir}/{name}")).unwrap();
        assert!(
            on_disk == text,
            "{name} is stale: run `ghv vehicle tables --out configs/vehicle/ghv/aero`"
        );
    }
    // And the loader reads them back into the same model the binary embeds.
    let from_disk = AeroTables::load_dir(std::path::Path::new(dir)).unwrap();
    let embedded = AeroTables::from_polynomials(&polys(), &TableGrid::default_grid()).unwrap();
    let inp = AeroInput {
        mach: 6.3,
        alpha_deg: 2.7,
        beta_rad: 0.01,
        left_elevon_deg: -7.0,
        right_elevon_deg: -9.0,
        rudder_data_deg: 3.0,
        ..Default::default()
    };
    assert_eq!(from_disk.coefficients(&inp), embedded.coefficients(&inp));
    // Every table, coefficient for coefficient (the files hold the fits sampled one
    // component at a time; the embedded tables sample all 28 per evaluation).
    assert!(
        from_disk == embedded,
        "embedded tables differ from the shipped files"
    );
}

#[test]
fn positive_rudder_yaws_the_nose_right() {
    let p = ghv();
    let t = trim(&p, 6.0, 80_000.0, 200_000.0, &TrimOptions::default()).unwrap();
    let mut u = t.input;
    u[2] = 5.0; // rudder trailing edge right
    let (xd, d) = p.derivative(&t.state, &u);
    assert!(d.coefficients.cn > 0.0, "Cn {}", d.coefficients.cn);
    assert!(xd[ix::R] > 0.0, "rdot {}", xd[ix::R]);
    // Trailing edge right pushes the tail left: negative side force.
    assert!(d.coefficients.cy < 0.0, "CY {}", d.coefficients.cy);
}

#[test]
fn trim_converges_at_the_corners_and_centre_of_the_schedule_box() {
    let p = ghv();
    let mut count = 0;
    for mach in [4.9, 6.0, 7.1] {
        for weight in [160_000.0, 195_000.0, 230_000.0] {
            for alt in [68_000.0, 80_000.0, 92_000.0] {
                let t = trim(&p, mach, alt, weight, &TrimOptions::default())
                    .unwrap_or_else(|e| panic!("M {mach} W {weight} h {alt}: {e}"));
                assert!(t.residual_norm < 1e-8, "residual {}", t.residual_norm);
                let (xd, d) = p.derivative(&t.state, &t.input);
                assert!((d.mach - mach).abs() < 1e-9 && d.beta_rad == 0.0);
                assert!(xd[ix::ALT].abs() < 1e-8 && xd[ix::Q].abs() < 1e-8);
                assert!(
                    t.input[1] < 0.0 && t.input[1] > -25.0,
                    "elevator {}",
                    t.input[1]
                );
                assert!(t.input[3] > 0.0 && t.input[3] < 2.0, "ER {}", t.input[3]);
                count += 1;
            }
        }
    }
    assert_eq!(count, 27);
}

#[test]
fn untrimmable_points_are_reported_not_returned() {
    let p = ghv();
    // Far too heavy for the dynamic pressure at Mach 2.5, 90,000 ft: alpha leaves the data.
    let e = trim(&p, 2.5, 90_000.0, 230_000.0, &TrimOptions::default()).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("cannot trim"), "{s}");
    assert!(trim(&p, f64::NAN, 80_000.0, 200_000.0, &TrimOptions::default()).is_err());
    assert!(trim(&p, 6.0, 80_000.0, 100_000.0, &TrimOptions::default()).is_err());
}

#[test]
fn linearization_matches_the_analytic_kinematics() {
    let p = ghv();
    let t = trim(&p, 6.0, 80_000.0, 200_000.0, &TrimOptions::default()).unwrap();
    let mut x = t.state;
    // A non-level, rotating point so that every kinematic term is exercised.
    x[ix::PHI] = 0.2;
    x[ix::PSI] = 0.7;
    x[ix::P] = 0.01;
    x[ix::Q] = 0.02;
    x[ix::R] = -0.015;
    x[ix::V] = 40.0;
    let lin = linearize(&p, &x, &t.input);
    let (u, v, w) = (x[ix::U], x[ix::V], x[ix::W]);
    let (sf, cf) = x[ix::PHI].sin_cos();
    let (st, ct) = x[ix::THETA].sin_cos();
    let (q, r) = (x[ix::Q], x[ix::R]);
    let checks = [
        // hdot = u st - v sf ct - w cf ct
        ((ix::ALT, ix::U), st),
        ((ix::ALT, ix::V), -sf * ct),
        ((ix::ALT, ix::W), -cf * ct),
        ((ix::ALT, ix::THETA), u * ct + v * sf * st + w * cf * st),
        ((ix::ALT, ix::PHI), -v * cf * ct + w * sf * ct),
        // thetadot = q cf - r sf
        ((ix::THETA, ix::Q), cf),
        ((ix::THETA, ix::R), -sf),
        ((ix::THETA, ix::PHI), -q * sf - r * cf),
        // phidot = p + tan(theta) (q sf + r cf)
        ((ix::PHI, ix::P), 1.0),
        ((ix::PHI, ix::Q), st / ct * sf),
        ((ix::PHI, ix::THETA), (q * sf + r * cf) / (ct * ct)),
        // psidot = (q sf + r cf) / ct
        ((ix::PSI, ix::R), cf / ct),
        ((ix::PSI, ix::THETA), (q * sf + r * cf) * st / (ct * ct)),
    ];
    for ((i, j), want) in checks {
        let got = lin.a[(i, j)];
        let tol = 1e-6 * (1.0 + want.abs());
        assert!(
            (got - want).abs() < tol,
            "A[{i},{j}] = {got}, analytic {want}"
        );
    }
    // Output matrix: beta = asin(v/V) so dbeta/dv = 1/(V cos beta) at v; dmach/du = u/(V a).
    let vt = (u * u + v * v + w * w).sqrt();
    let a = p.atmosphere.at(x[ix::ALT]).sound_speed_fps;
    let cb = (1.0 - (v / vt).powi(2)).sqrt();
    let dbeta_dv = (1.0 / vt - v * v / vt.powi(3)) / cb;
    assert!((lin.c[(2, ix::V)] - dbeta_dv).abs() < 1e-9);
    assert!((lin.c[(3, ix::U)] - u / (vt * a)).abs() < 1e-12);
    assert_eq!(lin.c[(0, ix::PHI)], 1.0);
}

#[test]
fn stengel_validation_reproduces_table_3() {
    let p = build_plant(AeroKind::StengelM15, None).unwrap();
    // The spec's operating point: M 15, 110,000 ft, alpha 0.0315 rad, theta = alpha,
    // throttle 0.183, elevator -0.0066 rad; c.g. at the MRC, constant mass.
    let alpha: f64 = 0.0315;
    let speed = 15.0 * p.atmosphere.at(110_000.0).sound_speed_fps;
    let mut x = [0.0; 13];
    x[ix::ALT] = 110_000.0;
    x[ix::U] = speed * alpha.cos();
    x[ix::W] = speed * alpha.sin();
    x[ix::THETA] = alpha;
    x[ix::WEIGHT] = 9375.0 * G0_FTPS2;
    let u = [0.0, (-0.0066f64).to_degrees(), 0.0, 0.183];
    let lin = linearize(&p, &x, &u);
    let ev = eigenvalues(&lin.a_sub(&[ix::ALT, ix::U, ix::W, ix::THETA, ix::Q])).unwrap();
    let reals: Vec<f64> = ev.iter().filter(|e| e.1 == 0.0).map(|e| e.0).collect();
    let sp_stable = reals.iter().cloned().fold(f64::INFINITY, f64::min);
    let sp_unstable = reals.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (sp_stable - -0.801).abs() / 0.801 < 0.05,
        "stable short period {sp_stable}"
    );
    assert!(
        (sp_unstable - 0.687).abs() / 0.687 < 0.05,
        "unstable short period {sp_unstable}"
    );
    let phugoid: Vec<_> = ev.iter().filter(|e| e.1 > 0.0).collect();
    assert_eq!(phugoid.len(), 1, "one complex pair expected: {ev:?}");
    let wn = (phugoid[0].0.powi(2) + phugoid[0].1.powi(2)).sqrt();
    let zeta = -phugoid[0].0 / wn;
    assert!(
        (wn - 0.0229).abs() / 0.0229 < 0.25,
        "phugoid natural frequency {wn}"
    );
    assert!(zeta.abs() < 0.05, "phugoid lightly damped: zeta {zeta}");
    let altitude_mode = reals.iter().filter(|r| r.abs() < 0.01).count();
    assert_eq!(altitude_mode, 1, "one slow real altitude mode: {ev:?}");
}

#[test]
fn fuel_burn_lowers_weight_and_moves_the_cg_forward() {
    let p = ghv();
    let t = trim(&p, 6.0, 80_000.0, 200_000.0, &TrimOptions::default()).unwrap();
    let (xd, d0) = p.derivative(&t.state, &t.input);
    assert!(xd[ix::WEIGHT] < 0.0);
    assert!((xd[ix::WEIGHT] + d0.fuel_flow_lbps).abs() < 1e-12);
    let mut x = t.state;
    for _ in 0..10_000 {
        p.rk4_step(&mut x, &t.input, 1e-3);
    }
    let burnt = 200_000.0 - x[ix::WEIGHT];
    assert!(
        (burnt - d0.fuel_flow_lbps * 10.0).abs() / burnt < 0.05,
        "burnt {burnt} lb in 10 s"
    );
    let (_, d1) = p.derivative(&x, &t.input);
    assert!(
        d1.x_cg_ft > d0.x_cg_ft,
        "lighter vehicle has its c.g. further aft (Fig. 33)"
    );
    assert!(d1.iyy_slug_ft2 < d0.iyy_slug_ft2);
}

#[test]
fn actuator_limits_are_applied_and_flagged() {
    let p = ghv();
    let l = p.apply_limits(&[0.0, -40.0, 3.0, 0.5]);
    assert_eq!(l.input[1], -25.0);
    assert!(l.saturated[1] && !l.saturated[2]);
    let l = p.apply_limits(&[8.0, -25.0, 0.0, 3.0]);
    // elevons would be -17 and -33: aileron is cut back to keep both within 30 deg.
    assert!(l.saturated[0] && l.saturated[3]);
    assert_eq!(l.input[3], 2.0);
    assert!((l.input[0] - 5.0).abs() < 1e-12);
}
