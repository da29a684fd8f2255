//! Randomized campaign against SLICOT (issue 18): every plant slycot solves, we solve, with
//! gamma within 5e-3 of its gamma_opt (or below it, certified), a stable loop and an achieved
//! norm at most gamma; every plant slycot rejects, we reject with a reason, unless SLICOT
//! itself solves the plant once balanced (TB01ID), in which case we must match that.
//!
//! The plants come from `controller::synthesis::campaign` (seed `CAMPAIGN_SEED`); the stored
//! files in `tests/data/campaign/` are the exported plants (`plants.json`, which the reference
//! script reads) and SLICOT's results (`refs.json`). Regenerate both with
//!
//! ```text
//! cargo bench -p controller --bench synthesis_campaign -- --export controller/tests/data/campaign/plants.json
//! python3 scripts/slycot_baseline.py --campaign controller/tests/data/campaign/plants.json \
//!     --out controller/tests/data/campaign/refs.json
//! ```
//!
//! The default suite runs every tenth plant (110 plants, all classes); the whole campaign is
//! `cargo test -p controller --release --test synthesis_campaign -- --ignored`.

use controller::synthesis::campaign::{
    campaign_plant, evaluate, load_references, summary_table, Evaluation, PlantClass, Reference,
    Verdict, CAMPAIGN_SEED, CAMPAIGN_SIZE, GENERATOR,
};
use controller::synthesis::case::HinfCase;
use std::path::Path;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/campaign");

fn refs() -> Vec<Reference> {
    let (seed, generator, refs) = load_references(&Path::new(DIR).join("refs.json")).unwrap();
    assert_eq!(
        seed, CAMPAIGN_SEED,
        "references were computed for another seed"
    );
    assert_eq!(
        generator, GENERATOR,
        "references were computed for another generator"
    );
    refs
}

fn run(stride: usize) -> Vec<Evaluation> {
    let refs = refs();
    let evals: Vec<Evaluation> = refs
        .iter()
        .filter(|r| r.index % stride == 0)
        .map(|r| evaluate(&campaign_plant(CAMPAIGN_SEED, r.index), r))
        .collect();
    eprintln!("{}", summary_table(&evals, &refs));
    let failures: Vec<String> = evals
        .iter()
        .filter_map(|e| match &e.verdict {
            Verdict::Failed(why) => Some(format!("plant {} ({}): {why}", e.index, e.class.name())),
            _ => None,
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} plants fail:\n{}",
        failures.len(),
        evals.len(),
        failures.join("\n")
    );
    evals
}

#[test]
fn stored_plants_match_the_generator() {
    let text = std::fs::read_to_string(Path::new(DIR).join("plants.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["seed"].as_u64(), Some(CAMPAIGN_SEED));
    assert_eq!(v["generator"].as_str(), Some(GENERATOR));
    let plants = v["plants"].as_array().unwrap();
    assert_eq!(plants.len(), CAMPAIGN_SIZE);
    for (i, p) in plants.iter().enumerate() {
        let want = campaign_plant(CAMPAIGN_SEED, i);
        assert_eq!(p["index"].as_u64(), Some(i as u64));
        assert_eq!(p["class"].as_str(), Some(want.class.name()));
        let got = HinfCase::from_json_str(&p["case"].to_string(), "plants.json").unwrap();
        // Entries are rounded to 8 digits, so they read back exactly.
        assert_eq!(got, want.case, "plant {i} drifted from the generator");
    }
}

#[test]
fn references_cover_the_campaign() {
    let refs = refs();
    assert_eq!(refs.len(), CAMPAIGN_SIZE);
    for (i, r) in refs.iter().enumerate() {
        assert_eq!(r.index, i);
        let class = PlantClass::from_name(&r.class).expect("known class");
        assert_eq!(class, campaign_plant(CAMPAIGN_SEED, i).class);
        if r.solved {
            assert!(r.gamma_opt.is_some_and(|g| g > 0.0 && g.is_finite()));
        } else {
            assert!(r.reason.as_deref().is_some_and(|s| !s.is_empty()));
        }
        // The reject classes are built so that no controller exists.
        if class.expects_rejection() {
            assert!(!r.solved, "SLICOT solves the {} plant {i}", r.class);
            assert!(
                r.gamma_opt_balanced.is_none(),
                "SLICOT solves plant {i} balanced"
            );
        }
    }
    assert!(refs.iter().filter(|r| r.solved).count() >= 800);
}

#[test]
fn campaign_slice_agrees_with_slycot() {
    let evals = run(10);
    assert_eq!(evals.len(), CAMPAIGN_SIZE / 10);
    for c in PlantClass::ALL {
        assert!(
            evals.iter().any(|e| e.class == c),
            "no {} plant in the slice",
            c.name()
        );
    }
    // The reject classes are rejected for what they are, not for a numerical accident.
    for e in &evals {
        if let Verdict::Rejected(why) = &e.verdict {
            match e.class {
                PlantClass::ImaginaryAxis => assert!(why.contains("infeasible"), "{why}"),
                PlantClass::Unstabilizable => assert!(why.contains("not stabilizable"), "{why}"),
                _ => {}
            }
        }
    }
}

#[test]
#[ignore = "whole campaign (1,100 plants, about 30 s in release): run with --ignored"]
fn campaign_full_agrees_with_slycot() {
    let evals = run(1);
    assert_eq!(evals.len(), CAMPAIGN_SIZE);
}

#[test]
fn issue18_plants_solve_and_verify() {
    // Issue 18's plant class (9 states, 4x4, a pole near +1.2, one near -1e-3, a pair with
    // zeta near 0.05, 17-state generalized plant), all 100 of them, on the CLI's path.
    use controller::synthesis::{hinfsyn, HinfOptions};
    let is_issue18 = |i: &usize| PlantClass::ALL[i % PlantClass::ALL.len()] == PlantClass::Issue18;
    for i in (0..CAMPAIGN_SIZE).filter(is_issue18) {
        let p = campaign_plant(CAMPAIGN_SEED, i);
        let gp = p.case.generalized_plant().unwrap();
        assert_eq!(gp.p.nstates(), 17);
        let opts = HinfOptions {
            verify: true,
            ..HinfOptions::default()
        };
        let sol =
            hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts).unwrap_or_else(|e| panic!("plant {i}: {e}"));
        let chk = sol.check.unwrap();
        assert_eq!(chk.poles.len(), 34);
        assert!(
            chk.stable && chk.achieved_norm.unwrap() <= sol.gamma * (1.0 + 1e-4),
            "plant {i}"
        );
    }
}

#[test]
fn verified_synthesis_rebuilds_a_controller_that_misses_its_gamma() {
    // Plant 145 (SISO, two unstable poles, gamma_opt about 8.8e6): at the 1.001 back-off the
    // central controller achieves 5e-4 more than its gamma; the verified path must return one
    // that achieves its gamma, at a slightly larger one.
    use controller::synthesis::{check_loop, hinfsyn, HinfOptions};
    let p = campaign_plant(CAMPAIGN_SEED, 145);
    let gp = p.case.generalized_plant().unwrap();
    let plain = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &HinfOptions::default()).unwrap();
    let chk = check_loop(&gp.p, &plain.k, gp.nmeas, gp.ncon).unwrap();
    assert!(
        // Above the gamma, or NaN: either way not achieved.
        !matches!(
            chk.achieved_norm
                .unwrap()
                .partial_cmp(&(plain.gamma * (1.0 + 1e-4))),
            Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
        ),
        "plant 145 no longer exercises the retry"
    );
    let opts = HinfOptions {
        verify: true,
        ..HinfOptions::default()
    };
    let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts).unwrap();
    let chk = sol.check.as_ref().unwrap();
    assert!(chk.stable && chk.achieved_norm.unwrap() <= sol.gamma * (1.0 + 1e-4));
    assert!(sol.gamma > plain.gamma && sol.gamma <= 1.2 * plain.gamma);
    assert_eq!(sol.gamma_opt_estimate, plain.gamma_opt_estimate);
}
