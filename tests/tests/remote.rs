//! A role on another host (issue 29): two network namespaces joined by a veth pair, the
//! run in the first, `ghv join` in the second and in its own mount namespace with a
//! private `/dev/shm` and iceoryx2 root, so nothing can pass through shared memory; the
//! link is QUIC (TLS 1.3) with the client certificates `ghv zenoh keygen` writes. A relay
//! (`tests/netem/udp_link.py`: this kernel has no `netem` qdisc) delays, loses and cuts the
//! link.
//!
//! Root only (namespaces, mounts, qdiscs); with `CI` set a missing capability fails,
//! elsewhere the tests say they are skipped.

use ghv_e2e::{
    bin, ensure_schedule, ghv, ghv_node, prefix, serial, shipped_scenario, text, tmp, workspace,
};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn schedule() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("climb_e2e_schedule.bin")
}

/// Two hosts: `a` (the run) and `b` (the joiner), 10.N.M.1 and 10.N.M.2.
struct Hosts {
    a: String,
    b: String,
    addr_a: String,
}

fn ip(args: &[&str]) -> bool {
    Command::new("ip")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

fn must(cmd: &str, args: &[&str]) {
    let o = Command::new(cmd).args(args).output().expect("starts");
    assert!(o.status.success(), "{cmd} {args:?}: {}", text(&o));
}

impl Hosts {
    /// The two namespaces, or `None` (skipped) where they cannot be made.
    fn new(n: u8) -> Option<Self> {
        let pid = std::process::id();
        let a = format!("ghv{pid}a{n}");
        let b = format!("ghv{pid}b{n}");
        if !ip(&["netns", "add", &a]) {
            assert!(
                std::env::var_os("CI").is_none(),
                "network namespaces are needed in CI (run as root with iproute2)"
            );
            println!("skipped: cannot create network namespaces (root and iproute2 needed)");
            return None;
        }
        must("ip", &["netns", "add", &b]);
        let (va, vb) = (format!("v{pid}a{n}"), format!("v{pid}b{n}"));
        let (va, vb) = (&va[..va.len().min(15)], &vb[..vb.len().min(15)]);
        must(
            "ip",
            &[
                "link", "add", va, "netns", &a, "type", "veth", "peer", "name", vb, "netns", &b,
            ],
        );
        let net = format!("10.{}.{}", 100 + (pid % 100), n);
        let addr_a = format!("{net}.1");
        for (ns, dev, addr) in [
            (&a, va, format!("{net}.1/24")),
            (&b, vb, format!("{net}.2/24")),
        ] {
            must("ip", &["-n", ns, "addr", "add", &addr, "dev", dev]);
            must("ip", &["-n", ns, "link", "set", dev, "up"]);
            must("ip", &["-n", ns, "link", "set", "lo", "up"]);
        }
        let h = Self { a, b, addr_a };
        Some(h)
    }

    /// A bad link in front of the run's `port`, on its host: the joiner's QUIC datagrams
    /// to `addr_a:port + 1` are relayed with `delay_ms +- jitter_ms` each way, and after
    /// SIGUSR1 `loss` of them dropped, after SIGUSR2 all (`tests/netem/udp_link.py`; this
    /// kernel has no netem qdisc).
    fn relay(&self, port: u16, delay_ms: f64, jitter_ms: f64, loss: f64) -> (Running, String) {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.a, "python3"])
            .arg(ghv_e2e::workspace().join("tests/netem/udp_link.py"))
            .arg(format!("{}:{}", self.addr_a, port + 1))
            .arg(format!("{}:{port}", self.addr_a))
            .args([
                delay_ms.to_string(),
                jitter_ms.to_string(),
                loss.to_string(),
            ]);
        let mut r = Running::start(c);
        r.wait_line("ready", Duration::from_secs(10));
        (r, format!("quic/{}:{}", self.addr_a, port + 1))
    }

    /// A `ghv` command on the run's host.
    fn on_a(&self) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.a])
            .arg(ghv())
            .env("GHV_NODE_EXE", ghv_node())
            .env("GHV_BRIDGE_EXE", bin("ghv-bridge"))
            .env(controller::schedule::SCHEDULE_ENV, schedule());
        c
    }

    /// `ghv ARGS` on the joiner's host, with a private /dev/shm and iceoryx2 root.
    fn on_b(&self, args: &[&str]) -> Command {
        let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
        let script = format!(
            "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /tmp/iceoryx2 && exec '{}' {}",
            ghv().display(),
            quoted.join(" ")
        );
        let mut c = Command::new("ip");
        c.args([
            "netns", "exec", &self.b, "unshare", "-m", "sh", "-c", &script,
        ])
        .env("GHV_NODE_EXE", ghv_node())
        .env("GHV_BRIDGE_EXE", bin("ghv-bridge"))
        .env(controller::schedule::SCHEDULE_ENV, schedule());
        c
    }
}

impl Hosts {
    /// `ghv run SCN --remote ROLE` on the run's host, listening on `endpoint` with the
    /// credentials `listen`, waited for until its bridge waits for a joiner.
    #[allow(clippy::too_many_arguments)]
    fn remote_run_of(
        &self,
        role: &str,
        scn: &Path,
        endpoint: &str,
        listen: &Path,
        pfx: &str,
        out: &Path,
        extra: &[&str],
    ) -> Running {
        let mut c = self.on_a();
        c.arg("run")
            .arg(scn)
            .args(["--remote", role, "--zenoh-listen", endpoint])
            .arg("--zenoh-config")
            .arg(listen)
            .args(["--prefix", pfx])
            .args(extra)
            .arg("--out")
            .arg(out);
        let mut r = Running::start(c);
        r.wait_line("waits for a joiner", Duration::from_secs(60));
        r
    }

    /// `ghv join --zenoh-connect endpoint --zenoh-config connect --out out` on the
    /// joiner's host.
    fn join(&self, endpoint: &str, connect: &Path, out: &Path) -> Command {
        self.on_b(&[
            "join",
            "--zenoh-connect",
            endpoint,
            "--zenoh-config",
            connect.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        ip(&["netns", "del", &self.a]);
        ip(&["netns", "del", &self.b]);
    }
}

/// A running command whose stderr lines can be waited for; killed (its process group) if
/// the test panics.
struct Running {
    child: Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl Running {
    fn start(mut c: Command) -> Self {
        use std::os::unix::process::CommandExt;
        let mut child = c
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0)
            .spawn()
            .expect("starts");
        let (tx, rx) = mpsc::channel();
        for r in [
            Box::new(child.stderr.take().expect("piped")) as Box<dyn std::io::Read + Send>,
            Box::new(child.stdout.take().expect("piped")),
        ] {
            let tx = tx.clone();
            std::thread::spawn(move || {
                for l in BufReader::new(r).lines().map_while(Result::ok) {
                    if tx.send(l).is_err() {
                        return;
                    }
                }
            });
        }
        Self {
            child,
            lines: rx,
            seen: Vec::new(),
        }
    }

    fn wait_line(&mut self, needle: &str, timeout: Duration) {
        let end = Instant::now() + timeout;
        loop {
            match self
                .lines
                .recv_timeout(end.saturating_duration_since(Instant::now()))
            {
                Ok(l) => {
                    let hit = l.contains(needle);
                    self.seen.push(l);
                    if hit {
                        return;
                    }
                }
                Err(_) => panic!("no line with `{needle}`; got:\n{}", self.seen.join("\n")),
            }
        }
    }

    fn finish(mut self, timeout: Duration) -> (bool, String) {
        let end = Instant::now() + timeout;
        let status = loop {
            if let Some(s) = self.child.try_wait().expect("wait") {
                break s;
            }
            assert!(
                Instant::now() < end,
                "did not end in {timeout:?}:\n{}",
                self.seen.join("\n")
            );
            std::thread::sleep(Duration::from_millis(50));
        };
        while let Ok(l) = self.lines.recv_timeout(Duration::from_secs(2)) {
            self.seen.push(l);
        }
        (status.success(), self.seen.join("\n"))
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = ghv_sys::send_group_signal(self.child.id(), ghv_sys::Sig::Kill);
            let _ = self.child.wait();
        }
    }
}

fn sha(p: &Path) -> String {
    let o = Command::new("sha256sum")
        .arg(p)
        .output()
        .expect("sha256sum");
    String::from_utf8_lossy(&o.stdout)[..64].to_string()
}

/// The last line of a failed command's stderr, which must be its only `error:` line.
fn one_line_failure(o: &Output, needle: &str) {
    assert!(!o.status.success(), "{}", text(o));
    let e = String::from_utf8_lossy(&o.stderr);
    let errors: Vec<&str> = e.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{e}");
    assert!(errors[0].contains(needle), "{e}");
}

fn keygen(dir: &Path, host: &str) -> (PathBuf, PathBuf) {
    let o = Command::new(ghv())
        .env("GHV_BRIDGE_EXE", bin("ghv-bridge"))
        .args(["zenoh", "keygen"])
        .arg(dir)
        .args(["--host", host])
        .output()
        .expect("ghv");
    assert!(o.status.success(), "{}", text(&o));
    (dir.join("listen.json5"), dir.join("connect.json5"))
}

/// The hold, lockstep, with its controller on the other host over QUIC with certificates: the history is the
/// one-host history byte for byte. A listener off loopback without credentials, a joiner
/// without credentials or with another CA's, and a second joiner are refused in one line.
#[test]
fn a_lockstep_controller_on_another_host_flies_the_one_host_history_and_only_who_belongs_joins() {
    let _s = serial();
    let Some(h) = Hosts::new(1) else { return };
    let d = tmp("remote-lockstep");
    let (listen, connect) = keygen(&d.join("keys"), &h.addr_a);
    let (_, stranger) = keygen(&d.join("other-keys"), &h.addr_a);
    let scn = ghv_e2e::hold_scenario(&d, 120.0, "lockstep");
    let reference = d.join("one-host");
    let o = ghv_e2e::run_ghv(&[
        "run",
        scn.to_str().unwrap(),
        "--in-process",
        "--no-report",
        "--out",
        reference.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let tls = format!("quic/{}:7447", h.addr_a);
    let tcp = format!("tcp/{}:7447", h.addr_a);
    let pfx = prefix("rl");
    let out = d.join("run");
    // Off loopback without credentials: refused before anything starts.
    let o = h
        .on_a()
        .arg("run")
        .arg(&scn)
        .args([
            "--remote",
            "controller",
            "--zenoh-listen",
            &tcp,
            "--prefix",
            &pfx,
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("ghv");
    one_line_failure(&o, "needs credentials");
    let run = h.remote_run_of(
        "controller",
        &scn,
        &tls,
        &listen,
        &pfx,
        &out,
        &["--no-report", "--ready-timeout-s", "60"],
    );
    let jout = d.join("joined");
    let j = |extra: &[&str]| {
        let mut a = vec![
            "join",
            "--out",
            jout.to_str().unwrap(),
            "--ready-timeout-s",
            "20",
        ];
        a.extend_from_slice(extra);
        h.on_b(&a).output().expect("ghv join")
    };
    one_line_failure(&j(&["--zenoh-connect", &tls]), "needs the certificates");
    one_line_failure(
        &j(&[
            "--zenoh-connect",
            &tls,
            "--zenoh-config",
            stranger.to_str().unwrap(),
        ]),
        &format!("cannot join the run at {tls}"),
    );
    one_line_failure(
        &j(&[
            "--zenoh-connect",
            &tcp,
            "--zenoh-config",
            connect.to_str().unwrap(),
        ]),
        &format!("cannot join the run at {tcp}"),
    );
    let mut joiner = Running::start(h.join(&tls, &connect, &jout));
    joiner.wait_line("joined the run at", Duration::from_secs(30));
    let second = d.join("second");
    let o = h.join(&tls, &connect, &second).output().expect("ghv join");
    one_line_failure(&o, "is already joined");
    let (ok, jtext) = joiner.finish(Duration::from_secs(120));
    assert!(ok, "{jtext}");
    let (ok, rtext) = run.finish(Duration::from_secs(60));
    assert!(ok, "{rtext}");
    assert!(rtext.contains("remote controller's bridge"), "{rtext}");
    assert_eq!(
        sha(&out.join("history.csv")),
        sha(&reference.join("history.csv")),
        "the history across hosts differs from the one-host history"
    );
    let link: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("link_controller.json")).unwrap())
            .unwrap();
    assert_eq!(link["tick_rtt"]["count"], 12_000, "{link}");
    assert_eq!(link["refused_messages"], 0, "{link}");
    assert!(link["peer"].as_str().unwrap().contains("pid"), "{link}");
}

/// The other roles that may fly on another host, the guidance and the backup, in
/// lockstep: each flight's history is its one-host history byte for byte. `--remote
/// recorder` (and the plant) is refused in one line.
#[test]
fn the_guidance_and_the_backup_fly_on_another_host_too() {
    let _s = serial();
    let Some(h) = Hosts::new(4) else { return };
    let d = tmp("remote-roles");
    let (listen, connect) = keygen(&d.join("keys"), &h.addr_a);
    let quic = format!("quic/{}:7447", h.addr_a);
    for refused in ["recorder", "plant"] {
        let o = h
            .on_a()
            .args(["run", "--remote", refused, "--out"])
            .arg(d.join("refused"))
            .output()
            .expect("ghv");
        one_line_failure(&o, "only the controller, the backup and the guidance");
    }
    let hold = ghv_e2e::hold_scenario(&d, 30.0, "lockstep");
    let standby = d.join("standby.toml");
    std::fs::write(
        &standby,
        std::fs::read_to_string(&hold).unwrap().replace(
            "[rates]",
            "[backup_controller]\nkind = \"lqr-point\"\n\n[rates]",
        ),
    )
    .unwrap();
    for (role, scn) in [("guidance", &hold), ("backup", &standby)] {
        let reference = d.join(format!("one-host-{role}"));
        let o = ghv_e2e::run_ghv(&[
            "run",
            scn.to_str().unwrap(),
            "--no-report",
            "--prefix",
            &prefix(&format!("o{role}")),
            "--out",
            reference.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let out = d.join(format!("run-{role}"));
        let run = h.remote_run_of(
            role,
            scn,
            &quic,
            &listen,
            &prefix(&format!("r{role}")),
            &out,
            &["--no-report"],
        );
        let joiner = Running::start(h.join(&quic, &connect, &d.join(format!("joined-{role}"))));
        let (ok, jtext) = joiner.finish(Duration::from_secs(120));
        assert!(ok, "{jtext}");
        assert!(
            jtext.contains(&format!(
                "as its {}",
                if role == "backup" {
                    "backup controller"
                } else {
                    role
                }
            )),
            "{jtext}"
        );
        let (ok, rtext) = run.finish(Duration::from_secs(60));
        assert!(ok, "{rtext}");
        assert_eq!(
            sha(&out.join("history.csv")),
            sha(&reference.join("history.csv")),
            "{role} across hosts: the history differs from one host"
        );
        assert!(out.join(format!("link_{role}.json")).is_file(), "{rtext}");
    }
}

fn realtime_climb(dir: &Path, duration_s: f64, standby: bool) -> PathBuf {
    let src = if standby {
        "climb_m5_m7_standby.toml"
    } else {
        "climb_m5_m7.toml"
    };
    let text = std::fs::read_to_string(shipped_scenario(src))
        .unwrap()
        .replace(
            "duration_s = 700.0",
            &format!("duration_s = {duration_s:?}"),
        )
        .replace("mode = \"lockstep\"", "mode = \"realtime\"");
    let p = dir.join(format!("climb_{duration_s}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// A child's output once it ends (killed, and the test failed, after `within`).
fn wait_output(mut c: Child, within: Duration) -> Output {
    let end = Instant::now() + within;
    while c.try_wait().unwrap().is_none() {
        if Instant::now() > end {
            let _ = c.kill();
            panic!("pid {} did not end within {within:?}", c.id());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    c.wait_with_output().unwrap()
}

fn faults(out: &Path) -> Vec<String> {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report/summary.json")).unwrap())
            .unwrap();
    s["faults"]
        .as_array()
        .map(|a| a.iter().map(|f| f.to_string()).collect())
        .unwrap_or_default()
}

/// Real time over a link with 1 ms +- 0.2 ms of delay each way: the 60 s climb passes
/// with no command missed, and the report shows the link's round trips. The live view
/// stays on the simulation host: a viewer there (`tests/live/client.py`) receives the
/// remote controller's commands.
#[test]
fn a_realtime_climb_over_a_delayed_link_passes_with_no_command_missed() {
    let _s = serial();
    let Some(h) = Hosts::new(2) else { return };
    ensure_schedule(&schedule());
    let d = tmp("remote-delay");
    let (listen, connect) = keygen(&d.join("keys"), &h.addr_a);
    let scn = realtime_climb(&d, 60.0, false);
    let tls = format!("quic/{}:7447", h.addr_a);
    let out = d.join("run");
    let run = h.remote_run_of(
        "controller",
        &scn,
        &tls,
        &listen,
        &prefix("rd"),
        &out,
        &["--require-pass", "--no-twin", "--live", "127.0.0.1:0"],
    );
    let mut run = run;
    // The recorder's line and the bridge's may come in either order.
    if !run.seen.iter().any(|l| l.contains("live view: ws://")) {
        run.wait_line("live view: ws://", Duration::from_secs(30));
    }
    let url = {
        let l = run
            .seen
            .iter()
            .find(|l| l.contains("live view: ws://"))
            .expect("the run serves its live view before the joiner comes");
        l[l.find("ws://").unwrap()..]
            .split_whitespace()
            .next()
            .unwrap()
            .to_string()
    };
    let viewed = d.join("viewer.json");
    let viewer = Command::new("ip")
        .args(["netns", "exec", &h.a, "python3"])
        .arg(workspace().join("tests/live/client.py"))
        .args([url.as_str(), "/surface_cmd,/plant_state"])
        .arg(&viewed)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 starts in the run's namespace");
    let (_relay, via) = h.relay(7447, 1.0, 0.2, 0.0);
    let joiner = Running::start(h.join(&via, &connect, &d.join("joined")));
    let (ok, rtext) = run.finish(Duration::from_secs(180));
    assert!(ok, "{rtext}");
    let (ok, jtext) = joiner.finish(Duration::from_secs(30));
    assert!(ok, "{jtext}");
    assert!(rtext.contains("pass criteria: PASS"), "{rtext}");
    let link: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("link_controller.json")).unwrap())
            .unwrap();
    // Two delayed hops: a ping's round trip shows the 2 ms the relay adds; a tick's also
    // holds the remote controller's wait for its deadline (half a period after the tick).
    let ping = link["ping_rtt"]["p50_us"].as_f64().unwrap();
    assert!((2000.0..8000.0).contains(&ping), "{link}");
    let tick = link["tick_rtt"]["p50_us"].as_f64().unwrap();
    assert!((2000.0..20000.0).contains(&tick), "{link}");
    assert!(
        link["tick_rtt"]["count"].as_u64().unwrap() >= 5900,
        "{link}"
    );
    assert!(link["outages"].as_array().unwrap().is_empty(), "{link}");
    let md = std::fs::read_to_string(out.join("report/summary.md")).unwrap();
    assert!(md.contains("Link of the remote controller"), "{md}");
    let rt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("realtime.json")).unwrap()).unwrap();
    let missed = rt.to_string();
    assert!(
        rt.get("controller").is_some(),
        "the joiner's loop statistics came back: {missed}"
    );
    assert!(faults(&out).is_empty(), "{:?}", faults(&out));
    // The viewer's connection ends with the flight.
    let viewer = wait_output(viewer, Duration::from_secs(30));
    assert!(viewer.status.success(), "the viewer: {}", text(&viewer));
    let got: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&viewed).unwrap()).unwrap();
    for topic in ["/surface_cmd", "/plant_state"] {
        let n = got["messages"][topic].as_array().map_or(0, Vec::len);
        assert!(
            n >= 1000,
            "the live viewer received {n} messages on {topic}"
        );
    }
}

/// 10 % loss for 2 s, then a cut link, in real time: the failsafe (without a standby) or
/// the local standby (with one) takes over, the faults name the link, and the log and the
/// report are complete.
#[test]
fn a_lossy_then_cut_link_hands_over_to_the_failsafe_or_the_local_standby() {
    let _s = serial();
    let Some(h) = Hosts::new(3) else { return };
    ensure_schedule(&schedule());
    let d = tmp("remote-cut");
    let (listen, connect) = keygen(&d.join("keys"), &h.addr_a);
    let tls = format!("quic/{}:7447", h.addr_a);
    for standby in [false, true] {
        let scn = realtime_climb(&d, 20.0, standby);
        let out = d.join(format!("run-{standby}"));
        let pfx = prefix(&format!("rc{standby}"));
        let mut run = h.remote_run_of(
            "controller",
            &scn,
            &tls,
            &listen,
            &pfx,
            &out,
            &["--no-twin"],
        );
        let (relay, via) = h.relay(7447, 0.1, 0.0, 0.1);
        let joiner = Running::start(h.join(&via, &connect, &d.join(format!("joined-{standby}"))));
        run.wait_line("clock started", Duration::from_secs(60));
        std::thread::sleep(Duration::from_secs(5));
        must("kill", &["-USR1", &relay.child.id().to_string()]);
        std::thread::sleep(Duration::from_secs(2));
        must("kill", &["-USR2", &relay.child.id().to_string()]);
        let (ok, jtext) = joiner.finish(Duration::from_secs(30));
        assert!(!ok, "the joiner must end on the lost link: {jtext}");
        assert!(jtext.contains("link down"), "{jtext}");
        let (_, rtext) = run.finish(Duration::from_secs(120));
        assert!(
            rtext.contains("controller lost: link down (nothing from") && rtext.contains(&tls),
            "the fault names the link: {rtext}"
        );
        if standby {
            // The remote primary flies from the start (a local standby that answers first
            // is no reason to switch) until the cut, then the standby takes over.
            assert!(
                rtext.contains("primary -> backup (lost)")
                    && !rtext.contains("(tick 1): primary -> backup"),
                "the standby takes over at the cut: {rtext}"
            );
        } else {
            assert!(
                rtext.contains("fault from plant") && rtext.contains("controller lost ("),
                "the plant's failsafe engages: {rtext}"
            );
        }
        assert!(out.join("report/summary.json").is_file(), "{rtext}");
        let o = Command::new(ghv())
            .args(["log", "info"])
            .arg(out.join("run.mcap"))
            .output()
            .unwrap();
        assert!(o.status.success(), "the log is complete: {}", text(&o));
        let f = faults(&out).join("\n");
        assert!(f.contains("link down"), "{f}");
    }
}
