//! The GHV runtime: scenario files, the in-process runner, the node runtime and the four
//! process nodes, and the launcher that starts and supervises them.
//!
//! * [`scenario`] – what to fly (TOML scenario files), validated with file/field errors.
//! * [`runner`] – plant, controller and guidance setup, and the in-process loop: the same
//!   step calls the processes make, without IPC.
//! * [`node`] – the node runtime every process shares (start barrier, heartbeats, peer
//!   supervision, lockstep and real-time loops, stop flag).
//! * [`nodes`] – plant, controller, guidance and recorder: each its step plus its wiring.
//! * [`launcher`] – starts the set as `ghv-node ROLE` processes and supervises them.

pub mod arbiter;
pub mod history;
pub mod launcher;
pub mod node;
pub mod nodes;
pub mod runner;
pub mod scenario;
