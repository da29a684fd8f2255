//! The benchmark plant exported for the slycot baseline must stay in sync with the generator.
//!
//! `UPDATE_BENCH_PLANT=1 cargo test -p controller --test synthesis_bench_plant` rewrites it.

use controller::synthesis::case::{aircraft_like_case, HinfCase};
use controller::synthesis::{hinfsyn, HinfOptions};

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/bench_plant_17.json");

#[test]
fn exported_benchmark_plant_matches_generator() {
    let mut case = aircraft_like_case(1);
    let gp = case.generalized_plant().unwrap();
    assert_eq!(gp.p.nstates(), 17);
    assert_eq!((gp.nmeas, gp.ncon), (4, 4));
    if std::env::var_os("UPDATE_BENCH_PLANT").is_some() {
        let sol = hinfsyn(
            &gp.p,
            gp.nmeas,
            gp.ncon,
            &HinfOptions {
                rtol: 1e-6,
                ..HinfOptions::default()
            },
        )
        .unwrap();
        case.expected = Some(controller::synthesis::case::CaseExpected {
            gamma_opt_full: sol.gamma_opt_estimate,
        });
        let text = serde_json::to_string_pretty(&case.to_json()).unwrap();
        std::fs::write(PATH, text + "\n").unwrap();
    }
    let stored =
        HinfCase::from_path(std::path::Path::new(PATH)).expect("run with UPDATE_BENCH_PLANT=1");
    // serde_json's default float parsing may be off by one ulp, hence the tolerance.
    for (x, y) in [
        (&stored.g.a, &case.g.a),
        (&stored.g.b, &case.g.b),
        (&stored.g.c, &case.g.c),
        (&stored.g.d, &case.g.d),
    ] {
        assert_eq!(x.shape(), y.shape());
        assert!(
            (x - y).norm() <= 1e-14 * y.norm().max(1.0),
            "benchmark plant drifted from the generator"
        );
    }
    assert_eq!(stored.w1.len(), 4);
    for (s, c) in stored
        .w1
        .iter()
        .chain(&stored.w2)
        .chain(&stored.w3)
        .zip(case.w1.iter().chain(&case.w2).chain(&case.w3))
    {
        assert_eq!(s, c);
    }
}
