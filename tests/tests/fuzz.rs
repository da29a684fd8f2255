//! Property-test fuzz harness of issue 16 for the four input parsers: the scenario parser,
//! the operating-point parser (and the linearization of what it accepts), the MCAP scanner,
//! recovery and replay reader, and the schedule artifact decoder. Arbitrary bytes and mutations of valid
//! inputs must never panic (or hang): each parser returns `Ok` or a one-line `Err`, and what
//! is accepted is within its documented ranges.
//!
//! Default: 256 cases per target. A long run (its figures are in BENCHMARKS.md, "Malformed
//! input"):
//!
//! ```text
//! PROPTEST_CASES=100000 cargo test --release -p ghv-e2e --test fuzz fuzz_
//! ```

use controller::schedule::artifact;
use ghv_flight::scenario::{Scenario, HOLD_SCENARIO, MAX_TICKS};
use plant::oppoint::OperatingPoint;
use proptest::prelude::*;
use recorder::scan::{self, Mode};
use sha2::Digest as _;
use std::path::PathBuf;
use std::sync::OnceLock;

fn one_line(e: &str) {
    assert!(
        !e.is_empty() && !e.contains('\n'),
        "not a one-line error: {e:?}"
    );
}

/// A scenario with most sections, the base of the mutations.
fn base_scenario() -> String {
    format!(
        "{HOLD_SCENARIO}recover_periods = 10\nlockstep_timeout_ms = 1000\n\n[profile]\nstart_s = 10.0\nmach = 6.2\nmach_duration_s = 20.0\nalt_ft = 82000.0\nalt_duration_s = 30.0\n\n[sensors]\nseed = 7\n\n[sensors.channels.mach]\nnoise = 0.0005\nbias = 0.0\n\n[criteria]\nsettle_s = 200.0\nmax_failsafe_s = 0.0\n\n[dispersion.aero]\nlift = 1.05\n"
    )
}

fn check_scenario(text: &str) {
    match Scenario::from_toml(text, "fuzz.toml") {
        Ok(s) => {
            assert!(s.duration_s.is_finite() && s.duration_s > 0.0);
            assert!(s.ticks() <= MAX_TICKS);
            assert!(s.initial.mach.is_finite() && s.initial.alt_ft >= 0.0);
            if let Some(p) = s.profile {
                assert!(p.mach.is_finite() && p.alt_ft.is_finite());
            }
        }
        Err(e) => {
            assert_eq!(e.file, "fuzz.toml");
            let e = e.to_string();
            one_line(&e);
            assert!(e.starts_with("fuzz.toml: "), "{e}");
        }
    }
}

/// A trimmed operating point (JSON) and the plant it was trimmed on.
fn op_base() -> &'static (plant::Plant, String) {
    static B: OnceLock<(plant::Plant, String)> = OnceLock::new();
    B.get_or_init(|| {
        let p = plant::build_plant(plant::AeroKind::Ghv, None).expect("plant");
        let t = plant::trim::trim(&p, 6.0, 80_000.0, 200_000.0, &Default::default()).expect("trim");
        let op = OperatingPoint::new(&t.state, &t.input);
        (p, serde_json::to_string_pretty(&op).expect("json"))
    })
}

fn check_op(text: &str) {
    let (p, _) = op_base();
    match OperatingPoint::from_json(text, "fuzz.json") {
        Ok(op) => {
            let (x, u) = op.arrays();
            assert!(x.iter().chain(&u).all(|v| v.is_finite()));
            // What is accepted linearizes to a finite model or a one-line error, in bounded
            // time (the eigenvalue iteration is limited).
            if plant::oppoint::check_envelope(p, &x).is_ok() {
                let lin = plant::linearize::linearize(p, &x, &u);
                if lin.check_finite().is_ok() {
                    if let Err(e) = lin.eigenvalues() {
                        one_line(&e);
                    }
                }
            }
        }
        Err(e) => one_line(&e),
    }
}

/// A small finalized log (three simulated seconds, small chunks).
fn mcap_base() -> &'static Vec<u8> {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        use bus_schema::{Measurement, PlantState};
        let p = tmp_dir().join("base.mcap");
        let cfg = recorder::RecorderConfig {
            chunk_size: 2048,
            ..Default::default()
        };
        let mut r = recorder::McapRecorder::create(&p, cfg).expect("recorder");
        for k in 0..100u64 {
            let st = PlantState {
                seq: k,
                sim_time_ns: k * 10_000_000,
                mach: 6.0,
                alt_ft: 80_000.0,
                ..Default::default()
            };
            r.record_plant_state(&st).expect("record");
            r.record(&Measurement::from_truth(&st)).expect("record");
        }
        r.finish().expect("finish");
        std::fs::read(&p).expect("read")
    })
}

fn tmp_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("ghv-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp folder");
    d
}

fn check_mcap(buf: &[u8]) {
    for mode in [Mode::Strict, Mode::Lenient] {
        let mut n = 0u64;
        let mut visit = |_: scan::Event<'_>| {
            n += 1;
            Ok(())
        };
        if let Err(e) = scan::scan(buf, mode, &mut visit) {
            one_line(&e.to_string());
        }
    }
}

/// A two-node schedule artifact, built once.
fn artifact_base() -> &'static Vec<u8> {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        use controller::schedule::{design, grid::Grid, weights};
        let (p, _) = op_base();
        let g =
            Grid::from_specs("6:6:0.1", "195000:200000:5000", "80000:80000:2000").expect("grid");
        let s = design::build_schedule(
            p,
            &g,
            &weights::default_weights(),
            &design::BuildOptions::default(),
        )
        .expect("schedule");
        artifact::encode(&s).expect("encode")
    })
}

fn check_artifact(bytes: &[u8]) {
    match artifact::decode(bytes, "fuzz.bin") {
        Ok(s) => assert_eq!(s.nodes.len(), s.grid.len()),
        Err(e) => one_line(&e.to_string()),
    }
}

/// Re-seals a payload with a valid header and checksum (a forger's artifact).
fn reseal(payload: &[u8]) -> Vec<u8> {
    let mut b = artifact::MAGIC.to_vec();
    b.extend_from_slice(&artifact::FORMAT_VERSION.to_le_bytes());
    b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    b.extend_from_slice(&sha2::Sha256::digest(payload));
    b.extend_from_slice(payload);
    b
}

/// Mutations of a valid input: `(position, kind, value)` triples applied in turn
/// (overwrite a byte, flip a bit, truncate, insert a byte, overwrite 8 bytes with a u64).
fn mutate(base: &[u8], ops: &[(usize, u8, u64)]) -> Vec<u8> {
    let mut b = base.to_vec();
    for &(pos, kind, v) in ops {
        if b.is_empty() {
            break;
        }
        let at = pos % b.len();
        match kind % 5 {
            0 => b[at] = v as u8,
            1 => b[at] ^= 1 << (v % 8),
            2 => b.truncate(at),
            3 => b.insert(at, v as u8),
            _ => {
                let end = (at + 8).min(b.len());
                let bytes = v.to_le_bytes();
                b[at..end].copy_from_slice(&bytes[..end - at]);
            }
        }
    }
    b
}

fn ops() -> impl Strategy<Value = Vec<(usize, u8, u64)>> {
    prop::collection::vec((any::<usize>(), any::<u8>(), any::<u64>()), 1..6)
}

/// Numbers a mutation puts in a field: any f64 bit pattern's text, specials, huge integers.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:?}")),
        any::<i64>().prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("\"x\"".to_string()),
        Just("true".to_string()),
        (-1e6f64..1e6).prop_map(|v| format!("{v:?}")),
    ]
}

proptest! {
    #[test]
    fn fuzz_scenario_arbitrary_bytes(b in prop::collection::vec(any::<u8>(), 0..2048)) {
        check_scenario(&String::from_utf8_lossy(&b));
    }

    #[test]
    fn fuzz_scenario_mutated_bytes(o in ops()) {
        let b = mutate(base_scenario().as_bytes(), &o);
        check_scenario(&String::from_utf8_lossy(&b));
    }

    #[test]
    fn fuzz_scenario_field_values(line in any::<usize>(), v in number()) {
        let base = base_scenario();
        let lines: Vec<&str> = base.lines().collect();
        let numeric: Vec<usize> = (0..lines.len())
            .filter(|&i| lines[i].split('=').nth(1).is_some_and(|v| {
                v.trim().starts_with(|c: char| c.is_ascii_digit() || c == '-')
            }))
            .collect();
        let i = numeric[line % numeric.len()];
        let key = lines[i].split('=').next().unwrap_or("").trim();
        let mut t: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        t[i] = format!("{key} = {v}");
        check_scenario(&t.join("\n"));
    }

    #[test]
    fn fuzz_oppoint_arbitrary_bytes(b in prop::collection::vec(any::<u8>(), 0..1024)) {
        check_op(&String::from_utf8_lossy(&b));
    }

    #[test]
    fn fuzz_oppoint_mutated(o in ops()) {
        let (_, base) = op_base();
        check_op(&String::from_utf8_lossy(&mutate(base.as_bytes(), &o)));
    }

    #[test]
    fn fuzz_oppoint_field_values(field in any::<usize>(), v in number()) {
        let (_, base) = op_base();
        let lines: Vec<&str> = base.lines().collect();
        let numeric: Vec<usize> = (0..lines.len())
            .filter(|&i| lines[i].contains(": ") && !lines[i].trim_end().ends_with('{'))
            .collect();
        let i = numeric[field % numeric.len()];
        let (k, rest) = lines[i].split_once(':').unwrap_or((lines[i], ""));
        let comma = if rest.trim_end().ends_with(',') { "," } else { "" };
        let mut t: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        t[i] = format!("{k}: {v}{comma}");
        check_op(&t.join("\n"));
    }

    #[test]
    fn fuzz_mcap_arbitrary_bytes(b in prop::collection::vec(any::<u8>(), 0..4096)) {
        let mut with_magic = b"\x89MCAP0\r\n".to_vec();
        with_magic.extend_from_slice(&b);
        check_mcap(&b);
        check_mcap(&with_magic);
    }

    #[test]
    fn fuzz_mcap_mutated(o in ops()) {
        check_mcap(&mutate(mcap_base(), &o));
    }

    #[test]
    fn fuzz_mcap_recover_mutated(o in ops()) {
        let d = tmp_dir();
        let (i, out) = (d.join("in.mcap"), d.join("out.mcap"));
        std::fs::write(&i, mutate(mcap_base(), &o)).expect("write");
        if let Err(e) = recorder::tools::info(&i) {
            one_line(&e.to_string());
        }
        match recorder::tools::recover(&i, &out) {
            // What was recovered reads back in strict mode.
            Ok(_) => {
                recorder::tools::info(&out).expect("a recovered log is complete");
            }
            Err(e) => one_line(&e.to_string()),
        }
    }

    #[test]
    fn fuzz_mcap_messages_mutated(o in ops()) {
        // The reader behind `ghv replay --live`: every message it returns is on a channel
        // it returns.
        let d = tmp_dir();
        let i = d.join("messages.mcap");
        std::fs::write(&i, mutate(mcap_base(), &o)).expect("write");
        match recorder::tools::messages(&i) {
            Ok((channels, msgs)) => {
                for (_, ch, _) in &msgs {
                    assert!(channels.iter().any(|c| c.id == *ch), "message on undeclared channel {ch}");
                }
            }
            Err(e) => one_line(&e.to_string()),
        }
    }

    #[test]
    fn fuzz_artifact_arbitrary_bytes(b in prop::collection::vec(any::<u8>(), 0..4096)) {
        check_artifact(&b);
        check_artifact(&reseal(&b));
    }

    #[test]
    fn fuzz_artifact_mutated(o in ops()) {
        let base = artifact_base();
        check_artifact(&mutate(base, &o));
        // The same damage to the payload, resealed with a valid checksum.
        check_artifact(&reseal(&mutate(&base[52..], &o)));
    }
}
