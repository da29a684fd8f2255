//! `ghv ctl switch --prefix P primary|backup`: asks the plant of a running flight to switch
//! controllers, and waits for its verdict (the plant refuses a target that is lost or
//! unhealthy, and says why).

use anyhow::{anyhow, bail, Result};
use bus_schema::{arbitration, Arbitration, SwitchRequest};
use bus_transport::Bus;
use ghv_flight::arbiter::Slot;
use std::time::Duration;

/// `ghv ctl` subcommands.
#[derive(clap::Subcommand)]
pub enum CtlCommand {
    /// Switch the flying controller to the primary or the backup.
    Switch {
        /// The slot to fly: `primary` or `backup`.
        target: Slot,
        /// Service prefix of the flight (`ghv run --prefix`).
        #[arg(long)]
        prefix: String,
        /// Seconds to wait for the plant's verdict.
        #[arg(long, default_value_t = 5.0)]
        timeout_s: f64,
    },
}

/// Runs `ghv ctl`.
pub fn run(c: &CtlCommand) -> Result<()> {
    match c {
        CtlCommand::Switch {
            target,
            prefix,
            timeout_s,
        } => switch(*target, prefix, *timeout_s),
    }
}

fn switch(target: Slot, prefix: &str, timeout_s: f64) -> Result<()> {
    if let Err(e) = bus_schema::services::check_prefix(prefix) {
        anyhow::bail!("--prefix {prefix:?}: {e}");
    }
    if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 3600.0) {
        bail!("--timeout-s: must be within (0, 3600], got {timeout_s}");
    }
    let bus = Bus::new(&bus_transport::node_name("ghv-ctl", prefix), prefix)
        .map_err(|e| anyhow!("{e}"))?;
    // Subscribed first, so the verdict cannot be missed.
    let verdicts = bus
        .subscriber::<Arbitration>()
        .map_err(|e| anyhow!("{e}"))?;
    let first = verdicts
        .recv_timeout(Duration::from_secs(2))
        .map_err(|e| anyhow!("{e}"))?
        .ok_or_else(|| {
            anyhow!(
                "prefix `{prefix}`: no flight with a standby answers (no arbitration published)"
            )
        })?;
    let id = (u64::from(std::process::id()) << 20) | (first.seq & 0xf_ffff) | 1;
    let requests = bus
        .publisher::<SwitchRequest>()
        .map_err(|e| anyhow!("{e}"))?;
    requests
        .publish(&SwitchRequest {
            request_id: id,
            target_slot: target.code(),
            ..Default::default()
        })
        .map_err(|e| anyhow!("{e}"))?;
    let Some(a) = verdicts
        .wait_for(Duration::from_secs_f64(timeout_s), |a| a.request_id == id)
        .map_err(|e| anyhow!("{e}"))?
    else {
        bail!("no verdict from the plant within {timeout_s} s (is the flight still running?)");
    };
    let t = a.sim_time_ns as f64 * 1e-9;
    match a.request_result {
        arbitration::RESULT_DONE => {
            outln!(
                "switched to {} at tick {} (t = {t:.2} s)",
                target.name(),
                a.seq
            );
            Ok(())
        }
        arbitration::RESULT_ALREADY_ACTIVE => {
            outln!("{} already flies (t = {t:.2} s)", target.name());
            Ok(())
        }
        _ => {
            let state = match target {
                Slot::Primary => a.primary_state,
                Slot::Backup => a.backup_state,
            };
            let why = match state {
                arbitration::STATE_LOST => "it is lost",
                arbitration::STATE_ABSENT => "the flight has no such controller",
                _ => "it is unhealthy",
            };
            bail!("switch to {} refused at t = {t:.2} s: {why}", target.name())
        }
    }
}
