//! `ghv join`: the other host's half of a run with a remote role. Starts the bridge
//! (`ghv-bridge join`), which joins the run and writes the scenario it flies, then the
//! role's node (built in, or the scenario's process) exactly as `ghv run` would start it
//! on one host, and supervises both: the node's end is the goodbye the bridge carries back,
//! the bridge's end (a link down) stops the node.

use super::{
    bus_thread, say, spawn_one, supervised, BusCmd, BusEvent, ChildOutcome, LaunchError,
    LaunchOptions, Proc,
};
use bus_schema::process::Role;
use ghv_flight::link::{Bye, Joined, JOINED};
use ghv_flight::scenario::Scenario;
use ghv_sys::Sig;
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::mpsc as std_mpsc;
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::sync::mpsc;
use tokio::time::Instant;

/// What `ghv join` is given.
#[derive(Debug, Clone)]
pub struct JoinOptions {
    /// The run's zenoh endpoint (`--zenoh-connect`).
    pub connect: String,
    /// zenoh configuration file (`--zenoh-config`: credentials).
    pub config: Option<PathBuf>,
    /// This host's output folder (the received scenario, the node's outputs).
    pub out: PathBuf,
    /// The node executable (`ghv-node` beside `ghv`).
    pub node_exe: PathBuf,
    /// The bridge executable (`ghv-bridge` beside `ghv`).
    pub bridge_exe: PathBuf,
    /// How long the join may take (the run's answer, the node's start).
    pub ready_timeout: Duration,
}

/// How a join ended.
#[derive(Debug)]
pub struct JoinReport {
    /// The role flown, once joined.
    pub role: Option<Role>,
    /// How the role's process ended.
    pub node: Option<ChildOutcome>,
    /// How the bridge ended.
    pub bridge: Option<ChildOutcome>,
    /// What went wrong, in one line (the join refused, the link down), if anything.
    pub error: Option<String>,
    /// Ctrl-C stopped it.
    pub interrupted: bool,
}

impl JoinReport {
    /// The role flew to its end and the link closed cleanly.
    pub fn success(&self) -> bool {
        self.error.is_none()
            && !self.interrupted
            && self.node.as_ref().is_some_and(|n| n.status.success())
            && self.bridge.as_ref().is_some_and(|b| b.status.success())
    }
}

/// Joins the run at `opts.connect` and flies its remote role until it ends.
pub fn join(opts: &JoinOptions) -> Result<JoinReport, LaunchError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(LaunchError::Runtime)?;
    ghv_sys::install_stop_signals().map_err(LaunchError::Runtime)?;
    rt.block_on(supervise(opts))
}

async fn supervise(opts: &JoinOptions) -> Result<JoinReport, LaunchError> {
    std::fs::create_dir_all(&opts.out).map_err(|err| LaunchError::Spawn {
        bin: opts.out.display().to_string(),
        err,
    })?;
    let mut cmd = tokio::process::Command::new(&opts.bridge_exe);
    cmd.args(["join", "--zenoh-connect", &opts.connect, "--out"])
        .arg(&opts.out);
    if let Some(c) = &opts.config {
        cmd.arg("--zenoh-config").arg(c);
    }
    cmd.stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    supervised(&mut cmd);
    let mut child = cmd.spawn().map_err(|err| LaunchError::Spawn {
        bin: opts.bridge_exe.display().to_string(),
        err,
    })?;
    let bridge_pid = child.id().unwrap_or(0);
    let mut stdin = child.stdin.take();
    let stdout = child.stdout.take().expect("piped");
    let stderr = child.stderr.take().expect("piped");
    // The bridge's own lines: shown, and the last one kept (its error, if it fails).
    let (err_tx, mut err_rx) = mpsc::unbounded_channel::<String>();
    let err_task = tokio::spawn(async move {
        let mut r = BufReader::new(stderr).lines();
        while let Ok(Some(l)) = r.next_line().await {
            ghv_sys::eprint_line(&l);
            let _ = err_tx.send(l);
        }
    });
    let mut bridge = Proc {
        role: Role::Controller,
        remote: true,
        pid: bridge_pid,
        child,
        status: None,
    };
    let mut report = JoinReport {
        role: None,
        node: None,
        bridge: None,
        error: None,
        interrupted: false,
    };
    let mut last_err = String::new();
    let mut lines = BufReader::new(stdout).lines();
    let deadline = Instant::now() + opts.ready_timeout;
    let joined: Option<Joined> = loop {
        tokio::select! {
            l = lines.next_line() => match l {
                Ok(Some(l)) => {
                    if let Some(j) = l.strip_prefix(JOINED) {
                        match serde_json::from_str::<Joined>(j) {
                            Ok(j) => break Some(j),
                            Err(e) => { last_err = format!("the bridge said it joined, but not how: {e}"); break None; }
                        }
                    }
                }
                _ => break None,
            },
            _ = tokio::time::sleep_until(deadline) => {
                last_err = format!("not joined within {:.0} s", opts.ready_timeout.as_secs_f64());
                break None;
            }
            _ = tokio::time::sleep(Duration::from_millis(50)) => {
                if ghv_sys::stop_requested() {
                    report.interrupted = true;
                    break None;
                }
            }
        }
    };
    let Some(joined) = joined else {
        bridge.signal(Sig::Terminate);
        let _ = tokio::time::timeout(Duration::from_secs(5), bridge.child.wait()).await;
        bridge.signal(Sig::Kill);
        let _ = bridge.child.wait().await;
        bridge.status = bridge.child.try_wait().ok().flatten();
        let _ = tokio::time::timeout(Duration::from_secs(1), err_task).await;
        while let Ok(l) = err_rx.try_recv() {
            last_err = l;
        }
        report.bridge = bridge.outcome();
        if !report.interrupted {
            report.error = Some(
                last_err
                    .strip_prefix("ghv-bridge: ")
                    .unwrap_or(&last_err)
                    .to_string(),
            );
        }
        return Ok(report);
    };
    let role = Role::from_name(&joined.role)
        .ok_or_else(|| LaunchError::Bus(format!("the run offered the role `{}`", joined.role)))?;
    report.role = Some(role);
    let scenario = Scenario::load(&joined.scenario).map_err(|e| {
        LaunchError::Bus(format!(
            "the run's scenario ({}): {e}",
            joined.scenario.display()
        ))
    })?;
    say(&format!(
        "joined the run at {} as its {} (scenario {}, prefix {})",
        opts.connect,
        role.label(),
        scenario.name,
        joined.prefix
    ));
    let lopts = LaunchOptions {
        source: format!("the run at {}", opts.connect),
        scenario,
        prefix: joined.prefix.clone(),
        out: opts.out.clone(),
        node_exe: opts.node_exe.clone(),
        ready_timeout: opts.ready_timeout,
        live: None,
        log_epoch_ns: None,
        remote: None,
    };
    // This host's bus side: what the node prints goes onto the bus as its log lines,
    // which the bridge carries to the run's recorder.
    let (ev_tx, mut ev_rx) = mpsc::unbounded_channel::<BusEvent>();
    let (cmd_tx, cmd_rx) = std_mpsc::channel::<BusCmd>();
    let prefix = joined.prefix.clone();
    let bus_hz = lopts.scenario.rates.bus_hz;
    let bus = std::thread::spawn(move || bus_thread(prefix, bus_hz, ev_tx, cmd_rx));
    let _ = ev_rx.recv().await;
    let mut streams = Vec::new();
    let mut node = match spawn_one(&lopts, role, &joined.scenario, &cmd_tx, &mut streams) {
        Ok(p) => p,
        Err(e) => {
            report.error = Some(e.to_string());
            bridge.signal(Sig::Terminate);
            let _ = bridge.child.wait().await;
            return Ok(report);
        }
    };
    let mut poll = tokio::time::interval(Duration::from_millis(20));
    let mut kill_at: Option<Instant> = None;
    loop {
        poll.tick().await;
        while let Ok(l) = err_rx.try_recv() {
            last_err = l;
        }
        if ghv_sys::stop_requested() && !report.interrupted {
            report.interrupted = true;
            say("interrupted: stopping the role's process");
            node.signal(Sig::Interrupt);
            kill_at = Some(Instant::now() + Duration::from_secs(5));
        }
        if node.reap().is_some() {
            let o = node.outcome().expect("reaped");
            say(&o.describe());
            let rt =
                std::fs::read_to_string(opts.out.join(format!("realtime_{}.json", role.name())))
                    .ok();
            let bye = Bye {
                ok: o.status.success(),
                status: o.describe(),
                realtime: rt,
            };
            let line = serde_json::to_string(&bye).expect("a goodbye serializes");
            if let Some(mut s) = stdin.take() {
                let _ = s.write_all(format!("{line}\n").as_bytes()).await;
                let _ = s.flush().await;
            }
            break;
        }
        if bridge.reap().is_some() {
            // The link is gone: the node must not fly on unsupervised.
            report.error = Some(
                last_err
                    .strip_prefix("ghv-bridge: ")
                    .unwrap_or(&last_err)
                    .to_string(),
            );
            node.signal(Sig::Terminate);
            kill_at.get_or_insert(Instant::now() + Duration::from_secs(3));
        }
        if kill_at.is_some_and(|t| Instant::now() >= t) {
            node.signal(Sig::Kill);
        }
    }
    // The bridge sends the goodbye and closes the link.
    let end = Instant::now() + Duration::from_secs(5);
    while bridge.status.is_none() && Instant::now() < end {
        bridge.reap();
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    if bridge.status.is_none() {
        say("the bridge did not end; killing it");
        bridge.signal(Sig::Kill);
        let _ = bridge.child.wait().await;
        bridge.reap();
    }
    let _ = tokio::time::timeout(Duration::from_secs(1), err_task).await;
    while let Ok(l) = err_rx.try_recv() {
        last_err = l;
    }
    if report.error.is_none() && !bridge.status.is_some_and(|s| s.success()) && !report.interrupted
    {
        report.error = Some(
            last_err
                .strip_prefix("ghv-bridge: ")
                .unwrap_or(&last_err)
                .to_string(),
        );
    }
    for s in streams {
        let _ = tokio::time::timeout(Duration::from_secs(1), s).await;
    }
    let _ = cmd_tx.send(BusCmd::Stop);
    let _ = tokio::task::spawn_blocking(move || bus.join()).await;
    if node.alive() {
        node.signal(Sig::Kill);
    }
    report.node = node.outcome();
    report.bridge = bridge.outcome();
    Ok(report)
}
