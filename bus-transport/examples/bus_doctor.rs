//! Lists iceoryx2 nodes and GHV services and optionally removes dead nodes' stale resources.
//!
//! `cargo run -p bus-schema --example bus_doctor -- [--iox-prefix P] [--clean]`
//!
//! Without `--iox-prefix` the global iceoryx2 config (production) is used. `--clean` goes
//! through iceoryx2's dead-node cleanup, never through deleting files in /dev/shm.

use core::time::Duration;

use bus_schema::layout::ParsedTypeName;
use bus_transport::iceoryx2::prelude::*;
use bus_transport::iceoryx2::service::static_config::messaging_pattern::MessagingPattern as Pattern;
use bus_transport::{cleanup_dead_nodes, isolated_config, BusError};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut iox_prefix = None;
    let mut clean = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--iox-prefix" => iox_prefix = args.next(),
            "--clean" => clean = true,
            "-h" | "--help" => {
                println!("bus_doctor [--iox-prefix P] [--clean]");
                return Ok(());
            }
            other => return Err(format!("unknown argument '{other}'").into()),
        }
    }
    let config = match &iox_prefix {
        Some(p) => isolated_config(p)?,
        None => bus_transport::bus_config().clone(),
    };

    let (mut alive, mut dead, mut other) = (0, 0, 0);
    Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => alive += 1,
            NodeState::Dead(_) => dead += 1,
            _ => other += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| format!("listing nodes failed: {e:?}"))?;
    println!("nodes: {alive} alive, {dead} dead, {other} inaccessible/undefined");

    <ipc::Service as bus_transport::iceoryx2::service::Service>::list(&config, |s| {
        if let Pattern::PublishSubscribe(ps) = s.static_details.messaging_pattern() {
            let p = &ps.message_type_details().payload;
            let name = p.type_name().to_string();
            let tag = match ParsedTypeName::parse(&name) {
                Some(t) => format!("v{} {:016x}", t.version, t.fingerprint),
                None => "foreign".to_string(),
            };
            println!(
                "service {:<40} {:<50} {:>5} B  {}  max_publishers {}",
                s.static_details.name().to_string(),
                name,
                p.size(),
                tag,
                ps.max_publishers()
            );
        }
        CallbackProgression::Continue
    })
    .map_err(|e| format!("listing services failed: {e:?}"))?;

    if clean {
        let report = cleanup_dead_nodes(&config, Duration::from_secs(1))
            .map_err(|e: BusError| e.to_string())?;
        for d in &report.removed {
            println!(
                "removed dead node {:?} (pid {:?}, {:?})",
                d.node_name, d.pid, d.executable
            );
        }
        for (d, why) in &report.failed {
            println!("could not clean {:?} (pid {:?}): {why}", d.node_name, d.pid);
        }
    }
    Ok(())
}
