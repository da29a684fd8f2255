//! The live view (`ghv run --live`, `ghv replay --live`) against an independent client of
//! the Foxglove WebSocket protocol (`tests/live/client.py`, written from the protocol's
//! specification): what a viewer receives equals the log, byte for byte; a viewer that
//! stops reading stalls nothing.

use ghv_e2e::{hold_scenario, prefix, tmp, Flight};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The URL a `... live view: ws://ADDR ...` line names.
fn url_in(lines: &[String]) -> String {
    let l = lines
        .iter()
        .find(|l| l.contains("live view: ws://"))
        .expect("a live view line");
    let at = l.find("ws://").expect("ws://");
    l[at..].split_whitespace().next().expect("url").to_string()
}

fn client(url: &str, topics: &str, out: &Path, extra: &[&str]) -> Child {
    Command::new("python3")
        .arg(ghv_e2e::workspace().join("tests/live/client.py"))
        .args([url, topics])
        .arg(out)
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 starts")
}

fn wait(mut c: Child, within: Duration) -> String {
    let end = Instant::now() + within;
    loop {
        if let Some(st) = c.try_wait().expect("wait") {
            let mut err = String::new();
            if let Some(mut e) = c.stderr.take() {
                use std::io::Read as _;
                let _ = e.read_to_string(&mut err);
            }
            assert!(st.success(), "the live client failed: {err}");
            return err;
        }
        if Instant::now() > end {
            let _ = c.kill();
            panic!("the live client did not end within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Every message of the log by topic, in file order: (log time, data). Several messages
/// of one topic may share a log time (the Log lines of one tick).
fn log_messages(log: &Path) -> BTreeMap<String, Vec<(u64, Vec<u8>)>> {
    let (channels, msgs) = recorder::tools::messages(log).expect("the log reads");
    let topic: BTreeMap<u16, String> = channels.into_iter().map(|c| (c.id, c.topic)).collect();
    let mut out: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    for (t, ch, data) in msgs {
        out.entry(topic[&ch].clone()).or_default().push((t, data));
    }
    out
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Checks what the client received on `topic` against the log: every message is one of
/// the log's messages of that log time, byte for byte, and they arrive in the log's order;
/// returns how many arrived.
fn check_equal(
    got: &serde_json::Value,
    log: &BTreeMap<String, Vec<(u64, Vec<u8>)>>,
    topic: &str,
) -> usize {
    let rx = got["messages"][topic]
        .as_array()
        .expect("messages of the topic");
    let want = &log[topic];
    // Received messages are a subsequence of the log's (a viewer may join late).
    let mut at = 0;
    for m in rx {
        let t = m[0].as_u64().expect("time");
        let data = m[1].as_str().expect("hex");
        let found = want[at..]
            .iter()
            .position(|(wt, wd)| *wt == t && hex(wd) == data)
            .unwrap_or_else(|| {
                panic!("{topic}: message at log time {t} is not the log's next one")
            });
        at += found + 1;
    }
    rx.len()
}

#[test]
fn a_real_time_flight_is_served_live_and_a_viewer_receives_what_the_log_holds() {
    let _serial = ghv_e2e::serial();
    let d = tmp("live-rt");
    let scn = hold_scenario(&d, 12.0, "realtime");
    let out = d.join("out");
    let mut f = Flight::start(&scn, &prefix("livert"), &out, &["--live", "127.0.0.1:0"]);
    f.wait_line("live view: ws://", Duration::from_secs(60));
    let url = url_in(&f.seen);
    let got_path = d.join("client.json");
    let c = client(&url, "/plant_state,/tf,/vehicle_model", &got_path, &[]);
    let (status, all) = f.finish();
    assert!(status.success(), "{all}");
    wait(c, Duration::from_secs(30));
    let got: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&got_path).unwrap()).unwrap();
    assert_eq!(got["server_info"]["op"], "serverInfo");
    assert!(got["server_info"]["capabilities"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c == "time"));
    let log = log_messages(&out.join("run.mcap"));
    let n_state = check_equal(&got, &log, "/plant_state");
    let n_tf = check_equal(&got, &log, "/tf");
    // Written once, at the start, before the viewer joined: served on subscribing.
    assert_eq!(
        check_equal(&got, &log, "/vehicle_model"),
        1,
        "the vehicle model"
    );
    let total = log["/plant_state"].len();
    // The client connects within the first second or two of a 12 s flight.
    assert!(
        n_state * 10 >= total * 7 && n_tf * 10 >= total * 7,
        "received {n_state} plant states and {n_tf} transforms of {total}"
    );
    // Decoded with the advertised schema alone: the fields are the log's (a message's log
    // time is the epoch plus its simulated time).
    let epoch = recorder::tools::convention(&out.join("run.mcap"))
        .unwrap()
        .epoch_ns();
    let states: Vec<bus_schema::PlantState> =
        recorder::tools::read_payloads(&out.join("run.mcap")).unwrap();
    let by_t: BTreeMap<u64, &bus_schema::PlantState> =
        states.iter().map(|s| (epoch + s.sim_time_ns, s)).collect();
    for m in got["messages"]["/plant_state"].as_array().unwrap() {
        let t = m[0].as_u64().unwrap();
        let alt = m[2]["alt_ft"].as_f64().expect("alt_ft decoded");
        assert_eq!(alt, by_t[&t].alt_ft, "alt_ft at {t}");
    }
    // The time frames are on the log's clock: its wall-clock start plus the simulated time
    // flown (12 s), never 1970 nor the bare simulated time.
    let newest = got["newest_time_ns"].as_u64().unwrap();
    assert!(epoch > 1_700_000_000_000_000_000, "epoch {epoch}");
    assert!(
        got["time_frames"].as_u64().unwrap() > 0
            && (10_000_000_000..=12_000_000_000).contains(&(newest - epoch)),
        "newest time frame {newest}, epoch {epoch}"
    );
    println!(
        "live: {n_state} plant states and {n_tf} transforms of {total} received, equal to the log"
    );
}

#[test]
fn a_viewer_that_stops_reading_stalls_nothing_and_loses_only_its_own_frames() {
    let _serial = ghv_e2e::serial();
    let d = tmp("live-stall");
    let scn = hold_scenario(&d, 12.0, "realtime");
    // This VM stalls whole for up to ~100 ms now and then (BENCHMARKS.md, issue 4); a
    // 30 ms deadline would make the verdict about the VM, not about the viewer.
    let text = std::fs::read_to_string(&scn)
        .unwrap()
        .replace("deadline_periods = 3", "deadline_periods = 20");
    std::fs::write(&scn, text).unwrap();
    let out = d.join("out");
    let mut f = Flight::start(&scn, &prefix("livestall"), &out, &["--live", "127.0.0.1:0"]);
    f.wait_line("live view: ws://", Duration::from_secs(60));
    let url = url_in(&f.seen);
    // Every topic, then it stops reading after 200 messages and holds the socket open.
    let topics =
        "/plant_state,/tf,/measurement,/surface_cmd,/controller_status,/inner_ref,/location";
    let stalled = client(
        &url,
        topics,
        &d.join("stalled.json"),
        &["--stop-after", "200"],
    );
    let t0 = Instant::now();
    let (status, all) = f.finish();
    let wall = t0.elapsed().as_secs_f64();
    let _ = wait(stalled, Duration::from_secs(30));
    assert!(status.success(), "{all}");
    assert!(all.contains("pass criteria: PASS"), "{all}");
    assert!(
        all.contains(", 0 samples missed"),
        "the log lost nothing: {all}"
    );
    assert!(wall < 12.0 + 10.0, "the flight took {wall:.1} s wall");
    let line = all
        .lines()
        .find(|l| l.contains("frames dropped by viewers"))
        .expect("the live view's drop line");
    println!("{line}");
    // The viewer did fall behind (its 16 KiB receive buffer and the server's 1 MiB are
    // full within seconds): it lost frames, the log lost none.
    let before = line.split(" frames dropped by viewers").next().unwrap();
    let n: u64 = before
        .rsplit(' ')
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("a count in {line}"));
    assert!(n > 0, "the stalled viewer lost no frame: {line}");
}

#[test]
fn a_replay_serves_every_channel_of_the_log_on_the_recorded_clock() {
    let _serial = ghv_e2e::serial();
    let d = tmp("live-replay");
    let out = ghv_e2e::fly_hold(&d, 5.0, &prefix("liverec"));
    let log = out.join("run.mcap");
    let mut replay = ghv_e2e::ghv_cmd()
        .arg("replay")
        .arg(&log)
        .args(["--speed", "2", "--prefix", &prefix("livereplay")])
        .args(["--live", "127.0.0.1:0", "--live-wait-s", "3"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    {
        use std::io::BufRead as _;
        let mut r = std::io::BufReader::new(replay.stdout.as_mut().unwrap());
        r.read_line(&mut first).unwrap();
    }
    let url = url_in(&[first.clone()]);
    let got_path = d.join("client.json");
    let c = client(&url, "/plant_state,/log,/vehicle_model", &got_path, &[]);
    let t0 = Instant::now();
    let st = replay.wait().unwrap();
    let wall = t0.elapsed().as_secs_f64();
    assert!(st.success());
    wait(c, Duration::from_secs(30));
    let got: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&got_path).unwrap()).unwrap();
    let msgs = log_messages(&log);
    // Subscribed before the replay started: every message of these topics, equal.
    for t in ["/plant_state", "/log", "/vehicle_model"] {
        let n = check_equal(&got, &msgs, t);
        assert_eq!(n, msgs[t].len(), "{t}");
    }
    // 5 s of flight at 2x: about 2.5 s after the 3 s wait.
    assert!(wall >= 3.0 + 2.0, "replayed in {wall:.2} s");
    let advertised = got["channels"].as_object().unwrap().len();
    assert_eq!(
        advertised,
        msgs.len(),
        "every channel of the log is advertised"
    );
}

/// VmRSS of `pid`, kB.
fn rss_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS")
}

fn abuse(url: &str, args: &[&str]) -> serde_json::Value {
    let o = Command::new("python3")
        .arg(ghv_e2e::workspace().join("tests/live/abuse.py"))
        .arg(url)
        .args(args)
        .output()
        .expect("python3 starts");
    assert!(
        o.status.success(),
        "abuse.py {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().last().unwrap()).unwrap()
}

#[test]
fn abusive_viewers_are_refused_with_a_reason_and_the_recorder_stays_small() {
    let _serial = ghv_e2e::serial();
    let d = tmp("live-abuse");
    let scn = hold_scenario(&d, 20.0, "realtime");
    let text = std::fs::read_to_string(&scn)
        .unwrap()
        .replace("deadline_periods = 3", "deadline_periods = 20");
    std::fs::write(&scn, text).unwrap();
    let out = d.join("out");
    let mut f = Flight::start(&scn, &prefix("liveabuse"), &out, &["--live", "127.0.0.1:0"]);
    f.wait_line("live view: ws://", Duration::from_secs(60));
    f.wait_line("clock started", Duration::from_secs(60));
    let url = url_in(&f.seen);
    let rec = f.pid_of("recorder");
    std::thread::sleep(Duration::from_secs(2));
    let before = rss_kb(rec);
    // A 16 MB client frame: refused with 1009 and the limit.
    let big = abuse(&url, &["big", "16777216"]);
    assert_eq!(big["code"], 1009, "{big}");
    assert!(
        big["reason"]
            .as_str()
            .unwrap()
            .contains("at most 65536 bytes"),
        "{big}"
    );
    // 64 connections at once: at most 8 served, the rest closed with 1013 and why, while
    // they are held open.
    let mut many = Command::new("python3")
        .arg(ghv_e2e::workspace().join("tests/live/abuse.py"))
        .args([url.as_str(), "many", "64", "4"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let during = rss_kb(rec);
    let mut text = String::new();
    use std::io::Read as _;
    many.stdout
        .take()
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    assert!(many.wait().unwrap().success());
    let m: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    let refused = m["refused"].as_array().unwrap();
    assert_eq!(m["served"].as_u64().unwrap(), 8, "{m}");
    assert_eq!(refused.len(), 56, "{m}");
    assert!(
        refused
            .iter()
            .all(|r| r[0] == 1013 && r[1].as_str().unwrap().contains("at most 8")),
        "{m}"
    );
    let (status, all) = f.finish();
    assert!(status.success(), "{all}");
    assert!(all.contains(", 0 samples missed"), "{all}");
    let grew_mb = (during as f64 - before as f64) / 1024.0;
    println!("recorder RSS {before} kB before the abuse, {during} kB during (+{grew_mb:.1} MB)");
    assert!(
        grew_mb < 20.0,
        "the recorder grew {grew_mb:.1} MB under abuse"
    );
}
