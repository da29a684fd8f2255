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

fn fail(msg: &str) -> ExitCode {
    ghv_sys::eprint_line(&format!("ghv-bridge: {msg}"));
    ExitCode::from(1)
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
    let locator = |s: &str, flag: &str| Locator::parse(s).map_err(|e| format!("{flag}: {e}"));
    match cli.cmd {
        Cmd::Keygen { dir, mut hosts } => {
            if hosts.is_empty() {
                hosts = vec!["localhost".into(), "127.0.0.1".into()];
            }
            match ghv_bridge::keygen::keygen(&dir, &hosts) {
                Ok(w) => {
                    for f in w.files {
                        println!("{}", f.display());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&e.to_string()),
            }
        }
        Cmd::Check {
            zenoh_listen,
            zenoh_config,
        } => {
            let listen = match locator(&zenoh_listen, "--zenoh-listen") {
                Ok(l) => l,
                Err(e) => return fail(&e),
            };
            match ghv_bridge::link::config(
                ghv_bridge::link::End::Listen,
                &listen,
                zenoh_config.as_deref(),
            ) {
                Ok(_) => ExitCode::SUCCESS,
                Err(e) => fail(&e.to_string()),
            }
        }
        Cmd::Serve {
            zenoh_listen,
            zenoh_config,
        } => {
            let listen = match locator(&zenoh_listen, "--zenoh-listen") {
                Ok(l) => l,
                Err(e) => return fail(&e),
            };
            let env = match ProcessEnv::from_env() {
                Ok(e) => e,
                Err(e) => return fail(&e.to_string()),
            };
            if let Err(e) = ghv_sys::install_stop_signals() {
                return fail(&format!("signals: {e}"));
            }
            let o = ghv_bridge::serve::ServeOptions {
                env,
                listen,
                config: zenoh_config,
            };
            match ghv_bridge::serve::serve(&o) {
                Ok(ServeEnd::Clean) => ExitCode::SUCCESS,
                Ok(ServeEnd::Interrupted) => ExitCode::from(130),
                Ok(ServeEnd::RemoteFailed(how)) => fail(&how),
                Err(e) => fail(&e.to_string()),
            }
        }
        Cmd::Join {
            zenoh_connect,
            zenoh_config,
            out,
        } => {
            let connect = match locator(&zenoh_connect, "--zenoh-connect") {
                Ok(l) => l,
                Err(e) => return fail(&e),
            };
            let o = ghv_bridge::join::JoinOptions {
                connect,
                config: zenoh_config,
                out,
            };
            match ghv_bridge::join::join(&o) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => fail(&e.to_string()),
            }
        }
    }
}
