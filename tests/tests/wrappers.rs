//! External processes behind wrappers (`sh -c`, a shell script, `uv run`-style launchers
//! that fork the real program): the launcher signals the whole process group, ends a start
//! that never comes within its bound, leaves no process behind (no orphan with PPID 1),
//! honours SIGTERM while it waits, and hands a child no descriptor of its own (the bus and
//! iceoryx2's node-monitor files).

use bus_transport::{bus_config, services_under};
use ghv_e2e::{ghv_cmd, prefix, text, tmp};
use ghv_flight::scenario::HOLD_SCENARIO;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

fn scenario_with(dir: &Path, controller: &str) -> PathBuf {
    let text = HOLD_SCENARIO
        .replace("duration_s = 60.0", "duration_s = 5.0")
        .replace("kind = \"lqr-point\"", controller);
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Pids of the processes whose command line contains `marker`.
fn processes_with(marker: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() {
            continue;
        }
        if let Ok(c) = std::fs::read(e.path().join("cmdline")) {
            let c = String::from_utf8_lossy(&c).replace('\0', " ");
            if c.contains(marker) {
                out.push(pid);
            }
        }
    }
    out
}

/// A `sleep` whose argument is unique to this test, so its processes can be found.
fn marker(tag: &str) -> String {
    format!("{}.{}", 1000 + std::process::id() % 1000, tag.len() + 17)
}

#[test]
fn a_wrapped_process_that_never_connects_is_ended_with_everything_it_started() {
    let d = tmp("wrap-silent");
    let m = marker("silent");
    let scn = scenario_with(
        &d,
        &format!("kind = \"process\"\ncommand = [\"/bin/sh\", \"-c\", \"sleep {m}; true\"]"),
    );
    let pfx = prefix("wrapsil");
    let t0 = Instant::now();
    let o = ghv_cmd()
        .arg("run")
        .arg(&scn)
        .args(["--prefix", &pfx, "--ready-timeout-s", "2", "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    let all = text(&o);
    let took = t0.elapsed();
    assert!(!o.status.success(), "{all}");
    assert!(
        took < Duration::from_secs(20),
        "ghv run took {took:?}: {all}"
    );
    assert!(
        all.contains("not every node connected within 2 s") && all.contains("controller"),
        "{all}"
    );
    // The sleep behind the shell is gone too (it was in the controller's process group).
    std::thread::sleep(Duration::from_millis(200));
    let left = processes_with(&format!("sleep {m}"));
    assert!(left.is_empty(), "left behind: {left:?}\n{all}");
    assert!(services_under(bus_config(), &pfx).unwrap().is_empty());
}

#[test]
fn sigterm_stops_a_launcher_waiting_for_a_wrapped_process() {
    let d = tmp("wrap-term");
    let m = marker("term");
    let scn = scenario_with(
        &d,
        &format!("kind = \"process\"\ncommand = [\"/bin/sh\", \"-c\", \"sleep {m}; true\"]"),
    );
    let pfx = prefix("wrapterm");
    let mut child = ghv_cmd()
        .arg("run")
        .arg(&scn)
        .args(["--prefix", &pfx, "--ready-timeout-s", "60", "--out"])
        .arg(d.join("out"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(20);
    while processes_with(&format!("sleep {m}")).is_empty() {
        assert!(Instant::now() < end, "the wrapped sleep never started");
        std::thread::sleep(Duration::from_millis(50));
    }
    let t0 = Instant::now();
    ghv_sys::send_signal(child.id(), ghv_sys::Sig::Terminate).unwrap();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(15),
            "the launcher ignored SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(!status.success());
    std::thread::sleep(Duration::from_millis(200));
    assert!(processes_with(&format!("sleep {m}")).is_empty());
}

#[test]
fn a_killed_wrapper_takes_what_it_started_with_it() {
    // The shell starts the program in the background and waits; `kill -9` of the shell
    // must not leave the program running unsupervised.
    let d = tmp("wrap-die");
    let m = marker("die");
    let scn = scenario_with(
        &d,
        &format!("kind = \"process\"\ncommand = [\"/bin/sh\", \"-c\", \"sleep {m} & wait\"]"),
    );
    let pfx = prefix("wrapdie");
    let mut f = ghv_e2e::Flight::start(&scn, &pfx, &d.join("out"), &["--ready-timeout-s", "60"]);
    f.wait_line("[ghv] started controller (pid ", Duration::from_secs(20));
    let shell = f.pid_of("controller");
    let end = Instant::now() + Duration::from_secs(20);
    while processes_with(&format!("sleep {m}")).is_empty() {
        assert!(Instant::now() < end, "the wrapped sleep never started");
        std::thread::sleep(Duration::from_millis(50));
    }
    ghv_e2e::signal(shell, ghv_sys::Sig::Kill);
    let t0 = Instant::now();
    let (st, all) = f.finish();
    assert!(!st.success(), "{all}");
    assert!(t0.elapsed() < Duration::from_secs(20), "{all}");
    // Either the launcher saw the group outlive the shell and killed it, or the run was
    // already stopping (the death before the start ends it) and the stop signalled the
    // group: what matters is that nothing the shell started is left.
    assert!(
        all.contains("left processes behind; killing its process group")
            || all.contains("before every node connected"),
        "{all}"
    );
    std::thread::sleep(Duration::from_millis(200));
    assert!(processes_with(&format!("sleep {m}")).is_empty(), "{all}");
    assert!(services_under(bus_config(), &pfx).unwrap().is_empty());
}

#[test]
fn a_child_inherits_no_descriptor_of_the_launcher() {
    let d = tmp("wrap-fds");
    let listing = d.join("fds.txt");
    // The program lists its own descriptors (`ls` adds the one it reads the list through).
    let scn = scenario_with(
        &d,
        &format!(
            "kind = \"process\"\ncommand = [\"/bin/sh\", \"-c\", \"exec ls -l /proc/self/fd/ > {}\"]",
            listing.display()
        ),
    );
    let o = ghv_cmd()
        .arg("run")
        .arg(&scn)
        .args([
            "--prefix",
            &prefix("wrapfds"),
            "--ready-timeout-s",
            "2",
            "--out",
        ])
        .arg(d.join("out"))
        .output()
        .unwrap();
    let all = text(&o);
    let fds = std::fs::read_to_string(&listing).unwrap_or_else(|e| panic!("{e}: {all}"));
    let targets: Vec<(u32, String)> = fds
        .lines()
        .filter_map(|l| {
            let (left, target) = l.split_once(" -> ")?;
            let fd = left.split_whitespace().last()?.parse().ok()?;
            Some((fd, target.to_string()))
        })
        .collect();
    assert!(targets.len() >= 3, "{fds}");
    let leaked: Vec<&(u32, String)> = targets
        .iter()
        .filter(|(fd, t)| *fd > 2 && !t.starts_with("/proc/"))
        .collect();
    assert!(
        leaked.is_empty(),
        "descriptors a child inherited: {leaked:?}\n{fds}"
    );
}
