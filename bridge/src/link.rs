//! The zenoh side of a link: the configuration both ends open, who may listen where, and
//! the key expressions of a joined role.

use crate::BridgeError;
use std::net::IpAddr;
use std::path::Path;
use zenoh::Wait;

/// The port `ghv run --remote` listens on by default (zenoh's own default port).
pub const DEFAULT_PORT: u16 = 7447;

/// The default listen endpoint: this machine only.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

/// Key expression of the run's join queryable.
pub const JOIN_KEY: &str = "ghv/join";

/// Largest zenoh message either end accepts, bytes: the scenario of a join is the largest
/// thing on the link, and nothing a peer sends may grow without bound.
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;

/// Which end of the link a configuration is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The simulation host: a zenoh peer listening on one endpoint.
    Listen,
    /// The joining host: a zenoh client of the run's endpoint.
    Connect,
}

/// What a user's zenoh configuration says about credentials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Credentials {
    /// TLS with client certificates (`transport/link/tls/enable_mtls` and the certificates
    /// of this end).
    pub mtls: bool,
    /// zenoh's user/password authentication (`transport/auth/usrpwd`).
    pub usrpwd: bool,
}

impl Credentials {
    /// Either kind.
    pub fn any(self) -> bool {
        self.mtls || self.usrpwd
    }
}

fn json_is_set(cfg: &zenoh::Config, key: &str) -> bool {
    cfg.get_json(key)
        .map(|v| v != "null" && v != "\"\"" && v != "false")
        .unwrap_or(false)
}

/// The credentials a configuration carries for `end`.
pub fn credentials(cfg: &zenoh::Config, end: End) -> Credentials {
    let (key, cert) = match end {
        End::Listen => ("listen_private_key", "listen_certificate"),
        End::Connect => ("connect_private_key", "connect_certificate"),
    };
    let tls = |k: &str| json_is_set(cfg, &format!("transport/link/tls/{k}"));
    let own = (tls(key) || tls(&format!("{key}_base64")))
        && (tls(cert) || tls(&format!("{cert}_base64")));
    let ca = tls("root_ca_certificate") || tls("root_ca_certificate_base64");
    Credentials {
        mtls: tls("enable_mtls") && own && ca,
        usrpwd: json_is_set(cfg, "transport/auth/usrpwd/user")
            || json_is_set(cfg, "transport/auth/usrpwd/dictionary_file"),
    }
}

/// A zenoh locator the bridge accepts: `tcp/ADDR:PORT` or `quic/ADDR:PORT` (QUIC: TLS 1.3
/// with the configuration's certificates). zenoh's `tls/` link is not offered: in zenoh
/// 1.10 it reads and writes one rustls stream from two tasks at once (eclipse-zenoh/zenoh
/// issue 2557), which crashed the bridge here under traffic both ways.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Locator {
    /// `tcp` or `quic`.
    pub protocol: String,
    /// The host part (an address or a name).
    pub host: String,
    /// The port.
    pub port: u16,
}

impl Locator {
    /// Parses `tcp/ADDR:PORT` or `quic/ADDR:PORT` (`[v6]:PORT` for IPv6).
    pub fn parse(s: &str) -> Result<Self, String> {
        let (protocol, rest) = s.split_once('/').ok_or_else(|| {
            format!("`{s}` is not a zenoh locator (tcp/ADDR:PORT or quic/ADDR:PORT)")
        })?;
        if protocol != "tcp" && protocol != "quic" {
            return Err(format!(
                "`{s}`: protocol `{protocol}` is not offered (tcp, or quic for TLS with certificates)"
            ));
        }
        let (host, port) = rest
            .rsplit_once(':')
            .ok_or_else(|| format!("`{s}` has no port (tcp/ADDR:PORT)"))?;
        let port: u16 = port
            .parse()
            .map_err(|_| format!("`{s}`: port `{port}` is not a number from 0 to 65535"))?;
        let host = host.trim_start_matches('[').trim_end_matches(']');
        if host.is_empty() {
            return Err(format!("`{s}` has no address"));
        }
        Ok(Self {
            protocol: protocol.to_string(),
            host: host.to_string(),
            port,
        })
    }

    /// Whether it names this machine only (127.0.0.0/8, ::1, `localhost`).
    pub fn is_loopback(&self) -> bool {
        self.host == "localhost"
            || self
                .host
                .parse::<IpAddr>()
                .map(|a| a.is_loopback())
                .unwrap_or(false)
    }
}

impl std::fmt::Display for Locator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.host.contains(':') {
            write!(f, "{}/[{}]:{}", self.protocol, self.host, self.port)
        } else {
            write!(f, "{}/{}:{}", self.protocol, self.host, self.port)
        }
    }
}

/// The configuration one end opens: the user's file (credentials, tuning) or zenoh's
/// defaults, with what the bridge needs set over it: the mode and the one endpoint, no
/// discovery (a link goes where the command line says, nowhere else), no batching (a
/// lockstep tick waits for every message), a bounded message size, and a 2 s lease.
pub fn config(
    end: End,
    locator: &Locator,
    file: Option<&Path>,
) -> Result<zenoh::Config, BridgeError> {
    let mut cfg = match file {
        Some(p) => zenoh::Config::from_file(p).map_err(|e| BridgeError::Config {
            file: p.display().to_string(),
            message: one_line(&e.to_string()),
        })?,
        None => zenoh::Config::default(),
    };
    let creds = credentials(&cfg, end);
    let what = match end {
        End::Listen => "--zenoh-listen",
        End::Connect => "--zenoh-connect",
    };
    if end == End::Listen && !locator.is_loopback() && !creds.any() {
        return Err(BridgeError::Usage(format!(
            "{what} {locator}: a listener off this machine needs credentials (--zenoh-config with TLS client certificates or user/password; `ghv zenoh keygen DIR` writes them); without them the bridge listens on loopback only"
        )));
    }
    if locator.protocol == "quic" && !creds.mtls {
        return Err(BridgeError::Usage(format!(
            "{what} {locator}: a quic endpoint needs the certificates of this end and the CA in --zenoh-config (transport/link/tls: root_ca_certificate, enable_mtls, {}_private_key, {}_certificate)",
            if end == End::Listen { "listen" } else { "connect" },
            if end == End::Listen { "listen" } else { "connect" },
        )));
    }
    let set = |cfg: &mut zenoh::Config, k: &str, v: String| {
        cfg.insert_json5(k, &v).map_err(|e| BridgeError::Config {
            file: file.map_or("(built-in)".into(), |p| p.display().to_string()),
            message: format!("{k}: {}", one_line(&e.to_string())),
        })
    };
    let ep = serde_json::to_string(&[locator.to_string()]).expect("strings serialize");
    match end {
        End::Listen => {
            set(&mut cfg, "mode", "\"peer\"".into())?;
            set(&mut cfg, "listen/endpoints", ep)?;
            set(&mut cfg, "connect/endpoints", "[]".into())?;
        }
        End::Connect => {
            set(&mut cfg, "mode", "\"client\"".into())?;
            set(&mut cfg, "connect/endpoints", ep)?;
            set(&mut cfg, "listen/endpoints", "[]".into())?;
        }
    }
    set(&mut cfg, "scouting/multicast/enabled", "false".into())?;
    set(&mut cfg, "scouting/gossip/enabled", "false".into())?;
    set(
        &mut cfg,
        "transport/link/tx/queue/batching/enabled",
        "false".into(),
    )?;
    set(
        &mut cfg,
        "transport/link/rx/max_message_size",
        MAX_MESSAGE_BYTES.to_string(),
    )?;
    set(&mut cfg, "transport/link/tx/lease", "2000".into())?;
    Ok(cfg)
}

/// zenoh's runtime layout for the bridge, unless the user set `ZENOH_RUNTIME`: the
/// receive tasks run on the application's runtime, which takes a thread hand-over off
/// every message received (hold_m6 across a link on the project VM: 3.29 -> 3.15 s wall,
/// ping p50 316 -> 279 us). The transmit tasks stay on their own runtime: the joiner
/// answers a ping from inside zenoh's callback, which would wait on itself there. Call
/// before any thread starts.
pub fn tune_runtime() {
    if std::env::var_os("ZENOH_RUNTIME").is_none() {
        // From `main` before any thread starts: nobody reads the environment concurrently.
        std::env::set_var("ZENOH_RUNTIME", "(rx: (handover: app))");
    }
}

/// Opens a session, naming the endpoint when it fails.
pub fn open(
    cfg: zenoh::Config,
    end: End,
    locator: &Locator,
) -> Result<zenoh::Session, BridgeError> {
    zenoh::open(cfg).wait().map_err(|e| match end {
        End::Listen => BridgeError::Link(format!(
            "cannot listen on {locator}: {}",
            one_line(&e.to_string())
        )),
        End::Connect => BridgeError::Link(format!(
            "cannot join the run at {locator}: no link could be opened (nothing listens there, or the run refused this peer's credentials: --zenoh-config)"
        )),
    })
}

/// A publisher on a link: express (no batching delay), real-time priority; in lockstep
/// nothing is dropped (a full queue waits), in real time a full queue drops, so a cut link
/// never blocks the bridge.
pub fn publisher(
    s: &zenoh::Session,
    key: &str,
    lockstep: bool,
) -> Result<zenoh::pubsub::Publisher<'static>, BridgeError> {
    use zenoh::qos::{CongestionControl, Priority};
    s.declare_publisher(key.to_string())
        .congestion_control(if lockstep {
            CongestionControl::Block
        } else {
            CongestionControl::Drop
        })
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| BridgeError::Link(one_line(&e.to_string())))
}

/// Which way a message goes on a link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Way {
    /// From the run to the joined role.
    Down,
    /// From the joined role to the run.
    Up,
}

/// The key expression of `topic` going `way` on a joined role's link
/// (`ghv/link/<token>/down/<topic>`); `*` for every topic. Each end subscribes to the
/// other's way only, so nothing it sends comes back to it.
pub fn key(token: &str, way: Way, topic: &str) -> String {
    let w = match way {
        Way::Down => "down",
        Way::Up => "up",
    };
    format!("ghv/link/{token}/{w}/{topic}")
}

/// zenoh's errors carry their source location over several lines: the first line.
pub fn one_line(s: &str) -> String {
    let l = s.lines().next().unwrap_or("").trim();
    match l.find("  at ") {
        Some(i) => l[..i].trim().to_string(),
        None => l.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locators_parse_and_name_loopback() {
        let l = Locator::parse("tcp/127.0.0.1:7447").unwrap();
        assert!(l.is_loopback());
        assert_eq!(l.to_string(), "tcp/127.0.0.1:7447");
        let l = Locator::parse("quic/[::1]:9").unwrap();
        assert!(l.is_loopback());
        assert_eq!(l.to_string(), "quic/[::1]:9");
        assert!(!Locator::parse("tcp/10.1.0.1:7447").unwrap().is_loopback());
        for bad in [
            "udp/1.2.3.4:5",
            "10.0.0.1:7447",
            "tcp/1.2.3.4",
            "tcp/:5",
            "tcp/h:99999",
        ] {
            assert!(Locator::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_listener_off_loopback_needs_credentials() {
        let off = Locator::parse("tcp/10.1.0.1:7447").unwrap();
        let e = config(End::Listen, &off, None).unwrap_err().to_string();
        assert!(e.contains("needs credentials"), "{e}");
        let lo = Locator::parse("tcp/127.0.0.1:7447").unwrap();
        assert!(config(End::Listen, &lo, None).is_ok());
        let tls = Locator::parse("quic/127.0.0.1:7447").unwrap();
        let e = config(End::Connect, &tls, None).unwrap_err().to_string();
        assert!(e.contains("needs the certificates"), "{e}");
    }
}
