//! The malformed-input corpus of issue 16: over a thousand generated cases (seeded, so the
//! same every run) against the release binary: scenario TOML (`ghv scenario check`),
//! operating points (`ghv linearize`, `ghv plant derivative`), trim conditions (`ghv trim`),
//! MCAP logs (`ghv log info|export|recover`) and schedule artifacts (`ghv design check`).
//!
//! Each case runs under a timeout that kills the child. Asserted over the whole corpus:
//! no panic (exit 101 or "panicked"), no abort (a signal), no hang, and every case either a
//! one-line `error: ...` with a non-zero exit or a sane result with exit 0; cases whose
//! input is known to be invalid (absurd or non-finite numbers, wrong types, unknown fields)
//! must be refused.
//!
//! `cargo test --release -p ghv-e2e --test corpus` (the binaries built first).

use ghv_e2e::{ghv, scratch};
use std::fmt::Write as _;
use std::os::unix::process::ExitStatusExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Per-case wall-clock limit; a child still running then is killed and counted as a hang.
const CASE_TIMEOUT: Duration = Duration::from_secs(30);

/// SplitMix64: the corpus's only source of randomness, seeded per family.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Expect {
    /// The input is invalid: it must be refused.
    Fail,
    /// Either a one-line error or a sane result.
    Either,
}

struct Case {
    label: String,
    args: Vec<String>,
    expect: Expect,
}

struct Corpus {
    dir: PathBuf,
    cases: Vec<Case>,
    files: usize,
}

impl Corpus {
    fn file(&mut self, ext: &str, bytes: &[u8]) -> String {
        self.files += 1;
        let p = self.dir.join(format!("c{:05}.{ext}", self.files));
        std::fs::write(&p, bytes).expect("write a case");
        p.display().to_string()
    }
    fn add(&mut self, label: String, args: Vec<String>, expect: Expect) {
        self.cases.push(Case {
            label,
            args,
            expect,
        });
    }
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

/// Byte-level mutations of `base`: truncations, bit flips, bursts of random bytes.
fn byte_mutations(rng: &mut Rng, base: &[u8], n: usize) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for k in 0..n {
        let mut b = base.to_vec();
        let label = match k % 3 {
            0 => {
                let at = rng.below(b.len());
                b.truncate(at);
                format!("truncated at {at}")
            }
            1 => {
                let flips = 1 + rng.below(3);
                let mut l = String::from("bit flips at");
                for _ in 0..flips {
                    let at = rng.below(b.len());
                    b[at] ^= 1 << rng.below(8);
                    let _ = write!(l, " {at}");
                }
                l
            }
            _ => {
                let at = rng.below(b.len());
                let len = 1 + rng.below(64);
                for i in at..(at + len).min(b.len()) {
                    b[i] = rng.next() as u8;
                }
                format!("burst of {len} at {at}")
            }
        };
        out.push((label, b));
    }
    out
}

/// A scenario with every section the parser knows, for the field mutations.
fn rich_scenario() -> String {
    format!(
        "{}recover_periods = 10\nlockstep_timeout_ms = 1000\n\n[profile]\nstart_s = 10.0\nmach = 6.2\nmach_duration_s = 20.0\nalt_ft = 82000.0\nalt_duration_s = 30.0\nbeta_deg = 0.0\nheading_deg = 0.0\nshape = \"cosine\"\n\n[sensors]\nseed = 7\n\n[sensors.channels.mach]\nnoise = 0.0005\ndisturbance = 0.001\ncorner_hz = 0.5\nbias = 0.0\n\n[sensors.channels.q_dps]\nnoise = 0.01\n\n[criteria]\nalt_overshoot_pct = 2.0\nsettle_s = 200.0\nmach_error = 0.01\nalt_error_ft = 100.0\nbeta_deg = 0.1\nphi_deg = 1.0\nmax_faults = 0\nmax_failsafe_s = 0.0\n\n[switching]\nsaturation_s = 0.0\nrestart_limit = 1\n\n[cpu]\nrealtime_priority = 0\naffinity = \"none\"\n\n[dispersion.aero]\nlift = 1.05\n\n[dispersion.actuator]\ndelay_s = 0.01\n",
        ghv_flight::scenario::HOLD_SCENARIO
    )
}

fn is_numeric(v: &str) -> bool {
    let v = v.trim();
    !v.is_empty()
        && v.chars()
            .all(|c| c.is_ascii_digit() || "+-.eE_".contains(c))
        && v.chars().any(|c| c.is_ascii_digit())
}

/// `key = value` of a line, without its comment.
fn key_value(line: &str) -> Option<(&str, &str)> {
    let code = line.split('#').next()?;
    let (k, v) = code.split_once('=')?;
    let k = k.trim();
    (!k.is_empty() && !k.starts_with('[')).then_some((k, v.trim()))
}

fn scenario_cases(c: &mut Corpus) {
    let base = rich_scenario();
    let lines: Vec<&str> = base.lines().collect();
    // The base itself is valid.
    let f = c.file("toml", base.as_bytes());
    c.add(
        "scenario: the rich base".into(),
        s(&["scenario", "check", &f]),
        Expect::Either,
    );
    // Absurd numbers and wrong types in every numeric field: always refused.
    let absurd = [
        "1e308",
        "-1e308",
        "nan",
        "inf",
        "-inf",
        "1e12",
        "-1e12",
        "\"text\"",
        "true",
        "[1, 2]",
        "{ a = 1 }",
        "1979-05-27",
    ];
    // Edge values: refused or accepted, never a crash.
    let edge = [
        "0",
        "-1",
        "1",
        "0.5",
        "-50000.0",
        "100000.0",
        "100000.1",
        "9200000000000000000",
        "18446744073709551616",
        "1e-320",
        "-0.0",
        "4294967296",
    ];
    for (i, line) in lines.iter().enumerate() {
        let Some((k, v)) = key_value(line) else {
            continue;
        };
        let numeric = is_numeric(v);
        let put = |c: &mut Corpus, val: &str, expect: Expect| {
            let mut t: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            t[i] = format!("{k} = {val}");
            let f = c.file("toml", t.join("\n").as_bytes());
            c.add(
                format!("scenario: line {} `{k}` = {val}", i + 1),
                s(&["scenario", "check", &f]),
                expect,
            );
        };
        if numeric {
            for val in absurd {
                put(c, val, Expect::Fail);
            }
            for val in edge {
                // A huge integer is a valid seed; everything else in this list may be either.
                put(c, val, Expect::Either);
            }
            if k != "seed" {
                put(c, "9200000000000000000", Expect::Fail);
            }
        } else {
            for val in ["42", "\"\"", "\"zzz\"", "[]", "3.5"] {
                let e = if val == "42" || val == "[]" || val == "3.5" {
                    Expect::Fail
                } else {
                    Expect::Either
                };
                put(c, val, e);
            }
            put(c, &format!("\"{}\"", "x".repeat(100_000)), Expect::Either);
        }
        // The line removed (a missing field, or a default).
        let t: Vec<&str> = lines
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, l)| *l)
            .collect();
        let f = c.file("toml", t.join("\n").as_bytes());
        c.add(
            format!("scenario: line {} `{k}` removed", i + 1),
            s(&["scenario", "check", &f]),
            Expect::Either,
        );
        // The line twice: a duplicate key.
        let mut t: Vec<&str> = lines.clone();
        t.insert(i, line);
        let f = c.file("toml", t.join("\n").as_bytes());
        c.add(
            format!("scenario: line {} `{k}` duplicated", i + 1),
            s(&["scenario", "check", &f]),
            Expect::Fail,
        );
    }
    // Unknown fields in every table, and every table header removed.
    for (i, line) in lines.iter().enumerate() {
        if !line.trim_start().starts_with('[') {
            continue;
        }
        let mut t: Vec<&str> = lines.clone();
        t.insert(i + 1, "bogus_field = 1.0");
        let f = c.file("toml", t.join("\n").as_bytes());
        c.add(
            format!("scenario: unknown field under {line}"),
            s(&["scenario", "check", &f]),
            Expect::Fail,
        );
        let t: Vec<&str> = lines
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, l)| *l)
            .collect();
        let f = c.file("toml", t.join("\n").as_bytes());
        c.add(
            format!("scenario: header {line} removed"),
            s(&["scenario", "check", &f]),
            Expect::Either,
        );
    }
    // Unknown tables and top-level fields, sections of the wrong type.
    for extra in [
        "\n[turbo]\nx = 1\n",
        "\nwind = 3\n",
        "\n[sensors.channels.nonsense]\nnoise = 1.0\n",
        "\n[[events]]\nt_s = 5.0\nswitch_to = \"backup\"\n",
        "\n[dispersion.aero]\nlfit = 1.1\n",
        "\n[guidance]\nkind = \"warp\"\n",
        "\n[guidance]\nkind = \"hold\"\ncommand = [\"x\"]\n",
        "\n[guidance]\nkind = \"outer-loops\"\ngains = \"/dev/zero\"\n",
        "\n[guidance]\nkind = \"outer-loops\"\ngains = \"/nonexistent/gains.toml\"\n",
        "\n[backup_controller]\nkind = \"no-such-kind\"\n",
        "\n[backup_controller]\nkind = \"process\"\ncommand = []\n",
    ] {
        let f = c.file("toml", format!("{base}{extra}").as_bytes());
        c.add(
            format!("scenario: appended {extra:?}"),
            s(&["scenario", "check", &f]),
            Expect::Fail,
        );
    }
    // The controller slot's parameters.
    for (t, expect) in [
        ("kind = \"lqr-point\"\nmach = 1e308", Expect::Fail),
        ("kind = \"lqr-point\"\nalt_ft = -50000.0", Expect::Fail),
        ("kind = \"lqr-point\"\nweight_lb = nan", Expect::Fail),
        ("kind = \"lqr-point\"\nwhatever = 1", Expect::Fail),
        ("kind = 7", Expect::Fail),
        ("kind = \"hinf-schedule\"\nschedule = 3", Expect::Fail),
        (
            "kind = \"hinf-schedule\"\nschedule_every_ticks = 0",
            Expect::Fail,
        ),
        (
            "kind = \"hinf-schedule\"\nweights = \"/nonexistent.toml\"",
            Expect::Fail,
        ),
        ("kind = \"process\"\ncommand = [\"\"]", Expect::Fail),
        (
            "kind = \"process\"\ncommand = [\"x\"]\nenv = { GHV_PREFIX = \"y\" }",
            Expect::Fail,
        ),
    ] {
        let text = base.replace("kind = \"lqr-point\"", t);
        let f = c.file("toml", text.as_bytes());
        c.add(
            format!("scenario: [controller] {t:?}"),
            s(&["scenario", "check", &f]),
            expect,
        );
    }
    // Byte-level damage, of the rich base and of the embedded climb.
    let mut rng = Rng(0x5ce7_a410);
    for (label, b) in byte_mutations(&mut rng, base.as_bytes(), 150) {
        let f = c.file("toml", &b);
        c.add(
            format!("scenario: {label}"),
            s(&["scenario", "check", &f]),
            Expect::Either,
        );
    }
    let climb = ghv_flight::scenario::DEFAULT_SCENARIO.as_bytes();
    for (label, b) in byte_mutations(&mut rng, climb, 60) {
        let f = c.file("toml", &b);
        c.add(
            format!("climb scenario: {label}"),
            s(&["scenario", "check", &f]),
            Expect::Either,
        );
    }
    // Not a scenario at all.
    let big = vec![b'#'; 20 << 20];
    let nonutf8 = [0xff, 0xfe, 0x00, 0x80, b'\n'];
    for (label, bytes) in [
        ("empty", &b""[..]),
        ("20 MB of comment", &big[..]),
        ("not UTF-8", &nonutf8[..]),
        ("a key without a value", &b"a = "[..]),
    ] {
        let f = c.file("toml", bytes);
        c.add(
            format!("scenario: {label}"),
            s(&["scenario", "check", &f]),
            Expect::Fail,
        );
    }
    let deep = format!("a = {}1{}", "[".repeat(50_000), "]".repeat(50_000));
    let f = c.file("toml", deep.as_bytes());
    c.add(
        "scenario: 50,000 nested arrays".into(),
        s(&["scenario", "check", &f]),
        Expect::Fail,
    );
    for p in ["/dev/zero", "/nonexistent.toml", "/tmp"] {
        c.add(
            format!("scenario: {p}"),
            s(&["scenario", "check", p]),
            Expect::Fail,
        );
    }
}

fn op_cases(c: &mut Corpus) {
    let out = Command::new(ghv())
        .args([
            "trim",
            "--mach",
            "6",
            "--alt-ft",
            "80000",
            "--weight-lb",
            "200000",
            "--json",
        ])
        .output()
        .expect("ghv trim");
    assert!(out.status.success(), "trim for the base operating point");
    let base = String::from_utf8(out.stdout).expect("UTF-8");
    let lines: Vec<&str> = base.lines().collect();
    let f = c.file("json", base.as_bytes());
    c.add(
        "op: the trim itself".into(),
        s(&["linearize", "--operating-point", &f]),
        Expect::Either,
    );
    let absurd = [
        "1e308", "-1e308", "1e400", "\"x\"", "null", "true", "[]", "{}", "NaN", "Infinity",
        "-1e300",
    ];
    let edge = ["0", "-1", "1e5", "-50000", "0.5", "1e-320", "-0.0", "3"];
    let mut rng = Rng(0x0b_0b);
    for (i, line) in lines.iter().enumerate() {
        let Some((k, v)) = line.split_once(':') else {
            continue;
        };
        let v = v.trim().trim_end_matches(',');
        if !is_numeric(v) {
            continue;
        }
        let comma = if line.trim_end().ends_with(',') {
            ","
        } else {
            ""
        };
        let key = k.trim().trim_matches('"').to_string();
        let put = |c: &mut Corpus, val: &str, expect: Expect, rng: &mut Rng| {
            let mut t: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            t[i] = format!("{k}: {val}{comma}");
            let f = c.file("json", t.join("\n").as_bytes());
            // Every third case through `plant derivative`, the rest through `linearize`.
            let cmd = if rng.below(3) == 0 {
                s(&["plant", "derivative", "--operating-point", &f])
            } else {
                s(&["linearize", "--operating-point", &f])
            };
            c.add(format!("op: `{key}` = {val}"), cmd, expect);
        };
        // The trim figures are optional and informational: null or absent is fine, and
        // only their type and finiteness matter.
        let optional = ["alpha_deg", "residual_norm", "iterations"].contains(&key.as_str());
        for val in absurd {
            let e = if optional && ["1e308", "null"].contains(&val) {
                Expect::Either
            } else {
                Expect::Fail
            };
            put(c, val, e, &mut rng);
        }
        for val in edge {
            put(c, val, Expect::Either, &mut rng);
        }
        // The key removed.
        let mut t: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        t[i] = String::new();
        let f = c.file("json", t.join("\n").as_bytes());
        c.add(
            format!("op: `{key}` removed"),
            s(&["linearize", "--operating-point", &f]),
            // Removing the last key of an object leaves a trailing comma: invalid JSON.
            if optional && !comma.is_empty() {
                Expect::Either
            } else {
                Expect::Fail
            },
        );
    }
    // Unknown keys.
    for extra in ["\"bogus\": 1", "\"state\": {}", "\"input\": 3"] {
        let text = base.replacen('{', &format!("{{\n  {extra},"), 1);
        let f = c.file("json", text.as_bytes());
        c.add(
            format!("op: added {extra}"),
            s(&["linearize", "--operating-point", &f]),
            Expect::Fail,
        );
    }
    for (label, b) in byte_mutations(&mut rng, base.as_bytes(), 60) {
        let f = c.file("json", &b);
        c.add(
            format!("op: {label}"),
            s(&["linearize", "--operating-point", &f]),
            Expect::Either,
        );
    }
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    for (label, bytes) in [
        ("empty", &b""[..]),
        ("100,000 nested arrays", deep.as_bytes()),
    ] {
        let f = c.file("json", bytes);
        c.add(
            format!("op: {label}"),
            s(&["linearize", "--operating-point", &f]),
            Expect::Fail,
        );
    }
    for p in ["/dev/zero", "/nonexistent.json", "/tmp"] {
        c.add(
            format!("op: {p}"),
            s(&["linearize", "--operating-point", p]),
            Expect::Fail,
        );
        c.add(
            format!("op: derivative {p}"),
            s(&["plant", "derivative", "--operating-point", p]),
            Expect::Fail,
        );
    }
    // Trim conditions on the command line.
    let vals = [
        ("6", "80000", "200000", Expect::Either),
        ("1e308", "80000", "200000", Expect::Fail),
        ("6", "1e308", "200000", Expect::Fail),
        ("6", "80000", "1e308", Expect::Fail),
        ("nan", "80000", "200000", Expect::Fail),
        ("6", "nan", "200000", Expect::Fail),
        ("6", "80000", "inf", Expect::Fail),
        ("6", "-50000", "200000", Expect::Fail),
        ("-6", "80000", "200000", Expect::Fail),
        ("6", "80000", "-200000", Expect::Fail),
        ("6", "80000", "0", Expect::Fail),
        ("0", "80000", "200000", Expect::Fail),
        ("30", "80000", "200000", Expect::Fail),
        ("6", "250000", "200000", Expect::Fail),
        ("4", "80000", "200000", Expect::Either),
        ("6", "0", "200000", Expect::Either),
        ("6", "150000", "200000", Expect::Either),
        ("6", "80000", "100", Expect::Either),
        ("7.9", "120000", "999999", Expect::Either),
        ("5", "20000", "150000", Expect::Either),
    ];
    for (m, h, w, e) in vals {
        c.add(
            format!("trim: M {m}, {h} ft, {w} lb"),
            s(&["trim", "--mach", m, "--alt-ft", h, "--weight-lb", w]),
            e,
        );
        c.add(
            format!("linearize: M {m}, {h} ft, {w} lb"),
            s(&["linearize", "--mach", m, "--alt-ft", h, "--weight-lb", w]),
            e,
        );
    }
}

/// Three simulated seconds of two topics and log lines, in small chunks.
fn small_log(p: &Path) {
    use bus_schema::{Measurement, PlantState};
    let cfg = recorder::RecorderConfig {
        chunk_size: 4096,
        flush_interval_ns: 500_000_000,
        ..Default::default()
    };
    let mut r = recorder::McapRecorder::create(p, cfg).expect("recorder");
    let mut meta = std::collections::BTreeMap::new();
    meta.insert("scenario".to_string(), "corpus".to_string());
    r.write_metadata(recorder::tools::FLIGHT_METADATA, &meta)
        .expect("metadata");
    for k in 0..300u64 {
        let t = k * 10_000_000;
        let st = PlantState {
            seq: k,
            sim_time_ns: t,
            mach: 6.0 + k as f64 * 1e-4,
            alt_ft: 80_000.0,
            ..Default::default()
        };
        r.record_plant_state(&st).expect("record");
        r.record(&Measurement::from_truth(&st)).expect("record");
        if k % 100 == 0 {
            r.log(t, recorder::foxglove::Level::Info, "corpus", "tick")
                .expect("log");
        }
    }
    r.finish().expect("finish");
}

/// Offsets `(position, opcode, length)` of the top-level MCAP records.
fn records(b: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= b.len() {
        let len = u64::from_le_bytes(b[pos + 1..pos + 9].try_into().expect("8 bytes")) as usize;
        out.push((pos, b[pos], len));
        if b[pos] == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    out
}

fn mcap_cases(c: &mut Corpus) {
    let p = c.dir.join("base.mcap");
    small_log(&p);
    let base = std::fs::read(&p).expect("the base log");
    let mut rng = Rng(0x3ca9);
    let mut logs: Vec<(String, String, Expect)> = Vec::new();
    logs.push(("intact".into(), c.file("mcap", &base), Expect::Either));
    for (label, b) in byte_mutations(&mut rng, &base, 150) {
        let f = c.file("mcap", &b);
        logs.push((label, f, Expect::Either));
    }
    // Forged record lengths: huge, off by one, zero.
    let recs = records(&base);
    for k in 0..60 {
        let (pos, op, len) = recs[rng.below(recs.len())];
        let forged: u64 = match k % 6 {
            0 => u64::MAX,
            1 => 1 << 40,
            2 => len as u64 + 1,
            3 => (len as u64).saturating_sub(1),
            4 => 0,
            _ => rng.next(),
        };
        let mut b = base.clone();
        b[pos + 1..pos + 9].copy_from_slice(&forged.to_le_bytes());
        let f = c.file("mcap", &b);
        logs.push((
            format!("record 0x{op:02x} at {pos}: length {len} forged to {forged}"),
            f,
            Expect::Either,
        ));
    }
    // Forged lengths inside chunks (uncompressed size, compressed size: the 8-byte fields
    // after the chunk's start and end times).
    for (pos, op, _) in recs.iter().filter(|r| r.1 == 0x06).take(10) {
        for (off, what) in [
            (9 + 16, "uncompressed_size"),
            (9 + 16 + 8 + 4, "compression length"),
        ] {
            for forged in [u64::MAX, 1 << 40, 0] {
                let mut b = base.clone();
                if pos + off + 8 <= b.len() {
                    b[pos + off..pos + off + 8].copy_from_slice(&forged.to_le_bytes());
                }
                let f = c.file("mcap", &b);
                logs.push((
                    format!("chunk 0x{op:02x} at {pos}: {what} forged to {forged}"),
                    f,
                    Expect::Either,
                ));
            }
        }
    }
    for (label, bytes) in [
        ("empty", &b""[..]),
        ("magic only", &base[..8]),
        ("zeros", &[0u8; 4096][..]),
    ] {
        let f = c.file("mcap", bytes);
        logs.push((label.into(), f, Expect::Fail));
    }
    for (k, (label, f, e)) in logs.into_iter().enumerate() {
        c.add(format!("log info: {label}"), s(&["log", "info", &f]), e);
        match k % 4 {
            0 => {
                let out = format!("{f}.recovered.mcap");
                c.add(
                    format!("log recover: {label}"),
                    s(&["log", "recover", &f, &out]),
                    e,
                );
            }
            1 => {
                let out = format!("{f}.csv");
                c.add(
                    format!("log export: {label}"),
                    s(&["log", "export", &f, "--csv", &out]),
                    e,
                );
            }
            _ => {}
        }
    }
    c.add(
        "log info: /dev/zero".into(),
        s(&["log", "info", "/dev/zero"]),
        Expect::Fail,
    );
}

fn artifact_cases(c: &mut Corpus) {
    use controller::schedule::artifact;
    use sha2::Digest as _;
    let p = c.dir.join("base.bin");
    let out = Command::new(ghv())
        .args([
            "design",
            "schedule",
            "--mach",
            "6:6:0.1",
            "--weight",
            "195000:200000:5000",
            "--alt",
            "80000:80000:2000",
            "--out",
        ])
        .arg(&p)
        .output()
        .expect("ghv design schedule");
    assert!(
        out.status.success(),
        "a two-node schedule: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let base = std::fs::read(&p).expect("the base artifact");
    let check = |f: &str| s(&["design", "check", f]);
    let f = c.file("bin", &base);
    c.add("artifact: intact".into(), check(&f), Expect::Either);
    let mut rng = Rng(0xa47);
    for (label, b) in byte_mutations(&mut rng, &base, 90) {
        let f = c.file("bin", &b);
        c.add(format!("artifact: {label}"), check(&f), Expect::Either);
    }
    // Every header byte flipped.
    for at in 0..52 {
        let mut b = base.clone();
        b[at] ^= 0x10;
        let f = c.file("bin", &b);
        c.add(
            format!("artifact: header byte {at} flipped"),
            check(&f),
            Expect::Fail,
        );
    }
    // Forged payload lengths.
    for forged in [u64::MAX, 1 << 40, 0, (base.len() - 52) as u64 + 1] {
        let mut b = base.clone();
        b[12..20].copy_from_slice(&forged.to_le_bytes());
        let f = c.file("bin", &b);
        c.add(
            format!("artifact: payload length forged to {forged}"),
            check(&f),
            Expect::Fail,
        );
    }
    // Forged payloads with a recomputed checksum: the decoder and the structural checks
    // are all that stand between them and a flight.
    let reseal = |payload: &[u8]| {
        let mut b = base[..12].to_vec();
        b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        b.extend_from_slice(&sha2::Sha256::digest(payload));
        b.extend_from_slice(payload);
        b
    };
    for (label, payload) in byte_mutations(&mut rng, &base[52..], 60) {
        let f = c.file("bin", &reseal(&payload));
        c.add(
            format!("artifact: resealed payload, {label}"),
            check(&f),
            Expect::Either,
        );
    }
    // A forged string length (the code version's, after the format version and the input
    // hash) in a resealed payload: refused before anything is allocated.
    for forged in [u64::MAX, 1 << 61, 1 << 40, 1 << 31] {
        let mut payload = base[52..52 + 33].to_vec();
        payload.push(0xfd);
        payload.extend_from_slice(&forged.to_le_bytes());
        payload.extend_from_slice(&base[52 + 34..]);
        let f = c.file("bin", &reseal(&payload));
        c.add(
            format!("artifact: resealed, code version length forged to {forged}"),
            check(&f),
            Expect::Fail,
        );
    }
    let good = artifact::decode(&base, "base").expect("the base decodes");
    let forge = |label: &str, edit: &dyn Fn(&mut artifact::Schedule), c: &mut Corpus| {
        let mut s = good.clone();
        edit(&mut s);
        let b = artifact::encode(&s).expect("encode");
        let f = c.file("bin", &b);
        c.add(
            format!("artifact: forged, {label}"),
            check(&f),
            Expect::Fail,
        );
    };
    forge("no nodes", &|s| s.nodes.clear(), c);
    forge("a node too many", &|s| s.nodes.push(s.nodes[0].clone()), c);
    forge(
        "A_k short",
        &|s| {
            s.nodes[0].ak.pop();
        },
        c,
    );
    forge("B_k long", &|s| s.nodes[0].bk.push(1.0), c);
    forge("NaN in C_k", &|s| s.nodes[0].ck[3] = f64::NAN, c);
    forge(
        "inf in the trim",
        &|s| s.nodes[1].trim_u[1] = f64::INFINITY,
        c,
    );
    forge(
        "a node off its grid point",
        &|s| s.nodes[0].point.0 = 9.0,
        c,
    );
    forge("an empty Mach axis", &|s| s.grid.mach.clear(), c);
    forge(
        "a NaN on the altitude axis",
        &|s| s.grid.alt_ft[0] = f64::NAN,
        c,
    );
    forge(
        "a decreasing weight axis",
        &|s| s.grid.weight_lb.reverse(),
        c,
    );
    forge("nodes swapped", &|s| s.nodes.swap(0, 1), c);
    forge(
        "a 10^6-point axis",
        &|s| s.grid.mach = (0..1_000_000).map(|i| 4.0 + i as f64 * 1e-6).collect(),
        c,
    );
    for p in ["/dev/zero", "/nonexistent.bin", "/tmp"] {
        c.add(format!("artifact: {p}"), check(p), Expect::Fail);
    }
}

#[derive(Default)]
struct Tally {
    ok: usize,
    refused: usize,
    failures: Vec<String>,
}

fn run_case(case: &Case, out_path: &Path, err_path: &Path) -> Result<bool, String> {
    let stdout = std::fs::File::create(out_path).expect("stdout file");
    let stderr = std::fs::File::create(err_path).expect("stderr file");
    let mut child = Command::new(ghv())
        .args(&case.args)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .spawn()
        .expect("ghv starts");
    let start = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait") {
            break st;
        }
        if start.elapsed() > CASE_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("HANG (killed after {CASE_TIMEOUT:?})"));
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let out = std::fs::read(out_path).unwrap_or_default();
    let err = std::fs::read(err_path).unwrap_or_default();
    let (out, err) = (String::from_utf8_lossy(&out), String::from_utf8_lossy(&err));
    let head = |t: &str| t.chars().take(300).collect::<String>().replace('\n', " | ");
    if let Some(sig) = status.signal() {
        return Err(format!("ABORT (signal {sig}): {}", head(&err)));
    }
    if status.code() == Some(101) || err.contains("panicked") {
        return Err(format!("PANIC: {}", head(&err)));
    }
    if status.success() {
        if case.expect == Expect::Fail {
            return Err(format!("ACCEPTED an invalid input: {}", head(&out)));
        }
        let non_finite = out
            .split(|c: char| !(c.is_alphanumeric() || "+-.".contains(c)))
            .any(|w| ["NaN", "inf", "-inf", "+inf", "null"].contains(&w));
        if out.trim().is_empty() || non_finite {
            return Err(format!(
                "exit 0 with an empty or non-finite result: {}",
                head(&out)
            ));
        }
        return Ok(true);
    }
    // A refusal: exactly one line, `error: ...`. Tools that report progress (recover's
    // drop report) may print lines before it; the error itself is the last, single line.
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    let errors: Vec<&&str> = lines.iter().filter(|l| l.starts_with("error:")).collect();
    if errors.len() != 1 || !lines.last().is_some_and(|l| l.starts_with("error:")) {
        return Err(format!(
            "exit {:?} without a one-line error: {}",
            status.code(),
            head(&err)
        ));
    }
    if !case.args.iter().any(|a| a == "recover") && lines.len() != 1 {
        return Err(format!(
            "a refusal of {} lines: {}",
            lines.len(),
            head(&err)
        ));
    }
    Ok(false)
}

#[test]
fn a_thousand_malformed_inputs_get_one_line_errors_or_correct_results() {
    let t0 = Instant::now();
    let dir = scratch("corpus", "cases");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("corpus folder");
    let mut c = Corpus {
        dir: dir.clone(),
        cases: Vec::new(),
        files: 0,
    };
    scenario_cases(&mut c);
    let n_scn = c.cases.len();
    op_cases(&mut c);
    let n_op = c.cases.len() - n_scn;
    mcap_cases(&mut c);
    let n_mcap = c.cases.len() - n_scn - n_op;
    artifact_cases(&mut c);
    let n_art = c.cases.len() - n_scn - n_op - n_mcap;
    let total = c.cases.len();
    assert!(total >= 1000, "only {total} cases");

    let next = AtomicUsize::new(0);
    let tally = Mutex::new(Tally::default());
    let workers = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(2)
        .min(4);
    std::thread::scope(|sc| {
        for w in 0..workers {
            let (c, next, tally, dir) = (&c, &next, &tally, &dir);
            sc.spawn(move || {
                let (o, e) = (dir.join(format!("w{w}.out")), dir.join(format!("w{w}.err")));
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(case) = c.cases.get(i) else {
                        return;
                    };
                    let r = run_case(case, &o, &e);
                    let mut t = tally.lock().expect("tally");
                    match r {
                        Ok(true) => t.ok += 1,
                        Ok(false) => t.refused += 1,
                        Err(why) => t.failures.push(format!(
                            "{}: ghv {}: {why}",
                            case.label,
                            case.args.join(" ")
                        )),
                    }
                }
            });
        }
    });
    let t = tally.into_inner().expect("tally");
    eprintln!(
        "corpus: {total} cases ({n_scn} scenario, {n_op} operating point/trim, {n_mcap} MCAP, {n_art} artifact): {} results, {} one-line errors, {} failures, {:.1} s",
        t.ok,
        t.refused,
        t.failures.len(),
        t0.elapsed().as_secs_f64()
    );
    assert!(
        t.failures.is_empty(),
        "{} of {total} cases failed:\n{}",
        t.failures.len(),
        t.failures.join("\n")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 26's families: a recover onto its own input (or a hard link of it), extreme
/// replay speeds, every command writing into a full stdout, an empty or bad prefix, and a
/// process behind a wrapper that never connects: each a one-line error with a non-zero
/// exit, no panic, no hang, nothing destroyed, nothing left running.
#[test]
fn issue_26_families_end_in_one_line_errors() {
    let dir = scratch("corpus26", "cases");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // A small finalized log.
    let log = dir.join("small.mcap");
    {
        let mut r =
            recorder::McapRecorder::create(&log, recorder::RecorderConfig::default()).unwrap();
        for k in 0..200u64 {
            let st = bus_schema::PlantState {
                seq: k,
                sim_time_ns: k * 10_000_000,
                mach: 6.0,
                alt_ft: 80_000.0,
                ..Default::default()
            };
            r.record_plant_state(&st).unwrap();
            r.record(&bus_schema::Measurement::from_truth(&st)).unwrap();
        }
        r.finish().unwrap();
    }
    let original = std::fs::read(&log).unwrap();
    let link = dir.join("link.mcap");
    std::fs::hard_link(&log, &link).unwrap();
    let scn = dir.join("hold.toml");
    std::fs::write(&scn, ghv_flight::scenario::HOLD_SCENARIO).unwrap();
    let wrapper = dir.join("wrapper.toml");
    std::fs::write(
        &wrapper,
        ghv_flight::scenario::HOLD_SCENARIO.replace(
            "kind = \"lqr-point\"",
            "kind = \"process\"\ncommand = [\"/bin/sh\", \"-c\", \"sleep 777.25; true\"]",
        ),
    )
    .unwrap();
    let (l, k, sc, w) = (
        log.display().to_string(),
        link.display().to_string(),
        scn.display().to_string(),
        wrapper.display().to_string(),
    );
    let out = dir.join("out").display().to_string();
    // (arguments, stdout to /dev/full, what the one line must say)
    let cases: Vec<(Vec<String>, bool, &str)> = vec![
        (
            s(&["log", "recover", &l, &l]),
            false,
            "would destroy the only copy",
        ),
        (s(&["log", "recover", &l, &k]), false, "hard link"),
        (s(&["replay", &l, "--speed", "1e-300"]), false, "--speed"),
        (s(&["replay", &l, "--speed", "1e300"]), false, "--speed"),
        (s(&["replay", &l, "--speed", "nan"]), false, "--speed"),
        (s(&["replay", &l, "--prefix", ""]), false, "--prefix"),
        (
            s(&["run", &sc, "--prefix", "", "--out", &out]),
            false,
            "--prefix",
        ),
        (
            s(&["run", &sc, "--prefix", "a/b", "--out", &out]),
            false,
            "--prefix",
        ),
        (
            s(&["ctl", "switch", "backup", "--prefix", ""]),
            false,
            "--prefix",
        ),
        (s(&["log", "info", &l]), true, "writing to stdout"),
        (s(&["log", "info", &l, "--json"]), true, "writing to stdout"),
        (s(&["scenario", "check", &sc]), true, "writing to stdout"),
        (
            s(&[
                "trim",
                "--mach",
                "6",
                "--alt-ft",
                "80000",
                "--weight-lb",
                "200000",
                "--json",
            ]),
            true,
            "writing to stdout",
        ),
        (s(&["design", "lqr", "--json"]), true, "writing to stdout"),
        (s(&["--version"]), true, ""),
        (
            s(&[
                "run",
                &w,
                "--ready-timeout-s",
                "1",
                "--no-report",
                "--out",
                &out,
            ]),
            false,
            "not every node connected within 1 s",
        ),
    ];
    let mut failures = Vec::new();
    for (args, full, needle) in &cases {
        let mut cmd = Command::new(ghv());
        cmd.args(args).stdin(Stdio::null()).stderr(Stdio::piped());
        if *full {
            cmd.stdout(
                std::fs::OpenOptions::new()
                    .write(true)
                    .open("/dev/full")
                    .unwrap(),
            );
        } else {
            cmd.stdout(Stdio::piped());
        }
        let t0 = Instant::now();
        let mut child = cmd.spawn().unwrap();
        let status = loop {
            if let Some(st) = child.try_wait().unwrap() {
                break Some(st);
            }
            if t0.elapsed() > CASE_TIMEOUT {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        let name = format!(
            "ghv {}{}",
            args.join(" "),
            if *full { " > /dev/full" } else { "" }
        );
        let Some(st) = status else {
            failures.push(format!("{name}: hung"));
            continue;
        };
        if st.signal().is_some() || st.code() == Some(101) || err.contains("panicked") {
            failures.push(format!("{name}: crashed ({st:?}): {err}"));
            continue;
        }
        // `--version` writes one line and is the one case clap prints itself.
        if needle.is_empty() {
            continue;
        }
        let errs: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
        if st.success() || errs.len() != 1 || !errs[0].contains(needle) {
            failures.push(format!("{name}: expected one `error: ...{needle}...` line and a failure, got {st:?}: {err}"));
        }
    }
    // `--version` into a full stdout: clap's own printing must not panic either (checked
    // above); the damaged-input cases destroyed nothing.
    assert_eq!(
        std::fs::read(&log).unwrap(),
        original,
        "the input log was changed"
    );
    let leftover: Vec<String> = std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| std::fs::read(e.path().join("cmdline")).ok())
        .map(|c| String::from_utf8_lossy(&c).replace('\0', " "))
        .filter(|c| c.contains("sleep 777.25"))
        .collect();
    assert!(leftover.is_empty(), "left running: {leftover:?}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}
