//! The join: what a joining host says (its schema) and what the run answers (the role,
//! the scenario, the link's token), as JSON over the run's `ghv/join` queryable.

use crate::ports::type_name;
use bus_schema::process::Role;
use bus_schema::services::{ServiceSpec, ALL};
use serde::{Deserialize, Serialize};

/// Largest join request the run reads, bytes.
pub const MAX_HELLO_BYTES: usize = 64 * 1024;

/// A joiner's request.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Hello {
    /// The bus schema version it speaks.
    pub schema_version: u32,
    /// `(topic, bus type name)` of every service it knows.
    pub types: Vec<(String, String)>,
    /// Its host name, for messages.
    pub host: String,
    /// Its process id, for messages.
    pub pid: u32,
}

/// The run's answer to an accepted join.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Welcome {
    /// The role the joiner flies (`controller`, `backup`, `guidance`).
    pub role: String,
    /// The run's service-name prefix.
    pub prefix: String,
    /// The resolved scenario, as the run's processes read it.
    pub scenario_toml: String,
    /// The link's key (`ghv/link/<token>/...`): only the accepted joiner knows it.
    pub token: String,
    /// The flight is lockstep: nothing may be dropped on the link (a full queue waits);
    /// in real time a full queue drops, so a cut link never blocks the bridge.
    pub lockstep: bool,
    /// `(topic, bus type name)` of the services the role uses, as the run speaks them.
    pub types: Vec<(String, String)>,
}

/// `(topic, type name)` of every service this build speaks.
pub fn our_types() -> Vec<(String, String)> {
    ALL.iter()
        .filter_map(|s| type_name(s).map(|t| (s.topic.to_string(), t.to_string())))
        .collect()
}

/// The services `role` uses over a link.
pub fn link_services(role: Role) -> Vec<ServiceSpec> {
    role.reads().iter().copied().chain(role.writes()).collect()
}

/// The first service of `role` whose type the two sides name differently: one line
/// naming both, as on one host.
pub fn mismatch(role: Role, theirs: &[(String, String)], who: &str) -> Option<String> {
    for s in link_services(role) {
        let ours = type_name(&s)?;
        match theirs.iter().find(|(t, _)| t == s.topic) {
            None => {
                return Some(format!(
                    "service `{}`: {who} does not know it (this side speaks {ours})",
                    s.topic
                ))
            }
            Some((_, t)) if t != ours => {
                return Some(format!(
                    "service `{}` carries {ours} here but {who} speaks {t}: build both hosts from the same source",
                    s.topic
                ))
            }
            _ => {}
        }
    }
    None
}

/// This machine's host name, for messages.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "?".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peer_of_another_layout_is_named_with_both_types() {
        let mut theirs = our_types();
        assert!(mismatch(Role::Controller, &theirs, "the joiner").is_none());
        let i = theirs.iter().position(|(t, _)| t == "measurement").unwrap();
        theirs[i].1 = "ghv.Measurement.v1.0123456789abcdef".into();
        let e = mismatch(Role::Controller, &theirs, "the joiner").unwrap();
        assert!(e.contains("ghv.Measurement.v1.0123456789abcdef"), "{e}");
        assert!(e.contains(&our_types()[i].1), "{e}");
    }
}
