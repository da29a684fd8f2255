//! A GHV flight without IPC: what to fly and how one tick goes, for every way of flying it
//! (the in-process runner, the process set's nodes, a campaign's threads).
//!
//! * [`scenario`] – what to fly (TOML scenario files), validated with file/field errors,
//!   written back resolved for the processes of a run.
//! * [`runner`] – plant, controller and guidance setup, and the in-process loop: the same
//!   step calls the processes make.
//! * [`arbiter`] – which of two controllers flies (hot standby).
//! * [`failsafe`] – the input applied: the chosen command, or the failsafe's.
//! * [`history`] – `history.csv`, one format for every path.
//! * [`link`] – what a bridge measured of a remote role's link (`link_<role>.json`).

pub mod arbiter;
pub mod failsafe;
pub mod history;
pub mod link;
pub mod runner;
pub mod scenario;
