//! One module per `ghv` subcommand; each parses its arguments and calls library code.

pub mod hinfsyn;
pub mod plant;
