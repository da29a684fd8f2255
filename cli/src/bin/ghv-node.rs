//! `ghv-node ROLE [ARGS]`: one process of the GHV process set (plant, controller, guidance
//! or recorder), configured by the process contract's environment (`GHV_*`,
//! bus-schema/README.md "External processes"). The launcher (`ghv run`) starts each
//! process this way. Links only the node runtime: no report, plotting, FFT or tokio.

use clap::Parser;

/// One process of the GHV process set.
#[derive(Parser)]
#[command(name = "ghv-node", version)]
struct Cli {
    #[command(subcommand)]
    role: ghv_nodes::NodeCommand,
}

fn main() -> std::process::ExitCode {
    Cli::parse().role.run()
}
