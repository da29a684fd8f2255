//! `ghv replay LOG.mcap [--speed X] [--prefix P]`: republishes a recorded flight's
//! measurements, inner-loop references and guidance commands on the bus, on the recorded
//! clock, so any controller can be re-run open-loop against it (and its new commands
//! recorded by a `ghv-node recorder` on the same prefix, for comparison).

use anyhow::{anyhow, bail, Result};
use bus_schema::{BusPayload, GuidanceCommand, InnerLoopRef, Measurement};
use bus_transport::Bus;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Arguments of `ghv replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// Recorded MCAP log.
    pub log: PathBuf,
    /// Playback speed relative to the recorded clock (2 = twice as fast).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// iceoryx2 service prefix to publish on.
    #[arg(long, default_value = bus_schema::services::DEFAULT_PREFIX)]
    pub prefix: String,
    /// Also serve every channel of the log, on the same clock, over the Foxglove WebSocket
    /// protocol on ADDR (default 127.0.0.1:8765).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = recorder::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// With --live: wait this long for a viewer to connect before the replay starts, s.
    #[arg(long, default_value_t = 0.0)]
    pub live_wait_s: f64,
}

/// One sample to republish, in time order.
enum Sample {
    Meas(Measurement),
    Ref(InnerLoopRef),
    Cmd(GuidanceCommand),
}

impl Sample {
    fn time_ns(&self) -> u64 {
        match self {
            Sample::Meas(m) => m.sim_time_ns(),
            Sample::Ref(r) => r.sim_time_ns(),
            Sample::Cmd(c) => c.sim_time_ns(),
        }
    }
}

/// Runs `ghv replay`.
pub fn run(a: &ReplayArgs) -> Result<()> {
    if let Err(e) = bus_schema::services::check_prefix(&a.prefix) {
        bail!("--prefix {:?}: {e}", a.prefix);
    }
    // Bounded: a wait of `recorded / speed` must stay a representable duration, and a
    // replay slower than 1/1000 or faster than 10,000 times the recorded clock is no replay.
    if !(a.speed.is_finite() && (1e-3..=1e4).contains(&a.speed)) {
        bail!("--speed {}: must be within [0.001, 10000]", a.speed);
    }
    let meas = recorder::tools::read_payloads::<Measurement>(&a.log).map_err(|e| anyhow!(e))?;
    if meas.is_empty() {
        bail!("{}: no /measurement samples to replay", a.log.display());
    }
    let refs = recorder::tools::read_payloads::<InnerLoopRef>(&a.log).map_err(|e| anyhow!(e))?;
    let cmds = recorder::tools::read_payloads::<GuidanceCommand>(&a.log).map_err(|e| anyhow!(e))?;
    let mut all: Vec<Sample> = meas.into_iter().map(Sample::Meas).collect();
    all.extend(refs.into_iter().map(Sample::Ref));
    all.extend(cmds.into_iter().map(Sample::Cmd));
    // Stable: at equal times guidance samples stay after the measurement they answered.
    all.sort_by_key(Sample::time_ns);
    let bus = Bus::new(
        &bus_transport::node_name("ghv-replay", &a.prefix),
        &a.prefix,
    )
    .map_err(|e| anyhow!("{e}"))?;
    let p_meas = bus.publisher::<Measurement>().map_err(|e| anyhow!("{e}"))?;
    let p_ref = bus
        .publisher::<InnerLoopRef>()
        .map_err(|e| anyhow!("{e}"))?;
    let p_cmd = bus
        .publisher::<GuidanceCommand>()
        .map_err(|e| anyhow!("{e}"))?;
    let t0_ns = all[0].time_ns();
    let live = match &a.live {
        Some(addr) => Some(serve_log(a, addr)?),
        None => None,
    };
    // The live view sends the log's own times (a real date since issue 28, simulated time
    // in older logs), paced on the same clock as the samples republished below.
    let t0_log_ns = recorder::tools::convention(&a.log)
        .map_err(|e| anyhow!(e))?
        .epoch_ns()
        .saturating_add(t0_ns);
    let start = Instant::now();
    let live_thread = live.map(|(server, msgs)| {
        let speed = a.speed;
        std::thread::spawn(move || {
            for (t, ch, data) in &msgs {
                let due =
                    Duration::from_secs_f64(t.saturating_sub(t0_log_ns) as f64 * 1e-9 / speed);
                if let Some(wait) = due.checked_sub(start.elapsed()) {
                    std::thread::sleep(wait);
                }
                server.send(*ch, *t, data);
            }
            let (dropped, viewer_dropped) = server.shutdown();
            (msgs.len(), dropped, viewer_dropped)
        })
    });
    let mut counts = [0u64; 3];
    for s in &all {
        let due = Duration::from_secs_f64((s.time_ns() - t0_ns) as f64 * 1e-9 / a.speed);
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        match s {
            Sample::Meas(m) => {
                p_meas.publish(m).map_err(|e| anyhow!("{e}"))?;
                counts[0] += 1;
            }
            Sample::Ref(r) => {
                p_ref.publish(r).map_err(|e| anyhow!("{e}"))?;
                counts[1] += 1;
            }
            Sample::Cmd(c) => {
                p_cmd.publish(c).map_err(|e| anyhow!("{e}"))?;
                counts[2] += 1;
            }
        }
    }
    outln!(
        "replayed {} measurements, {} inner-loop references, {} guidance commands from {} at {}x in {:.2} s on prefix {}",
        counts[0],
        counts[1],
        counts[2],
        a.log.display(),
        a.speed,
        start.elapsed().as_secs_f64(),
        a.prefix
    );
    if let Some(t) = live_thread {
        let (n, dropped, viewer_dropped) = t
            .join()
            .map_err(|_| anyhow!("the live view thread failed"))?;
        outln!(
            "live view: {n} messages served, {dropped} dropped from its queue, {viewer_dropped} frames dropped by viewers that did not keep up"
        );
    }
    Ok(())
}

/// The live server for `--live`, with the log's channels declared, once a viewer had
/// `--live-wait-s` to connect; and every message of the log in time order.
fn serve_log(
    a: &ReplayArgs,
    addr: &str,
) -> Result<(recorder::live::LiveServer, Vec<recorder::tools::LogMessage>)> {
    if !(a.live_wait_s.is_finite() && (0.0..=3600.0).contains(&a.live_wait_s)) {
        bail!(
            "--live-wait-s: must be in [0, 3600] s, got {}",
            a.live_wait_s
        );
    }
    let (channels, msgs) = recorder::tools::messages(&a.log).map_err(|e| anyhow!(e))?;
    let start_ns = msgs.first().map_or(0, |m| m.0);
    let server =
        recorder::live::LiveServer::bind(addr, start_ns).map_err(|e| anyhow!("--live: {e}"))?;
    for c in channels {
        server.add_channel(c);
    }
    outln!(
        "live view: ws://{} (Foxglove: Open connection, Foxglove WebSocket)",
        server.local_addr()
    );
    std::thread::sleep(Duration::from_secs_f64(a.live_wait_s));
    Ok((server, msgs))
}
