//! The plant commands' stable interface: JSON shapes, round trips, and bad input.

fn ghv(args: &[&str]) -> std::process::Output {
    ghv_e2e::ghv_cmd().args(args).output().expect("run ghv")
}

fn tmp(name: &str) -> std::path::PathBuf {
    ghv_e2e::scratch("plant-cli", name)
}

#[test]
fn trim_output_is_an_operating_point_for_linearize_and_derivative() {
    let out = ghv(&[
        "trim",
        "--mach",
        "6",
        "--alt-ft",
        "80000",
        "--weight-lb",
        "200000",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["state", "input", "alpha_deg", "residual_norm", "iterations"] {
        assert!(v.get(k).is_some(), "trim --json lacks {k}");
    }
    assert!(v["residual_norm"].as_f64().unwrap() < 1e-8);
    let op = tmp("op.json");
    std::fs::write(&op, &out.stdout).unwrap();
    let lin = ghv(&[
        "linearize",
        "--operating-point",
        op.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        lin.status.success(),
        "{}",
        String::from_utf8_lossy(&lin.stderr)
    );
    let l: serde_json::Value = serde_json::from_slice(&lin.stdout).unwrap();
    assert_eq!(l["A"].as_array().unwrap().len(), 13);
    assert_eq!(l["B"][0].as_array().unwrap().len(), 4);
    assert_eq!(l["C"].as_array().unwrap().len(), 4);
    assert_eq!(l["output_names"][2], "beta_rad");
    assert_eq!(l["eigenvalues"].as_array().unwrap().len(), 13);
    let d = ghv(&[
        "plant",
        "derivative",
        "--operating-point",
        op.to_str().unwrap(),
        "--json",
    ]);
    assert!(d.status.success());
    let dv: serde_json::Value = serde_json::from_slice(&d.stdout).unwrap();
    let xdot = dv["xdot"].as_array().unwrap();
    assert_eq!(xdot.len(), 13);
    // Trimmed: u, w and q rates vanish; weight falls at the fuel flow.
    assert!(xdot[3].as_f64().unwrap().abs() < 1e-8 && xdot[10].as_f64().unwrap().abs() < 1e-8);
    let ff = dv["derived"]["fuel_flow_lbps"].as_f64().unwrap();
    assert!((xdot[12].as_f64().unwrap() + ff).abs() < 1e-12 && ff > 0.0);
}

#[test]
fn bad_input_gives_one_line_errors_and_nonzero_exit() {
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "trim",
                "--mach",
                "1",
                "--alt-ft",
                "80000",
                "--weight-lb",
                "2e5",
            ],
            "outside the aero data",
        ),
        (
            vec![
                "trim",
                "--mach",
                "30",
                "--alt-ft",
                "80000",
                "--weight-lb",
                "2e5",
            ],
            "--mach = 30: must be finite and in (0, 25]",
        ),
        (
            vec![
                "trim",
                "--mach",
                "6",
                "--alt-ft",
                "80000",
                "--weight-lb",
                "-1",
            ],
            "--weight-lb",
        ),
        (
            vec![
                "trim",
                "--mach",
                "NaN",
                "--alt-ft",
                "80000",
                "--weight-lb",
                "2e5",
            ],
            "--mach",
        ),
        (
            vec![
                "trim",
                "--mach",
                "6",
                "--alt-ft",
                "80000",
                "--weight-lb",
                "2e5",
                "--aero",
                "nope",
            ],
            "unknown aero model",
        ),
    ];
    for (args, needle) in cases {
        let out = ghv(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    let bad = tmp("bad.json");
    std::fs::write(&bad, r#"{"state": {"north_ft": 0}, "input": {}}"#).unwrap();
    let out = ghv(&[
        "plant",
        "derivative",
        "--operating-point",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("bad.json") && err.lines().count() == 1,
        "{err}"
    );
    let unknown = tmp("unknown.json");
    let ok = ghv(&[
        "trim",
        "--mach",
        "6",
        "--alt-ft",
        "80000",
        "--weight-lb",
        "200000",
        "--json",
    ])
    .stdout;
    let text = String::from_utf8(ok)
        .unwrap()
        .replacen("\"rudder_deg\"", "\"rudder\"", 1);
    std::fs::write(&unknown, text).unwrap();
    let out = ghv(&["linearize", "--operating-point", unknown.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("unknown field `rudder`"),
        "{err}"
    );
    let missing = ghv(&[
        "trim",
        "--vehicle",
        "/nonexistent-dir",
        "--mach",
        "6",
        "--alt-ft",
        "8e4",
        "--weight-lb",
        "2e5",
    ]);
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(
        !missing.status.success() && err.contains("/nonexistent-dir/vehicle.toml"),
        "{err}"
    );
}
