//! What a bridge measured of a remote role's link (`OUT/link_<role>.json`): written by
//! `ghv-bridge` on the simulation host, read by the report. Round trips are measured on one
//! host's clock (the `mono_ns` stamps of two hosts are not comparable).

use serde::{Deserialize, Serialize};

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
