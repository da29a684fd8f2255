//! The MCAP writer: one channel per bus topic (protobuf, schema from the payload's field
//! table), the Foxglove well-known channels derived from the plant state, and log lines.
//! Log time is the flight's clock: the configured epoch (the wall-clock start of the
//! flight) plus simulated time, declared in the log's `ghv.log_time` metadata record
//! (`crate::logtime`). Chunks are closed and flushed to the OS at least every simulated
//! second, so a killed recorder loses at most the last second.

use crate::foxglove::{self, Level};
use crate::live::{LiveChannel, LiveServer};
use crate::logtime::{Convention, LOG_TIME_METADATA};
use crate::mcap_out::McapOut;
use crate::proto;
use bus_schema::{BusPayload, Heartbeat, PlantState};
use std::collections::BTreeMap;
use std::path::Path;

/// Topic of the world -> vehicle transforms.
pub const TOPIC_TF: &str = "/tf";
/// Topic of the vehicle position fix.
pub const TOPIC_LOCATION: &str = "/location";
/// Topic of log lines (faults, lifecycle, supervision).
pub const TOPIC_LOG: &str = "/log";
/// Topic of the vehicle scene entity.
pub const TOPIC_SCENE: &str = "/vehicle_model";
/// Topic of the vehicle's trajectory trail (`foxglove.SceneUpdate`, a line strip in `map`).
pub const TOPIC_TRAIL: &str = "/vehicle_trail";
/// Simulated time between two points of the trail, ns.
pub const TRAIL_POINT_PERIOD_NS: u64 = 1_000_000_000;
/// Trail points between two trail messages.
pub const TRAIL_POINTS_PER_MESSAGE: usize = 2;
/// Most points a trail message carries (the last 30 min at one point a second), so a long
/// flight's trail messages stay bounded.
pub const TRAIL_MAX_POINTS: usize = 1800;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// File could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
}

/// Recorder settings.
#[derive(Debug, Clone, Copy)]
pub struct RecorderConfig {
    /// Latitude and longitude (deg) of the north/east origin for the Map panel.
    pub origin_deg: (f64, f64),
    /// Longest simulated time between chunk flushes, ns.
    pub flush_interval_ns: u64,
    /// Target uncompressed chunk size, bytes.
    pub chunk_size: u64,
    /// Log time of simulated time 0, ns since the Unix epoch: the recorder process gives
    /// the wall-clock start of the flight, or the `--log-epoch` a user pinned.
    pub log_epoch_ns: u64,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            // Edwards AFB, a fitting place for a hypersonic test flight.
            origin_deg: (34.905, -117.884),
            flush_interval_ns: 1_000_000_000,
            chunk_size: 256 * 1024,
            // A library user's log starts on 1970-01-01 unless it says otherwise: the
            // recorder process always does (it is the only writer of flight logs).
            log_epoch_ns: 0,
        }
    }
}

/// An open MCAP log.
pub struct McapRecorder {
    w: McapOut,
    path: String,
    cfg: RecorderConfig,
    /// Per channel key (service topic or well-known topic): channel id and MCAP topic.
    channels: BTreeMap<&'static str, (u16, String)>,
    counts: BTreeMap<String, u64>,
    seqs: BTreeMap<u16, u32>,
    buf: Vec<u8>,
    /// Scratch text of the per-tick JSON messages.
    text: String,
    /// Per channel: newest log time written, and newest log time already flushed. A flush
    /// happens when any channel runs a flush interval past its own flushed time, so no
    /// channel can lose more than one interval, however the drains interleave topics.
    written_ns: BTreeMap<u16, u64>,
    flushed_ns: BTreeMap<u16, u64>,
    dirty: bool,
    scene_written: bool,
    /// The trail's points in `world` (m), the newest last, at most [`TRAIL_MAX_POINTS`].
    trail_m: std::collections::VecDeque<[f64; 3]>,
    /// Simulated time of the next trail point, ns.
    trail_next_ns: u64,
    /// Points added since the last trail message.
    trail_unsent: usize,
    /// Newest simulated time recorded, ns (when unstamped heartbeats arrive).
    newest_sim_ns: u64,
    /// The live view, if one is served: every channel and message goes to it too.
    live: Option<LiveServer>,
}

impl McapRecorder {
    /// Creates `path` and writes the header and the `ghv.log_time` metadata record (how
    /// the log's times are stamped, with the epoch).
    pub fn create(path: &Path, cfg: RecorderConfig) -> Result<Self, RecordError> {
        let p = path.display().to_string();
        // Compression runs in the recorder's own thread: a zstd worker per core would take
        // time from the lockstep chain on two cores.
        let w = McapOut::create(path, "ghv-recorder", cfg.chunk_size).map_err(|source| {
            RecordError::Io {
                path: p.clone(),
                source,
            }
        })?;
        let mut rec = Self {
            w,
            path: p,
            cfg,
            channels: BTreeMap::new(),
            counts: BTreeMap::new(),
            seqs: BTreeMap::new(),
            buf: Vec::with_capacity(1024),
            text: String::with_capacity(2048),
            written_ns: BTreeMap::new(),
            flushed_ns: BTreeMap::new(),
            dirty: false,
            scene_written: false,
            trail_m: std::collections::VecDeque::with_capacity(TRAIL_MAX_POINTS),
            trail_next_ns: 0,
            trail_unsent: 0,
            newest_sim_ns: 0,
            live: None,
        };
        let convention = Convention::EpochPlusSim {
            epoch_ns: cfg.log_epoch_ns,
        };
        rec.write_metadata(LOG_TIME_METADATA, &convention.record())?;
        Ok(rec)
    }

    /// The log time of simulated time `sim_ns`.
    fn at(&self, sim_ns: u64) -> u64 {
        self.cfg.log_epoch_ns.saturating_add(sim_ns)
    }

    /// Writes a metadata record `name` (MCAP `Metadata`): facts about the flight that are
    /// not messages (wall-clock start, scenario, controller, schedule, program version).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        self.w
            .write_metadata(name, entries)
            .map_err(|e| self.err(e))
    }

    /// Serves every channel and message of the log on `live` as well, from now on.
    pub fn serve_live(&mut self, live: LiveServer) {
        self.live = Some(live);
    }

    /// Ends the live view (what is queued is sent first) and returns what it dropped: from
    /// its queue, and frames viewers that did not keep up lost (0 without a live view).
    pub fn stop_live(&mut self) -> (u64, u64) {
        self.live.take().map_or((0, 0), LiveServer::shutdown)
    }

    fn err(&self, source: std::io::Error) -> RecordError {
        RecordError::Io {
            path: self.path.clone(),
            source,
        }
    }

    fn channel(
        &mut self,
        key: &'static str,
        topic: String,
        schema: &str,
        schema_enc: &str,
        data: &[u8],
        msg_enc: &str,
    ) -> Result<u16, RecordError> {
        let sid = self
            .w
            .add_schema(schema, schema_enc, data)
            .map_err(|e| self.err(e))?;
        let cid = self
            .w
            .add_channel(sid, &topic, msg_enc, &BTreeMap::new())
            .map_err(|e| self.err(e))?;
        if let Some(l) = &self.live {
            l.add_channel(LiveChannel {
                id: cid,
                topic: topic.clone(),
                encoding: msg_enc.to_string(),
                schema_name: schema.to_string(),
                schema_encoding: schema_enc.to_string(),
                schema: data.to_vec(),
            });
        }
        self.counts.insert(topic.clone(), 0);
        self.channels.insert(key, (cid, topic));
        Ok(cid)
    }

    /// Writes one message at log time `time_ns`, its publish time too (see
    /// `crate::logtime`: on the flight's clock the two are the same instant).
    fn write(
        &mut self,
        key: &'static str,
        cid: u16,
        time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let seq = self.seqs.entry(cid).or_insert(0);
        *seq = seq.wrapping_add(1);
        let seq = *seq;
        self.w
            .write(cid, seq, time_ns, time_ns, data)
            .map_err(|e| self.err(e))?;
        if let Some(l) = &self.live {
            l.send(cid, time_ns, data);
        }
        if let Some((_, topic)) = self.channels.get(key) {
            if let Some(c) = self.counts.get_mut(topic) {
                *c += 1;
            }
        }
        self.dirty = true;
        let w = self.written_ns.entry(cid).or_insert(time_ns);
        *w = (*w).max(time_ns);
        let flushed = *self.flushed_ns.entry(cid).or_insert(time_ns);
        if time_ns >= flushed + self.cfg.flush_interval_ns {
            self.flush()?;
        }
        Ok(())
    }

    fn write_json(
        &mut self,
        topic: &'static str,
        schema: &str,
        schema_json: fn() -> serde_json::Value,
        time_ns: u64,
        v: &serde_json::Value,
    ) -> Result<(), RecordError> {
        self.write_json_text(topic, schema, schema_json, time_ns, &v.to_string())
    }

    fn write_json_text(
        &mut self,
        topic: &'static str,
        schema: &str,
        // Built only when the channel is first written: a schema is a tree of maps, and
        // building two per tick was a measurable share of the recorder's CPU.
        schema_json: fn() -> serde_json::Value,
        time_ns: u64,
        text: &str,
    ) -> Result<(), RecordError> {
        let cid = match self.channels.get(topic) {
            Some((c, _)) => *c,
            None => {
                let s = schema_json().to_string();
                self.channel(
                    topic,
                    topic.to_string(),
                    schema,
                    "jsonschema",
                    s.as_bytes(),
                    "json",
                )?
            }
        };
        self.write(topic, cid, time_ns, text.as_bytes())
    }

    /// Records one bus sample on its topic (`/` + the service topic).
    pub fn record<T: BusPayload>(&mut self, p: &T) -> Result<(), RecordError> {
        self.record_on(T::SERVICE.topic, p)
    }

    /// Records one bus sample that travelled on the service `topic` (e.g. the standby
    /// controller's `surface_cmd_backup`), on the MCAP topic `/<topic>`, at its own
    /// simulated time.
    pub fn record_on<T: BusPayload>(
        &mut self,
        topic: &'static str,
        p: &T,
    ) -> Result<(), RecordError> {
        self.newest_sim_ns = self.newest_sim_ns.max(p.sim_time_ns());
        let t = self.at(p.sim_time_ns());
        self.record_at(topic, p, t)
    }

    /// Records a heartbeat: at its own simulated time, or when it carries none (the
    /// launcher's, which has no simulated clock) at the newest simulated time recorded,
    /// the moment it was received on the flight's clock.
    pub fn record_heartbeat(&mut self, h: &Heartbeat) -> Result<(), RecordError> {
        let sim = if h.sim_time_ns == 0 {
            self.newest_sim_ns
        } else {
            h.sim_time_ns
        };
        let t = self.at(sim);
        self.record_at(Heartbeat::SERVICE.topic, h, t)
    }

    fn record_at<T: BusPayload>(
        &mut self,
        topic: &'static str,
        p: &T,
        time_ns: u64,
    ) -> Result<(), RecordError> {
        let key = topic;
        let cid = match self.channels.get(key) {
            Some((c, _)) => *c,
            None => {
                let d = proto::descriptor_set::<T>();
                self.channel(
                    key,
                    format!("/{topic}"),
                    &proto::schema_name::<T>(),
                    "protobuf",
                    &d,
                    "protobuf",
                )?
            }
        };
        let mut buf = std::mem::take(&mut self.buf);
        proto::encode(p, &mut buf);
        let r = self.write(key, cid, time_ns, &buf);
        self.buf = buf;
        r
    }

    /// Records a plant state plus its transform, position fix (and the vehicle model once).
    /// The transforms come before the vehicle model at the same time, and the model with
    /// the first state, so that a viewer opening the log at its first time stamp draws the
    /// vehicle before any seek.
    pub fn record_plant_state(&mut self, s: &PlantState) -> Result<(), RecordError> {
        self.record(s)?;
        let t = self.at(s.sim_time_ns);
        let mut text = std::mem::take(&mut self.text);
        text.clear();
        foxglove::frame_transforms_text(&mut text, s, t);
        let r = self.write_json_text(
            TOPIC_TF,
            "foxglove.FrameTransforms",
            foxglove::frame_transforms_schema,
            t,
            &text,
        );
        self.text = text;
        r?;
        if !self.scene_written {
            self.write_json(
                TOPIC_SCENE,
                "foxglove.SceneUpdate",
                foxglove::scene_update_schema,
                t,
                &foxglove::vehicle_scene(t),
            )?;
            self.scene_written = true;
        }
        self.record_trail(s)?;
        let origin = self.cfg.origin_deg;
        let mut text = std::mem::take(&mut self.text);
        text.clear();
        foxglove::location_fix_text(&mut text, s, origin, t);
        let r = self.write_json_text(
            TOPIC_LOCATION,
            "foxglove.LocationFix",
            foxglove::location_fix_schema,
            t,
            &text,
        );
        self.text = text;
        r
    }

    /// Adds a trail point once a second of simulated time and writes the whole (bounded)
    /// trail every few points: Foxglove 1.48's 3D panel keeps no transform history, so the
    /// path flown is a line of its own, replaced by each message.
    fn record_trail(&mut self, s: &PlantState) -> Result<(), RecordError> {
        if s.sim_time_ns < self.trail_next_ns {
            return Ok(());
        }
        self.trail_next_ns = s.sim_time_ns + TRAIL_POINT_PERIOD_NS;
        if self.trail_m.len() == TRAIL_MAX_POINTS {
            self.trail_m.pop_front();
        }
        self.trail_m.push_back(foxglove::map_position_m(s));
        self.trail_unsent += 1;
        if self.trail_unsent < TRAIL_POINTS_PER_MESSAGE && self.trail_m.len() > 1 {
            return Ok(());
        }
        self.trail_unsent = 0;
        let t = self.at(s.sim_time_ns);
        let scene = foxglove::trail_scene(t, self.trail_m.iter());
        self.write_json(
            TOPIC_TRAIL,
            "foxglove.SceneUpdate",
            foxglove::scene_update_schema,
            t,
            &scene,
        )
    }

    /// Records a log line at simulated time `sim_time_ns`.
    pub fn log(
        &mut self,
        sim_time_ns: u64,
        level: Level,
        name: &str,
        message: &str,
    ) -> Result<(), RecordError> {
        let t = self.at(sim_time_ns);
        self.write_json(
            TOPIC_LOG,
            "foxglove.Log",
            foxglove::log_schema,
            t,
            &foxglove::log(t, level, name, message),
        )
    }

    /// Closes the current chunk and flushes it to the OS.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.w.flush().map_err(|e| self.err(e))?;
        self.flushed_ns.clone_from(&self.written_ns);
        self.dirty = false;
        Ok(())
    }

    /// Flushes if anything was written since the last flush (the recorder calls this when
    /// the bus goes quiet, so an idle or finished run sits safely on disk).
    pub fn flush_if_dirty(&mut self) -> Result<(), RecordError> {
        if self.dirty {
            self.flush()?;
        }
        Ok(())
    }

    /// Messages written per topic so far.
    pub fn counts(&self) -> &BTreeMap<String, u64> {
        &self.counts
    }

    /// Writes the summary and indexes and closes the file; returns per-topic counts.
    pub fn finish(self) -> Result<BTreeMap<String, u64>, RecordError> {
        self.w.finish().map_err(|e| RecordError::Io {
            path: self.path.clone(),
            source: e,
        })?;
        Ok(self.counts)
    }
}
