//! `ghv-bridge`: the bridge node of a remote role (`serve`, `join`) and the link's
//! certificates (`keygen`). `ghv run --remote`, `ghv join` and `ghv zenoh keygen` start it.

use bus_schema::process::ProcessEnv;
use clap::{Parser, Subcommand};
use ghv_bridge::link::Locator;
use ghv_bridge::serve::ServeEnd;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "ghv-bridge",
    version,
    about = "The bus of one remote role over zenoh"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The simulation host's end, in the remote role's place (its contract in the
    /// environment, as for every process `ghv run` starts).
    Serve {
        /// The zenoh endpoint to listen on (tcp/ADDR:PORT, quic/ADDR:PORT).
        #[arg(long, default_value = ghv_bridge::link::DEFAULT_LISTEN)]
        zenoh_listen: String,
        /// zenoh configuration file (credentials).
        #[arg(long)]
        zenoh_config: Option<PathBuf>,
    },
    /// The joining host's end: joins the run, writes OUT/scenario.toml, prints one
    /// `JOINED {...}` line, carries the role's services until its goodbye on stdin.
    Join {
        /// The run's endpoint.
        #[arg(long)]
        zenoh_connect: String,
        /// zenoh configuration file (credentials).
        #[arg(long)]
        zenoh_config: Option<PathBuf>,
        /// This host's output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Checks a listen endpoint and its credentials without opening anything (what `ghv
    /// run --remote` asks before it starts the process set).
    Check {
        /// The zenoh endpoint to listen on.
        #[arg(long, default_value = ghv_bridge::link::DEFAULT_LISTEN)]
        zenoh_listen: String,
        /// zenoh configuration file (credentials).
        #[arg(long)]
        zenoh_config: Option<PathBuf>,
    },
    /// Writes a CA, a certificate for each end and DIR/listen.json5, DIR/connect.json5.
    Keygen {
        /// The folder (created; never overwritten).
        dir: PathBuf,
        /// A name or address the listening host is reached at (repeat; default localhost
        /// and 127.0.0.1).
        #[arg(long = "host")]
        hosts: Vec<String>,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(2);
        }
    };
    ghv_bridge::link::tune_runtime();
    match run(cli.cmd) {
        Ok(code) => code,
        Err(e) => {
            ghv_sys::eprint_line(&format!("ghv-bridge: {e}"));
            ExitCode::from(1)
        }
    }
}

fn locator(s: &str, flag: &str) -> Result<Locator, String> {
    Locator::parse(s).map_err(|e| format!("{flag}: {e}"))
}

fn run(cmd: Cmd) -> Result<ExitCode, String> {
    let text = |e: ghv_bridge::BridgeError| e.to_string();
    Ok(match cmd {
        Cmd::Keygen { dir, mut hosts } => {
            if hosts.is_empty() {
                hosts = vec!["localhost".into(), "127.0.0.1".into()];
            }
            for f in ghv_bridge::keygen::keygen(&dir, &hosts)
                .map_err(text)?
                .files
            {
                println!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Cmd::Check {
            zenoh_listen,
            zenoh_config,
        } => {
            let listen = locator(&zenoh_listen, "--zenoh-listen")?;
            ghv_bridge::link::config(
                ghv_bridge::link::End::Listen,
                &listen,
                zenoh_config.as_deref(),
            )
            .map_err(text)?;
            ExitCode::SUCCESS
        }
        Cmd::Serve {
            zenoh_listen,
            zenoh_config,
        } => {
            let listen = locator(&zenoh_listen, "--zenoh-listen")?;
            let env = ProcessEnv::from_env().map_err(|e| e.to_string())?;
            ghv_sys::install_stop_signals().map_err(|e| format!("signals: {e}"))?;
            let o = ghv_bridge::serve::ServeOptions {
                env,
                listen,
                config: zenoh_config,
            };
            match ghv_bridge::serve::serve(&o).map_err(text)? {
                ServeEnd::Clean => ExitCode::SUCCESS,
                ServeEnd::Interrupted => ExitCode::from(130),
                ServeEnd::RemoteFailed(how) => return Err(how),
            }
        }
        Cmd::Join {
            zenoh_connect,
            zenoh_config,
            out,
        } => {
            let o = ghv_bridge::join::JoinOptions {
                connect: locator(&zenoh_connect, "--zenoh-connect")?,
                config: zenoh_config,
                out,
            };
            ghv_bridge::join::join(&o).map_err(text)?;
            ExitCode::SUCCESS
        }
    })
}
