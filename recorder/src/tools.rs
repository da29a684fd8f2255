//! Log tools behind `ghv log info | export | recover`: every malformed, truncated or
//! corrupt input ends in a one-line error naming the file, the byte offset and the record
//! (the verifying reader of [`crate::scan`]), never a panic, a hang or an unbounded
//! allocation; `recover` keeps only what verifies and says what it dropped.

use crate::logtime::Convention;
use crate::mcap_out::McapOut;
use crate::proto::{self, Value};
use crate::scan::{self, Event, Mode, Problem};
use bus_schema::layout::FieldDesc;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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

fn read(path: &Path) -> Result<scan::LogBytes, LogError> {
    scan::read_file(path).map_err(|e| err(path, e))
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
    /// Simulated time of the first message, ns (its log time less the log's epoch).
    pub first_ns: u64,
    /// Simulated time of the last message, ns.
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
    /// True if the file has its summary section and every CRC of the file verifies
    /// (finalized cleanly; a corrupt file is an error, never "finalized").
    pub has_summary: bool,
    /// Metadata records by name (`ghv.flight`: wall-clock start, scenario, controller, ...;
    /// `ghv.log_time`: how the times are stamped).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// How the log's times are stamped: `epoch+sim` (log time = epoch + simulated time)
    /// or `simulated-time` (logs written before issue 28: simulated time from 0).
    pub log_time_convention: String,
    /// Log time of simulated time 0, ns since 1970 (0 for `simulated-time`).
    pub log_time_epoch_ns: u64,
    /// The first message's log time as a date (RFC 3339, UTC), what a viewer's timeline shows.
    pub start: String,
}

/// A message handed to the tools' closures.
type Msg<'a> = scan::Message<'a>;

/// Reads every message of the complete, verified file `buf`, handing each to `f`; the
/// first problem (or `f`'s refusal) is a one-line error naming the offset and record.
fn for_each_message(
    path: &Path,
    buf: &scan::LogBytes,
    mut f: impl FnMut(&Msg<'_>) -> Result<(), String>,
    mut meta: impl FnMut(&str, &BTreeMap<String, String>),
) -> Result<scan::Scan, LogError> {
    let mut visit = |ev: Event<'_>| match ev {
        Event::Message(m) => f(&m),
        Event::Metadata { name, entries, .. } => {
            meta(name, entries);
            Ok(())
        }
    };
    scan::scan_releasing(buf, Mode::Strict, &mut visit, &mut |upto| buf.release(upto))
        .map_err(|e| err(path, e.to_string()))
}

/// One message of a log: `(log time ns, channel id, data)`.
pub type LogMessage = (u64, u16, Vec<u8>);

/// Every message of a complete, verified log in log-time order (stable: file order at
/// equal times), with the channels they are on.
pub type LogMessages = (Vec<crate::live::LiveChannel>, Vec<LogMessage>);

/// How the times of the log at `path` are stamped (from its metadata records: logs without
/// a `ghv.log_time` record are on simulated time from 0).
pub fn convention(path: &Path) -> Result<Convention, LogError> {
    Convention::of(&metadata(path)?).map_err(|e| err(path, e))
}

/// Reads a whole log for replay: its channels and every message in time order (log times
/// as recorded; [`convention`] says how they relate to the simulated time).
pub fn messages(path: &Path) -> Result<LogMessages, LogError> {
    let buf = read(path)?;
    let mut channels: Vec<crate::live::LiveChannel> = Vec::new();
    let mut out = Vec::new();
    for_each_message(
        path,
        &buf,
        |m| {
            if !channels.iter().any(|c| c.id == m.channel.id) {
                channels.push(crate::live::LiveChannel {
                    id: m.channel.id,
                    topic: m.channel.topic.clone(),
                    encoding: m.channel.message_encoding.clone(),
                    schema_name: m.schema.map(|s| s.name.clone()).unwrap_or_default(),
                    schema_encoding: m.schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                    schema: m.schema.map(|s| s.data.clone()).unwrap_or_default(),
                });
            }
            out.push((m.log_time, m.channel.id, m.data.to_vec()));
            Ok(())
        },
        |_, _| {},
    )?;
    out.sort_by_key(|x| x.0);
    Ok((channels, out))
}

/// Name of the metadata record every `ghv run` log carries.
pub const FLIGHT_METADATA: &str = "ghv.flight";

/// The metadata records of a log, by name (readable in a truncated file too, up to its
/// last complete record).
pub fn metadata(path: &Path) -> Result<BTreeMap<String, BTreeMap<String, String>>, LogError> {
    let buf = read(path)?;
    if !buf.starts_with(scan::MAGIC) {
        return Err(err(
            path,
            "offset 0: not an MCAP file (no MCAP magic at the start)",
        ));
    }
    Ok(scan::metadata_records_releasing(&buf, &mut |upto| {
        buf.release(upto)
    }))
}

/// Reads the whole log at `path` strictly (every record, CRC and index), keeping nothing:
/// `Ok` when the tools can read it as it is, `Err` when it is damaged or was not finalized.
pub fn verify(path: &Path) -> Result<(), LogError> {
    let buf = read(path)?;
    for_each_message(path, &buf, |_| Ok(()), |_, _| {}).map(|_| ())
}

/// `ghv log info`: channels, counts, duration, gaps.
pub fn info(path: &Path) -> Result<LogInfo, LogError> {
    let buf = read(path)?;
    let mut metadata = BTreeMap::new();
    let mut per: BTreeMap<String, (String, String, Vec<u64>)> = BTreeMap::new();
    let sc = for_each_message(
        path,
        &buf,
        |m| {
            let e = per.entry(m.channel.topic.clone()).or_insert_with(|| {
                (
                    m.schema.map(|s| s.name.clone()).unwrap_or_default(),
                    m.channel.message_encoding.clone(),
                    Vec::new(),
                )
            });
            e.2.push(m.log_time);
            Ok(())
        },
        |name, entries| {
            metadata.insert(name.to_string(), entries.clone());
        },
    )?;
    let conv = Convention::of(&metadata).map_err(|e| err(path, e))?;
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
        let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
            continue;
        };
        t0 = t0.min(first);
        t1 = t1.max(last);
        total += times.len() as u64;
        channels.push(ChannelInfo {
            topic,
            schema,
            encoding,
            count: times.len() as u64,
            first_ns: conv.sim_ns(first),
            last_ns: conv.sim_ns(last),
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
        has_summary: sc.complete && sc.has_summary,
        metadata,
        log_time_convention: match conv {
            Convention::SimulatedTime => "simulated-time",
            Convention::EpochPlusSim { .. } => crate::logtime::EPOCH_PLUS_SIM,
        }
        .into(),
        log_time_epoch_ns: conv.epoch_ns(),
        start: crate::logtime::format_rfc3339(if total > 0 { t0 } else { conv.epoch_ns() }),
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

/// Whether a message's data decodes against its channel: protobuf by the bus field table
/// of its `ghv.<Payload>` schema, JSON by parsing; other encodings are not checked.
pub fn check_decodes(m: &Msg<'_>) -> Result<(), String> {
    let schema = m.schema.map(|s| s.name.as_str()).unwrap_or_default();
    match m.channel.message_encoding.as_str() {
        "protobuf" => match fields_of(schema) {
            Some(fields) => proto::decode_fields(fields, m.data)
                .map(|_| ())
                .map_err(|e| format!("does not decode as {schema}: {e}")),
            None => Err(format!("unknown protobuf schema `{schema}`")),
        },
        "json" => serde_json::from_slice::<serde::de::IgnoredAny>(m.data)
            .map(|_| ())
            .map_err(|e| format!("invalid JSON message: {e}")),
        _ => Ok(()),
    }
}

/// `ghv log export --csv DIR`: one CSV per topic (`log_time_ns` then every field).
/// Returns the files written with their row counts.
pub fn export_csv(path: &Path, dir: &Path) -> Result<Vec<(String, u64)>, LogError> {
    let buf = read(path)?;
    let mut files: BTreeMap<String, (String, u64)> = BTreeMap::new();
    for_each_message(
        path,
        &buf,
        |m| {
            let schema = m.schema.map(|s| s.name.as_str()).unwrap_or_default();
            let (header, row): (Vec<String>, Vec<String>) =
                match m.channel.message_encoding.as_str() {
                    "protobuf" => {
                        let fields = fields_of(schema)
                            .ok_or_else(|| format!("unknown protobuf schema `{schema}`"))?;
                        let vals =
                            proto::decode_fields(fields, m.data).map_err(|e| e.to_string())?;
                        (
                            fields.iter().map(|f| f.name.to_string()).collect(),
                            vals.iter().map(Value::to_string).collect(),
                        )
                    }
                    "json" => {
                        let v = serde_json::from_slice::<serde_json::Value>(m.data)
                            .map_err(|e| format!("invalid JSON message: {e}"))?;
                        let mut kv = Vec::new();
                        flatten("", &v, &mut kv);
                        kv.into_iter().unzip()
                    }
                    other => {
                        return Err(format!(
                            "unsupported message encoding `{}`",
                            other.escape_default().take(40).collect::<String>()
                        ))
                    }
                };
            let e = files
                .entry(m.channel.topic.clone())
                .or_insert_with(|| (format!("log_time_ns,{}\n", header.join(",")), 0));
            let _ = writeln!(e.0, "{},{}", m.log_time, row.join(","));
            e.1 += 1;
            Ok(())
        },
        |_, _| {},
    )?;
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
    /// How the log's times are stamped (its metadata, copied).
    pub convention: Convention,
    /// True if the input was complete (data-end record, footer, end magic) and nothing
    /// was dropped.
    pub input_was_complete: bool,
    /// Simulated time of the first message recovered, ns (log time less the epoch).
    pub first_ns: u64,
    /// Simulated time of the last message recovered, ns.
    pub last_ns: u64,
    /// What was dropped or could not be verified, in file order.
    pub problems: Vec<Problem>,
    /// Chunks (or unreadable spans) dropped.
    pub dropped_chunks: u64,
    /// Messages dropped one by one (in chunks that were kept).
    pub dropped_messages: u64,
}

/// Uncompressed size at which `recover` closes a chunk (the `mcap` crate's default).
const RECOVER_CHUNK_BYTES: u64 = 768 * 1024;

/// Largest jump of log time, past the newest message kept, that a message no CRC covers may
/// make before `recover` drops it as corrupt: 600 s (the recorder flushes every simulated
/// second).
pub const MAX_UNVERIFIED_JUMP_NS: u64 = 600_000_000_000;

/// Whether `a` and `b` are the same file (the same inode of the same device).
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// `ghv log recover IN OUT`: rewrites every message of a (possibly truncated or corrupt)
/// log that verifies into a complete, indexed file, with its metadata records. A chunk
/// whose sizes, decompression or CRC fail is dropped whole; a message whose channel is
/// unknown or whose data does not decode against its channel's schema is dropped, and so is
/// one that no CRC covers whose log time jumps more than [`MAX_UNVERIFIED_JUMP_NS`] past
/// the newest kept. Every drop is reported; nothing usable left is an error (and no output
/// file). The output is written beside `output` and renamed into place when complete.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, LogError> {
    let mut tmp_name = output.as_os_str().to_owned();
    tmp_name.push(".partial");
    let tmp = PathBuf::from(tmp_name);
    // The input is often the only copy of a flight: never write over it (the output, or
    // the scratch file renamed onto it, being the input or a hard link of it).
    for p in [output, tmp.as_path()] {
        if same_file(input, p) {
            return Err(err(
                output,
                format!(
                    "is the input {} itself (or a hard link of it): recovering into it would destroy the only copy; give another output file",
                    input.display()
                ),
            ));
        }
    }
    let buf = read(input)?;
    let cleanup = |e: LogError| {
        let _ = std::fs::remove_file(&tmp);
        e
    };
    let mut w = McapOut::create(&tmp, "ghv-log-recover", RECOVER_CHUNK_BYTES)
        .map_err(|e| cleanup(err(&tmp, e.to_string())))?;
    let mut ids: BTreeMap<u16, u16> = BTreeMap::new();
    let mut failure: Option<String> = None;
    let (mut first_ns, mut last_ns) = (u64::MAX, 0u64);
    let mut newest: Option<u64> = None;
    let mut meta = BTreeMap::new();
    let mut visit = |ev: Event<'_>| -> scan::Verdict {
        if failure.is_some() {
            return Ok(());
        }
        match ev {
            Event::Metadata { name, entries, .. } => {
                meta.insert(name.to_string(), entries.clone());
                if let Err(e) = w.write_metadata(name, entries) {
                    failure = Some(e.to_string());
                }
                Ok(())
            }
            Event::Message(m) => {
                if !m.loc.verified {
                    if let Some(n) = newest {
                        if m.log_time > n.saturating_add(MAX_UNVERIFIED_JUMP_NS) {
                            return Err(format!(
                                "log time more than {} s after the newest message kept, and no CRC covers it",
                                MAX_UNVERIFIED_JUMP_NS / 1_000_000_000
                            ));
                        }
                    }
                }
                check_decodes(&m)?;
                let cid = match ids.get(&m.channel.id) {
                    Some(c) => *c,
                    None => {
                        let sid = match m.schema {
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
                                return Ok(());
                            }
                        }
                    }
                };
                if let Err(e) = w.write(cid, m.sequence, m.log_time, m.publish_time, m.data) {
                    failure = Some(e.to_string());
                }
                first_ns = first_ns.min(m.log_time);
                last_ns = last_ns.max(m.log_time);
                newest = Some(newest.map_or(m.log_time, |n| n.max(m.log_time)));
                Ok(())
            }
        }
    };
    let sc = match scan::scan(&buf, Mode::Lenient, &mut visit) {
        Ok(sc) => sc,
        Err(e) => {
            drop(w);
            return Err(cleanup(err(input, e.to_string())));
        }
    };
    if let Some(f) = failure {
        drop(w);
        return Err(cleanup(err(output, f)));
    }
    let dropped_chunks = sc.problems.iter().filter(|p| p.chunk).count() as u64;
    let dropped_messages = sc.problems.iter().map(|p| p.messages).sum();
    if sc.messages == 0 {
        drop(w);
        let why = sc
            .problems
            .first()
            .map(|p| format!(": {p}"))
            .unwrap_or_else(|| ": the log holds no messages".into());
        let more = match sc.problems.len() {
            0 | 1 => String::new(),
            n => format!(" (and {} more problems)", n - 1),
        };
        return Err(cleanup(err(
            input,
            format!("nothing usable to recover, no message verifies{why}{more}"),
        )));
    }
    w.finish()
        .map_err(|e| cleanup(err(output, e.to_string())))?;
    std::fs::rename(&tmp, output).map_err(|e| cleanup(err(output, e.to_string())))?;
    // A damaged convention record reads as the old convention: the times are then shown as
    // they are, and the record is in the output as it was.
    let convention = Convention::of(&meta).unwrap_or(Convention::SimulatedTime);
    Ok(Recovered {
        messages: sc.messages,
        convention,
        input_was_complete: sc.complete && sc.problems.is_empty(),
        first_ns: convention.sim_ns(first_ns),
        last_ns: convention.sim_ns(last_ns),
        problems: sc.problems,
        dropped_chunks,
        dropped_messages,
    })
}

/// A collection of one payload type filled while a log is read (see [`read_payload_sets`]).
pub trait PayloadSink {
    /// The MCAP topic and channel schema (`ghv.<Payload>`) this sink takes.
    fn channel(&self) -> (String, String);
    /// Decodes one message's data and keeps it.
    fn push(&mut self, data: &[u8]) -> Result<(), String>;
}

/// Decodes one recorded message's data back into the bus payload `T`.
pub fn decode_payload<T: bus_schema::BusPayload>(data: &[u8]) -> Result<T, String> {
    let vals = proto::decode_fields(T::FIELDS, data).map_err(|e| e.to_string())?;
    Ok(proto::payload_from_values::<T>(&vals))
}

/// A payload's own service topic: `Vec<T>` collects `/<T's topic>`.
impl<T: bus_schema::BusPayload> PayloadSink for Vec<T> {
    fn channel(&self) -> (String, String) {
        (format!("/{}", T::SERVICE.topic), proto::schema_name::<T>())
    }

    fn push(&mut self, data: &[u8]) -> Result<(), String> {
        Vec::push(self, decode_payload::<T>(data)?);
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
        self.into.push(decode_payload::<T>(data)?);
        Ok(())
    }
}

/// Every recorded sample of several payload types in one pass over `path` (one read and
/// one decompression however many types are wanted), each into its sink in log order. The
/// file must be complete and verify; the first problem is a one-line error.
pub fn read_payload_sets(path: &Path, sinks: &mut [&mut dyn PayloadSink]) -> Result<(), LogError> {
    let buf = read(path)?;
    let channels: Vec<(String, String)> = sinks.iter().map(|s| s.channel()).collect();
    for_each_message(
        path,
        &buf,
        |m| {
            let Some(name) = m.schema.map(|s| s.name.as_str()) else {
                return Ok(());
            };
            match channels
                .iter()
                .position(|(t, s)| *t == m.channel.topic && s == name)
            {
                Some(k) => sinks[k].push(m.data),
                None => Ok(()),
            }
        },
        |_, _| {},
    )?;
    Ok(())
}

/// Every recorded sample of payload `T` on its own topic in `path` (channel schema
/// `ghv.<T>`), in log order, decoded back into the bus payload. `ghv replay` republishes
/// these.
pub fn read_payloads<T: bus_schema::BusPayload>(path: &Path) -> Result<Vec<T>, LogError> {
    let mut out = Vec::<T>::new();
    read_payload_sets(path, &mut [&mut out])?;
    Ok(out)
}

/// Hands every recorded sample of payload `T` on its own topic to `f`, in log order,
/// keeping none (a log of any length in bounded memory).
pub fn for_each_payload<T: bus_schema::BusPayload>(
    path: &Path,
    f: impl FnMut(T),
) -> Result<(), LogError> {
    struct Each<T, F>(F, std::marker::PhantomData<T>);
    impl<T: bus_schema::BusPayload, F: FnMut(T)> PayloadSink for Each<T, F> {
        fn channel(&self) -> (String, String) {
            (format!("/{}", T::SERVICE.topic), proto::schema_name::<T>())
        }
        fn push(&mut self, data: &[u8]) -> Result<(), String> {
            (self.0)(decode_payload::<T>(data)?);
            Ok(())
        }
    }
    read_payload_sets(path, &mut [&mut Each(f, std::marker::PhantomData)])
}
