//! The recorder's MCAP writer read back by an independent reader (the `mcap` crate:
//! linear with its CRC checks, and indexed through the summary's chunk and message
//! indexes) and by the verifying reader of `ghv log info`.

use recorder::mcap_out::McapOut;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ghv-mcap-out-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `(topic, sequence, log_time, data)` of every message written.
type Written = Vec<(String, u32, u64, Vec<u8>)>;

/// A file of four channels (one without a schema, two sharing one), metadata before and
/// between chunks, an explicit flush, and many small chunks.
fn write_sample(path: &std::path::Path) -> Written {
    let mut w = McapOut::create(path, "test", 2048).unwrap();
    let s1 = w.add_schema("a.A", "protobuf", b"schema-a").unwrap();
    let s2 = w.add_schema("b.B", "jsonschema", b"{}").unwrap();
    assert_eq!(w.add_schema("a.A", "protobuf", b"schema-a").unwrap(), s1);
    let mut meta = BTreeMap::new();
    meta.insert("scenario".to_string(), "sample".to_string());
    w.write_metadata("flight", &meta).unwrap();
    let mut cmeta = BTreeMap::new();
    cmeta.insert("k".to_string(), "v".to_string());
    let topics = ["/a", "/b", "/raw", "/a2"];
    let ids = [
        w.add_channel(s1, topics[0], "protobuf", &BTreeMap::new())
            .unwrap(),
        w.add_channel(s2, topics[1], "json", &cmeta).unwrap(),
        w.add_channel(0, topics[2], "bytes", &BTreeMap::new())
            .unwrap(),
        w.add_channel(s1, topics[3], "protobuf", &BTreeMap::new())
            .unwrap(),
    ];
    let mut out = Vec::new();
    for k in 0..3000u32 {
        let c = (k % 7 % 4) as usize;
        let t = 1_000 + u64::from(k) * 10_000_000;
        let data: Vec<u8> = (0..(k % 50)).map(|i| (i as u8) ^ (k as u8)).collect();
        w.write(ids[c], k, t, t + 1, &data).unwrap();
        out.push((topics[c].to_string(), k, t, data));
        if k == 1500 {
            w.flush().unwrap();
            w.write_metadata("midway", &BTreeMap::new()).unwrap();
        }
    }
    w.finish().unwrap();
    out
}

#[test]
fn a_file_reads_back_in_order_through_the_mcap_crate_and_the_verifying_reader() {
    let d = dir("read");
    let p = d.join("sample.mcap");
    let want = write_sample(&p);
    let files: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(files, vec!["sample.mcap"], "nothing is left beside the log");
    let buf = std::fs::read(&p).unwrap();

    let got: Written = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            assert_eq!(m.publish_time, m.log_time + 1);
            (
                m.channel.topic.clone(),
                m.sequence,
                m.log_time,
                m.data.into_owned(),
            )
        })
        .collect();
    assert_eq!(got, want);

    let s = mcap::Summary::read(&buf).unwrap().expect("a summary");
    let st = s.stats.as_ref().expect("statistics");
    assert_eq!(st.message_count, want.len() as u64);
    assert_eq!(
        (st.schema_count, st.channel_count, st.metadata_count),
        (2, 4, 2)
    );
    assert_eq!(st.chunk_count as usize, s.chunk_indexes.len());
    assert!(
        s.chunk_indexes.len() > 20,
        "{} chunks",
        s.chunk_indexes.len()
    );
    assert_eq!(
        (st.message_start_time, st.message_end_time),
        (want[0].2, want.last().unwrap().2)
    );
    for (id, c) in &s.channels {
        let n = want.iter().filter(|w| w.0 == *c.topic).count() as u64;
        assert_eq!(st.channel_message_counts.get(id), Some(&n), "{}", c.topic);
    }
    assert_eq!(
        s.channels
            .values()
            .find(|c| c.topic == "/b")
            .unwrap()
            .metadata
            .get("k")
            .unwrap(),
        "v"
    );
    assert!(s
        .channels
        .values()
        .find(|c| c.topic == "/raw")
        .unwrap()
        .schema
        .is_none());
    let names: Vec<_> = s.metadata_indexes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["flight", "midway"]);

    // Indexed: every chunk's messages, and its message indexes pointing at them.
    let mut indexed = Vec::new();
    for ci in &s.chunk_indexes {
        let msgs: Vec<_> = s
            .stream_chunk(&buf, ci)
            .unwrap()
            .map(|m| m.unwrap())
            .collect();
        assert!(msgs
            .iter()
            .all(|m| m.log_time >= ci.message_start_time && m.log_time <= ci.message_end_time));
        let idx = s.read_message_indexes(&buf, ci).unwrap();
        let entries: usize = idx.values().map(|v| v.len()).sum();
        assert_eq!(entries, msgs.len());
        for (ch, es) in &idx {
            for e in es {
                let m = s.seek_message(&buf, ci, e).unwrap();
                assert_eq!((m.channel.id, m.log_time), (ch.id, e.log_time));
            }
        }
        indexed.extend(msgs.into_iter().map(|m| {
            (
                m.channel.topic.clone(),
                m.sequence,
                m.log_time,
                m.data.into_owned(),
            )
        }));
    }
    assert_eq!(indexed, want);

    let info = recorder::tools::info(&p).unwrap();
    assert!(info.has_summary, "ghv log info: finalized");
    assert_eq!(info.messages, want.len() as u64);
}
