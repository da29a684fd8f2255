//! The README is the cross-language contract: it must match the compiled layout exactly.
//!
//! Regenerates the tables from the field tables (which are built with `offset_of!`) and
//! fails if `README.md` differs. `BLESS=1 cargo test -p bus-schema --test layout_doc`
//! rewrites the generated section instead.

use bus_schema::doc::{all_payloads, splice_readme, BEGIN_MARKER, END_MARKER};
use bus_schema::layout::{layout_fingerprint, layout_is_dense, ParsedTypeName};

const README: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");

#[test]
fn readme_matches_layout() {
    let current = std::fs::read_to_string(README).expect("read README.md");
    let fresh = splice_readme(&current).unwrap_or_else(|| {
        panic!("README.md lacks the markers\n{BEGIN_MARKER}\n...\n{END_MARKER}")
    });
    if std::env::var_os("BLESS").is_some_and(|v| v == "1") {
        if fresh != current {
            std::fs::write(README, &fresh).expect("write README.md");
        }
        return;
    }
    if fresh != current {
        let diff: Vec<String> = current
            .lines()
            .zip(fresh.lines())
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .take(10)
            .map(|(i, (a, b))| format!("line {}:\n  README: {a}\n  layout: {b}", i + 1))
            .collect();
        panic!(
            "README.md is out of date with the compiled layout (run with BLESS=1 after \
             checking whether SCHEMA_VERSION must be bumped). First differences:\n{}\n\
             (README has {} lines, expected {})",
            diff.join("\n"),
            current.lines().count(),
            fresh.lines().count()
        );
    }
}

/// Independent check of the tables themselves, so a bug in the macro cannot hide behind
/// a README that was blessed from the same bug.
#[test]
fn field_tables_are_exact() {
    for p in all_payloads() {
        assert!(layout_is_dense(p.fields, p.size), "{} not dense", p.base);
        assert_eq!(p.align, 8, "{}: every payload is 8-byte aligned", p.base);
        assert_eq!(p.size % 8, 0, "{}", p.base);
        assert_eq!(
            p.fingerprint,
            layout_fingerprint(p.fields, p.size, p.align),
            "{}",
            p.base
        );
        let parsed = ParsedTypeName::parse(p.type_name).expect("ghv type name");
        assert_eq!(parsed.base, p.base);
        assert_eq!(parsed.fingerprint, p.fingerprint);
        assert_eq!(parsed.version, bus_schema::SCHEMA_VERSION);
        let names: Vec<_> = p.fields.iter().map(|f| f.name).collect();
        assert_eq!(
            &names[..3],
            &["seq", "sim_time_ns", "mono_ns"],
            "{}",
            p.base
        );
        for f in p.fields {
            assert!(!f.doc.trim().is_empty(), "{}.{} has no doc", p.base, f.name);
            assert!(!f.unit.is_empty(), "{}.{} has no unit", p.base, f.name);
        }
    }
}

/// Hand-checked offsets of the two payloads most likely to be reimplemented elsewhere.
#[test]
fn spot_check_offsets() {
    use bus_schema::{PlantState, SurfaceCommand};
    use core::mem::offset_of;
    assert_eq!(offset_of!(PlantState, north_ft), 24);
    assert_eq!(offset_of!(PlantState, weight_lb), 24 + 12 * 8);
    assert_eq!(offset_of!(PlantState, mach), 24 + 13 * 8);
    assert_eq!(offset_of!(SurfaceCommand, plant_seq), 24);
    assert_eq!(offset_of!(SurfaceCommand, right_elevon_deg), 24 + 6 * 8);
    assert_eq!(core::mem::size_of::<SurfaceCommand>(), 80);
}

/// The examples of the README's prose name the payload as this build has it: a C++ peer's
/// `IOX2_TYPE_NAME` line and the refusal a peer of another version gets (the transport's
/// format; its `tests/transport.rs` produces the real message).
#[test]
fn prose_examples_name_the_current_layout() {
    use bus_schema::{BusPayload, SurfaceCommand};
    let readme = std::fs::read_to_string(README).unwrap();
    let cpp = format!(
        "static constexpr const char* IOX2_TYPE_NAME = \"{}\";",
        SurfaceCommand::bus_type_name()
    );
    assert!(readme.contains(&cpp), "README lacks `{cpp}`");
    let refusal = format!(
        "service 'ghv/surface_cmd' carries ghv.SurfaceCommand v{} (fingerprint {:016x}, {} bytes) but this peer speaks ghv.SurfaceCommand v",
        bus_schema::SCHEMA_VERSION,
        SurfaceCommand::FINGERPRINT,
        std::mem::size_of::<SurfaceCommand>()
    );
    assert!(readme.contains(&refusal), "README lacks `{refusal}...`");
    // Untagged code blocks would be compiled as Rust by the transport's README doctest.
    let mut open = false;
    for (i, l) in readme.lines().enumerate() {
        let Some(tag) = l.trim_start().strip_prefix("```") else {
            continue;
        };
        if !open {
            assert!(
                !tag.is_empty(),
                "line {}: a code block without a language tag",
                i + 1
            );
        }
        open = !open;
    }
}
