//! The verifying reader against the corruptions of issue 16: a forged chunk size, flipped
//! bits in chunk data and in the summary, truncations; `recover` keeps only what verifies
//! and says what it dropped.

use bus_schema::{Measurement, PlantState};
use recorder::tools::{self, info, recover};
use recorder::{McapRecorder, RecorderConfig};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("ghv-recorder-corrupt-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Three simulated seconds of two topics and log lines, in small chunks.
fn small_log(name: &str) -> PathBuf {
    let p = dir().join(name);
    let cfg = RecorderConfig {
        chunk_size: 4096,
        flush_interval_ns: 500_000_000,
        ..Default::default()
    };
    let mut r = McapRecorder::create(&p, cfg).unwrap();
    let mut meta = BTreeMap::new();
    meta.insert("scenario".to_string(), "test".to_string());
    r.write_metadata(tools::FLIGHT_METADATA, &meta).unwrap();
    for k in 0..300u64 {
        let t = k * 10_000_000;
        let s = PlantState {
            seq: k,
            sim_time_ns: t,
            mach: 6.0 + k as f64 * 1e-4,
            alt_ft: 80_000.0,
            ..Default::default()
        };
        r.record_plant_state(&s).unwrap();
        r.record(&Measurement::from_truth(&s)).unwrap();
        if k % 100 == 0 {
            r.log(t, recorder::foxglove::Level::Info, "test", "tick")
                .unwrap();
        }
    }
    r.finish().unwrap();
    p
}

fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Offsets of the top-level records.
fn records(b: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= b.len() {
        let len = u64::from_le_bytes(b[pos + 1..pos + 9].try_into().unwrap()) as usize;
        out.push((pos, b[pos], len));
        if b[pos] == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    out
}

#[test]
fn an_intact_log_is_finalized_and_reads_back() {
    let p = small_log("intact.mcap");
    let i = info(&p).unwrap();
    assert!(i.has_summary);
    // Per tick: plant state, transform, location fix, measurement; the scene once; 3 log
    // lines; the trail at its points of 0 s and 2 s (a message every second point).
    assert_eq!(i.messages, 300 * 4 + 1 + 3 + 2);
    assert!(i.metadata.contains_key(tools::FLIGHT_METADATA));
    let ps: Vec<PlantState> = tools::read_payloads(&p).unwrap();
    assert_eq!(ps.len(), 300);
    let fixed = dir().join("intact.fixed.mcap");
    let r = recover(&p, &fixed).unwrap();
    assert!(r.input_was_complete && r.problems.is_empty(), "{r:?}");
    assert_eq!(r.messages, i.messages);
    let j = info(&fixed).unwrap();
    assert_eq!(j.messages, i.messages);
    assert!(j.metadata.contains_key(tools::FLIGHT_METADATA));
}

#[test]
fn a_forged_uncompressed_size_is_refused_at_once() {
    let p = small_log("forged.mcap");
    let mut b = std::fs::read(&p).unwrap();
    let (off, _, _) = *records(&b).iter().find(|r| r.1 == 0x06).unwrap();
    // uncompressed_size sits after the opcode, the length and two u64 times.
    b[off + 9 + 16..off + 9 + 24].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let q = write("forged-bad.mcap", &b);
    let t = Instant::now();
    let e = info(&q).unwrap_err().to_string();
    assert!(t.elapsed().as_secs_f64() < 1.0);
    assert!(
        e.contains(&format!(
            "offset {off}: chunk record: uncompressed_size 1099511627776 exceeds the limit"
        )),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1);
    // Recovery drops that chunk, keeps the rest, and says so.
    let r = recover(&q, &dir().join("forged.fixed.mcap")).unwrap();
    assert_eq!(r.dropped_chunks, 1, "{r:?}");
    assert!(r.messages > 0 && !r.input_was_complete);
}

#[test]
fn a_flipped_bit_in_a_chunk_is_caught_and_recovery_keeps_only_what_verifies() {
    let p = small_log("flip.mcap");
    let orig = std::fs::read(&p).unwrap();
    let whole = info(&p).unwrap().messages;
    let chunks: Vec<_> = records(&orig).into_iter().filter(|r| r.1 == 0x06).collect();
    assert!(chunks.len() >= 4, "{}", chunks.len());
    let (off, _, len) = chunks[2];
    for bit in [0usize, 7, 100, 333] {
        let mut b = orig.clone();
        let at = off + 9 + len - 1 - (bit % (len - 60));
        b[at] ^= 1 << (bit % 8);
        let q = write(&format!("flip-{bit}.mcap"), &b);
        let e = info(&q).unwrap_err().to_string();
        assert!(e.contains(&format!("offset {off}: chunk record")), "{e}");
        let fixed = dir().join(format!("flip-{bit}.fixed.mcap"));
        let r = recover(&q, &fixed).unwrap();
        assert_eq!(r.dropped_chunks, 1, "{r:?}");
        assert!(r.messages < whole && r.messages > whole / 2, "{r:?}");
        // Every recovered plant state is one of the originals, bit for bit.
        let good: Vec<PlantState> = tools::read_payloads(&p).unwrap();
        let got: Vec<PlantState> = tools::read_payloads(&fixed).unwrap();
        assert!(got.iter().all(|g| good.contains(g)));
        assert!(got.len() < good.len());
    }
}

#[test]
fn a_wrong_summary_crc_is_not_finalized() {
    let p = small_log("summary.mcap");
    let mut b = std::fs::read(&p).unwrap();
    let n = b.len();
    // The last byte of the summary CRC (just before the end magic).
    b[n - 9] ^= 0x10;
    let q = write("summary-bad.mcap", &b);
    let e = info(&q).unwrap_err().to_string();
    assert!(e.contains("footer record: summary_crc mismatch"), "{e}");
    let r = recover(&q, &dir().join("summary.fixed.mcap")).unwrap();
    assert!(!r.input_was_complete);
    assert_eq!(r.dropped_chunks, 0);
}

#[test]
fn truncations_everywhere_end_in_one_line_or_a_partial_recovery() {
    let p = small_log("trunc.mcap");
    let b = std::fs::read(&p).unwrap();
    let whole = info(&p).unwrap().messages;
    let mut last = 0;
    for cut in (0..b.len()).step_by(b.len() / 97 + 1) {
        let q = write("trunc-cut.mcap", &b[..cut]);
        let e = info(&q).unwrap_err().to_string();
        assert_eq!(e.lines().count(), 1, "{e}");
        match recover(&q, &dir().join("trunc.fixed.mcap")) {
            Ok(r) => {
                assert!(r.messages <= whole && r.messages >= last, "{cut}: {r:?}");
                last = r.messages;
            }
            Err(e) => {
                let e = e.to_string();
                assert!(
                    e.contains("nothing usable") || e.contains("not an MCAP"),
                    "{e}"
                );
            }
        }
    }
}
