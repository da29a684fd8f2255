//! One module per `ghv` subcommand; each parses its arguments and calls library code.

pub mod analyze;
pub mod hinfsyn;
pub mod plant;
pub mod run;
