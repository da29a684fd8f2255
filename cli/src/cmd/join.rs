//! `ghv join --zenoh-connect LOCATOR`: flies the remote role of a `ghv run --remote ROLE`
//! on this host ([`ghv_launcher::join`]); `ghv zenoh keygen DIR`: the link's credentials
//! (both through `ghv-bridge`, which links zenoh; the default build does not).

use anyhow::{bail, Result};
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `ghv join`.
#[derive(clap::Args)]
pub struct JoinArgs {
    /// The run's zenoh endpoint (what its `--zenoh-listen` says, e.g. tcp/10.0.0.1:7447).
    #[arg(long, value_name = "LOCATOR")]
    pub zenoh_connect: String,
    /// zenoh configuration file with this end's credentials (`ghv zenoh keygen DIR` writes
    /// DIR/connect.json5).
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// This host's output folder (the scenario received, the role's outputs).
    #[arg(long, default_value = "runs/joined")]
    pub out: PathBuf,
    /// Seconds to wait for the run's answer.
    #[arg(long, default_value_t = 30.0)]
    pub ready_timeout_s: f64,
}

/// `ghv zenoh ...`.
#[derive(clap::Subcommand)]
pub enum ZenohCommand {
    /// Write a CA, a certificate for each end of a link and DIR/listen.json5 (for `ghv run
    /// --zenoh-config`) and DIR/connect.json5 (for `ghv join --zenoh-config`): TLS with
    /// client certificates. Use quic/ADDR:PORT endpoints with them.
    Keygen {
        /// The folder (created; never overwritten).
        dir: PathBuf,
        /// A name or address the listening host is reached at (repeat; default localhost
        /// and 127.0.0.1).
        #[arg(long = "host", value_name = "NAME|ADDR")]
        hosts: Vec<String>,
    },
}

/// Runs `ghv join`.
pub fn run(a: &JoinArgs) -> Result<()> {
    if !(a.ready_timeout_s.is_finite() && (0.1..=3600.0).contains(&a.ready_timeout_s)) {
        bail!(
            "--ready-timeout-s {}: must be in [0.1, 3600] s",
            a.ready_timeout_s
        );
    }
    if let Some(c) = &a.zenoh_config {
        if !c.is_file() {
            bail!("--zenoh-config {}: no such file", c.display());
        }
    }
    let r = ghv_launcher::join(&ghv_launcher::JoinOptions {
        connect: a.zenoh_connect.clone(),
        config: a.zenoh_config.clone(),
        out: a.out.clone(),
        node_exe: ghv_launcher::node_exe()?,
        bridge_exe: ghv_launcher::bridge_exe()?,
        ready_timeout: Duration::from_secs_f64(a.ready_timeout_s),
    })?;
    if let Some(e) = &r.error {
        bail!("{e}");
    }
    if r.interrupted {
        bail!("interrupted");
    }
    match (&r.role, &r.node) {
        (Some(role), Some(n)) if n.status.success() => {
            outln!(
                "joined the run at {} as its {}: {}",
                a.zenoh_connect,
                role.label(),
                n.describe()
            );
        }
        (_, Some(n)) => bail!("{}", n.describe()),
        _ => bail!("the role's process did not run"),
    }
    if !r.success() {
        bail!(
            "{}",
            r.bridge
                .map_or("the bridge did not end".to_string(), |b| b.describe())
        );
    }
    Ok(())
}

/// Runs `ghv zenoh ...` (through `ghv-bridge keygen`).
pub fn zenoh(c: &ZenohCommand) -> Result<()> {
    match c {
        ZenohCommand::Keygen { dir, hosts } => {
            let exe = ghv_launcher::bridge_exe()?;
            let mut cmd = std::process::Command::new(&exe);
            cmd.arg("keygen").arg(dir);
            for h in hosts {
                cmd.arg("--host").arg(h);
            }
            let o = cmd
                .output()
                .map_err(|e| anyhow::anyhow!("cannot start {}: {e}", exe.display()))?;
            if !o.status.success() {
                let e = String::from_utf8_lossy(&o.stderr);
                let line = e.lines().last().unwrap_or("").trim();
                bail!("{}", line.strip_prefix("ghv-bridge: ").unwrap_or(line));
            }
            for l in String::from_utf8_lossy(&o.stdout).lines() {
                outln!("{l}");
            }
            Ok(())
        }
    }
}
