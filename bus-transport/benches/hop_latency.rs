//! Per-hop latency of the bus vs. bare iceoryx2, measured in the same run.
//!
//! `cargo bench -p bus-schema --bench hop_latency -- [--rounds N] [--blocks B] [--warmup W]`
//!
//! Two processes play ping-pong. One hop = from the publisher's CLOCK_MONOTONIC stamp
//! (taken just before loaning the sample) to the subscriber holding the received sample
//! after its listener woke it. CLOCK_MONOTONIC is system-wide, so both directions are
//! measured one-way without clock sync: the leader records B→A hops, the follower A→B
//! hops and hands them back in a file.
//!
//! * `bare`: raw iceoryx2 publish-subscribe + event, 16-byte payload, default QoS.
//! * `ours`: `bus_transport::Bus` publisher/subscriber with the 264-byte `PlantState`.
//!
//! Every round plays one bare and then one bus-schema ping-pong between the same two
//! processes, so bursts of background load (2-core machine, shared with builds) hit both
//! variants alike; each block uses a fresh follower process and fresh services.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use bus_schema::PlantState;
use bus_transport::iceoryx2::config::Config;
use bus_transport::iceoryx2::prelude::*;
use bus_transport::isolated_config;
use bus_transport::Bus;
use ghv_sys::monotonic_ns;

/// iceoryx2 file prefix of the benchmark (fixed, so no per-run leftovers accumulate).
const IOX_PREFIX: &str = "ghvbench_";
/// Sequence number that tells the follower to stop.
const STOP: u64 = u64::MAX;
/// How long any single wait may take before the benchmark gives up.
const WAIT: Duration = Duration::from_secs(2);

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Minimal payload of the bare variant: sequence and publish stamp.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("ghvbench.BarePing")]
#[repr(C)]
struct BarePing {
    seq: u64,
    mono_ns: u64,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Mode {
    Bare,
    Ours,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Bare => "bare",
            Mode::Ours => "ours",
        }
    }
}

/// One side of the ping-pong: send a ping with `seq`, receive the peer's message, and
/// report the receive hop in ns.
trait Endpoint {
    fn send(&self, seq: u64) -> Res<()>;
    /// Blocks until a message arrives; returns (seq, hop_ns).
    fn recv(&self) -> Res<(u64, u64)>;
}

struct BareEnd {
    publisher: bus_transport::iceoryx2::port::publisher::Publisher<ipc::Service, BarePing, ()>,
    notifier: bus_transport::iceoryx2::port::notifier::Notifier<ipc::Service>,
    subscriber: bus_transport::iceoryx2::port::subscriber::Subscriber<ipc::Service, BarePing, ()>,
    listener: bus_transport::iceoryx2::port::listener::Listener<ipc::Service>,
    _node: Node<ipc::Service>,
}

impl BareEnd {
    fn new(config: &Config, tx: &str, rx: &str) -> Res<Self> {
        let node = NodeBuilder::new()
            .config(config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()?;
        let tx_name = ServiceName::new(tx)?;
        let rx_name = ServiceName::new(rx)?;
        // Default QoS on purpose: this is the reference "bare" iceoryx2 hop.
        let tx_ps = node
            .service_builder(&tx_name)
            .publish_subscribe::<BarePing>()
            .open_or_create()?;
        let rx_ps = node
            .service_builder(&rx_name)
            .publish_subscribe::<BarePing>()
            .open_or_create()?;
        let tx_ev = node.service_builder(&tx_name).event().open_or_create()?;
        let rx_ev = node.service_builder(&rx_name).event().open_or_create()?;
        Ok(Self {
            publisher: tx_ps.publisher_builder().create()?,
            notifier: tx_ev.notifier_builder().create()?,
            listener: rx_ev.listener_builder().create()?,
            subscriber: rx_ps.subscriber_builder().create()?,
            _node: node,
        })
    }
}

impl Endpoint for BareEnd {
    fn send(&self, seq: u64) -> Res<()> {
        let stamp = monotonic_ns();
        let s = self.publisher.loan_uninit()?;
        let n = s
            .write_payload(BarePing {
                seq,
                mono_ns: stamp,
            })
            .send()?;
        if n == 0 {
            return Err(format!("bare: ping {seq} reached no subscriber").into());
        }
        self.notifier.notify()?;
        Ok(())
    }

    fn recv(&self) -> Res<(u64, u64)> {
        let deadline = std::time::Instant::now() + WAIT;
        loop {
            if let Some(s) = self.subscriber.receive()? {
                let now = monotonic_ns();
                return Ok((s.seq, now.saturating_sub(s.mono_ns)));
            }
            // timed_wait may return early with 0 events (a notification whose event bits
            // an earlier drain already consumed), so only the clock decides "timeout".
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Err("bare: peer went silent".into());
            }
            self.listener.timed_wait(|_| {}, left)?;
        }
    }
}

struct OursEnd {
    publisher: bus_transport::BusPublisher<PlantState>,
    subscriber: bus_transport::BusSubscriber<PlantState>,
    _bus_tx: Bus,
    _bus_rx: Bus,
}

impl OursEnd {
    fn new(config: &Config, tx_prefix: &str, rx_prefix: &str) -> Res<Self> {
        // Two prefixes give two PlantState services, one per direction.
        let bus_tx = Bus::with_config("bench_tx", tx_prefix, config)?;
        let bus_rx = Bus::with_config("bench_rx", rx_prefix, config)?;
        Ok(Self {
            publisher: bus_tx.publisher::<PlantState>()?,
            subscriber: bus_rx.subscriber::<PlantState>()?,
            _bus_tx: bus_tx,
            _bus_rx: bus_rx,
        })
    }
}

impl Endpoint for OursEnd {
    fn send(&self, seq: u64) -> Res<()> {
        let s = PlantState {
            seq,
            alt_ft: 80_000.0,
            mach: 6.0,
            ..Default::default()
        };
        let p = self.publisher.publish(&s)?;
        if p.receivers == 0 {
            return Err(format!("ours: {seq} reached no subscriber").into());
        }
        Ok(())
    }

    fn recv(&self) -> Res<(u64, u64)> {
        let s = self
            .subscriber
            .recv_timeout(WAIT)?
            .ok_or("ours: peer went silent")?;
        let now = monotonic_ns();
        Ok((s.seq, now.saturating_sub(s.mono_ns)))
    }
}

fn endpoint(mode: Mode, config: &Config, tx: &str, rx: &str) -> Res<Box<dyn Endpoint>> {
    Ok(match mode {
        Mode::Bare => Box::new(BareEnd::new(
            config,
            &format!("{tx}/bare"),
            &format!("{rx}/bare"),
        )?),
        Mode::Ours => Box::new(OursEnd::new(config, tx, rx)?),
    })
}

/// The two variants, in the order they are played within every round.
const VARIANTS: [Mode; 2] = [Mode::Bare, Mode::Ours];

fn endpoints(config: &Config, tx: &str, rx: &str) -> Res<Vec<Box<dyn Endpoint>>> {
    VARIANTS
        .iter()
        .map(|&m| endpoint(m, config, tx, rx))
        .collect()
}

fn follower(ping: &str, pong: &str, out: &Path) -> Res<()> {
    let config = isolated_config(IOX_PREFIX)?;
    let ends = endpoints(&config, pong, ping)?;
    println!("FOLLOWER_READY");
    std::io::stdout().flush()?;
    let mut hops: Vec<Vec<u64>> = vec![Vec::with_capacity(1 << 17); VARIANTS.len()];
    'rounds: loop {
        for (i, end) in ends.iter().enumerate() {
            let (seq, hop) = end.recv()?;
            if seq == STOP {
                break 'rounds;
            }
            hops[i].push(hop);
            end.send(seq)?;
        }
    }
    let mut f = std::io::BufWriter::new(std::fs::File::create(out)?);
    for (i, v) in hops.iter().enumerate() {
        for h in v {
            writeln!(f, "{} {h}", VARIANTS[i].as_str())?;
        }
    }
    f.flush()?;
    Ok(())
}

/// Runs one block with a fresh follower process: every round plays one bare ping-pong and
/// then one bus-schema ping-pong, so background load hits both variants alike. Returns
/// the hops of both directions after warm-up, per variant.
fn block(block_no: usize, rounds: usize, warmup: usize) -> Res<[Vec<u64>; 2]> {
    let config = isolated_config(IOX_PREFIX)?;
    let tag = format!("hb{}x{}", std::process::id(), block_no);
    let (ping, pong) = (format!("{tag}a"), format!("{tag}b"));
    // Leader ports exist before the follower starts, so its first pong finds a subscriber.
    let ends = endpoints(&config, &ping, &pong)?;
    let out = std::env::temp_dir().join(format!("{tag}.hops"));
    let mut child = Command::new(std::env::current_exe()?)
        .args([
            "--role", "follower", "--ping", &ping, "--pong", &pong, "--out",
        ])
        .arg(&out)
        .stdout(Stdio::piped())
        .spawn()?;
    let stdout = child.stdout.take().ok_or("no child stdout")?;
    let mut ready = false;
    for line in BufReader::new(stdout).lines() {
        if line?.contains("FOLLOWER_READY") {
            ready = true;
            break;
        }
    }
    if !ready {
        return Err("follower did not start".into());
    }
    let mut result: [Vec<u64>; 2] = [
        Vec::with_capacity(2 * rounds),
        Vec::with_capacity(2 * rounds),
    ];
    for seq in 0..(warmup + rounds) as u64 {
        for (i, end) in ends.iter().enumerate() {
            end.send(seq)?;
            let (got, hop) = end.recv()?;
            if got != seq {
                return Err(
                    format!("{}: expected pong {seq}, got {got}", VARIANTS[i].as_str()).into(),
                );
            }
            if seq as usize >= warmup {
                result[i].push(hop);
            }
        }
    }
    ends[0].send(STOP)?;
    let status = child.wait()?;
    if !status.success() {
        return Err(format!("follower failed: {status}").into());
    }
    let text = std::fs::read_to_string(&out)?;
    std::fs::remove_file(&out).ok();
    let mut seen = [0usize; 2];
    for line in text.lines() {
        let (m, v) = line.split_once(' ').ok_or("bad hop line")?;
        let i = VARIANTS
            .iter()
            .position(|x| x.as_str() == m)
            .ok_or("bad variant")?;
        seen[i] += 1;
        if seen[i] > warmup {
            result[i].push(v.parse()?);
        }
    }
    Ok(result)
}

struct Stats {
    n: usize,
    p50: u64,
    p99: u64,
    p999: u64,
    max: u64,
    mean: f64,
}

fn stats(mut v: Vec<u64>) -> Stats {
    v.sort_unstable();
    let q = |p: f64| v[((v.len() as f64 - 1.0) * p).round() as usize];
    Stats {
        n: v.len(),
        p50: q(0.5),
        p99: q(0.99),
        p999: q(0.999),
        max: v[v.len() - 1],
        mean: v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64,
    }
}

fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1000.0)
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    if get("--role").as_deref() == Some("follower") {
        let out = PathBuf::from(get("--out").ok_or("--out")?);
        return follower(
            &get("--ping").ok_or("--ping")?,
            &get("--pong").ok_or("--pong")?,
            &out,
        );
    }
    let rounds: usize = get("--rounds").map_or(Ok(20_000), |s| s.parse())?;
    let blocks: usize = get("--blocks").map_or(Ok(5), |s| s.parse())?;
    let warmup: usize = get("--warmup").map_or(Ok(1_000), |s| s.parse())?;
    if rounds == 0 || blocks == 0 {
        return Err("--rounds and --blocks must be > 0".into());
    }

    let (mut bare, mut ours) = (Vec::new(), Vec::new());
    for b in 0..blocks {
        let [hb, ho] = block(b, rounds, warmup)?;
        bare.extend(hb);
        ours.extend(ho);
        eprintln!("block {}/{blocks} done", b + 1);
    }
    let (b, o) = (stats(bare), stats(ours));
    println!("hop latency, publish stamp -> subscriber woke and holds the sample (µs)");
    println!("rounds/block {rounds}, blocks {blocks}, warm-up {warmup}/block, both directions\n");
    println!("| variant | payload | hops | p50 | p99 | p99.9 | max | mean |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    for (name, payload, s) in [
        ("bare iceoryx2 event + pub/sub", "16 B", &b),
        ("bus-schema transport", "PlantState 264 B", &o),
    ] {
        println!(
            "| {name} | {payload} | {} | {} | {} | {} | {} | {:.1} |",
            s.n,
            us(s.p50),
            us(s.p99),
            us(s.p999),
            us(s.max),
            s.mean / 1000.0
        );
    }
    let r = |a: u64, b: u64| a as f64 / b.max(1) as f64;
    println!(
        "| ratio ours/bare | | | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
        r(o.p50, b.p50),
        r(o.p99, b.p99),
        r(o.p999, b.p999),
        r(o.max, b.max),
        o.mean / b.mean.max(1.0)
    );
    Ok(())
}
