//! The `ghv` front end's library: scenario files, the in-process runner, the process nodes
//! and the launcher, shared by the `ghv` command and the process binaries.

pub mod launcher;
pub mod nodes;
pub mod plot;
pub mod report;
pub mod runner;
pub mod scenario;
