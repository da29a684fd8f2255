//! The `ghv` front end's library: scenario files and the in-process runner, shared by the
//! `ghv` command and the process binaries.

pub mod runner;
pub mod scenario;
