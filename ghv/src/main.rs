//! `ghv`: the command-line front end of the GHV flight-control runtime.

mod cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// GHV flight-control runtime: plant, synthesis, gain schedule, process set and logs.
#[derive(Parser)]
#[command(name = "ghv", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Synthesize an H-infinity mixed-sensitivity controller for a case file.
    Hinfsyn(cmd::hinfsyn::HinfsynArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Hinfsyn(args) => cmd::hinfsyn::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
