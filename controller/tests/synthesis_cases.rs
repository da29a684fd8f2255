//! Acceptance on the reference cases of configs/hinf-cases.

use controller::synthesis::case::HinfCase;
use controller::synthesis::{check_loop, hinfsyn, hinfsyn_gamma, HinfOptions};
use std::path::PathBuf;

fn cases_dir() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/hinf-cases"
    ))
}

fn load(name: &str) -> HinfCase {
    HinfCase::from_path(&cases_dir().join(format!("{name}.json"))).expect("case parses")
}

const CASES: [&str; 5] = [
    "p1_siso_skogestad",
    "p2_mimo_skogestad",
    "p3_unstable_siso",
    "p4_near_origin_pole",
    "p5_strictly_proper_w1",
];

#[test]
fn every_case_meets_acceptance() {
    for name in CASES {
        let case = load(name);
        let gp = case.generalized_plant().unwrap();
        let opts = HinfOptions {
            verify: true,
            ..HinfOptions::default()
        };
        let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts).unwrap();
        let gopt = case.expected.as_ref().unwrap().gamma_opt_full;
        let chk = sol.check.as_ref().unwrap();
        let achieved = chk.achieved_norm.unwrap_or(f64::NAN);
        println!(
            "{name}: gamma {:.6} (opt est {:.6}, lower {:.6}) vs gamma_opt_full {gopt:.6}, rel {:+.2e}; achieved {achieved:.6}; tests {}",
            sol.gamma,
            sol.gamma_opt_estimate,
            sol.gamma_lower,
            (sol.gamma - gopt) / gopt,
            sol.gamma_tests
        );
        assert!(chk.stable, "{name}: closed loop unstable");
        assert!(
            achieved <= sol.gamma * (1.0 + 1e-4),
            "{name}: achieved {achieved} > gamma {}",
            sol.gamma
        );
        assert!(
            ((sol.gamma - gopt) / gopt).abs() <= 5e-3,
            "{name}: gamma {} vs {gopt}",
            sol.gamma
        );
        assert!(
            sol.gamma_lower <= gopt * (1.0 + 1e-9) && sol.gamma_opt_estimate >= gopt * (1.0 - 1e-6),
            "{name}: bracket [{}, {}] misses {gopt}",
            sol.gamma_lower,
            sol.gamma_opt_estimate
        );
        // Independent check of the returned controller.
        let again = check_loop(&gp.p, &sol.k, gp.nmeas, gp.ncon).unwrap();
        assert!(again.stable);
    }
}

fn expected_at_1p001(name: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(cases_dir().join(format!("{name}.json"))).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["expected"]["at_1p001_gamma_opt"].clone()
}

#[test]
fn controller_at_reference_gamma_matches_slicot_figures() {
    // The central controller is unique, so at the reference gamma the achieved norm must agree
    // with SLICOT's; when G is stable (Y = 0) ZDG and SB10RD coordinates coincide and even the
    // largest controller entry must agree.
    for name in CASES {
        let case = load(name);
        let gp = case.generalized_plant().unwrap();
        let r = expected_at_1p001(name);
        let gamma = r["gamma"].as_f64().unwrap();
        let opts = HinfOptions {
            verify: true,
            ..HinfOptions::default()
        };
        let sol = hinfsyn_gamma(&gp.p, gp.nmeas, gp.ncon, gamma, &opts).unwrap();
        let achieved = sol.check.as_ref().unwrap().achieved_norm.unwrap();
        let ref_norm = r["achieved_norm"].as_f64().unwrap();
        let kmax = sol
            .k
            .a
            .iter()
            .chain(sol.k.b.iter())
            .chain(sol.k.c.iter())
            .chain(sol.k.d.iter())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let ref_kmax = r["K_max_abs_entry"].as_f64().unwrap();
        let y_zero = sol.y.iter().all(|&v| v == 0.0);
        println!("{name}: achieved {achieved:.10} vs SLICOT {ref_norm:.10}; max|K| {kmax:.6e} vs {ref_kmax:.6e} (Y = 0: {y_zero})");
        assert!((achieved - ref_norm).abs() <= 1e-6 * ref_norm, "{name}");
        if y_zero {
            assert!(
                (kmax - ref_kmax).abs() <= 1e-4 * ref_kmax,
                "{name}: {kmax} vs {ref_kmax}"
            );
        }
    }
}
