//! The four process nodes, each its step plus its wiring on the [`crate::node`] runtime.
//! `ghv-node ROLE` runs one of them; the launcher starts every process that way.

pub mod controller;
pub mod guidance;
pub mod plant;
pub mod record_loop;
pub mod recorder;
mod standby;

use crate::node::{node_main, NodeArgs};
use std::process::ExitCode;

/// The roles `ghv-node` runs.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Role {
    /// The plant: integrates the vehicle, owns the clock, applies the failsafe.
    Plant(NodeArgs),
    /// The inner-loop controller.
    Controller(NodeArgs),
    /// The guidance (outer loops).
    Guidance(NodeArgs),
    /// The recorder: every topic to MCAP.
    Recorder(recorder::RecorderArgs),
}

impl Role {
    /// Runs this role to its end; the exit code says how it ended.
    pub fn run(&self) -> ExitCode {
        match self {
            Role::Plant(a) => node_main(|| plant::run(a)),
            Role::Controller(a) => node_main(|| controller::run(a)),
            Role::Guidance(a) => node_main(|| guidance::run(a)),
            Role::Recorder(a) => recorder::main(a),
        }
    }

    /// The role's name as the launcher and the logs spell it.
    pub fn name(&self) -> &'static str {
        match self {
            Role::Plant(_) => "plant",
            Role::Controller(_) => "controller",
            Role::Guidance(_) => "guidance",
            Role::Recorder(_) => "recorder",
        }
    }
}
