//! One module per `ghv` subcommand; each parses its arguments and calls library code.

pub mod analyze;
pub mod campaign;
pub mod compare;
pub mod ctl;
pub mod design;
pub mod hinfsyn;
pub mod join;
pub mod log;
pub mod plant;
pub mod replay;
pub mod report;
pub mod run;
pub mod scenario;
