//! `ghv`: the command-line front end of the GHV flight-control runtime.

#[macro_use]
mod out;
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
    /// Trim for straight-and-level flight at a Mach, altitude and weight.
    Trim(cmd::plant::TrimArgs),
    /// Linearize about a trim condition or an operating-point file.
    Linearize(cmd::plant::LinearizeArgs),
    /// Inspect the nonlinear plant.
    #[command(subcommand)]
    Plant(cmd::plant::PlantCommand),
    /// Vehicle data tools.
    #[command(subcommand)]
    Vehicle(cmd::plant::VehicleCommand),
    /// Analyses of the plant (chapter 4 mode analysis).
    #[command(subcommand)]
    Analyze(cmd::analyze::AnalyzeCommand),
    /// Scenario files: check one without flying it.
    #[command(subcommand)]
    Scenario(cmd::scenario::ScenarioCommand),
    /// Fly a scenario: the process set on the bus (or --in-process).
    Run(cmd::run::RunArgs),
    /// Monte Carlo dispersion campaigns: fly, rerun one run, merge shards, Slurm arrays.
    Campaign(cmd::campaign::CampaignArgs),
    /// Gain-schedule design: weights, schedule build, verification.
    #[command(subcommand)]
    Design(cmd::design::DesignCommand),
    /// Log tools: info, export, recover.
    #[command(subcommand)]
    Log(cmd::log::LogCommand),
    /// The report (summary, pass criteria, plots) of a recorded flight.
    Report(cmd::report::ReportArgs),
    /// Flights side by side: criteria, figures and their differences, overlay plots.
    Compare(cmd::compare::CompareArgs),
    /// Commands to a running flight (switch controllers).
    #[command(subcommand)]
    Ctl(cmd::ctl::CtlCommand),
    /// Republish a recorded flight's measurements and guidance on the bus (open-loop re-run).
    Replay(cmd::replay::ReplayArgs),
    /// Synthesize an H-infinity mixed-sensitivity controller for a case file.
    Hinfsyn(cmd::hinfsyn::HinfsynArgs),
    /// Fly the remote role of a `ghv run --remote ROLE` on this host, joined over zenoh.
    Join(cmd::join::JoinArgs),
    /// The zenoh link's credentials: `ghv zenoh keygen DIR`.
    #[command(subcommand)]
    Zenoh(cmd::join::ZenohCommand),
}

fn main() -> ExitCode {
    // `ghv ... | head` ends quietly, like any command-line tool.
    ghv_sys::default_sigpipe();
    // clap prints help and version itself and panics when stdout fails: print them here.
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = e.exit_code();
            if e.use_stderr() {
                let _ = e.print();
                return ExitCode::from(code as u8);
            }
            out!("{}", e.render());
            return match out::finish() {
                Ok(()) => ExitCode::from(code as u8),
                Err(m) => {
                    ghv_sys::eprint_line(&format!("error: {m}"));
                    ExitCode::FAILURE
                }
            };
        }
    };
    let result = match &cli.command {
        Command::Trim(a) => cmd::plant::trim(a),
        Command::Linearize(a) => cmd::plant::linearize(a),
        Command::Plant(cmd::plant::PlantCommand::Derivative(a)) => cmd::plant::derivative(a),
        Command::Vehicle(cmd::plant::VehicleCommand::Tables(a)) => cmd::plant::tables(a),
        Command::Analyze(a) => cmd::analyze::run(a),
        Command::Scenario(a) => cmd::scenario::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Campaign(a) => cmd::campaign::run(a),
        Command::Design(a) => cmd::design::run(a),
        Command::Log(a) => cmd::log::run(a),
        Command::Replay(a) => cmd::replay::run(a),
        Command::Report(a) => cmd::report::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::Ctl(a) => cmd::ctl::run(a),
        Command::Hinfsyn(args) => cmd::hinfsyn::run(args),
        Command::Join(a) => cmd::join::run(a),
        Command::Zenoh(a) => cmd::join::zenoh(a),
    };
    // A command that could not write its output failed, whatever it did otherwise.
    let result = result.and_then(|()| out::finish().map_err(anyhow::Error::msg));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line, whatever a message quotes from the input (a key with a newline).
            let msg: String = format!("{e:#}")
                .chars()
                .map(|c| {
                    if c.is_control() {
                        c.escape_default().to_string()
                    } else {
                        c.to_string()
                    }
                })
                .collect();
            ghv_sys::eprint_line(&format!("error: {msg}"));
            ExitCode::FAILURE
        }
    }
}
