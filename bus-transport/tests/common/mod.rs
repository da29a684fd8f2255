//! Helpers shared by the integration tests.

use std::sync::atomic::{AtomicU32, Ordering};

use bus_transport::iceoryx2::config::Config;
use bus_transport::isolated_config;
use bus_transport::Bus;

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// iceoryx2 file prefix of the ordinary tests: keeps them invisible to a production run.
///
/// Fixed rather than per test because iceoryx2 keeps one small persistent management
/// segment per prefix in /dev/shm; unique prefixes would leave one behind per test run.
pub const TEST_IOX_PREFIX: &str = "ghvtest_";

/// The shared test iceoryx2 prefix and a service prefix unique to this test and process,
/// so parallel tests never see each other's services.
pub fn unique(tag: &str) -> (String, String) {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let pid = std::process::id();
    (TEST_IOX_PREFIX.to_string(), format!("t{pid}x{n}{tag}"))
}

/// Isolated config; with `auto_cleanup == false` iceoryx2 never removes dead nodes by
/// itself, so only an explicit cleanup call can release their resources.
pub fn config(iox_prefix: &str, auto_cleanup: bool) -> Config {
    let mut c = isolated_config(iox_prefix).expect("isolated config");
    c.global.node.cleanup_dead_nodes_on_creation = auto_cleanup;
    c.global.node.cleanup_dead_nodes_on_destruction = auto_cleanup;
    c.global.service.cleanup_dead_nodes_on_open = auto_cleanup;
    c
}

/// A bus endpoint on an isolated config.
pub fn bus(node: &str, iox_prefix: &str, prefix: &str) -> Bus {
    Bus::with_config(node, prefix, &config(iox_prefix, true)).expect("bus")
}
