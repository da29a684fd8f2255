//! `ghv-bridge` on its own: bad endpoints and credentials end in one line each, keygen
//! never overwrites. (The links themselves are tested across network namespaces by
//! `tests/tests/remote.rs`; this file also makes cargo build the binary for them.)

use std::process::Command;

fn bridge() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ghv-bridge"))
}

fn one_line_error(args: &[&str], needle: &str) {
    let o = bridge().args(args).output().expect("starts");
    assert!(!o.status.success(), "{args:?}");
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.lines().count(), 1, "{args:?}: {e}");
    assert!(e.contains(needle), "{args:?}: {e}");
}

#[test]
fn endpoints_and_credentials_are_checked_in_one_line() {
    one_line_error(&["check", "--zenoh-listen", "udp/1.2.3.4:5"], "not offered");
    one_line_error(&["check", "--zenoh-listen", "tcp/10.9.8.7"], "no port");
    one_line_error(
        &["check", "--zenoh-listen", "tcp/10.9.8.7:7447"],
        "needs credentials",
    );
    one_line_error(
        &["check", "--zenoh-listen", "quic/127.0.0.1:7447"],
        "needs the certificates",
    );
    one_line_error(
        &["check", "--zenoh-config", "/nonexistent.json5"],
        "/nonexistent.json5",
    );
    assert!(bridge()
        .args(["check", "--zenoh-listen", "tcp/127.0.0.1:7447"])
        .status()
        .unwrap()
        .success());
    let d = std::env::temp_dir().join(format!("ghv-bridge-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let ds = d.to_str().unwrap();
    assert!(bridge()
        .args(["keygen", ds, "--host", "10.9.8.7"])
        .status()
        .unwrap()
        .success());
    let listen = d.join("listen.json5");
    assert!(bridge()
        .args([
            "check",
            "--zenoh-listen",
            "quic/10.9.8.7:7447",
            "--zenoh-config"
        ])
        .arg(&listen)
        .status()
        .unwrap()
        .success());
    one_line_error(&["keygen", ds], "never overwrites");
    let _ = std::fs::remove_dir_all(&d);
}
