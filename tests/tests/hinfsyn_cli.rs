//! `ghv hinfsyn`: JSON output on the shared reference cases, and clean failures.

const CASES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/hinf-cases");

fn ghv(args: &[&str]) -> std::process::Output {
    ghv_e2e::ghv_cmd().args(args).output().expect("run ghv")
}

#[test]
fn hinfsyn_prints_a_verified_controller_as_json() {
    let case = format!("{CASES}/p2_mimo_skogestad.json");
    let out = ghv(&["hinfsyn", &case, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["Ak", "Bk", "Ck", "Dk"] {
        assert!(
            v["controller"].get(k).is_some(),
            "missing controller.{k}: {v}"
        );
    }
    for k in [
        "gamma",
        "gamma_opt_estimate",
        "achieved_norm",
        "closed_loop_poles",
    ] {
        assert!(v.get(k).is_some(), "missing {k}: {v}");
    }
    assert_eq!(v["closed_loop_stable"], true);
    assert!(v["achieved_norm"].as_f64().unwrap() <= v["gamma"].as_f64().unwrap() * (1.0 + 1e-4));
    let gamma = v["gamma"].as_f64().unwrap();
    assert!((gamma - 2.843103).abs() / 2.843103 < 5e-3, "gamma {gamma}");
}

#[test]
fn malformed_case_fails_with_one_line_naming_the_file() {
    let dir = std::env::temp_dir().join(format!("ghv-hinfsyn-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad_case.json");
    std::fs::write(
        &bad,
        r#"{"G": {"A": [[1.0]], "B": [[1.0]], "C": "x", "D": [[0.0]]}}"#,
    )
    .unwrap();
    let out = ghv(&["hinfsyn", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "malformed case accepted");
    assert!(
        err.contains("bad_case.json") && err.trim().lines().count() == 1,
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}
