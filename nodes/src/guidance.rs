//! The guidance node: steps the guidance law on the plant's `Measurement` (the same
//! `Guidance::step` as the in-process runner) and publishes the `InnerLoopRef` every bus
//! tick and the `GuidanceCommand` at the guidance rate.

use crate::node::{
    check_plant, next_measurement, Cadence, Flow, Node, NodeArgs, NodeError, Step, Tick, Watch,
};
use bus_schema::services::GUIDANCE_RATE_HZ;
use bus_schema::{GuidanceCommand, InnerLoopRef, Measurement};
use bus_transport::{BusError, BusPublisher, BusSubscriber};
use ghv_flight::runner::{build_guidance, setup_plant};
use guidance::Guidance;
use std::ops::Range;
use std::time::Duration;

struct GuidanceNode {
    law: Box<dyn Guidance>,
    meas: BusSubscriber<Measurement>,
    ref_pub: BusPublisher<InnerLoopRef>,
    cmd_pub: BusPublisher<GuidanceCommand>,
    /// Guidance commands go out at the (slower) guidance rate, every `cmd_every` ticks.
    cmd_every: u64,
    dt_s: f64,
    ticks: u64,
    m: Measurement,
    plant_timeout: Duration,
    plant: Watch,
    plant_late: bool,
    epoch_ns: u64,
    bus_hz: u32,
    steps: u64,
    stepped: Option<u64>,
}

impl GuidanceNode {
    fn step_and_publish(&mut self, node: &mut Node) -> Result<(), BusError> {
        let (c, r) = self.law.step(&self.m, self.dt_s);
        self.ref_pub.publish(&r)?;
        if self.m.seq.is_multiple_of(self.cmd_every) {
            self.cmd_pub.publish(&c)?;
        }
        self.steps += 1;
        node.heart.beat(self.m.sim_time_ns)
    }
}

impl Step for GuidanceNode {
    fn lockstep_ticks(&self) -> Range<u64> {
        self.m.seq..self.ticks
    }

    fn lockstep(&mut self, node: &mut Node, k: u64) -> Result<Flow, NodeError> {
        if self.m.seq < k {
            self.m = next_measurement(node, &self.meas, self.m.sim_time_ns, k, self.plant_timeout)?;
        }
        // A measurement newer than `k` answers the ticks up to its own, once.
        if self.stepped == Some(self.m.seq) {
            return Ok(Flow::Continue);
        }
        self.stepped = Some(self.m.seq);
        self.step_and_publish(node)?;
        Ok(Flow::Continue)
    }

    fn cadence(&self) -> Cadence {
        // A quarter period after the plant's tick: the measurement is in, and the
        // controller (half a period after the tick) finds this reference.
        let period = 1_000_000_000 / u64::from(self.bus_hz);
        Cadence {
            name: "guidance",
            rate_hz: self.bus_hz,
            first: self.m.seq,
            end: self.ticks,
            epoch_ns: self.epoch_ns,
            phase_ns: period / 4,
        }
    }

    fn realtime(&mut self, node: &mut Node, t: Tick) -> Result<Flow, NodeError> {
        if let Some(x) = self.meas.latest()? {
            self.meas.drain_events()?;
            self.m = x;
            self.plant.fresh(t.now_ns);
        }
        let late = self.plant.silent_ns(t.now_ns) > self.plant_allowed_ns(node);
        check_plant(
            &self.meas,
            late,
            &mut self.plant_late,
            t.j,
            node.scn.failsafe.deadline_periods,
        )?;
        self.step_and_publish(node)?;
        Ok(Flow::Continue)
    }
}

impl GuidanceNode {
    fn plant_allowed_ns(&self, node: &Node) -> u64 {
        u64::from(node.scn.failsafe.deadline_periods) * 1_000_000_000 / u64::from(self.bus_hz)
    }
}

/// Runs the guidance node.
pub fn run(args: &NodeArgs) -> Result<(), NodeError> {
    let mut node = Node::open(args)?;
    let scn = node.scn.clone();
    // The plant model only for the trim the outer loops start from; no controller here.
    let s = setup_plant(&scn).map_err(|e| NodeError::Setup(e.to_string()))?;
    let law = build_guidance(&scn, &s.plant).map_err(|e| NodeError::Config(e.to_string()))?;
    let ref_pub = node.bus.publisher::<InnerLoopRef>()?;
    let cmd_pub = node.bus.publisher::<GuidanceCommand>()?;
    let meas = node.bus.subscriber::<Measurement>()?;
    node.ready()?;
    tracing::info!("ready: {:?}, prefix {}", scn.mode, args.prefix());
    let first = node.wait_first(&meas)?;
    let mut g = GuidanceNode {
        law,
        meas,
        ref_pub,
        cmd_pub,
        cmd_every: u64::from((scn.rates.bus_hz / GUIDANCE_RATE_HZ).max(1)),
        dt_s: s.plant.bus_period_ns() as f64 * 1e-9,
        ticks: scn.ticks(),
        m: first,
        plant_timeout: Duration::from_millis(scn.failsafe.lockstep_timeout_ms) * 10,
        plant: Watch::new(
            s.plant.bus_period_ns(),
            scn.failsafe.deadline_periods,
            scn.failsafe.recover_periods,
            ghv_sys::monotonic_ns(),
        ),
        plant_late: false,
        epoch_ns: first.mono_ns.saturating_sub(first.sim_time_ns),
        bus_hz: scn.rates.bus_hz,
        steps: 0,
        stepped: None,
    };
    let out = node.run(&mut g)?;
    node.finish(g.m.sim_time_ns, &out)?;
    tracing::info!("done: {} guidance steps", g.steps);
    if out.interrupted {
        return Err(NodeError::Interrupted);
    }
    Ok(())
}
