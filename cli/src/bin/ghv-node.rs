//! `ghv-node ROLE [ARGS]`: one process of the GHV process set (plant, controller, guidance
//! or recorder). The launcher (`ghv run`) starts each process this way; start one by hand
//! to replace it with your own. Links only the runtime: no report, plotting or FFT code.

use clap::Parser;

/// One process of the GHV process set.
#[derive(Parser)]
#[command(name = "ghv-node", version)]
struct Cli {
    #[command(subcommand)]
    role: ghv_runtime::nodes::Role,
}

fn main() -> std::process::ExitCode {
    Cli::parse().role.run()
}
