//! The controller node: hosts the inner-loop controller. Every tick it takes the plant's
//! `Measurement` and the guidance's `InnerLoopRef`, calls `Controller::step` (the same call
//! as the in-process runner) and publishes the `SurfaceCommand` and `ControllerStatus`.
//!
//! A guidance that stops publishing is detected (lockstep: wall timeout; realtime:
//! `deadline_periods` bus periods); the controller then holds the last references and
//! raises a fault.

use crate::node::{
    check_plant, next_measurement, Cadence, Flow, Node, NodeArgs, NodeError, Step, Tick,
    Transition, Watch,
};
use bus_schema::process::Role;
use bus_schema::{fault_code, ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
use bus_transport::{BusError, BusPublisher, BusSubscriber};
use controller::law::Controller;
use ghv_flight::arbiter::Slot;
use ghv_flight::runner::setup_plant;
use ghv_sys::monotonic_ns;
use std::ops::Range;
use std::time::Duration;

struct ControllerNode {
    ctrl: Box<dyn Controller>,
    /// This controller's slot code (`arbitration::PRIMARY` or `BACKUP`).
    slot: u64,
    limits: plant::vehicle::Limits,
    cmd_pub: BusPublisher<SurfaceCommand>,
    status_pub: BusPublisher<ControllerStatus>,
    meas: BusSubscriber<Measurement>,
    refs_sub: BusSubscriber<InnerLoopRef>,
    dt_s: f64,
    bus_ns: u64,
    bus_hz: u32,
    ticks: u64,
    m: Measurement,
    refs: InnerLoopRef,
    /// Lockstep: the tick this controller answers next.
    next: u64,
    lockstep_timeout: Duration,
    plant_timeout: Duration,
    /// Real time: the guidance's references and the plant's measurements.
    guidance: Watch,
    plant: Watch,
    plant_late: bool,
    /// Real time: the newest reference while the guidance is lost (applied on recovery).
    pending_ref: Option<InnerLoopRef>,
    have_ref: bool,
    guidance_lost: bool,
    epoch_ns: u64,
    steps: u64,
    misses: u64,
}

impl ControllerNode {
    /// The reference computed from tick `k` (or later); `None` if the guidance stayed
    /// silent for `timeout` or left.
    fn wait_ref(
        &mut self,
        node: &mut Node,
        k: u64,
        timeout: Duration,
    ) -> Result<Option<InnerLoopRef>, NodeError> {
        match node.wait(&self.refs_sub, 0, timeout, |r| r.source_seq >= k) {
            Err(NodeError::Bus(BusError::PublisherGone { .. })) => Ok(None),
            r => r,
        }
    }

    /// Takes measurement `k` (or later) if it is already queued; true if it was.
    fn measurement_queued(&mut self, k: u64) -> Result<bool, NodeError> {
        if self.m.seq >= k {
            return Ok(true);
        }
        match self.meas.wait_for(Duration::ZERO, |x| x.seq >= k) {
            Ok(Some(x)) => {
                self.m = x;
                Ok(true)
            }
            Ok(None) | Err(BusError::PublisherGone { .. }) => Ok(false),
            Err(e) => Err(e.into()),
        }
    }

    fn measurement(&mut self, node: &mut Node, k: u64) -> Result<(), NodeError> {
        if self.m.seq < k {
            self.m = next_measurement(node, &self.meas, 0, k, self.plant_timeout)?;
        }
        Ok(())
    }

    /// Steps the controller and publishes; `deadline_ns` counts real-time misses.
    fn step_and_publish(
        &mut self,
        node: &mut Node,
        deadline_ns: Option<u64>,
    ) -> Result<(), BusError> {
        let t = monotonic_ns();
        // Standing by: condition on what flew before computing this tick's answer.
        let applied = self.m.applied();
        if self.m.active_slot != self.slot && controller::law::trackable(&applied, &self.limits) {
            self.ctrl.track(&applied);
        }
        let c = self.ctrl.step(&self.m, &self.refs, self.dt_s);
        let mut st = self.ctrl.status();
        let end = monotonic_ns();
        st.loop_time_ns = end - t;
        if let Some(d) = deadline_ns {
            if end > d {
                self.misses += 1;
            }
            st.deadline_misses = self.misses;
        }
        self.cmd_pub.publish(&c)?;
        self.status_pub.publish(&st)?;
        self.steps += 1;
        node.heart.beat(self.m.sim_time_ns)
    }

    fn lose_guidance(&mut self, node: &Node, k: u64) {
        self.guidance_lost = true;
        node.fault(
            k,
            self.m.sim_time_ns,
            fault_code::GUIDANCE_LOST,
            "guidance lost; holding the last references",
        );
    }
}

impl Step for ControllerNode {
    fn lockstep_ticks(&self) -> Range<u64> {
        self.next..self.ticks
    }

    fn lockstep(&mut self, node: &mut Node, i: u64) -> Result<Flow, NodeError> {
        // A reference or measurement newer than `i` already answered this tick.
        if i < self.next {
            return Ok(Flow::Continue);
        }
        let mut k = self.next;
        if !self.guidance_lost {
            // The reference of tick k exists only after measurement k, so waking on the
            // reference alone gives one wake-up per tick; the measurement is queued. Half
            // the plant's timeout each: a lost guidance is declared (and the last
            // reference held) before the plant would blame this controller.
            let half = self.lockstep_timeout / 2;
            let mut r = self.wait_ref(node, k, half)?;
            if r.is_none() && !self.measurement_queued(k)? {
                // The plant is late, not the guidance: wait for it, then give the
                // guidance its time from there.
                self.measurement(node, k)?;
                r = self.wait_ref(node, k, half)?;
            }
            match r {
                Some(r) => {
                    self.refs = r;
                    k = r.source_seq;
                }
                None => self.lose_guidance(node, k),
            }
        }
        // The measurements' wake-ups are left pending on purpose: the reference is what
        // this loop blocks on, and a listener already notified costs the plant's notifier
        // no system call. A later wait on measurements just wakes once early.
        self.measurement(node, k)?;
        self.step_and_publish(node, None)?;
        self.next = self.m.seq + 1;
        Ok(Flow::Continue)
    }

    fn cadence(&self) -> Cadence {
        // The plant's tick k is published at epoch + k * period; run half a period later so
        // the measurement and the guidance's reference (a quarter period after the tick)
        // are both in.
        Cadence {
            name: "controller",
            rate_hz: self.bus_hz,
            first: self.m.seq,
            end: self.ticks,
            epoch_ns: self.epoch_ns,
            phase_ns: self.bus_ns / 2,
        }
    }

    fn realtime(&mut self, node: &mut Node, t: Tick) -> Result<Flow, NodeError> {
        let now = t.now_ns;
        if let Some(x) = self.meas.latest()? {
            self.meas.drain_events()?;
            self.m = x;
            self.plant.fresh(now);
        }
        if let Some(r) = self.refs_sub.latest()? {
            self.refs_sub.drain_events()?;
            self.guidance.fresh(now);
            if self.guidance_lost {
                self.pending_ref = Some(r);
            } else {
                self.refs = r;
                self.have_ref = true;
            }
        }
        if self.guidance.check_recovery(now) == Transition::Recovered {
            self.guidance_lost = false;
            if let Some(r) = self.pending_ref.take() {
                self.refs = r;
            }
            node.fault(
                t.j,
                self.m.sim_time_ns,
                fault_code::GUIDANCE_RECOVERED,
                &format!(
                    "guidance recovered: on time for {} periods; its references apply again",
                    node.scn.failsafe.recover_periods
                ),
            );
        }
        let allowed = u64::from(node.scn.failsafe.deadline_periods) * self.bus_ns;
        check_plant(
            &self.meas,
            self.plant.silent_ns(now) > allowed,
            &mut self.plant_late,
            t.j,
            node.scn.failsafe.deadline_periods,
        )?;
        if self.guidance.check_loss(now) == Transition::Lost {
            self.lose_guidance(node, t.j);
        }
        if !self.have_ref && !self.guidance_lost {
            // Nothing to track yet (first period); the plant holds trim meanwhile.
            return Ok(Flow::Continue);
        }
        self.step_and_publish(node, Some(t.deadline_ns + self.bus_ns))?;
        Ok(Flow::Continue)
    }
}

/// Runs the controller node of the contract's slot (`GHV_SLOT`) with the slot's built-in
/// controller.
pub fn run(args: &NodeArgs) -> Result<(), NodeError> {
    run_with(args, |scn, nominal| {
        let (slot, section) = match args.role() {
            Role::Backup => (
                scn.backup().ok_or_else(|| {
                    NodeError::Config(
                        "GHV_SLOT=backup: the scenario has no [backup_controller]".into(),
                    )
                })?,
                "backup controller",
            ),
            _ => (scn.controller(), "controller"),
        };
        slot.builtin(section)
            .map_err(|e| NodeError::Config(e.to_string()))?
            .build(nominal)
            .map_err(|e| NodeError::Setup(e.to_string()))
    })
}

/// Runs the controller node of the contract's slot around the controller `build` makes
/// from the scenario and the nominal plant: the same ports, heartbeats, lockstep and
/// real-time loops, failsafe and shutdown for every law (`ghv_bus_native` hosts a Python
/// `step` this way).
pub fn run_with(
    args: &NodeArgs,
    build: impl FnOnce(
        &ghv_flight::scenario::Scenario,
        &plant::Plant,
    ) -> Result<Box<dyn Controller>, NodeError>,
) -> Result<(), NodeError> {
    let role = args.role();
    let (Some(cmd_spec), Some(status_spec)) = (role.command_service(), role.status_service())
    else {
        return Err(NodeError::Config(format!(
            "GHV_ROLE: a controller node cannot fill the {} slot",
            role.label()
        )));
    };
    let mut node = Node::open(args)?;
    let scn = node.scn.clone();
    let s = setup_plant(&scn).map_err(|e| NodeError::Setup(e.to_string()))?;
    let ctrl = build(&scn, &s.nominal)?;
    // The command publisher first: a second controller must be refused before it does
    // anything else.
    let cmd_pub = node.bus.publisher_on::<SurfaceCommand>(&cmd_spec)?;
    let status_pub = node.bus.publisher_on::<ControllerStatus>(&status_spec)?;
    let meas = node.bus.subscriber::<Measurement>()?;
    let refs_sub = node.bus.subscriber::<InnerLoopRef>()?;
    node.ready()?;
    tracing::info!(
        "ready: controller {}, {:?}, prefix {}",
        ctrl.name(),
        scn.mode,
        args.prefix()
    );
    // The plant is the clock: wait for its first tick for as long as the start may take.
    let first = node.wait_first(&meas)?;
    let lockstep_timeout = Duration::from_millis(scn.failsafe.lockstep_timeout_ms);
    let bus_ns = s.plant.bus_period_ns();
    let watch = || {
        Watch::new(
            bus_ns,
            scn.failsafe.deadline_periods,
            scn.failsafe.recover_periods,
            monotonic_ns(),
        )
    };
    let mut c = ControllerNode {
        ctrl,
        slot: if role == Role::Backup {
            Slot::Backup.code()
        } else {
            Slot::Primary.code()
        },
        limits: s.plant.plant().vehicle.limits,
        cmd_pub,
        status_pub,
        meas,
        refs_sub,
        dt_s: bus_ns as f64 * 1e-9,
        bus_ns,
        bus_hz: scn.rates.bus_hz,
        ticks: scn.ticks(),
        m: first,
        refs: InnerLoopRef::default(),
        next: first.seq,
        lockstep_timeout,
        plant_timeout: lockstep_timeout * 10,
        guidance: watch(),
        plant: watch(),
        plant_late: false,
        pending_ref: None,
        have_ref: false,
        guidance_lost: false,
        epoch_ns: first.mono_ns.saturating_sub(first.sim_time_ns),
        steps: 0,
        misses: 0,
    };
    let out = node.run(&mut c)?;
    node.finish(c.ctrl.status().sim_time_ns, &out)?;
    tracing::info!(
        "done: {} control steps{}",
        c.steps,
        if c.guidance_lost {
            " (guidance was lost)"
        } else {
            ""
        }
    );
    if out.interrupted {
        return Err(NodeError::Interrupted);
    }
    Ok(())
}
