//! The verifying MCAP reader behind the log tools: every length is checked against the bytes
//! that are really there before anything is allocated or decompressed, chunks decompress
//! into a bounded buffer, and every CRC the file carries is verified (chunk
//! `uncompressed_crc`, the data section CRC of the data-end record, the summary CRC of the
//! footer). The `mcap` crate is used only to write.
//!
//! Two modes. [`Mode::Strict`] (`ghv log info|export`, `ghv report`, `ghv replay`) stops at
//! the first problem with one line naming the byte offset and the record, e.g.
//! `offset 1234567: chunk record: uncompressed_size 1099511627776 exceeds the limit of
//! 1073741824 bytes`. [`Mode::Lenient`] (`ghv log recover`) keeps only what verifies: a chunk
//! that fails any check is dropped whole and reading resumes at the next chunk whose CRC
//! verifies; each drop is a [`Problem`].
//!
//! Limits (documented in the recorder README): a log is at most [`MAX_LOG_BYTES`]; a chunk
//! decompresses to at most [`MAX_CHUNK_BYTES`] and to at most [`MAX_ZSTD_RATIO`] times its
//! compressed size (chunks up to [`RATIO_FREE_BYTES`] are exempt from the ratio).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::Path;

/// MCAP magic, at both ends of a file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Largest log the tools read, bytes (16 GiB, a 50-hour flight; the file is mapped, not
/// read whole).
pub const MAX_LOG_BYTES: u64 = 16 << 30;
/// Largest uncompressed chunk, bytes (the recorder writes 256 KiB chunks).
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;
/// Largest ratio of a zstd chunk's uncompressed to compressed size (the chunks of the
/// tests' flight logs compress 2-7x).
pub const MAX_ZSTD_RATIO: u64 = 200;
/// Chunks whose uncompressed size is at most this are exempt from [`MAX_ZSTD_RATIO`].
pub const RATIO_FREE_BYTES: u64 = 1 << 20;

/// Record opcodes.
pub mod op {
    #![allow(missing_docs)]
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// A record's name, for errors.
pub fn op_name(o: u8) -> &'static str {
    match o {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        0x80..=0xff => "private",
        _ => "unknown",
    }
}

/// What is wrong, and where: `offset N: <record> record: <what>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Bad {
    /// Byte offset of the record in the file.
    pub offset: u64,
    /// The record (`chunk`, `message in the chunk`, ...).
    pub record: String,
    /// What is wrong.
    pub what: String,
}

impl std::fmt::Display for Bad {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.record.is_empty() {
            write!(f, "offset {}: {}", self.offset, self.what)
        } else {
            write!(
                f,
                "offset {}: {} record: {}",
                self.offset, self.record, self.what
            )
        }
    }
}

fn bad(offset: usize, record: impl Into<String>, what: impl Into<String>) -> Bad {
    Bad {
        offset: offset as u64,
        record: record.into(),
        what: what.into(),
    }
}

/// A cursor over one record's body; every read is checked against what is left.
struct Cur<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Cur<'a> {
    fn new(b: &'a [u8]) -> Self {
        Self { b, pos: 0 }
    }

    fn left(&self) -> usize {
        self.b.len() - self.pos
    }

    fn take(&mut self, n: u64, field: &str) -> Result<&'a [u8], String> {
        if n > self.left() as u64 {
            return Err(format!(
                "{field}: length {n} exceeds the {} bytes left in the record",
                self.left()
            ));
        }
        let s = &self.b[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }

    fn fixed<const N: usize>(&mut self, field: &str) -> Result<[u8; N], String> {
        if N > self.left() {
            return Err(format!(
                "{field}: record ends {} bytes into this {N}-byte field",
                self.left()
            ));
        }
        let mut a = [0u8; N];
        a.copy_from_slice(&self.b[self.pos..self.pos + N]);
        self.pos += N;
        Ok(a)
    }

    fn u16(&mut self, field: &str) -> Result<u16, String> {
        self.fixed::<2>(field).map(u16::from_le_bytes)
    }

    fn u32(&mut self, field: &str) -> Result<u32, String> {
        self.fixed::<4>(field).map(u32::from_le_bytes)
    }

    fn u64(&mut self, field: &str) -> Result<u64, String> {
        self.fixed::<8>(field).map(u64::from_le_bytes)
    }

    fn string(&mut self, field: &str) -> Result<&'a str, String> {
        let n = self.u32(field)?;
        let s = self.take(n as u64, field)?;
        std::str::from_utf8(s).map_err(|_| format!("{field}: not UTF-8"))
    }

    fn string_map(&mut self, field: &str) -> Result<BTreeMap<String, String>, String> {
        let n = self.u32(field)?;
        let mut c = Cur::new(self.take(n as u64, field)?);
        let mut m = BTreeMap::new();
        while c.left() > 0 {
            let k = c.string(&format!("{field} key"))?;
            let v = c.string(&format!("{field} value"))?;
            if m.insert(k.to_string(), v.to_string()).is_some() {
                return Err(format!("{field}: duplicate key `{k}`"));
            }
        }
        Ok(m)
    }

    fn rest(&mut self) -> &'a [u8] {
        let s = &self.b[self.pos..];
        self.pos = self.b.len();
        s
    }
}

/// A schema record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// Id (never 0).
    pub id: u16,
    /// Name (`ghv.PlantState`, `foxglove.Log`, ...).
    pub name: String,
    /// Encoding (`protobuf`, `jsonschema`).
    pub encoding: String,
    /// The schema itself.
    pub data: Vec<u8>,
}

/// A channel record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Id.
    pub id: u16,
    /// Schema id (0: none).
    pub schema_id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Metadata.
    pub metadata: BTreeMap<String, String>,
}

fn parse_schema(body: &[u8]) -> Result<Schema, String> {
    let mut c = Cur::new(body);
    let id = c.u16("id")?;
    if id == 0 {
        return Err("id 0 is reserved (no schema)".into());
    }
    let name = c.string("name")?.to_string();
    let encoding = c.string("encoding")?.to_string();
    let n = c.u32("data")?;
    let data = c.take(n as u64, "data")?.to_vec();
    Ok(Schema {
        id,
        name,
        encoding,
        data,
    })
}

fn parse_channel(body: &[u8]) -> Result<Channel, String> {
    let mut c = Cur::new(body);
    Ok(Channel {
        id: c.u16("id")?,
        schema_id: c.u16("schema_id")?,
        topic: c.string("topic")?.to_string(),
        message_encoding: c.string("message_encoding")?.to_string(),
        metadata: c.string_map("metadata")?,
    })
}

/// Header fields of a message record, and its data.
struct RawMessage<'a> {
    channel_id: u16,
    sequence: u32,
    log_time: u64,
    publish_time: u64,
    data: &'a [u8],
}

fn parse_message(body: &[u8]) -> Result<RawMessage<'_>, String> {
    let mut c = Cur::new(body);
    Ok(RawMessage {
        channel_id: c.u16("channel_id")?,
        sequence: c.u32("sequence")?,
        log_time: c.u64("log_time")?,
        publish_time: c.u64("publish_time")?,
        data: c.rest(),
    })
}

fn parse_metadata(body: &[u8]) -> Result<(String, BTreeMap<String, String>), String> {
    let mut c = Cur::new(body);
    let name = c.string("name")?.to_string();
    let m = c.string_map("metadata")?;
    Ok((name, m))
}

/// One record: where it starts, its opcode and its body.
#[derive(Debug, Clone, Copy)]
struct Raw<'a> {
    offset: usize,
    op: u8,
    body: &'a [u8],
}

impl Raw<'_> {
    fn end(&self) -> usize {
        self.offset + 9 + self.body.len()
    }
}

/// The record at `pos` of `b` (a file or a chunk's records), its length checked against
/// what is left.
fn record_at(b: &[u8], pos: usize, base: usize) -> Result<Raw<'_>, Bad> {
    let left = b.len() - pos;
    if left < 9 {
        return Err(bad(
            base + pos,
            "",
            format!("truncated record header ({left} of 9 bytes)"),
        ));
    }
    let o = b[pos];
    let mut l8 = [0u8; 8];
    l8.copy_from_slice(&b[pos + 1..pos + 9]);
    let len = u64::from_le_bytes(l8);
    if len > (left - 9) as u64 {
        return Err(bad(
            base + pos,
            op_name(o),
            format!(
                "length {len} exceeds the {} bytes left in the {}",
                left - 9,
                if base == 0 { "file" } else { "chunk" }
            ),
        ));
    }
    Ok(Raw {
        offset: pos,
        op: o,
        body: &b[pos + 9..pos + 9 + len as usize],
    })
}

/// The header fields of a chunk record.
#[derive(Debug, Clone)]
struct ChunkHead<'a> {
    start: u64,
    end: u64,
    uncompressed_size: u64,
    crc: u32,
    compression: &'a str,
    records: &'a [u8],
}

fn chunk_head(body: &[u8]) -> Result<ChunkHead<'_>, String> {
    let mut c = Cur::new(body);
    let start = c.u64("message_start_time")?;
    let end = c.u64("message_end_time")?;
    let uncompressed_size = c.u64("uncompressed_size")?;
    let crc = c.u32("uncompressed_crc")?;
    let compression = c.string("compression")?;
    let n = c.u64("compressed_size")?;
    if n > c.left() as u64 {
        return Err(format!(
            "compressed_size {n} exceeds the {} bytes left in the record",
            c.left()
        ));
    }
    let records = c.take(n, "records")?;
    if start > end {
        return Err(format!(
            "message_start_time {start} is after message_end_time {end}"
        ));
    }
    if uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "uncompressed_size {uncompressed_size} exceeds the limit of {MAX_CHUNK_BYTES} bytes"
        ));
    }
    match compression {
        "" => {
            if uncompressed_size != n {
                return Err(format!(
                    "uncompressed_size {uncompressed_size} differs from compressed_size {n} of an uncompressed chunk"
                ));
            }
        }
        "zstd" => {
            let allowed = RATIO_FREE_BYTES.max(n.saturating_mul(MAX_ZSTD_RATIO));
            if uncompressed_size > allowed {
                return Err(format!(
                    "uncompressed_size {uncompressed_size} is more than {MAX_ZSTD_RATIO} times the compressed size {n}"
                ));
            }
        }
        "lz4" => return Err("lz4 compression is not supported (ghv logs use zstd)".into()),
        other => {
            return Err(format!(
                "unknown compression `{}`",
                other.escape_default().take(40).collect::<String>()
            ))
        }
    }
    Ok(ChunkHead {
        start,
        end,
        uncompressed_size,
        crc,
        compression,
        records,
    })
}

/// The decompressed records of a chunk, at most `uncompressed_size` bytes ever held, CRC
/// checked when the chunk has one.
fn chunk_records<'a>(h: &ChunkHead<'a>) -> Result<Cow<'a, [u8]>, String> {
    let data: Cow<'a, [u8]> = match h.compression {
        "" => Cow::Borrowed(h.records),
        _ => {
            let mut out = Vec::new();
            let dec = zstd::stream::read::Decoder::with_buffer(h.records)
                .map_err(|e| format!("zstd: {e}"))?;
            // One byte more than announced, to see whether there is more.
            dec.take(h.uncompressed_size + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("records do not decompress (zstd: {e})"))?;
            if out.len() as u64 != h.uncompressed_size {
                return Err(format!(
                    "records decompress to {}{} bytes, uncompressed_size says {}",
                    out.len().min(h.uncompressed_size as usize),
                    if out.len() as u64 > h.uncompressed_size {
                        " or more"
                    } else {
                        ""
                    },
                    h.uncompressed_size
                ));
            }
            Cow::Owned(out)
        }
    };
    if h.crc != 0 {
        let got = crc32fast::hash(&data);
        if got != h.crc {
            return Err(format!(
                "uncompressed_crc mismatch (record 0x{:08x}, records 0x{got:08x})",
                h.crc
            ));
        }
    }
    Ok(data)
}

/// Where a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Loc {
    /// Offset of the record in the file (of its chunk for a message in a chunk).
    pub offset: u64,
    /// True for a message in a chunk.
    pub in_chunk: bool,
    /// True if a CRC covers the message (a chunk with `uncompressed_crc`).
    pub verified: bool,
}

impl std::fmt::Display for Loc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.in_chunk {
            write!(f, "offset {}: message in the chunk record", self.offset)
        } else {
            write!(f, "offset {}: message record", self.offset)
        }
    }
}

/// A message, with its channel and schema.
#[derive(Debug)]
pub struct Message<'a> {
    /// The channel.
    pub channel: &'a Channel,
    /// Its schema (none for schema id 0).
    pub schema: Option<&'a Schema>,
    /// Sequence number.
    pub sequence: u32,
    /// Log time, ns.
    pub log_time: u64,
    /// Publish time, ns.
    pub publish_time: u64,
    /// The message data.
    pub data: &'a [u8],
    /// Where it is.
    pub loc: Loc,
}

/// What the scan hands to its visitor.
#[derive(Debug)]
pub enum Event<'a> {
    /// A message whose channel (and schema) are known.
    Message(Message<'a>),
    /// A metadata record.
    Metadata {
        /// Name.
        name: &'a str,
        /// Entries.
        entries: &'a BTreeMap<String, String>,
        /// Offset.
        offset: u64,
    },
}

/// Strict (first problem is an error) or lenient (keep what verifies).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// One-line error at the first problem; the file must be complete.
    Strict,
    /// Drop what does not verify and go on; a truncated file is fine.
    Lenient,
}

/// Something the lenient scan dropped or could not verify.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Where (the first occurrence for merged message drops).
    pub at: Bad,
    /// Messages dropped with it (0 for a chunk: unknown; see `between_ns`).
    pub messages: u64,
    /// Whether a whole chunk (or span of bytes) was dropped.
    pub chunk: bool,
    /// For dropped messages: their log times, first and last (ns).
    pub times_ns: Option<(u64, u64)>,
    /// For a dropped chunk: the log times of the last message kept before it and of the
    /// first kept after it (ns), the span its messages were in.
    pub between_ns: (Option<u64>, Option<u64>),
    /// Bytes skipped (a dropped chunk or an unreadable span).
    pub bytes: u64,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = |t: u64| format!("{:.3} s", t as f64 * 1e-9);
        write!(f, "{}", self.at)?;
        if self.chunk {
            write!(f, "; dropped {} bytes", self.bytes)?;
            match self.between_ns {
                (Some(a), Some(b)) => write!(f, " (messages between {} and {})", s(a), s(b))?,
                (Some(a), None) => write!(f, " (messages after {})", s(a))?,
                (None, Some(b)) => write!(f, " (messages before {})", s(b))?,
                (None, None) => {}
            }
        } else if self.messages > 0 {
            write!(f, "; dropped {} message(s)", self.messages)?;
            if let Some((a, b)) = self.times_ns {
                write!(f, " logged {} .. {}", s(a), s(b))?;
            }
        }
        Ok(())
    }
}

/// What a scan found.
#[derive(Debug, Clone, Default)]
pub struct Scan {
    /// Messages handed to the visitor and accepted by it.
    pub messages: u64,
    /// The file has its data-end record, footer and end magic.
    pub complete: bool,
    /// The file has a summary section whose CRC verifies (or carries none).
    pub has_summary: bool,
    /// Lenient mode: what was dropped or could not be verified.
    pub problems: Vec<Problem>,
}

/// A log's bytes: the file mapped read-only ([`ghv_sys::MappedFile`]: reading it in one
/// pass keeps a bounded part resident), or read into memory where it cannot be mapped.
pub enum LogBytes {
    /// Mapped; a scan hands the pages it passed back.
    Mapped(ghv_sys::MappedFile),
    /// Read whole (an empty file).
    Owned(Vec<u8>),
}

impl std::ops::Deref for LogBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            LogBytes::Mapped(m) => m.bytes(),
            LogBytes::Owned(v) => v,
        }
    }
}

impl LogBytes {
    /// Hands back the pages before `upto` (mapped files only; see [`scan_releasing`]).
    pub fn release(&self, upto: usize) {
        if let LogBytes::Mapped(m) = self {
            m.release(upto);
        }
    }
}

/// Opens a log file for reading, refusing anything that is not a regular file or is over
/// [`MAX_LOG_BYTES`]. The file is mapped at its length now: bytes appended later are not
/// seen, so a file that grows cannot exhaust memory.
pub fn read_file(path: &Path) -> Result<LogBytes, String> {
    let mut f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let md = f.metadata().map_err(|e| e.to_string())?;
    if !md.is_file() {
        return Err("not a regular file".into());
    }
    if md.len() > MAX_LOG_BYTES {
        return Err(format!(
            "{} bytes is over the log tools' limit of {MAX_LOG_BYTES} bytes",
            md.len()
        ));
    }
    if md.len() == 0 {
        let mut buf = Vec::new();
        (&mut f)
            .take(MAX_LOG_BYTES + 1)
            .read_to_end(&mut buf)
            .map_err(|e| e.to_string())?;
        return Ok(LogBytes::Owned(buf));
    }
    ghv_sys::MappedFile::map(&f, md.len() as usize)
        .map(LogBytes::Mapped)
        .map_err(|e| e.to_string())
}

/// The visitor's verdict on an event: `Err(why)` refuses it (strict: the error; lenient:
/// the message is dropped, counted under `why`).
pub type Verdict = Result<(), String>;

/// The scan's state: definitions seen, problems, the visitor.
struct Scanner<'f, F: FnMut(Event<'_>) -> Verdict> {
    mode: Mode,
    schemas: BTreeMap<u16, Schema>,
    channels: BTreeMap<u16, Channel>,
    visit: &'f mut F,
    out: Scan,
    last_kept_ns: Option<u64>,
    /// Problems whose `between_ns.1` waits for the next kept message.
    open: Vec<usize>,
    /// `(offset, length)` of every chunk record of the data section, for the summary's
    /// chunk indexes (checked against these, not by reading the chunks again).
    chunks: Vec<(usize, usize)>,
}

impl<F: FnMut(Event<'_>) -> Verdict> Scanner<'_, F> {
    fn strict(&self) -> bool {
        self.mode == Mode::Strict
    }

    fn drop_span(&mut self, at: Bad, bytes: u64) {
        self.out.problems.push(Problem {
            at,
            messages: 0,
            chunk: true,
            times_ns: None,
            between_ns: (self.last_kept_ns, None),
            bytes,
        });
        self.open.push(self.out.problems.len() - 1);
    }

    fn note(&mut self, at: Bad) {
        self.out.problems.push(Problem {
            at,
            messages: 0,
            chunk: false,
            times_ns: None,
            between_ns: (None, None),
            bytes: 0,
        });
    }

    fn drop_message(&mut self, at: Bad, t: u64) {
        if let Some(p) = self
            .out
            .problems
            .iter_mut()
            .rev()
            .find(|p| !p.chunk && p.messages > 0 && p.at.what == at.what)
        {
            p.messages += 1;
            p.times_ns = p.times_ns.map(|(a, b)| (a.min(t), b.max(t)));
            return;
        }
        self.out.problems.push(Problem {
            at,
            messages: 1,
            chunk: false,
            times_ns: Some((t, t)),
            between_ns: (None, None),
            bytes: 0,
        });
    }

    fn kept(&mut self, t: u64) {
        for i in self.open.drain(..) {
            self.out.problems[i].between_ns.1 = Some(t);
        }
        self.last_kept_ns = Some(self.last_kept_ns.map_or(t, |l| l.max(t)));
        self.out.messages += 1;
    }

    fn add_schema(&mut self, s: Schema, at: usize, rec: &str) -> Result<(), Bad> {
        match self.schemas.get(&s.id) {
            Some(old) if *old != s => Err(bad(
                at,
                rec,
                format!("schema {} redefined differently", s.id),
            )),
            Some(_) => Ok(()),
            None => {
                self.schemas.insert(s.id, s);
                Ok(())
            }
        }
    }

    fn add_channel(&mut self, c: Channel, at: usize, rec: &str) -> Result<(), Bad> {
        if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
            return Err(bad(
                at,
                rec,
                format!(
                    "channel {} refers to schema {}, not defined before it",
                    c.id, c.schema_id
                ),
            ));
        }
        match self.channels.get(&c.id) {
            Some(old) if *old != c => Err(bad(
                at,
                rec,
                format!("channel {} redefined differently", c.id),
            )),
            Some(_) => Ok(()),
            None => {
                self.channels.insert(c.id, c);
                Ok(())
            }
        }
    }

    /// Hands one message to the visitor; strict: its refusal is the error.
    fn message(&mut self, m: &RawMessage<'_>, loc: Loc) -> Result<(), Bad> {
        let rec = if loc.in_chunk {
            "message in the chunk"
        } else {
            "message"
        };
        let Some(ch) = self.channels.get(&m.channel_id) else {
            let e = bad(
                loc.offset as usize,
                rec,
                "unknown channel (its channel record is missing or was dropped)",
            );
            if self.strict() {
                return Err(Bad {
                    what: format!("channel {}: {}", m.channel_id, e.what),
                    ..e
                });
            }
            self.drop_message(e, m.log_time);
            return Ok(());
        };
        let schema = match ch.schema_id {
            0 => None,
            id => self.schemas.get(&id),
        };
        let ev = Event::Message(Message {
            channel: ch,
            schema,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: m.data,
            loc,
        });
        let topic = ch.topic.clone();
        match (self.visit)(ev) {
            Ok(()) => {
                self.kept(m.log_time);
                Ok(())
            }
            Err(why) => {
                let e = bad(loc.offset as usize, rec, format!("topic {topic}: {why}"));
                if self.strict() {
                    return Err(Bad {
                        what: format!(
                            "topic {topic}, log time {:.3} s: {why}",
                            m.log_time as f64 * 1e-9
                        ),
                        ..e
                    });
                }
                self.drop_message(e, m.log_time);
                Ok(())
            }
        }
    }

    /// A chunk: verified whole (sizes, decompression, CRC, every inner record, schema and
    /// channel definitions) before any of it is used.
    fn chunk(&mut self, r: &Raw<'_>) -> Result<(), Bad> {
        let here = |what: String| bad(r.offset, "chunk", what);
        let h = chunk_head(r.body).map_err(here)?;
        let data = chunk_records(&h).map_err(here)?;
        enum Item<'d> {
            Schema(Schema),
            Channel(Channel),
            Message(RawMessage<'d>),
        }
        let mut items = Vec::new();
        let mut schemas: BTreeMap<u16, &Schema> = BTreeMap::new();
        let mut new_schemas = Vec::new();
        let mut pos = 0;
        while pos < data.len() {
            let inner = record_at(&data, pos, r.offset).map_err(|e| {
                here(format!(
                    "byte {pos} of its records: {}{}",
                    if e.record.is_empty() {
                        String::new()
                    } else {
                        format!("{} record: ", e.record)
                    },
                    e.what
                ))
            })?;
            let at = |what: String| {
                here(format!(
                    "byte {pos} of its records: {} record: {what}",
                    op_name(inner.op)
                ))
            };
            let item = match inner.op {
                op::SCHEMA => {
                    let sc = parse_schema(inner.body).map_err(at)?;
                    if let Some(old) = self.schemas.get(&sc.id) {
                        if *old != sc {
                            return Err(at(format!("schema {} redefined differently", sc.id)));
                        }
                    }
                    new_schemas.push(sc.id);
                    Item::Schema(sc)
                }
                op::CHANNEL => {
                    let c = parse_channel(inner.body).map_err(at)?;
                    if let Some(old) = self.channels.get(&c.id) {
                        if *old != c {
                            return Err(at(format!("channel {} redefined differently", c.id)));
                        }
                    }
                    let known = c.schema_id == 0
                        || self.schemas.contains_key(&c.schema_id)
                        || new_schemas.contains(&c.schema_id);
                    if !known {
                        return Err(at(format!(
                            "channel {} refers to schema {}, not defined before it",
                            c.id, c.schema_id
                        )));
                    }
                    Item::Channel(c)
                }
                op::MESSAGE => {
                    let m = parse_message(inner.body).map_err(at)?;
                    if m.log_time < h.start || m.log_time > h.end {
                        let e = format!(
                            "log_time {} is outside the chunk's message_start_time..message_end_time {}..{}",
                            m.log_time, h.start, h.end
                        );
                        if h.crc == 0 || self.strict() {
                            return Err(at(e));
                        }
                        // The records verify; only the (unchecksummed) chunk header is off.
                        self.note(bad(
                            r.offset,
                            "chunk",
                            format!("{e} (header times ignored: the records verify)"),
                        ));
                    }
                    Item::Message(m)
                }
                o => return Err(at(format!("opcode 0x{o:02x} is not allowed in a chunk"))),
            };
            items.push(item);
            pos = inner.end();
        }
        // Two schemas of one id in the same chunk must agree too.
        for it in &items {
            if let Item::Schema(sc) = it {
                if schemas.insert(sc.id, sc).is_some_and(|o| o != sc) {
                    return Err(here(format!("schema {} redefined differently", sc.id)));
                }
            }
        }
        let loc = Loc {
            offset: r.offset as u64,
            in_chunk: true,
            verified: h.crc != 0,
        };
        for it in items {
            match it {
                Item::Schema(sc) => self.add_schema(sc, r.offset, "chunk")?,
                Item::Channel(c) => self.add_channel(c, r.offset, "chunk")?,
                Item::Message(m) => self.message(&m, loc)?,
            }
        }
        Ok(())
    }

    /// One top-level record of the data section. `Ok(true)` at the data-end record.
    fn record(&mut self, r: &Raw<'_>) -> Result<bool, Bad> {
        let here = |what: String| bad(r.offset, op_name(r.op), what);
        match r.op {
            op::HEADER => {
                if r.offset != MAGIC.len() {
                    return Err(here("a second header record".into()));
                }
                let mut c = Cur::new(r.body);
                c.string("profile").map_err(here)?;
                c.string("library").map_err(here)?;
            }
            op::SCHEMA => {
                let s = parse_schema(r.body).map_err(here)?;
                self.add_schema(s, r.offset, "schema")?;
            }
            op::CHANNEL => {
                let c = parse_channel(r.body).map_err(here)?;
                self.add_channel(c, r.offset, "channel")?;
            }
            op::MESSAGE => {
                let m = parse_message(r.body).map_err(here)?;
                let loc = Loc {
                    offset: r.offset as u64,
                    in_chunk: false,
                    verified: false,
                };
                self.message(&m, loc)?;
            }
            op::CHUNK => {
                self.chunks.push((r.offset, r.end() - r.offset));
                self.chunk(r)?
            }
            op::METADATA => {
                let (name, entries) = parse_metadata(r.body).map_err(here)?;
                let ev = Event::Metadata {
                    name: &name,
                    entries: &entries,
                    offset: r.offset as u64,
                };
                (self.visit)(ev).map_err(here)?;
            }
            op::DATA_END => {
                if r.body.len() < 4 {
                    return Err(here(format!(
                        "{} bytes, too short for data_section_crc",
                        r.body.len()
                    )));
                }
                return Ok(true);
            }
            op::FOOTER => return Err(here("footer before the data-end record".into())),
            op::MESSAGE_INDEX
            | op::CHUNK_INDEX
            | op::ATTACHMENT
            | op::ATTACHMENT_INDEX
            | op::STATISTICS
            | op::METADATA_INDEX
            | op::SUMMARY_OFFSET => {}
            // Private records: skipped when reading strictly (the data section CRC covers
            // them); a log of ours has none, so leniently they are a corrupt opcode.
            0x80..=0xff if self.strict() => {}
            o => return Err(here(format!("unknown opcode 0x{o:02x}"))),
        }
        Ok(false)
    }
}

/// The next offset at or after `from` where a chunk record starts that verifies (has a
/// CRC that matches), or a data-end record followed by a footer and the end magic.
fn resync(buf: &[u8], from: usize) -> Option<usize> {
    let end = buf.len().checked_sub(9)?;
    (from..=end).find(|&p| match buf[p] {
        op::CHUNK => record_at(buf, p, 0)
            .ok()
            .and_then(|r| chunk_head(r.body).ok())
            .is_some_and(|h| h.crc != 0 && chunk_records(&h).is_ok()),
        op::DATA_END => {
            record_at(buf, p, 0).is_ok_and(|r| r.body.len() == 4)
                && footer(buf, p + 13)
                    .is_ok_and(|(_, start, _, _)| start == 0 || start == (p + 13) as u64)
        }
        _ => false,
    })
}

/// Scans `buf` (a whole file) in `mode`, handing every message whose channel is known and
/// every metadata record to `visit`. `Err` in strict mode at the first problem; in lenient
/// mode only when the file is not an MCAP file at all.
pub fn scan<F: FnMut(Event<'_>) -> Verdict>(
    buf: &[u8],
    mode: Mode,
    visit: &mut F,
) -> Result<Scan, Bad> {
    scan_releasing(buf, mode, visit, &mut |_| {})
}

/// [`scan`], telling `passed` after each record of the data section how far the scan has
/// read (it never looks before that offset again, except the summary section's check of
/// the schemas it kept): a mapped file hands those pages back.
pub fn scan_releasing<F: FnMut(Event<'_>) -> Verdict>(
    buf: &[u8],
    mode: Mode,
    visit: &mut F,
    passed: &mut dyn FnMut(usize),
) -> Result<Scan, Bad> {
    let mut s = Scanner {
        mode,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        visit,
        out: Scan::default(),
        last_kept_ns: None,
        open: Vec::new(),
        chunks: Vec::new(),
    };
    if buf.len() < MAGIC.len() || &buf[..MAGIC.len()] != MAGIC {
        let header_follows = buf.len() > 9 && buf[MAGIC.len()] == op::HEADER;
        if mode == Mode::Strict || !header_follows {
            return Err(bad(0, "", "not an MCAP file (no MCAP magic at the start)"));
        }
        s.note(bad(0, "", "the start magic is corrupt (ignored)"));
    }
    if mode == Mode::Lenient {
        preload_summary_definitions(buf, &mut s.schemas, &mut s.channels);
    }
    let mut pos = MAGIC.len();
    let hint = "; the file was not finalized (`ghv log recover` can rewrite what is readable)";
    // First record: the header.
    match record_at(buf, pos, 0) {
        Ok(r) if r.op == op::HEADER => {}
        Ok(r) if mode == Mode::Strict => {
            return Err(bad(
                pos,
                op_name(r.op),
                "the first record must be the header",
            ))
        }
        Err(e) if mode == Mode::Strict => {
            return Err(Bad {
                what: format!("{}{hint}", e.what),
                ..e
            })
        }
        _ => s.note(bad(pos, "header", "missing or corrupt (ignored)")),
    }
    let mut crc = crc32fast::Hasher::new();
    let mut hashed = 0;
    let data_end = loop {
        if pos == buf.len() {
            if mode == Mode::Strict {
                return Err(bad(
                    pos,
                    "",
                    format!("the file ends without a data-end record{hint}"),
                ));
            }
            break None;
        }
        let step = record_at(buf, pos, 0).and_then(|r| s.record(&r).map(|end| (r, end)));
        match step {
            Ok((r, true)) => break Some(r),
            Ok((r, false)) => {
                pos = r.end();
                // The data section CRC, as the scan goes, so passed pages need not return.
                crc.update(&buf[hashed..pos]);
                hashed = pos;
                passed(pos);
            }
            Err(e) if mode == Mode::Strict => {
                let truncated = e.what.contains("bytes left in the file")
                    || e.what.contains("truncated record header");
                return Err(if truncated {
                    Bad {
                        what: format!("{}{hint}", e.what),
                        ..e
                    }
                } else {
                    e
                });
            }
            Err(e) => match resync(buf, pos + 1) {
                Some(next) => {
                    s.drop_span(e, (next - pos) as u64);
                    pos = next;
                }
                None => {
                    s.drop_span(e, (buf.len() - pos) as u64);
                    break None;
                }
            },
        }
    };
    let Some(de) = data_end else {
        finish_open(&mut s);
        return Ok(s.out);
    };
    // The data section CRC covers the file from the magic up to the data-end record.
    let stored = u32::from_le_bytes([de.body[0], de.body[1], de.body[2], de.body[3]]);
    if stored != 0 {
        crc.update(&buf[hashed..de.offset]);
        let got = crc.finalize();
        if got != stored {
            let e = bad(
                de.offset,
                "data end",
                format!("data_section_crc mismatch (record 0x{stored:08x}, data 0x{got:08x})"),
            );
            if mode == Mode::Strict {
                return Err(e);
            }
            s.note(e);
        }
    }
    match summary(
        buf,
        de.end(),
        &s.schemas,
        &s.channels,
        &s.chunks,
        s.out.messages,
    ) {
        Ok(has) => {
            s.out.complete = true;
            s.out.has_summary = has;
        }
        Err(e) if mode == Mode::Strict => return Err(e),
        Err(e) => s.note(e),
    }
    finish_open(&mut s);
    Ok(s.out)
}

fn finish_open<F: FnMut(Event<'_>) -> Verdict>(s: &mut Scanner<'_, F>) {
    s.open.clear();
}

/// Footer position, checked against the end magic: `(footer offset, summary_start,
/// summary_offset_start, summary_crc)`.
fn footer(buf: &[u8], from: usize) -> Result<(usize, u64, u64, u32), Bad> {
    let need = 9 + 20 + MAGIC.len();
    if buf.len() < from + need {
        return Err(bad(
            from,
            "footer",
            format!(
                "the file ends {} bytes after the data-end record, too short for a footer and the end magic",
                buf.len() - from
            ),
        ));
    }
    let fo = buf.len() - need;
    if &buf[buf.len() - MAGIC.len()..] != MAGIC {
        return Err(bad(buf.len() - MAGIC.len(), "", "the end magic is corrupt"));
    }
    let r = record_at(buf, fo, 0)?;
    if r.op != op::FOOTER || r.body.len() != 20 {
        return Err(bad(
            fo,
            "footer",
            format!(
                "expected the footer (opcode 0x02, length 20), found opcode 0x{:02x} length {}",
                r.op,
                r.body.len()
            ),
        ));
    }
    let mut c = Cur::new(r.body);
    let here = |e: String| bad(fo, "footer", e);
    Ok((
        fo,
        c.u64("summary_start").map_err(here)?,
        c.u64("summary_offset_start").map_err(here)?,
        c.u32("summary_crc").map_err(here)?,
    ))
}

/// Checks the summary section (between the data-end record ending at `from` and the footer):
/// its CRC, the footer's offsets, every record's length, the repeated schemas and channels
/// against the data section's, the chunk indexes against the chunks and the statistics'
/// message count. `Ok(true)` if there is a summary.
fn summary(
    buf: &[u8],
    from: usize,
    schemas: &BTreeMap<u16, Schema>,
    channels: &BTreeMap<u16, Channel>,
    chunks: &[(usize, usize)],
    messages: u64,
) -> Result<bool, Bad> {
    let (fo, start, offsets, crc) = footer(buf, from)?;
    if crc != 0 {
        let got = crc32fast::hash(&buf[from..fo + 9 + 16]);
        if got != crc {
            return Err(bad(
                fo,
                "footer",
                format!("summary_crc mismatch (record 0x{crc:08x}, summary 0x{got:08x})"),
            ));
        }
    }
    if start != 0 && start != from as u64 {
        return Err(bad(
            fo,
            "footer",
            format!("summary_start {start} is not where the summary starts ({from})"),
        ));
    }
    if offsets != 0 && !(from as u64..=fo as u64).contains(&offsets) {
        return Err(bad(
            fo,
            "footer",
            format!("summary_offset_start {offsets} is outside the summary ({from}..{fo})"),
        ));
    }
    if start == 0 {
        if fo != from {
            return Err(bad(
                from,
                "",
                format!(
                    "{} bytes between the data-end record and the footer, whose summary_start is 0",
                    fo - from
                ),
            ));
        }
        return Ok(false);
    }
    let region = &buf[..fo];
    let mut pos = from;
    while pos < fo {
        let r = record_at(region, pos, 0).map_err(|e| Bad {
            what: e.what.replace("in the file", "in the summary"),
            ..e
        })?;
        let here = |what: String| bad(r.offset, op_name(r.op), what);
        match r.op {
            op::SCHEMA => {
                let s = parse_schema(r.body).map_err(here)?;
                if schemas.get(&s.id).is_some_and(|d| *d != s) {
                    return Err(here(format!(
                        "schema {} differs from the data section's",
                        s.id
                    )));
                }
            }
            op::CHANNEL => {
                let c = parse_channel(r.body).map_err(here)?;
                if channels.get(&c.id).is_some_and(|d| *d != c) {
                    return Err(here(format!(
                        "channel {} differs from the data section's",
                        c.id
                    )));
                }
            }
            op::STATISTICS => {
                let mut c = Cur::new(r.body);
                let n = c.u64("message_count").map_err(here)?;
                if n != messages {
                    return Err(here(format!(
                        "message_count {n}, the data section holds {messages}"
                    )));
                }
            }
            op::CHUNK_INDEX => {
                let mut c = Cur::new(r.body);
                c.u64("message_start_time").map_err(here)?;
                c.u64("message_end_time").map_err(here)?;
                let off = c.u64("chunk_start_offset").map_err(here)?;
                let len = c.u64("chunk_length").map_err(here)?;
                let ok = usize::try_from(off).ok().is_some_and(|o| {
                    o < from
                        && chunks
                            .binary_search_by_key(&o, |c| c.0)
                            .is_ok_and(|i| chunks[i].1 as u64 == len)
                });
                if !ok {
                    return Err(here(format!(
                        "chunk_start_offset {off} / chunk_length {len} do not point at a chunk record"
                    )));
                }
            }
            op::ATTACHMENT_INDEX
            | op::METADATA_INDEX
            | op::SUMMARY_OFFSET
            | op::MESSAGE_INDEX
            | 0x80..=0xff => {}
            o => {
                return Err(here(format!(
                    "opcode 0x{o:02x} does not belong in the summary"
                )))
            }
        }
        pos = r.end();
    }
    Ok(true)
}

/// Lenient mode: the schemas and channels the summary repeats, if its CRC verifies, so
/// messages after a dropped chunk that defined their channel can still be kept.
fn preload_summary_definitions(
    buf: &[u8],
    schemas: &mut BTreeMap<u16, Schema>,
    channels: &mut BTreeMap<u16, Channel>,
) {
    let Ok((fo, start, _, crc)) = footer(buf, MAGIC.len()) else {
        return;
    };
    let Ok(from) = usize::try_from(start) else {
        return;
    };
    if crc == 0 || from == 0 || from > fo || crc32fast::hash(&buf[from..fo + 9 + 16]) != crc {
        return;
    }
    let region = &buf[..fo];
    let mut pos = from;
    while pos < fo {
        let Ok(r) = record_at(region, pos, 0) else {
            return;
        };
        match r.op {
            op::SCHEMA => {
                if let Ok(s) = parse_schema(r.body) {
                    schemas.entry(s.id).or_insert(s);
                }
            }
            op::CHANNEL => {
                if let Ok(c) = parse_channel(r.body) {
                    if c.schema_id == 0 || schemas.contains_key(&c.schema_id) {
                        channels.entry(c.id).or_insert(c);
                    }
                }
            }
            _ => {}
        }
        pos = r.end();
    }
}

/// The metadata records before the first record that does not parse (a truncated file's
/// too): the top level only, no chunk is decompressed.
pub fn metadata_records(buf: &[u8]) -> BTreeMap<String, BTreeMap<String, String>> {
    metadata_records_releasing(buf, &mut |_| {})
}

/// [`metadata_records`], telling `passed` how far it has read (as [`scan_releasing`]).
pub fn metadata_records_releasing(
    buf: &[u8],
    passed: &mut dyn FnMut(usize),
) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    if !buf.starts_with(MAGIC) {
        return out;
    }
    let mut pos = MAGIC.len();
    while let Ok(r) = record_at(buf, pos, 0) {
        if r.op == op::METADATA {
            match parse_metadata(r.body) {
                Ok((name, m)) => {
                    out.insert(name, m);
                }
                Err(_) => break,
            }
        }
        if r.op == op::DATA_END {
            break;
        }
        pos = r.end();
        passed(pos);
    }
    out
}
