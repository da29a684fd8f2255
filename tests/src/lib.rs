//! Helpers shared by the end-to-end tests of the real binaries: where `ghv` and `ghv-node`
//! are, fresh scratch folders, unique bus prefixes, scenario variants, process output, and
//! a launcher whose stderr lines can be waited for.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

pub use ghv_sys::Sig;

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the workspace")
        .to_path_buf()
}

/// A binary of this workspace, from the target folder the test itself runs from
/// (`target/<profile>/deps/<test>` -> `target/<profile>/<name>`). `cargo test --workspace`
/// builds them before any test runs because the `ghv` package has integration tests of its
/// own (`cli/tests/binaries.rs`); cargo builds a package's binaries only for those.
pub fn bin(name: &str) -> PathBuf {
    let me = std::env::current_exe().expect("own path");
    let dir = me
        .parent()
        .and_then(|d| d.parent())
        .expect("the test runs from target/<profile>/deps");
    let p = dir.join(name);
    assert!(
        p.is_file(),
        "{} is missing: build the workspace first (`cargo build --release`, or run the suite with `cargo test --workspace --release`)",
        p.display()
    );
    p
}

/// The `ghv` command line.
pub fn ghv() -> PathBuf {
    bin("ghv")
}

/// The node executable the launcher starts (`ghv-node ROLE`).
pub fn ghv_node() -> PathBuf {
    bin("ghv-node")
}

/// `ghv-node ROLE` started by hand on `prefix` as the launcher would start it: with the
/// process contract's environment for `role`, the scenario file `scn` and output `out`.
pub fn node_command(
    role: bus_schema::process::Role,
    scn: &Path,
    prefix: &str,
    out: &Path,
) -> Command {
    let s = ghv_flight::scenario::Scenario::load(scn).expect("a valid scenario");
    let env = bus_schema::process::ProcessEnv {
        role,
        prefix: prefix.to_string(),
        mode: s.mode,
        bus_hz: s.rates.bus_hz,
        plant_integration_hz: s.rates.plant_integration_hz,
        ticks: s.ticks(),
        duration_s: s.duration_s,
        scenario: std::fs::canonicalize(scn).expect("the scenario exists"),
        out: out.to_path_buf(),
        schema_version: bus_schema::SCHEMA_VERSION,
        lockstep_timeout_ms: s.failsafe.lockstep_timeout_ms,
        deadline_periods: s.failsafe.deadline_periods,
        recover_periods: s.failsafe.recover_periods,
    };
    let mut c = Command::new(ghv_node());
    c.arg(if role == bus_schema::process::Role::Backup {
        "controller"
    } else {
        role.name()
    });
    c.envs(env.vars());
    c
}

/// A `ghv` command whose nodes are this build's (`GHV_NODE_EXE`).
pub fn ghv_cmd() -> Command {
    let mut c = Command::new(ghv());
    c.env("GHV_NODE_EXE", ghv_node());
    c
}

/// Runs `ghv ARGS` to its end.
pub fn run_ghv(args: &[&str]) -> Output {
    ghv_cmd().args(args).output().expect("ghv starts")
}

/// A fresh, empty folder for one test.
pub fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ghv-e2e-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp folder");
    d
}

/// A path `name` in this test process's folder for `tag` (created, never wiped: tests in
/// one binary share it, each with its own file names).
pub fn scratch(tag: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ghv-e2e-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp folder");
    d.join(name)
}

/// A bus prefix unique to this test process and `tag`, so parallel tests never meet.
pub fn prefix(tag: &str) -> String {
    format!("ghvt{}{tag}", std::process::id())
}

/// A shipped scenario file.
pub fn shipped_scenario(name: &str) -> PathBuf {
    workspace().join("configs/scenarios").join(name)
}

/// The LQR hold (`configs/scenarios/hold_m6.toml`) with another duration and mode,
/// written to `dir/scenario.toml`.
pub fn hold_scenario(dir: &Path, duration_s: f64, mode: &str) -> PathBuf {
    let text = ghv_flight::scenario::HOLD_SCENARIO
        .replace("duration_s = 60.0", &format!("duration_s = {duration_s:?}"))
        .replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""));
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).expect("write the scenario");
    p
}

/// Flies the LQR hold for `duration_s` in lockstep through the process set into
/// `dir/out` (no report) and returns that folder; panics if the flight fails.
pub fn fly_hold(dir: &Path, duration_s: f64, pfx: &str) -> PathBuf {
    let scn = hold_scenario(dir, duration_s, "lockstep");
    let out = dir.join("out");
    let (scn_s, out_s) = (scn.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    let o = run_ghv(&["run", scn_s, "--out", out_s, "--no-report", "--prefix", pfx]);
    assert!(o.status.success(), "{}", text(&o));
    out
}

/// Stdout and stderr of a finished process, for assertion messages.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Sends `sig` to `pid`.
pub fn signal(pid: u32, sig: Sig) {
    ghv_sys::send_signal(pid, sig).expect("the process exists");
}

/// A running `ghv run` whose stderr lines arrive on a channel, killed if the test panics.
pub struct Flight {
    /// The launcher process.
    pub child: Child,
    lines: mpsc::Receiver<String>,
    /// Every line received so far.
    pub seen: Vec<String>,
}

impl Flight {
    /// Starts `ghv run SCENARIO --prefix P --out OUT EXTRA...`.
    pub fn start(scn: &Path, pfx: &str, out: &Path, extra: &[&str]) -> Self {
        let mut child = ghv_cmd()
            .arg("run")
            .arg(scn)
            .args(["--prefix", pfx, "--out"])
            .arg(out)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("ghv starts");
        let (tx, rx) = mpsc::channel();
        let err = child.stderr.take().expect("stderr piped");
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    return;
                }
            }
        });
        Self {
            child,
            lines: rx,
            seen: Vec::new(),
        }
    }

    /// Collects lines until one contains `needle`; panics after `timeout`.
    pub fn wait_line(&mut self, needle: &str, timeout: Duration) {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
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

    /// The pid the launcher reported for `role`.
    pub fn pid_of(&self, role: &str) -> u32 {
        let key = format!("[ghv] started {role} (pid ");
        let l = self
            .seen
            .iter()
            .find(|l| l.contains(&key))
            .unwrap_or_else(|| panic!("no start line for {role}"));
        l[l.find(&key).expect("key") + key.len()..]
            .trim_end_matches(')')
            .parse()
            .expect("a pid")
    }

    /// Waits for the launcher's end; returns its output (stdout, and every stderr line).
    pub fn finish(mut self) -> (std::process::ExitStatus, String) {
        let mut stdout = String::new();
        if let Some(mut o) = self.child.stdout.take() {
            use std::io::Read as _;
            let _ = o.read_to_string(&mut stdout);
        }
        let status = self.child.wait().expect("wait");
        while let Ok(l) = self.lines.recv_timeout(Duration::from_secs(2)) {
            self.seen.push(l);
        }
        (status, format!("{stdout}{}", self.seen.join("\n")))
    }
}

impl Drop for Flight {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Serializes the tests of one test binary that take it: a real-time flight measures its
/// deadlines, and two flights at once on a 2-core machine would measure each other.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Builds the gain schedule at `path` with `ghv design schedule` if it is missing, once per
/// test binary (its tests then share it instead of each building their own).
pub fn ensure_schedule(path: &Path) {
    static BUILT: std::sync::Mutex<bool> = std::sync::Mutex::new(false);
    let mut done = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if *done || path.is_file() {
        *done = true;
        return;
    }
    let o = Command::new(ghv())
        .args(["design", "schedule", "--out"])
        .arg(path)
        .output()
        .expect("ghv starts");
    assert!(o.status.success(), "ghv design schedule: {}", text(&o));
    *done = true;
}

/// A shipped campaign (`configs/campaigns/NAME`) written to `dir/FILE` with its base
/// scenario's path made absolute, `runs` runs, the flights cut to `duration_s` and `extra`
/// top-level lines (e.g. `trace_hz = 10.0`) added.
pub fn shipped_campaign(
    dir: &Path,
    name: &str,
    file: &str,
    runs: u64,
    duration_s: f64,
    extra: &str,
) -> PathBuf {
    let src = workspace().join("configs/campaigns").join(name);
    let mut t = std::fs::read_to_string(&src).expect("a shipped campaign");
    let scn = workspace().join("configs/scenarios");
    let from = "scenario = \"../scenarios/";
    assert!(t.contains(from), "{}: no `{from}`", src.display());
    t = t.replace(from, &format!("scenario = \"{}/", scn.display()));
    let runs_line = t
        .lines()
        .find(|l| l.starts_with("runs = "))
        .expect("a runs line")
        .to_string();
    t = t.replace(
        &runs_line,
        &format!("runs = {runs}\nduration_s = {duration_s:?}\n{extra}"),
    );
    let p = dir.join(file);
    std::fs::write(&p, t).expect("write the campaign");
    p
}

/// Waits until the flight on bus prefix `prefix` publishes a plant state at simulated time
/// `t_s` or later (within `within` of wall time), then sends SIGKILL to `pid`; returns the
/// kill's CLOCK_MONOTONIC stamp and the simulated time it read.
pub fn kill_at_sim_time(prefix: &str, pid: u32, t_s: f64, within: Duration) -> (u64, f64) {
    let bus = bus_transport::Bus::new("test-watcher", prefix).expect("watcher on the bus");
    let states = bus
        .subscriber::<bus_schema::PlantState>()
        .expect("plant state subscriber");
    let end = Instant::now() + within;
    loop {
        assert!(Instant::now() < end, "the flight never reached {t_s} s");
        if let Some(s) = states.latest().expect("plant state") {
            let t = s.sim_time_ns as f64 * 1e-9;
            if t >= t_s {
                signal(pid, Sig::Kill);
                return (ghv_sys::monotonic_ns(), t);
            }
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}
