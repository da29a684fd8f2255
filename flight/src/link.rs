//! A role on another host, what its two programs say to each other and what the report
//! reads: `ghv-bridge join` tells `ghv join` it joined ([`Joined`], one stdout line after
//! [`JOINED`]), `ghv join` tells the bridge how the role's process ended ([`Bye`], one
//! stdin line, carried to the run), and the run's bridge writes what it measured of the
//! link ([`LinkReport`], `OUT/link_<role>.json`). Round trips are measured on one host's
//! clock (the `mono_ns` stamps of two hosts are not comparable).

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The line prefix of [`Joined`] on the joining bridge's standard output.
pub const JOINED: &str = "JOINED ";

/// What the joining bridge prints once it is joined: what `ghv join` needs to start the
/// role's process.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Joined {
    /// The role (`controller`, `backup`, `guidance`).
    pub role: String,
    /// The run's service-name prefix.
    pub prefix: String,
    /// The scenario as written on the joining host.
    pub scenario: PathBuf,
}

/// How the role's process ended on the joining host (the goodbye).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Bye {
    /// It exited cleanly.
    pub ok: bool,
    /// How, in words (`controller (pid 12) exited cleanly`).
    pub status: String,
    /// Its `realtime_<role>.json`, if it wrote one.
    pub realtime: Option<String>,
}

/// Figures of a round-trip series, microseconds.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default)]
pub struct Quantiles {
    /// Samples.
    pub count: u64,
    /// Median, us.
    pub p50_us: f64,
    /// 90th percentile, us.
    pub p90_us: f64,
    /// 99th percentile, us.
    pub p99_us: f64,
    /// Largest, us.
    pub max_us: f64,
}

/// One span during which nothing came over the link.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Outage {
    /// The tick the plant had published when the link went quiet.
    pub from_tick: u64,
    /// How long nothing came, ms (to the end of the flight if it never came back).
    pub ms: f64,
    /// Whether traffic came back.
    pub recovered: bool,
}

/// What the simulation host's bridge measured of one remote role's link
/// (`OUT/link_<role>.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct LinkReport {
    /// The remote role.
    pub role: String,
    /// The endpoint the run listened on.
    pub endpoint: String,
    /// The joiner (`host pid N`), if one joined.
    pub peer: Option<String>,
    /// Bridge to bridge and back (a ping answered at once), us.
    pub ping_rtt: Quantiles,
    /// A tick across the link: a measurement leaving this host's bus to the command that
    /// answers it coming back, the remote role's own step included, us.
    pub tick_rtt: Quantiles,
    /// Messages that came over the link and were not published (wrong size, or a
    /// broadcast of another role).
    pub refused_messages: u64,
    /// Spans without traffic longer than the link timeout.
    pub outages: Vec<Outage>,
    /// The link timeout, ms.
    pub timeout_ms: f64,
}

impl LinkReport {
    /// Reads `dir/link_<role>.json` files, if any, in role order.
    pub fn read_all(dir: &std::path::Path) -> Vec<LinkReport> {
        let mut v: Vec<LinkReport> = ["controller", "backup", "guidance"]
            .iter()
            .filter_map(|r| std::fs::read_to_string(dir.join(format!("link_{r}.json"))).ok())
            .filter_map(|t| serde_json::from_str(&t).ok())
            .collect();
        v.sort_by(|a, b| a.role.cmp(&b.role));
        v
    }
}
