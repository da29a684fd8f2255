//! Log tools behind `ghv log info | export | recover`: every malformed or truncated input
//! ends in a one-line error naming the file, never a panic.

use crate::proto::{self, Value};
use bus_schema::layout::FieldDesc;
use mcap::read::Options;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// A problem with a log file.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct LogError {
    /// File at fault.
    pub file: String,
    /// What is wrong.
    pub message: String,
}

fn err(file: &Path, message: impl Into<String>) -> LogError {
    LogError {
        file: file.display().to_string(),
        message: message.into(),
    }
}

fn read(path: &Path) -> Result<Vec<u8>, LogError> {
    std::fs::read(path).map_err(|e| err(path, e.to_string()))
}

/// Per-channel figures of a log.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelInfo {
    /// Topic.
    pub topic: String,
    /// Schema name.
    pub schema: String,
    /// Message encoding.
    pub encoding: String,
    /// Messages.
    pub count: u64,
    /// First and last log time, ns.
    pub first_ns: u64,
    /// Last log time, ns.
    pub last_ns: u64,
    /// Gaps: intervals longer than 2.5x the channel's median interval.
    pub gaps: u64,
    /// Longest interval between two messages, ns.
    pub longest_interval_ns: u64,
}

/// Figures of a whole log.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LogInfo {
    /// Channels by topic.
    pub channels: Vec<ChannelInfo>,
    /// Messages in all channels.
    pub messages: u64,
    /// First to last log time, s.
    pub duration_s: f64,
    /// True if the file has its summary section (finalized cleanly).
    pub has_summary: bool,
    /// Metadata records by name (`ghv.flight`: wall-clock start, scenario, controller, ...).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

/// Reads every message of `path` (a complete file, or with `lenient` a truncated one up to
/// its last complete record) and hands `(topic, schema, encoding, log_time, data)` to `f`.
fn for_each_message(
    path: &Path,
    buf: &[u8],
    lenient: bool,
    mut f: impl FnMut(&mcap::Message<'_>),
) -> Result<(u64, bool), LogError> {
    if !buf.starts_with(mcap::MAGIC) {
        return Err(err(path, "not an MCAP file (no MCAP magic at the start)"));
    }
    let opts = if lenient {
        enumset_ignore_end()
    } else {
        Default::default()
    };
    let stream = mcap::MessageStream::new_with_options(buf, opts)
        .map_err(|e| err(path, format!("not an MCAP file: {e}")))?;
    let mut n = 0;
    for m in stream {
        match m {
            Ok(m) => {
                f(&m);
                n += 1;
            }
            Err(e) if lenient => {
                let _ = e;
                return Ok((n, false));
            }
            Err(e) => {
                return Err(err(
                    path,
                    format!("corrupt or truncated after {n} messages ({e}); `ghv log recover` can rewrite what is readable"),
                ))
            }
        }
    }
    Ok((n, true))
}

fn enumset_ignore_end() -> enumset::EnumSet<Options> {
    Options::IgnoreEndMagic.into()
}

/// Name of the metadata record every `ghv run` log carries.
pub const FLIGHT_METADATA: &str = "ghv.flight";

/// The metadata records of a log, by name (readable in a truncated file too, up to its
/// last complete record).
pub fn metadata(path: &Path) -> Result<BTreeMap<String, BTreeMap<String, String>>, LogError> {
    let buf = read(path)?;
    metadata_of(path, &buf)
}

fn metadata_of(
    path: &Path,
    buf: &[u8],
) -> Result<BTreeMap<String, BTreeMap<String, String>>, LogError> {
    if !buf.starts_with(mcap::MAGIC) {
        return Err(err(path, "not an MCAP file (no MCAP magic at the start)"));
    }
    let reader = mcap::read::LinearReader::new_with_options(buf, enumset_ignore_end())
        .map_err(|e| err(path, format!("not an MCAP file: {e}")))?;
    let mut out = BTreeMap::new();
    for r in reader {
        match r {
            Ok(mcap::records::Record::Metadata(m)) => {
                out.insert(m.name, m.metadata);
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    Ok(out)
}

/// `ghv log info`: channels, counts, duration, gaps.
pub fn info(path: &Path) -> Result<LogInfo, LogError> {
    let buf = read(path)?;
    let has_summary = matches!(mcap::Summary::read(&buf), Ok(Some(_)));
    let metadata = metadata_of(path, &buf)?;
    let mut per: BTreeMap<String, (String, String, Vec<u64>)> = BTreeMap::new();
    for_each_message(path, &buf, false, |m| {
        let e = per.entry(m.channel.topic.clone()).or_insert_with(|| {
            (
                m.channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                m.channel.message_encoding.clone(),
                Vec::new(),
            )
        });
        e.2.push(m.log_time);
    })?;
    let mut channels = Vec::new();
    let (mut t0, mut t1, mut total) = (u64::MAX, 0u64, 0u64);
    for (topic, (schema, encoding, mut times)) in per {
        times.sort_unstable();
        let mut d: Vec<u64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let longest = d.iter().copied().max().unwrap_or(0);
        d.sort_unstable();
        let median = d.get(d.len() / 2).copied().unwrap_or(0);
        let gaps = times
            .windows(2)
            .filter(|w| median > 0 && (w[1] - w[0]) as f64 > 2.5 * median as f64)
            .count() as u64;
        let (first, last) = (times[0], *times.last().unwrap_or(&times[0]));
        t0 = t0.min(first);
        t1 = t1.max(last);
        total += times.len() as u64;
        channels.push(ChannelInfo {
            topic,
            schema,
            encoding,
            count: times.len() as u64,
            first_ns: first,
            last_ns: last,
            gaps,
            longest_interval_ns: longest,
        });
    }
    Ok(LogInfo {
        channels,
        messages: total,
        duration_s: if total > 0 {
            (t1 - t0) as f64 * 1e-9
        } else {
            0.0
        },
        has_summary,
        metadata,
    })
}

/// Field table of a recorded protobuf schema (`ghv.<Base>`), from the bus payload list.
fn fields_of(schema: &str) -> Option<&'static [FieldDesc]> {
    let base = schema.strip_prefix("ghv.")?;
    bus_schema::doc::all_payloads()
        .into_iter()
        .find(|p| p.base == base)
        .map(|p| p.fields)
}

fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, String)>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&p, x, out);
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&format!("{prefix}[{i}]"), x, out);
            }
        }
        serde_json::Value::String(s) => out.push((prefix.to_string(), s.replace([',', '\n'], " "))),
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

/// `ghv log export --csv DIR`: one CSV per topic (`log_time_ns` then every field).
/// Returns the files written with their row counts.
pub fn export_csv(path: &Path, dir: &Path) -> Result<Vec<(String, u64)>, LogError> {
    let buf = read(path)?;
    let mut files: BTreeMap<String, (String, u64)> = BTreeMap::new();
    let mut bad: Option<String> = None;
    for_each_message(path, &buf, false, |m| {
        if bad.is_some() {
            return;
        }
        let topic = m.channel.topic.clone();
        let schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        let (header, row): (Vec<String>, Vec<String>) = match m.channel.message_encoding.as_str() {
            "protobuf" => match fields_of(&schema) {
                Some(fields) => match proto::decode_fields(fields, &m.data) {
                    Ok(vals) => (
                        fields.iter().map(|f| f.name.to_string()).collect(),
                        vals.iter().map(Value::to_string).collect(),
                    ),
                    Err(e) => {
                        bad = Some(format!("topic {topic}: {e}"));
                        return;
                    }
                },
                None => {
                    bad = Some(format!("topic {topic}: unknown protobuf schema `{schema}`"));
                    return;
                }
            },
            "json" => match serde_json::from_slice::<serde_json::Value>(&m.data) {
                Ok(v) => {
                    let mut kv = Vec::new();
                    flatten("", &v, &mut kv);
                    kv.into_iter().unzip()
                }
                Err(e) => {
                    bad = Some(format!("topic {topic}: invalid JSON message: {e}"));
                    return;
                }
            },
            other => {
                bad = Some(format!(
                    "topic {topic}: unsupported message encoding `{other}`"
                ));
                return;
            }
        };
        let e = files
            .entry(topic)
            .or_insert_with(|| (format!("log_time_ns,{}\n", header.join(",")), 0));
        let _ = writeln!(e.0, "{},{}", m.log_time, row.join(","));
        e.1 += 1;
    })?;
    if let Some(b) = bad {
        return Err(err(path, b));
    }
    std::fs::create_dir_all(dir).map_err(|e| err(dir, e.to_string()))?;
    let mut out = Vec::new();
    for (topic, (text, rows)) in files {
        let name = format!("{}.csv", topic.trim_start_matches('/').replace('/', "_"));
        let p = dir.join(&name);
        std::fs::write(&p, text).map_err(|e| err(&p, e.to_string()))?;
        out.push((p.display().to_string(), rows));
    }
    Ok(out)
}

/// What `recover` did.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    /// Messages rewritten.
    pub messages: u64,
    /// True if the input was already complete.
    pub input_was_complete: bool,
    /// Last log time recovered, ns.
    pub last_ns: u64,
}

/// `ghv log recover IN OUT`: rewrites every readable message of a (possibly truncated)
/// log into a complete, indexed file.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, LogError> {
    let buf = read(input)?;
    let file = std::fs::File::create(output).map_err(|e| err(output, e.to_string()))?;
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library("ghv-log-recover")
        .create(std::io::BufWriter::new(file))
        .map_err(|e| err(output, e.to_string()))?;
    let mut ids: BTreeMap<u16, u16> = BTreeMap::new();
    let mut failure: Option<String> = None;
    let mut last_ns = 0;
    let (n, complete) = for_each_message(input, &buf, true, |m| {
        if failure.is_some() {
            return;
        }
        let cid = match ids.get(&m.channel.id) {
            Some(c) => *c,
            None => {
                let sid = match &m.channel.schema {
                    Some(s) => w.add_schema(&s.name, &s.encoding, &s.data),
                    None => Ok(0),
                };
                let c = sid.and_then(|sid| {
                    w.add_channel(
                        sid,
                        &m.channel.topic,
                        &m.channel.message_encoding,
                        &m.channel.metadata,
                    )
                });
                match c {
                    Ok(c) => {
                        ids.insert(m.channel.id, c);
                        c
                    }
                    Err(e) => {
                        failure = Some(e.to_string());
                        return;
                    }
                }
            }
        };
        let h = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        if let Err(e) = w.write_to_known_channel(&h, &m.data) {
            failure = Some(e.to_string());
        }
        last_ns = last_ns.max(m.log_time);
    })?;
    if let Some(f) = failure {
        return Err(err(output, f));
    }
    w.finish().map_err(|e| err(output, e.to_string()))?;
    Ok(Recovered {
        messages: n,
        input_was_complete: complete,
        last_ns,
    })
}

/// A collection of one payload type filled while a log is read (see [`read_payload_sets`]).
pub trait PayloadSink {
    /// The MCAP topic and channel schema (`ghv.<Payload>`) this sink takes.
    fn channel(&self) -> (String, String);
    /// Decodes one message's data and keeps it.
    fn push(&mut self, data: &[u8]) -> Result<(), String>;
}

fn decode<T: bus_schema::BusPayload>(data: &[u8]) -> Result<T, String> {
    let vals = proto::decode_fields(T::FIELDS, data).map_err(|e| e.to_string())?;
    Ok(proto::payload_from_values::<T>(&vals))
}

/// A payload's own service topic: `Vec<T>` collects `/<T's topic>`.
impl<T: bus_schema::BusPayload> PayloadSink for Vec<T> {
    fn channel(&self) -> (String, String) {
        (format!("/{}", T::SERVICE.topic), proto::schema_name::<T>())
    }

    fn push(&mut self, data: &[u8]) -> Result<(), String> {
        Vec::push(self, decode::<T>(data)?);
        Ok(())
    }
}

/// The samples of payload `T` recorded on another service topic (the standby's
/// `surface_cmd_backup`).
pub struct OnTopic<'a, T> {
    /// The service topic, without the leading `/`.
    pub topic: &'static str,
    /// Where the samples go.
    pub into: &'a mut Vec<T>,
}

impl<T: bus_schema::BusPayload> PayloadSink for OnTopic<'_, T> {
    fn channel(&self) -> (String, String) {
        (format!("/{}", self.topic), proto::schema_name::<T>())
    }

    fn push(&mut self, data: &[u8]) -> Result<(), String> {
        self.into.push(decode::<T>(data)?);
        Ok(())
    }
}

/// Every recorded sample of several payload types in one pass over `path` (one read and
/// one decompression however many types are wanted), each into its sink in log order.
pub fn read_payload_sets(path: &Path, sinks: &mut [&mut dyn PayloadSink]) -> Result<(), LogError> {
    let buf = read(path)?;
    let channels: Vec<(String, String)> = sinks.iter().map(|s| s.channel()).collect();
    let mut bad = None;
    for_each_message(path, &buf, false, |m| {
        if bad.is_some() {
            return;
        }
        let Some(name) = m.channel.schema.as_ref().map(|s| s.name.as_str()) else {
            return;
        };
        if let Some(k) = channels
            .iter()
            .position(|(t, s)| *t == m.channel.topic && s == name)
        {
            if let Err(e) = sinks[k].push(&m.data) {
                bad = Some(format!("topic {}: {e}", m.channel.topic));
            }
        }
    })?;
    match bad {
        Some(b) => Err(err(path, b)),
        None => Ok(()),
    }
}

/// Every recorded sample of payload `T` on its own topic in `path` (channel schema
/// `ghv.<T>`), in log order, decoded back into the bus payload. `ghv replay` republishes
/// these.
pub fn read_payloads<T: bus_schema::BusPayload>(path: &Path) -> Result<Vec<T>, LogError> {
    let mut out = Vec::<T>::new();
    read_payload_sets(path, &mut [&mut out])?;
    Ok(out)
}
