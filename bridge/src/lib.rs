//! The process set across hosts: a bridge node that carries the bus services of one
//! remote role between this host's iceoryx2 bus and a zenoh link, the payload bytes
//! unchanged and the schema's type names checked across the link.
//!
//! * [`serve`] – the simulation host's end (`ghv run --remote ROLE` starts it in the role's
//!   place): one listener, one accepted joiner, the link supervised and timed.
//! * [`join`] – the other host's end (`ghv join` starts it): joins, writes the scenario,
//!   opens the role's ports on that host's bus.
//! * [`ports`] – one typed port per carried service; [`hello`] – the join's messages;
//!   [`link`] – zenoh configuration, endpoints and credentials; [`stats`] – round trips;
//!   [`keygen`] – a CA and the certificates of both ends.
//!
//! zenoh lives in this crate only: the default build (`cargo build --release`) does not
//! build it.

pub mod hello;
pub mod join;
pub mod keygen;
pub mod link;
pub mod ports;
pub mod serve;
pub mod stats;

/// The run's ping topic on a link (never on a bus).
pub const PING: &str = "ping";
/// The joiner's answer to a ping.
pub const PONG: &str = "pong";
/// The joiner's goodbye: how the role's process ended.
pub const BYE: &str = "bye";

pub use ghv_flight::link::Bye;

/// What can go wrong with a link: one line each.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A command-line value that cannot work.
    #[error("{0}")]
    Usage(String),
    /// The user's zenoh configuration.
    #[error("{file}: {message}")]
    Config {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The link (zenoh) failed.
    #[error("{0}")]
    Link(String),
    /// The other end refused this one.
    #[error("{0}")]
    Refused(String),
    /// This host's bus.
    #[error("bus: {0}")]
    Bus(#[from] bus_transport::BusError),
    /// A file.
    #[error("{path}: {err}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        err: std::io::Error,
    },
}
