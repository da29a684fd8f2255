//! The GHV node runtime and the four process nodes: each node is its step (the plain code
//! of `plant`, `controller`, `guidance`, run through [`ghv_flight`]) plus its wiring on
//! iceoryx2. `ghv-node ROLE` runs one of them; the launcher starts every process that way.
//! No tokio: a node's loop is one thread.
//!
//! * [`node`] – the node runtime every process shares (the process contract read from the
//!   environment, start barrier, heartbeats, peer supervision, lockstep and real-time
//!   loops, stop flag).
//! * [`plant`], [`controller`], [`guidance`], [`recorder`] – the nodes; [`standby`] is the
//!   plant's two-slot wiring, [`record_loop`] the recorder's bus loop.

pub mod controller;
pub mod guidance;
pub mod node;
pub mod plant;
pub mod record_loop;
pub mod recorder;
mod standby;

use bus_schema::process::Role;
use node::{node_main, PeerArgs, PlantArgs};
use std::process::ExitCode;

/// `ghv-node ROLE [ARGS]`: which node to run. Everything else a node needs comes from the
/// process contract's environment (`bus_schema::process`, set by the launcher).
#[derive(Debug, Clone, clap::Subcommand)]
pub enum NodeCommand {
    /// The plant: integrates the vehicle, owns the clock, applies the failsafe.
    Plant(PlantArgs),
    /// A controller, of the slot `GHV_SLOT` names (the primary or the hot standby).
    Controller(PeerArgs),
    /// The guidance (outer loops).
    Guidance(PeerArgs),
    /// The recorder: every topic to MCAP.
    Recorder(recorder::RecorderArgs),
}

impl NodeCommand {
    /// Runs this node to its end; the exit code says how it ended.
    pub fn run(&self) -> ExitCode {
        match self {
            NodeCommand::Plant(a) => node_main(|| plant::run(&a.node_args(&[Role::Plant])?)),
            NodeCommand::Controller(a) => {
                node_main(|| controller::run(&a.node_args(&[Role::Controller, Role::Backup])?))
            }
            NodeCommand::Guidance(a) => {
                node_main(|| guidance::run(&a.node_args(&[Role::Guidance])?))
            }
            NodeCommand::Recorder(a) => recorder::main(a),
        }
    }
}
