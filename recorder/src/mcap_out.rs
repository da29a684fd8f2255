//! The MCAP writer of the recorder and of `ghv log recover`, with memory that stays flat
//! however long the flight.
//!
//! Why not the `mcap` crate's `Writer`: it keeps every chunk's index (a `ChunkIndex` with a
//! map of message-index offsets per channel, about 1.3 kB with our 16 channels) in memory
//! until the file is finished. The recorder closes a chunk every simulated second so that
//! a killed recorder loses at most a second, which made it grow about 5 MB per simulated
//! hour. Here each chunk-index record is serialized as the chunk closes and spooled to an
//! unlinked scratch file beside the log (nothing is left behind, even after `kill -9`),
//! then copied into the summary by [`McapOut::finish`]. What stays in memory is bounded by
//! the number of schemas, channels and metadata records and by one chunk.
//!
//! Layout written (MCAP spec v0): magic, header, then schema and channel records in the
//! data section (outside chunks, so `ghv log recover` finds them even when every chunk is
//! damaged), zstd chunks each followed by its message-index records, metadata records
//! between chunks, data end with the data-section CRC, then the summary: schemas, channels,
//! chunk indexes, statistics and metadata indexes, one summary-offset record per group,
//! the footer with the summary CRC, and the closing magic. Every chunk carries the CRC of
//! its uncompressed records.

use crate::scan::{op, MAGIC};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::Path;

/// zstd level of the chunks (the library's default, as the `mcap` crate uses).
const ZSTD_LEVEL: i32 = 3;

struct Schema {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

struct Channel {
    schema_id: u16,
    topic: String,
    message_encoding: String,
    metadata: BTreeMap<String, String>,
    /// Messages written on the channel.
    count: u64,
    /// `(log_time, offset in the open chunk's records)` of its messages in the open chunk;
    /// cleared, not freed, when the chunk closes.
    index: Vec<(u64, u64)>,
}

/// An MCAP file being written.
pub struct McapOut {
    out: BufWriter<File>,
    /// Bytes written to the file so far.
    pos: u64,
    /// CRC of the data section (from the magic on).
    data_crc: crc32fast::Hasher,
    schemas: Vec<Schema>,
    channels: Vec<Channel>,
    /// Uncompressed records of the open chunk.
    chunk: Vec<u8>,
    /// Log times of the open chunk's first and last message.
    chunk_bounds: Option<(u64, u64)>,
    chunk_size: u64,
    compressor: zstd::bulk::Compressor<'static>,
    compressed: Vec<u8>,
    /// Scratch buffers for one record and for a chunk index's message-index offsets.
    rec: Vec<u8>,
    offsets: Vec<u8>,
    /// Serialized chunk-index records, unlinked.
    spool: BufWriter<File>,
    chunks: u32,
    bounds: Option<(u64, u64)>,
    /// `(offset, length, name)` of every metadata record.
    metadata: Vec<(u64, u64, String)>,
}

fn put_u16(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn len_u32(n: usize) -> io::Result<u32> {
    u32::try_from(n)
        .map_err(|_| io::Error::other(format!("a field of {n} bytes exceeds MCAP's 4 GiB limit")))
}
fn put_str(b: &mut Vec<u8>, s: &str) -> io::Result<()> {
    put_u32(b, len_u32(s.len())?);
    b.extend_from_slice(s.as_bytes());
    Ok(())
}
fn put_map(b: &mut Vec<u8>, m: &BTreeMap<String, String>) -> io::Result<()> {
    let n: usize = m.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
    put_u32(b, len_u32(n)?);
    for (k, v) in m {
        put_str(b, k)?;
        put_str(b, v)?;
    }
    Ok(())
}
/// Starts a record `op` in `b`; [`end`] fills in its length.
fn begin(b: &mut Vec<u8>, op: u8) -> usize {
    b.push(op);
    let at = b.len();
    put_u64(b, 0);
    at
}
fn end(b: &mut [u8], at: usize) {
    let n = (b.len() - at - 8) as u64;
    b[at..at + 8].copy_from_slice(&n.to_le_bytes());
}

impl McapOut {
    /// Creates `path` (truncating it) and writes the magic and header. Chunks close once
    /// their uncompressed records reach `chunk_size` bytes, or on [`McapOut::flush`].
    pub fn create(path: &Path, library: &str, chunk_size: u64) -> io::Result<Self> {
        let file = File::create(path)?;
        let mut spool_name = path.as_os_str().to_owned();
        spool_name.push(".chunk-index");
        let spool = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&spool_name)?;
        std::fs::remove_file(&spool_name)?;
        let mut w = Self {
            out: BufWriter::with_capacity(1 << 16, file),
            pos: 0,
            data_crc: crc32fast::Hasher::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk: Vec::with_capacity(chunk_size as usize + (1 << 12)),
            chunk_bounds: None,
            chunk_size,
            compressor: zstd::bulk::Compressor::new(ZSTD_LEVEL)?,
            compressed: Vec::new(),
            rec: Vec::with_capacity(1024),
            offsets: Vec::with_capacity(1024),
            spool: BufWriter::new(spool),
            chunks: 0,
            bounds: None,
            metadata: Vec::new(),
        };
        w.emit_data(MAGIC)?;
        let mut b = std::mem::take(&mut w.rec);
        b.clear();
        let at = begin(&mut b, op::HEADER);
        put_str(&mut b, "")?;
        put_str(&mut b, library)?;
        end(&mut b, at);
        w.emit_data(&b)?;
        w.rec = b;
        Ok(w)
    }

    /// Writes bytes of the data section.
    /// Encodes one data-section record with `build` into the scratch buffer and emits it
    /// (the buffer is kept for the next record, also when encoding fails).
    fn emit_record(
        &mut self,
        build: impl FnOnce(&Self, &mut Vec<u8>) -> io::Result<()>,
    ) -> io::Result<()> {
        let mut b = std::mem::take(&mut self.rec);
        b.clear();
        let r = build(self, &mut b).and_then(|()| self.emit_data(&b));
        self.rec = b;
        r
    }

    fn emit_data(&mut self, b: &[u8]) -> io::Result<()> {
        self.data_crc.update(b);
        self.out.write_all(b)?;
        self.pos += b.len() as u64;
        Ok(())
    }

    /// Schema id of `(name, encoding, data)`, written on first use (ids start at 1; the
    /// same content twice gets the same id).
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> io::Result<u16> {
        if let Some(i) = self
            .schemas
            .iter()
            .position(|s| s.name == name && s.encoding == encoding && s.data == data)
        {
            return Ok(i as u16 + 1);
        }
        let id = u16::try_from(self.schemas.len() + 1)
            .map_err(|_| io::Error::other("more than 65535 schemas"))?;
        self.schemas.push(Schema {
            name: name.into(),
            encoding: encoding.into(),
            data: data.into(),
        });
        self.emit_record(|w, b| schema_record(b, id, &w.schemas[id as usize - 1]))
            .map(|()| id)
    }

    /// Channel id of a new channel on `topic` (ids start at 0; `schema_id` 0 means none).
    pub fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> io::Result<u16> {
        if schema_id as usize > self.schemas.len() {
            return Err(io::Error::other(format!(
                "channel {topic}: unknown schema id {schema_id}"
            )));
        }
        let id = u16::try_from(self.channels.len())
            .map_err(|_| io::Error::other("more than 65536 channels"))?;
        self.channels.push(Channel {
            schema_id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
            metadata: metadata.clone(),
            count: 0,
            index: Vec::new(),
        });
        self.emit_record(|w, b| channel_record(b, id, &w.channels[id as usize]))
            .map(|()| id)
    }

    /// Appends a message on channel `channel_id` to the open chunk.
    pub fn write(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> io::Result<()> {
        let c = self
            .channels
            .get_mut(channel_id as usize)
            .ok_or_else(|| io::Error::other(format!("unknown channel id {channel_id}")))?;
        let offset = self.chunk.len() as u64;
        c.index.push((log_time, offset));
        c.count += 1;
        let b = &mut self.chunk;
        b.push(op::MESSAGE);
        put_u64(b, (2 + 4 + 8 + 8 + data.len()) as u64);
        put_u16(b, channel_id);
        put_u32(b, sequence);
        put_u64(b, log_time);
        put_u64(b, publish_time);
        b.extend_from_slice(data);
        let widen = |o: Option<(u64, u64)>| match o {
            Some((a, z)) => Some((a.min(log_time), z.max(log_time))),
            None => Some((log_time, log_time)),
        };
        self.chunk_bounds = widen(self.chunk_bounds);
        self.bounds = widen(self.bounds);
        if self.chunk.len() as u64 >= self.chunk_size {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Writes a metadata record `name` between chunks.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> io::Result<()> {
        self.close_chunk()?;
        let mut b = std::mem::take(&mut self.rec);
        b.clear();
        let at = begin(&mut b, op::METADATA);
        let r = put_str(&mut b, name).and_then(|()| put_map(&mut b, entries));
        end(&mut b, at);
        let offset = self.pos;
        let r = r.and_then(|()| self.emit_data(&b));
        self.metadata.push((offset, b.len() as u64, name.into()));
        self.rec = b;
        r
    }

    /// Closes the open chunk (if it holds anything) and hands the file's bytes to the OS.
    pub fn flush(&mut self) -> io::Result<()> {
        self.close_chunk()?;
        self.out.flush()
    }

    /// Compresses and writes the open chunk, its message indexes, and spools its index.
    fn close_chunk(&mut self) -> io::Result<()> {
        let Some((start_ns, end_ns)) = self.chunk_bounds.take() else {
            return Ok(());
        };
        self.compressed.clear();
        self.compressed
            .reserve(zstd::zstd_safe::compress_bound(self.chunk.len()));
        self.compressor
            .compress_to_buffer(&self.chunk[..], &mut self.compressed)?;
        let chunk_start = self.pos;
        let mut b = std::mem::take(&mut self.rec);
        b.clear();
        b.push(op::CHUNK);
        let n = 8 + 8 + 8 + 4 + 4 + 4 + 8 + self.compressed.len();
        put_u64(&mut b, n as u64);
        put_u64(&mut b, start_ns);
        put_u64(&mut b, end_ns);
        put_u64(&mut b, self.chunk.len() as u64);
        put_u32(&mut b, crc32fast::hash(&self.chunk));
        put_str(&mut b, "zstd")?;
        put_u64(&mut b, self.compressed.len() as u64);
        let compressed = std::mem::take(&mut self.compressed);
        let r = self
            .emit_data(&b)
            .and_then(|()| self.emit_data(&compressed));
        self.compressed = compressed;
        r?;
        let chunk_len = self.pos - chunk_start;

        // The message indexes, in channel order; the chunk index records where each is.
        let index_start = self.pos;
        let mut offsets = std::mem::take(&mut self.offsets);
        offsets.clear();
        let mut i = 0;
        while i < self.channels.len() {
            if self.channels[i].index.is_empty() {
                i += 1;
                continue;
            }
            put_u16(&mut offsets, i as u16);
            put_u64(&mut offsets, self.pos);
            b.clear();
            let at = begin(&mut b, op::MESSAGE_INDEX);
            put_u16(&mut b, i as u16);
            let entries = &self.channels[i].index;
            put_u32(&mut b, len_u32(entries.len() * 16)?);
            for &(t, o) in entries {
                put_u64(&mut b, t);
                put_u64(&mut b, o);
            }
            end(&mut b, at);
            self.emit_data(&b)?;
            self.channels[i].index.clear();
            i += 1;
        }
        let index_len = self.pos - index_start;

        b.clear();
        let at = begin(&mut b, op::CHUNK_INDEX);
        put_u64(&mut b, start_ns);
        put_u64(&mut b, end_ns);
        put_u64(&mut b, chunk_start);
        put_u64(&mut b, chunk_len);
        put_u32(&mut b, len_u32(offsets.len())?);
        b.extend_from_slice(&offsets);
        put_u64(&mut b, index_len);
        put_str(&mut b, "zstd")?;
        put_u64(&mut b, self.compressed.len() as u64);
        put_u64(&mut b, self.chunk.len() as u64);
        end(&mut b, at);
        self.spool.write_all(&b)?;
        self.rec = b;
        self.offsets = offsets;
        self.chunks += 1;
        self.chunk.clear();
        Ok(())
    }

    /// Closes the last chunk, writes the data end, the summary and the footer, and closes
    /// the file.
    pub fn finish(mut self) -> io::Result<()> {
        self.close_chunk()?;
        let crc = std::mem::take(&mut self.data_crc).finalize();
        let mut b = Vec::with_capacity(1024);
        let at = begin(&mut b, op::DATA_END);
        put_u32(&mut b, crc);
        end(&mut b, at);
        self.out.write_all(&b)?;
        self.pos += b.len() as u64;

        let summary_start = self.pos;
        let mut sum = Summary {
            out: &mut self.out,
            pos: self.pos,
            crc: crc32fast::Hasher::new(),
            groups: Vec::new(),
        };
        b.clear();
        for (i, s) in self.schemas.iter().enumerate() {
            schema_record(&mut b, i as u16 + 1, s)?;
        }
        sum.group(op::SCHEMA, &b)?;
        b.clear();
        for (i, c) in self.channels.iter().enumerate() {
            channel_record(&mut b, i as u16, c)?;
        }
        sum.group(op::CHANNEL, &b)?;

        let mut spool = self.spool.into_inner().map_err(|e| e.into_error())?;
        let spooled = spool.stream_position()?;
        spool.seek(SeekFrom::Start(0))?;
        sum.copy_group(op::CHUNK_INDEX, &mut spool, spooled)?;

        b.clear();
        let at = begin(&mut b, op::STATISTICS);
        let (t0, t1) = self.bounds.unwrap_or((0, 0));
        put_u64(&mut b, self.channels.iter().map(|c| c.count).sum());
        put_u16(&mut b, self.schemas.len() as u16);
        put_u32(&mut b, self.channels.len() as u32);
        put_u32(&mut b, 0);
        put_u32(&mut b, self.metadata.len() as u32);
        put_u32(&mut b, self.chunks);
        put_u64(&mut b, t0);
        put_u64(&mut b, t1);
        let counted: Vec<(u16, u64)> = (0u16..)
            .zip(self.channels.iter())
            .filter(|(_, c)| c.count > 0)
            .map(|(i, c)| (i, c.count))
            .collect();
        put_u32(&mut b, len_u32(counted.len() * 10)?);
        for (i, n) in counted {
            put_u16(&mut b, i);
            put_u64(&mut b, n);
        }
        end(&mut b, at);
        sum.group(op::STATISTICS, &b)?;

        b.clear();
        for (offset, length, name) in &self.metadata {
            let at = begin(&mut b, op::METADATA_INDEX);
            put_u64(&mut b, *offset);
            put_u64(&mut b, *length);
            put_str(&mut b, name)?;
            end(&mut b, at);
        }
        sum.group(op::METADATA_INDEX, &b)?;

        let summary_offset_start = sum.pos;
        b.clear();
        for &(group, start, len) in &sum.groups {
            let at = begin(&mut b, op::SUMMARY_OFFSET);
            b.push(group);
            put_u64(&mut b, start);
            put_u64(&mut b, len);
            end(&mut b, at);
        }
        b.push(op::FOOTER);
        put_u64(&mut b, 8 + 8 + 4);
        put_u64(&mut b, summary_start);
        put_u64(&mut b, summary_offset_start);
        sum.emit(&b)?;
        let crc = std::mem::take(&mut sum.crc).finalize();
        self.out.write_all(&crc.to_le_bytes())?;
        self.out.write_all(MAGIC)?;
        self.out
            .into_inner()
            .map_err(|e| e.into_error())?
            .sync_data()
    }
}

fn schema_record(b: &mut Vec<u8>, id: u16, s: &Schema) -> io::Result<()> {
    let at = begin(b, op::SCHEMA);
    put_u16(b, id);
    put_str(b, &s.name)?;
    put_str(b, &s.encoding)?;
    put_u32(b, len_u32(s.data.len())?);
    b.extend_from_slice(&s.data);
    end(b, at);
    Ok(())
}

fn channel_record(b: &mut Vec<u8>, id: u16, c: &Channel) -> io::Result<()> {
    let at = begin(b, op::CHANNEL);
    put_u16(b, id);
    put_u16(b, c.schema_id);
    put_str(b, &c.topic)?;
    put_str(b, &c.message_encoding)?;
    put_map(b, &c.metadata)?;
    end(b, at);
    Ok(())
}

/// The summary section being written: its CRC and where each group went.
struct Summary<'a> {
    out: &'a mut BufWriter<File>,
    pos: u64,
    crc: crc32fast::Hasher,
    /// `(opcode, start, length)` of every non-empty group.
    groups: Vec<(u8, u64, u64)>,
}

impl Summary<'_> {
    fn emit(&mut self, b: &[u8]) -> io::Result<()> {
        self.crc.update(b);
        self.out.write_all(b)?;
        self.pos += b.len() as u64;
        Ok(())
    }

    fn group(&mut self, group: u8, records: &[u8]) -> io::Result<()> {
        if records.is_empty() {
            return Ok(());
        }
        self.groups.push((group, self.pos, records.len() as u64));
        self.emit(records)
    }

    /// A group read from `src` (`len` bytes), in blocks.
    fn copy_group(&mut self, group: u8, src: &mut File, len: u64) -> io::Result<()> {
        if len == 0 {
            return Ok(());
        }
        self.groups.push((group, self.pos, len));
        let mut block = vec![0u8; 1 << 16];
        let mut left = len;
        while left > 0 {
            let n = (left as usize).min(block.len());
            src.read_exact(&mut block[..n])?;
            self.emit(&block[..n])?;
            left -= n as u64;
        }
        Ok(())
    }
}
