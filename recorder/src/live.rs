//! Live telemetry: the log's channels served over the Foxglove WebSocket protocol
//! (`foxglove.websocket.v1`, <https://github.com/foxglove/ws-protocol>) while they are
//! written, so Foxglove on another machine shows the flight as it happens.
//!
//! The recorder hands every message it writes to [`LiveServer::send`], which copies it into
//! a bounded queue and never waits: when the queue is full the message is dropped from the
//! live view (counted in [`LiveServer::dropped`]), never from the log, and nothing reaches
//! back to the bus. One server thread owns the sockets (non-blocking): it accepts viewers,
//! advertises the channels, answers `subscribe`/`unsubscribe`, and writes each message to
//! the viewers subscribed to its channel. A viewer that stops reading fills its own write
//! buffer ([`CLIENT_BUFFER_BYTES`], behind a kernel send buffer capped at
//! [`SOCKET_SEND_BYTES`]) and loses its own frames; a vanished one is dropped.
//! A viewer that subscribes mid-flight first gets the newest message of each channel it
//! subscribed to (the log writes the vehicle model once, at the start, and a 3D view that
//! joined later would otherwise never show the vehicle).
//!
//! Served: `serverInfo` (capability `time`), `advertise` (protobuf schemas base64-encoded,
//! JSON schemas as text), binary message data (opcode 1: subscription id, log time in ns,
//! the same bytes as the MCAP message) and binary time (opcode 2: the newest log time, on the
//! log's clock: the flight's wall-clock start plus simulated time), sent before any message a
//! viewer gets, so it never files a message at 1970-01-01.

use base64::Engine as _;
use std::collections::BTreeMap;
use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

/// The WebSocket subprotocol a viewer must offer.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// Default address of `--live` (Foxglove's default port, this machine only).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// Messages the recorder may have handed over that the server has not yet sent.
pub const QUEUE_MESSAGES: usize = 16_384;
/// Bytes a viewer may have pending before its frames are dropped.
pub const CLIENT_BUFFER_BYTES: usize = 1 << 20;
/// Largest message a viewer may send, bytes. The protocol's client messages (`subscribe`,
/// `unsubscribe`) are small; a larger one is refused and the viewer disconnected (close
/// code 1009), so no client can make the recorder hold megabytes.
pub const MAX_CLIENT_MESSAGE_BYTES: usize = 64 << 10;
/// Viewers served at once; one more is disconnected at once (close code 1013, "try again
/// later"), so no number of connections can grow the recorder's memory.
pub const MAX_VIEWERS: usize = 8;
/// How long a refused viewer's socket stays open after the close frame, for the viewer to
/// read it.
pub const LINGER: Duration = Duration::from_secs(2);
/// Bytes of a viewer's messages read and buffered at a time.
pub const CLIENT_READ_BUFFER_BYTES: usize = 16 << 10;
/// The kernel's send buffer of a viewer's socket (without a cap Linux grows it to 4 MiB,
/// half a minute of flight a slow viewer would see late instead of losing).
pub const SOCKET_SEND_BYTES: usize = 64 << 10;

/// A channel as the log declares it.
#[derive(Debug, Clone)]
pub struct LiveChannel {
    /// The MCAP channel id (also the advertised id).
    pub id: u16,
    /// Topic (`/plant_state`).
    pub topic: String,
    /// Message encoding (`protobuf`, `json`).
    pub encoding: String,
    /// Schema name (`ghv.PlantState`, `foxglove.FrameTransforms`).
    pub schema_name: String,
    /// Schema encoding (`protobuf`, `jsonschema`).
    pub schema_encoding: String,
    /// Schema bytes (a `FileDescriptorSet`, or JSON Schema text).
    pub schema: Vec<u8>,
}

struct Frame {
    channel: u16,
    log_time_ns: u64,
    data: Vec<u8>,
}

/// The live WebSocket server of one flight (or one replay).
pub struct LiveServer {
    tx: Option<SyncSender<Frame>>,
    channels: Arc<Mutex<Vec<LiveChannel>>>,
    dropped: Arc<AtomicU64>,
    viewer_dropped: Arc<AtomicU64>,
    addr: SocketAddr,
    thread: Option<JoinHandle<()>>,
}

impl LiveServer {
    /// Listens on `addr` (e.g. [`DEFAULT_ADDR`]) and starts the server thread; its clock
    /// starts at `start_ns` (the log time the flight or the replayed log starts at: a viewer
    /// gets it before the channels, so its timeline starts there).
    pub fn bind(addr: &str, start_ns: u64) -> io::Result<Self> {
        let listener = TcpListener::bind(addr)
            .map_err(|e| io::Error::new(e.kind(), format!("live view on {addr}: {e}")))?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let (tx, rx) = mpsc::sync_channel(QUEUE_MESSAGES);
        let channels = Arc::new(Mutex::new(Vec::new()));
        let dropped = Arc::new(AtomicU64::new(0));
        let viewer_dropped = Arc::new(AtomicU64::new(0));
        let st = Serve {
            viewer_dropped: viewer_dropped.clone(),
            listener,
            rx,
            channels: channels.clone(),
            clients: Vec::new(),
            closing: Vec::new(),
            latest: BTreeMap::new(),
            newest_ns: start_ns,
            done: false,
        };
        let thread = std::thread::Builder::new()
            .name("ghv-live".into())
            .spawn(move || st.run())?;
        Ok(Self {
            tx: Some(tx),
            channels,
            dropped,
            viewer_dropped,
            addr,
            thread: Some(thread),
        })
    }

    /// The address it listens on (the port chosen when `addr` asked for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Declares a channel (advertised to every viewer, now and later).
    pub fn add_channel(&self, c: LiveChannel) {
        if let Ok(mut v) = self.channels.lock() {
            v.push(c);
        }
    }

    /// Hands over one message; never blocks (a full queue drops it from the live view).
    pub fn send(&self, channel: u16, log_time_ns: u64, data: &[u8]) {
        let Some(tx) = &self.tx else { return };
        let f = Frame {
            channel,
            log_time_ns,
            data: data.to_vec(),
        };
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = tx.try_send(f) {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Messages the live view lost to a full queue.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Frames viewers lost because they did not keep up (summed over viewers).
    pub fn viewer_dropped(&self) -> u64 {
        self.viewer_dropped.load(Ordering::Relaxed)
    }

    /// Sends what is queued, closes every viewer and stops the thread; returns the final
    /// [`dropped`](Self::dropped) and [`viewer_dropped`](Self::viewer_dropped) counts.
    pub fn shutdown(mut self) -> (u64, u64) {
        self.stop();
        (self.dropped(), self.viewer_dropped())
    }

    fn stop(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.stop();
    }
}

struct Client {
    ws: WebSocket<TcpStream>,
    /// `(channel id, subscription id)` pairs.
    subs: Vec<(u16, u32)>,
    /// Channels advertised to this viewer.
    advertised: usize,
    dead: bool,
    /// Closed by the server with a reason (`refuse`): lingers before its socket closes.
    refused: bool,
    /// Frames this viewer lost to its full write buffer.
    dropped: u64,
    /// The server's clock this viewer was last sent (a viewer files a message under the
    /// newest time it has; before any it would file it at 1970-01-01 and start there).
    clock_ns: u64,
}

struct Serve {
    listener: TcpListener,
    rx: Receiver<Frame>,
    channels: Arc<Mutex<Vec<LiveChannel>>>,
    clients: Vec<Client>,
    /// Refused viewers after their close frame: their write side is shut and what they
    /// still send is read and discarded until they close or [`LINGER`] passes, since
    /// closing a socket with unread data resets the connection and the viewer would never
    /// read the close frame saying why. At most [`MAX_VIEWERS`].
    closing: Vec<(WebSocket<TcpStream>, std::time::Instant)>,
    /// The newest message of each channel, for viewers that subscribe later.
    latest: BTreeMap<u16, Frame>,
    newest_ns: u64,
    done: bool,
    viewer_dropped: Arc<AtomicU64>,
}

impl Serve {
    fn run(mut self) {
        while !self.done {
            self.accept();
            self.advertise_new();
            match self.rx.recv_timeout(Duration::from_millis(5)) {
                Ok(f) => {
                    self.forward(f);
                    // Whatever else is queued, in one go (bounded, so viewers get read).
                    for _ in 0..4096 {
                        match self.rx.try_recv() {
                            Ok(f) => self.forward(f),
                            Err(_) => break,
                        }
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => self.done = true,
            }
            let newest = self.newest_ns;
            for c in &mut self.clients {
                let added = read_requests(c);
                if !added.is_empty() && newest > 0 {
                    // The clock first: a viewer stamps what it receives with the server's
                    // newest time, and a message before any time frame would be filed at
                    // 1970-01-01 (and start the viewer's timeline there).
                    send_clock(c, newest);
                }
                for (ch, sub) in added {
                    if let Some(f) = self.latest.get(&ch).filter(|_| c.clock_ns > 0) {
                        send_binary(c, message_frame(sub, f));
                    }
                }
                flush(c);
                if c.dropped > 0 {
                    self.viewer_dropped.fetch_add(c.dropped, Ordering::Relaxed);
                    c.dropped = 0;
                }
            }
            if self.clients.iter().any(|c| c.dead) {
                let mut i = 0;
                while i < self.clients.len() {
                    if self.clients[i].dead {
                        let c = self.clients.remove(i);
                        self.linger(c);
                    } else {
                        i += 1;
                    }
                }
            }
            self.drain_closing();
        }
        // The end: what each viewer still has pending, for at most 2 s, then a close frame.
        let deadline = std::time::Instant::now() + Duration::from_secs(2);
        for c in &mut self.clients {
            let _ = c.ws.close(None);
            while !c.dead && std::time::Instant::now() < deadline {
                match c.ws.flush() {
                    Ok(()) => break,
                    Err(tungstenite::Error::Io(e)) if e.kind() == io::ErrorKind::WouldBlock => {
                        std::thread::sleep(Duration::from_millis(1));
                    }
                    Err(_) => c.dead = true,
                }
            }
        }
    }

    /// Keeps a refused viewer's socket open, write side shut, for [`LINGER`] (the oldest
    /// beyond [`MAX_VIEWERS`] closes at once); any other dead viewer closes now.
    fn linger(&mut self, c: Client) {
        if !c.refused {
            return;
        }
        let _ = c.ws.get_ref().shutdown(std::net::Shutdown::Write);
        if self.closing.len() >= MAX_VIEWERS {
            self.closing.remove(0);
        }
        self.closing
            .push((c.ws, std::time::Instant::now() + LINGER));
    }

    /// Reads and discards what refused viewers still send (bounded per call), and closes
    /// those that closed their end, failed, or outstayed [`LINGER`].
    fn drain_closing(&mut self) {
        use std::io::Read as _;
        let now = std::time::Instant::now();
        let mut scratch = [0u8; 4096];
        self.closing.retain_mut(|(ws, until)| {
            if now >= *until {
                return false;
            }
            for _ in 0..256 {
                match ws.get_mut().read(&mut scratch) {
                    Ok(0) => return false,
                    Ok(_) => {}
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => return true,
                    Err(_) => return false,
                }
            }
            true
        });
    }

    fn accept(&mut self) {
        loop {
            let stream = match self.listener.accept() {
                Ok((s, _)) => s,
                Err(_) => return,
            };
            if let Some(mut c) = handshake(stream) {
                if self.clients.len() >= MAX_VIEWERS {
                    refuse(
                        &mut c,
                        tungstenite::protocol::frame::coding::CloseCode::Again,
                        &format!("too many viewers: this recorder serves at most {MAX_VIEWERS}"),
                    );
                    self.linger(c);
                    continue;
                }
                let info = serde_json::json!({
                    "op": "serverInfo",
                    "name": format!("ghv {}", env!("CARGO_PKG_VERSION")),
                    "capabilities": ["time"],
                    "metadata": {},
                    "sessionId": format!("{}", std::process::id()),
                });
                send_text(&mut c, info.to_string());
                self.clients.push(c);
            }
        }
    }

    /// Advertises the channels a viewer has not seen yet, once the server has a clock and
    /// after sending it: Foxglove starts its timeline at its clock when the topics arrive,
    /// 1970-01-01 if it has none yet.
    fn advertise_new(&mut self) {
        let Ok(chans) = self.channels.lock() else {
            return;
        };
        let newest = self.newest_ns;
        if newest == 0 {
            return;
        }
        for c in self
            .clients
            .iter_mut()
            .filter(|c| c.advertised < chans.len())
        {
            if c.clock_ns == 0 {
                send_clock(c, newest);
                if c.clock_ns == 0 {
                    continue;
                }
            }
            let list: Vec<serde_json::Value> = chans[c.advertised..].iter().map(advert).collect();
            c.advertised = chans.len();
            send_text(
                c,
                serde_json::json!({"op": "advertise", "channels": list}).to_string(),
            );
        }
    }

    fn forward(&mut self, f: Frame) {
        self.newest_ns = self.newest_ns.max(f.log_time_ns);
        let newest = self.newest_ns;
        for c in &mut self.clients {
            if c.clock_ns < newest && !c.subs.is_empty() && newest > 0 {
                send_clock(c, newest);
            }
            if let Some(&(_, sub)) = c.subs.iter().find(|s| s.0 == f.channel) {
                if c.clock_ns > 0 {
                    send_binary(c, message_frame(sub, &f));
                }
            }
        }
        self.latest.insert(f.channel, f);
    }
}

/// Sends the server's clock to a viewer; it counts as sent only when the frame was
/// queued (a frame dropped for a full buffer is sent again before the next message).
fn send_clock(c: &mut Client, ns: u64) {
    let lost = c.dropped;
    send_binary(c, time_frame(ns));
    if c.dropped == lost && !c.dead {
        c.clock_ns = ns;
    }
}

/// A time frame (opcode 2): the server's clock, `ns`.
fn time_frame(ns: u64) -> Vec<u8> {
    let mut b = Vec::with_capacity(9);
    b.push(2);
    b.extend_from_slice(&ns.to_le_bytes());
    b
}

/// A message data frame (opcode 1) of subscription `sub`.
fn message_frame(sub: u32, f: &Frame) -> Vec<u8> {
    let mut b = Vec::with_capacity(13 + f.data.len());
    b.push(1);
    b.extend_from_slice(&sub.to_le_bytes());
    b.extend_from_slice(&f.log_time_ns.to_le_bytes());
    b.extend_from_slice(&f.data);
    b
}

/// The WebSocket handshake of a new viewer (blocking, at most 2 s), which must offer
/// [`SUBPROTOCOL`].
fn handshake(stream: TcpStream) -> Option<Client> {
    stream.set_nonblocking(false).ok()?;
    stream.set_read_timeout(Some(Duration::from_secs(2))).ok()?;
    stream.set_nodelay(true).ok()?;
    ghv_sys::set_send_buffer(std::os::fd::AsFd::as_fd(&stream), SOCKET_SEND_BYTES).ok()?;
    let cfg = WebSocketConfig::default()
        .max_write_buffer_size(CLIENT_BUFFER_BYTES)
        .read_buffer_size(CLIENT_READ_BUFFER_BYTES)
        .max_message_size(Some(MAX_CLIENT_MESSAGE_BYTES))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE_BYTES));
    let pick = |req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        let offered = req
            .headers()
            .get_all("Sec-WebSocket-Protocol")
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(','))
            .any(|p| p.trim() == SUBPROTOCOL);
        if !offered {
            let mut e = ErrorResponse::new(Some(format!("offer the {SUBPROTOCOL} subprotocol")));
            *e.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
            return Err(e);
        }
        resp.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            tungstenite::http::HeaderValue::from_static(SUBPROTOCOL),
        );
        Ok(resp)
    };
    let ws = tungstenite::accept_hdr_with_config(stream, pick, Some(cfg)).ok()?;
    ws.get_ref().set_nonblocking(true).ok()?;
    Some(Client {
        ws,
        subs: Vec::new(),
        advertised: 0,
        dead: false,
        refused: false,
        dropped: 0,
        clock_ns: 0,
    })
}

fn advert(c: &LiveChannel) -> serde_json::Value {
    let schema = if c.schema_encoding == "protobuf" {
        base64::engine::general_purpose::STANDARD.encode(&c.schema)
    } else {
        String::from_utf8_lossy(&c.schema).into_owned()
    };
    serde_json::json!({
        "id": c.id,
        "topic": c.topic,
        "encoding": c.encoding,
        "schemaName": c.schema_name,
        "schema": schema,
        "schemaEncoding": c.schema_encoding,
    })
}

fn send_text(c: &mut Client, t: String) {
    write(c, Message::Text(t.into()));
}

fn send_binary(c: &mut Client, b: Vec<u8>) {
    write(c, Message::Binary(b.into()));
}

fn write(c: &mut Client, m: Message) {
    if c.dead {
        return;
    }
    match c.ws.write(m) {
        Ok(()) => {}
        // A viewer that does not keep up loses this frame, nothing else.
        Err(tungstenite::Error::WriteBufferFull(_)) => c.dropped += 1,
        Err(tungstenite::Error::Io(e)) if e.kind() == io::ErrorKind::WouldBlock => {}
        Err(_) => c.dead = true,
    }
}

/// Closes a viewer's connection with `code` and `reason`, then forgets it.
fn refuse(c: &mut Client, code: tungstenite::protocol::frame::coding::CloseCode, reason: &str) {
    let _ = c.ws.close(Some(tungstenite::protocol::CloseFrame {
        code,
        reason: reason.to_string().into(),
    }));
    // Best effort: the close frame is small and the socket's send buffer empty or nearly.
    for _ in 0..20 {
        match c.ws.flush() {
            Err(tungstenite::Error::Io(e)) if e.kind() == io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(1));
            }
            _ => break,
        }
    }
    c.dead = true;
    c.refused = true;
}

fn flush(c: &mut Client) {
    if c.dead {
        return;
    }
    match c.ws.flush() {
        Ok(()) => {}
        Err(tungstenite::Error::Io(e)) if e.kind() == io::ErrorKind::WouldBlock => {}
        Err(_) => c.dead = true,
    }
}

/// Applies the viewer's `subscribe` / `unsubscribe` requests (anything else is ignored);
/// returns the new `(channel, subscription)` pairs.
fn read_requests(c: &mut Client) -> Vec<(u16, u32)> {
    let mut added = Vec::new();
    while !c.dead {
        match c.ws.read() {
            Ok(Message::Text(t)) => {
                let Ok(v) = serde_json::from_str::<serde_json::Value>(t.as_ref()) else {
                    continue;
                };
                match v["op"].as_str() {
                    Some("subscribe") => {
                        for s in v["subscriptions"].as_array().into_iter().flatten() {
                            let (Some(id), Some(ch)) = (s["id"].as_u64(), s["channelId"].as_u64())
                            else {
                                continue;
                            };
                            let (Ok(id), Ok(ch)) = (u32::try_from(id), u16::try_from(ch)) else {
                                continue;
                            };
                            if !c.subs.iter().any(|x| x.0 == ch || x.1 == id) {
                                c.subs.push((ch, id));
                                added.push((ch, id));
                            }
                        }
                    }
                    Some("unsubscribe") => {
                        for id in v["subscriptionIds"].as_array().into_iter().flatten() {
                            if let Some(id) = id.as_u64() {
                                c.subs.retain(|x| u64::from(x.1) != id);
                            }
                        }
                    }
                    _ => {}
                }
            }
            Ok(Message::Close(_)) => c.dead = true,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if e.kind() == io::ErrorKind::WouldBlock => break,
            Err(tungstenite::Error::Capacity(_)) => refuse(
                c,
                tungstenite::protocol::frame::coding::CloseCode::Size,
                &format!(
                    "a client message is at most {MAX_CLIENT_MESSAGE_BYTES} bytes (subscribe, unsubscribe)"
                ),
            ),
            Err(_) => c.dead = true,
        }
    }
    added
}
