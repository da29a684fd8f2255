//! Robustness: bad state scaling, near-axis and unstable poles, unsolvable plants, bad input.

use controller::synthesis::case::{aircraft_like_case, HinfCase};
use controller::synthesis::{
    diag_weight, hinfsyn, hinfsyn_gamma, mixsyn, GeneralizedPlant, HinfOptions, HinfSolution,
    StateSpace, SynthesisError, Tf,
};
use nalgebra::DMatrix;
use std::path::PathBuf;

fn case(name: &str) -> HinfCase {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/hinf-cases"
    ));
    HinfCase::from_path(&dir.join(format!("{name}.json"))).unwrap()
}

fn verified() -> HinfOptions {
    HinfOptions {
        verify: true,
        ..HinfOptions::default()
    }
}

fn assert_good(sol: &HinfSolution, what: &str) {
    let chk = sol.check.as_ref().unwrap();
    assert!(chk.stable, "{what}: closed loop unstable");
    let achieved = chk.achieved_norm.unwrap();
    assert!(
        achieved <= sol.gamma * (1.0 + 1e-4),
        "{what}: achieved {achieved} > gamma {}",
        sol.gamma
    );
}

fn with_g(c: &HinfCase, g: StateSpace) -> GeneralizedPlant {
    let mut c = c.clone();
    c.g = g;
    c.generalized_plant().unwrap()
}

fn logspace_scaling(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 10f64.powf(-4.0 + 8.0 * i as f64 / (n - 1) as f64))
        .collect()
}

#[test]
fn badly_scaled_states_give_the_same_gamma() {
    for base in [case("p4_near_origin_pole"), aircraft_like_case(1)] {
        let good = base.generalized_plant().unwrap();
        let t = logspace_scaling(base.g.nstates());
        let bad = with_g(&base, base.g.diag_similarity(&t));
        let s1 = hinfsyn(&good.p, good.nmeas, good.ncon, &verified()).unwrap();
        let s2 = hinfsyn(&bad.p, bad.nmeas, bad.ncon, &verified()).unwrap();
        println!(
            "{:?}",
            s2.check.as_ref().map(|c| (
                c.stable,
                c.achieved_norm,
                c.poles
                    .iter()
                    .map(|l| l.re)
                    .fold(f64::NEG_INFINITY, f64::max)
            ))
        );
        assert_good(&s2, "badly scaled");
        let rel = (s1.gamma - s2.gamma).abs() / s1.gamma;
        println!(
            "{}: gamma {} vs scaled {} (rel {rel:e})",
            base.name, s1.gamma, s2.gamma
        );
        assert!(rel <= 1e-6, "{}: {} vs {}", base.name, s1.gamma, s2.gamma);
    }
}

#[test]
fn controller_state_is_in_plant_coordinates() {
    // Same gamma, plant state x = T z: the controller must be the same system with its state
    // transformed the same way (one coordinate convention at every gain-schedule node).
    let base = aircraft_like_case(2);
    let gp = base.generalized_plant().unwrap();
    let opts = HinfOptions::default();
    let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts).unwrap();
    let t: Vec<f64> = (0..gp.p.nstates()).map(|i| 1.0 + 0.37 * i as f64).collect();
    let pt = gp.p.diag_similarity(&t);
    // Away from the optimum, so that rounding is not amplified by a near-singular Z.
    let gamma = 1.2 * sol.gamma;
    let k1 = hinfsyn_gamma(&gp.p, gp.nmeas, gp.ncon, gamma, &opts)
        .unwrap()
        .k;
    let k2 = hinfsyn_gamma(&pt, gp.nmeas, gp.ncon, gamma, &opts)
        .unwrap()
        .k;
    let k1t = k1.diag_similarity(&t);
    for (name, x, y) in [
        ("A", &k1t.a, &k2.a),
        ("B", &k1t.b, &k2.b),
        ("C", &k1t.c, &k2.c),
        ("D", &k1t.d, &k2.d),
    ] {
        let rel = (x - y).norm() / x.norm().max(1e-300);
        assert!(rel <= 1e-7, "K{name} differs by {rel:e}");
    }
}

fn two_by_two(slow_pole: f64, unstable: bool) -> StateSpace {
    // Modal 2x2 plant with an altitude-like slow mode, optionally an unstable one.
    let fast = if unstable { 0.5 } else { -2.0 };
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            slow_pole, 0.0, 0.0, 0.0, 0.0, fast, 0.0, 0.0, 0.0, 0.0, -5.0, 1.0, 0.0, 0.0, -1.0,
            -5.0,
        ],
    );
    let b = DMatrix::from_row_slice(4, 2, &[1.0, 0.2, 0.3, 1.0, 1.0, 0.0, 0.0, 1.0]);
    let c = DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 1.0, 0.5, 0.2, 1.0, 0.0, 1.0]);
    StateSpace::new(a, b, c, DMatrix::zeros(2, 2)).unwrap()
}

fn weights2() -> (StateSpace, StateSpace, StateSpace) {
    let w1 = diag_weight(&[
        Tf::new(vec![0.5, 1.0], vec![1.0, 1e-3]),
        Tf::new(vec![0.5, 1.0], vec![1.0, 1e-3]),
    ])
    .unwrap();
    let w2 = diag_weight(&[Tf::new(vec![0.1], vec![1.0]), Tf::new(vec![0.1], vec![1.0])]).unwrap();
    let w3 = diag_weight(&[
        Tf::new(vec![1.0, 10.0], vec![0.05, 20.0]),
        Tf::new(vec![1.0, 10.0], vec![0.05, 20.0]),
    ])
    .unwrap();
    (w1, w2, w3)
}

#[test]
fn pole_near_origin_and_unstable_pole_both_work() {
    let (w1, w2, w3) = weights2();
    let mut gammas = Vec::new();
    for (slow, unstable) in [(-1e-6, false), (-1e-3, false), (-1e-6, true)] {
        let gp = mixsyn(&two_by_two(slow, unstable), &w1, &w2, &w3).unwrap();
        let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &verified()).unwrap();
        assert_good(&sol, &format!("slow pole {slow}, unstable {unstable}"));
        println!(
            "slow pole {slow:e}, unstable {unstable}: gamma {}",
            sol.gamma
        );
        gammas.push(sol.gamma);
    }
    // Moving the near-integrator from -1e-3 to -1e-6 barely changes the design.
    assert!((gammas[0] - gammas[1]).abs() <= 1e-2 * gammas[1]);
}

#[test]
fn exact_integrator_is_reported_not_miscomputed() {
    let (w1, w2, w3) = weights2();
    let gp = mixsyn(&two_by_two(0.0, false), &w1, &w2, &w3).unwrap();
    let opts = HinfOptions {
        gamma_max: 1e4,
        ..HinfOptions::default()
    };
    let err = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts).unwrap_err();
    assert!(matches!(err, SynthesisError::Infeasible { .. }), "{err}");
}

#[test]
fn non_stabilizable_plant_is_rejected() {
    // G's unstable mode (+1) is not reachable from u.
    let g = StateSpace::new(
        DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]),
        DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
        DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        DMatrix::zeros(1, 1),
    )
    .unwrap();
    let w1 = Tf::new(vec![0.5, 1.0], vec![1.0, 1e-3]).to_ss().unwrap();
    let w2 = Tf::new(vec![0.1], vec![1.0]).to_ss().unwrap();
    let w3 = Tf::new(vec![1.0, 10.0], vec![0.05, 20.0]).to_ss().unwrap();
    let gp = mixsyn(&g, &w1, &w2, &w3).unwrap();
    let err = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &HinfOptions::default()).unwrap_err();
    assert!(matches!(err, SynthesisError::NotStabilizable(_)), "{err}");
    assert!(err.to_string().contains("not stabilizable"), "{err}");

    // And an unstable mode invisible in the measurement.
    let g = StateSpace::new(
        DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]),
        DMatrix::from_row_slice(2, 1, &[1.0, 1.0]),
        DMatrix::from_row_slice(1, 2, &[0.0, 1.0]),
        DMatrix::zeros(1, 1),
    )
    .unwrap();
    let gp = mixsyn(&g, &w1, &w2, &w3).unwrap();
    let err = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &HinfOptions::default()).unwrap_err();
    assert!(err.to_string().contains("not detectable"), "{err}");
}

#[test]
fn unpenalized_control_violates_d12_rank() {
    let c = case("p1_siso_skogestad");
    let w1 = diag_weight(&c.w1).unwrap();
    let w2 = diag_weight(&[Tf::new(vec![0.0], vec![1.0])]).unwrap();
    let w3 = diag_weight(&c.w3).unwrap();
    // W3 is biproper here, but G is strictly proper, so D12 = [0; 0; 0].
    let gp = mixsyn(&c.g, &w1, &w2, &w3).unwrap();
    let err = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &HinfOptions::default()).unwrap_err();
    assert!(matches!(err, SynthesisError::RankCondition(_)), "{err}");
}

#[test]
fn warm_bracket_agrees_with_cold_and_survives_bad_guesses() {
    let base = aircraft_like_case(1);
    let gp = base.generalized_plant().unwrap();
    let cold = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &HinfOptions::default()).unwrap();
    let g = cold.gamma_opt_estimate;
    for bracket in [(0.9 * g, 1.1 * g), (3.0 * g, 5.0 * g), (0.1 * g, 0.2 * g)] {
        let warm = hinfsyn(
            &gp.p,
            gp.nmeas,
            gp.ncon,
            &HinfOptions {
                warm_bracket: Some(bracket),
                verify: true,
                ..HinfOptions::default()
            },
        )
        .unwrap();
        assert_good(&warm, "warm");
        assert!(
            (warm.gamma_opt_estimate - g).abs() <= 2e-3 * g,
            "{bracket:?}: {} vs {g}",
            warm.gamma_opt_estimate
        );
        if bracket.0 < g && g < bracket.1 {
            assert!(
                warm.gamma_tests < cold.gamma_tests,
                "{} vs {}",
                warm.gamma_tests,
                cold.gamma_tests
            );
        }
    }
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let gp = case("p1_siso_skogestad").generalized_plant().unwrap();
    assert!(hinfsyn(&gp.p, 0, 1, &HinfOptions::default()).is_err());
    assert!(hinfsyn(&gp.p, 1, 5, &HinfOptions::default()).is_err());
    for opts in [
        HinfOptions {
            rtol: 0.0,
            ..HinfOptions::default()
        },
        HinfOptions {
            backoff: 0.9,
            ..HinfOptions::default()
        },
        HinfOptions {
            warm_bracket: Some((2.0, 1.0)),
            ..HinfOptions::default()
        },
    ] {
        assert!(matches!(
            hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts),
            Err(SynthesisError::InvalidOption(_))
        ));
    }
    let mut p = gp.p.clone();
    p.a[(0, 0)] = f64::NAN;
    assert!(matches!(
        hinfsyn(&p, gp.nmeas, gp.ncon, &HinfOptions::default()),
        Err(SynthesisError::NonFinite(_))
    ));
    let p = StateSpace {
        a: DMatrix::zeros(2, 2),
        ..gp.p.clone()
    };
    assert!(matches!(
        hinfsyn(&p, gp.nmeas, gp.ncon, &HinfOptions::default()),
        Err(SynthesisError::Dimension(_))
    ));
    // A gamma below the optimum at fixed gamma is a typed error.
    let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &HinfOptions::default()).unwrap();
    assert!(matches!(
        hinfsyn_gamma(
            &gp.p,
            gp.nmeas,
            gp.ncon,
            0.9 * sol.gamma_lower,
            &HinfOptions::default()
        ),
        Err(SynthesisError::GammaInfeasible { .. })
    ));
}

#[test]
fn p5_rejects_the_gamma_slycot_job3_returns() {
    // SB10AD job=3 returns 0.033 on p5 (||Tzw|| = 127); all four conditions must reject it.
    let gp = case("p5_strictly_proper_w1").generalized_plant().unwrap();
    let r = controller::synthesis::gamma_feasible(&gp.p, gp.nmeas, gp.ncon, 0.033047997896648945)
        .unwrap();
    assert!(r.is_err());
    let r = controller::synthesis::gamma_feasible(&gp.p, gp.nmeas, gp.ncon, 0.64).unwrap();
    assert!(r.is_ok());
}

#[test]
fn riccati_balancing_alone_copes_with_bad_scaling() {
    // Even with the plant-level state scaling switched off, the symplectic balancing inside
    // the Riccati solver must keep the answer.
    let base = case("p4_near_origin_pole");
    let good = base.generalized_plant().unwrap();
    let t = logspace_scaling(base.g.nstates());
    let bad = with_g(&base, base.g.diag_similarity(&t));
    let off = HinfOptions {
        scale_states: false,
        ..verified()
    };
    let s1 = hinfsyn(&good.p, good.nmeas, good.ncon, &off).unwrap();
    let s2 = hinfsyn(&bad.p, bad.nmeas, bad.ncon, &off).unwrap();
    assert_good(&s2, "unscaled solver on a badly scaled plant");
    assert!(
        (s1.gamma - s2.gamma).abs() <= 1e-6 * s1.gamma,
        "{} vs {}",
        s1.gamma,
        s2.gamma
    );
}

#[test]
fn many_seeded_17_state_plants_all_verify() {
    // The gain schedule will run thousands of nodes: no seed may produce an unstable loop, a
    // norm above gamma or a gamma that a slightly smaller value also passes.
    // Seed 193 has an X Hamiltonian whose imaginary pair (+-0.228i) reaches the axis at
    // gamma ~ 2.51, above the coupling bound; a sign iteration that stalls there must not be
    // taken for a solution (it once returned gamma 2.501 with A - G X eigenvalues at -2e-11).
    for seed in (0..40u64).chain([193]) {
        let c = aircraft_like_case(seed);
        let gp = c.generalized_plant().unwrap();
        let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &verified())
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert_good(&sol, &format!("seed {seed}"));
        let below =
            controller::synthesis::gamma_feasible(&gp.p, gp.nmeas, gp.ncon, sol.gamma_lower)
                .unwrap();
        assert!(
            below.is_err() || sol.gamma_lower == 0.0,
            "seed {seed}: lower end feasible"
        );
    }
}

#[test]
fn seed_193_optimum_is_where_slicot_controllers_bottom_out() {
    // On this plant SB10AD job=4 accepts any gamma down to 1.06, but the closed-loop norms of
    // its controllers never go below 2.513254 (2.513293 at gamma 2.4985, 2.513254 at 2.512);
    // the optimum is set by the X Hamiltonian reaching the imaginary axis.
    let gp = aircraft_like_case(193).generalized_plant().unwrap();
    let opts = HinfOptions {
        rtol: 1e-7,
        ..verified()
    };
    let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts).unwrap();
    assert_good(&sol, "seed 193");
    assert!(
        (sol.gamma_opt_estimate - 2.513254).abs() <= 2e-6,
        "{}",
        sol.gamma_opt_estimate
    );
}

#[test]
fn pure_integrator_weight_is_rejected_clearly() {
    // W1 = (0.5 s + 1)/s: its state is outside the loop (unobservable from y) and marginal,
    // so no controller can stabilize the generalized plant.
    let mut c = case("p1_siso_skogestad");
    c.w1 = vec![Tf::new(vec![0.5, 1.0], vec![1.0, 0.0])];
    let gp = c.generalized_plant().unwrap();
    let err = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &HinfOptions::default()).unwrap_err();
    assert!(matches!(err, SynthesisError::NotStabilizable(_)), "{err}");
    assert!(err.to_string().contains("not detectable"), "{err}");
}
