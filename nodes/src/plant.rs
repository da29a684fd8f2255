//! The plant node: integrates the vehicle, publishes `PlantState` and `Measurement` every
//! bus tick, applies the surface commands, supervises the controller and applies the
//! failsafe.
//!
//! Lockstep: publish tick k, wait (listener wake-ups) for the `SurfaceCommand` with
//! `plant_seq == k`, advance to k+1: the same calls as [`ghv_flight::runner::run_in_process`].
//! Realtime: a 1 kHz (configurable) integration loop on absolute deadlines that samples and
//! holds the newest command and publishes every `integration_hz / bus_hz` steps.

use crate::node::{
    Cadence, Flow, Node, NodeArgs, NodeError, Step, Tick, Transition, Watch, REJOIN_WAIT,
};
use crate::standby::{Slots, Verdict};
use bus_schema::{fault_code, role};
use bus_schema::{Heartbeat, Measurement, PlantState, SurfaceCommand};
use bus_transport::{BusError, BusPublisher, BusSubscriber, RecorderGate};
use ghv_flight::arbiter::Arbiter;
use ghv_flight::failsafe::failsafe_input;
use ghv_flight::runner::{setup_plant, PlantSetup};
use ghv_flight::scenario::{FailsafePolicy, Mode, Scenario};
use ghv_sys::monotonic_ns;
use plant::eom::Input;
use plant::sim::PlantStepper;
use std::ops::Range;
use std::time::{Duration, Instant};

struct PlantNode {
    s: PlantSetup,
    state_pub: BusPublisher<PlantState>,
    meas_pub: BusPublisher<Measurement>,
    /// The controller's commands (without a standby).
    cmd: Option<BusSubscriber<SurfaceCommand>>,
    /// With a standby: both controllers and the arbiter.
    standby: Option<Slots>,
    gate: Option<RecorderGate>,
    policy: FailsafePolicy,
    timeout: Duration,
    ticks: u64,
    /// `history.csv`, streamed while flying (with `--out`).
    history: Option<ghv_flight::history::Stream>,
    /// The newest state kept, and how many were.
    last: Option<PlantState>,
    kept: u64,
    /// A state was non-finite.
    non_finite: bool,
    /// Tick at which the controller was first lost.
    lost_at: Option<u64>,
    /// Lockstep without a standby: the controller is lost now, and how many ticks in a
    /// row it answered since (taken back at `recover_periods`; 0 latches the loss).
    lost: bool,
    answered_while_lost: u32,
    recover_periods: u32,
    failsafe_u: Input,
    /// Wall time spent integrating (lockstep), ns: the rest of the run is the bus.
    integrate_ns: u64,
    /// Real time: one integration step per deadline.
    rt: Option<Realtime>,
}

/// The real-time loop's state: a stepper at the integration rate, the held command and
/// the controller's supervision.
struct Realtime {
    st: PlantStepper,
    rate_hz: u32,
    substeps: u64,
    held: Input,
    controller: Watch,
    in_failsafe: bool,
}

fn input_of(c: &SurfaceCommand) -> Input {
    [
        c.aileron_deg,
        c.elevator_deg,
        c.rudder_deg,
        c.equivalence_ratio,
    ]
}

impl PlantNode {
    fn publish_tick(&mut self, truth: &PlantState) -> Result<(), BusError> {
        let mut m = self.s.sensors.measure(truth);
        if let Some(sb) = &self.standby {
            // The standby learns from it that it does not fly, and what did.
            m.active_slot = sb.arbiter.active().code();
        }
        // Measurement first: it is what the peers wait for.
        self.meas_pub.publish(&m)?;
        self.state_pub.publish(truth)?;
        Ok(())
    }

    fn failsafe_input(&self, held: &Input) -> Input {
        failsafe_input(self.policy, &self.s.trim_input, held)
    }

    /// Lockstep: the recorder must keep up, or it is declared lost and the run goes on
    /// unrecorded.
    fn wait_for_recorder(&mut self, node: &Node, truth: &PlantState) -> Result<(), BusError> {
        if let Some(g) = self.gate.as_mut() {
            if !g.wait_room(truth.seq, self.timeout)? {
                node.fault(
                    truth.seq,
                    truth.sim_time_ns,
                    fault_code::RECORDER_LOST,
                    "recorder stopped acknowledging; running on unrecorded",
                );
                self.gate = None;
            }
        }
        Ok(())
    }

    /// The final state has no command to answer; telemetry only (for the recorder).
    fn publish_last(&mut self) -> Result<(), BusError> {
        let last = match &self.rt {
            Some(r) => {
                let mut l = r.st.truth();
                l.seq = r.st.seq() / r.substeps;
                l
            }
            None => self.s.plant.truth(),
        };
        self.state_pub.publish(&last)?;
        self.keep(last);
        Ok(())
    }

    /// One state of the history (each tick's, and the final one).
    fn keep(&mut self, h: PlantState) {
        self.non_finite |= h.state_vector().iter().any(|v| !v.is_finite());
        self.last = Some(h);
        self.kept += 1;
        if let Some(w) = self.history.as_mut() {
            w.push(h);
        }
    }
}

impl Step for PlantNode {
    fn lockstep_ticks(&self) -> Range<u64> {
        0..self.ticks
    }

    fn lockstep(&mut self, node: &mut Node, _k: u64) -> Result<Flow, NodeError> {
        let truth = self.s.plant.truth();
        let k = truth.seq;
        self.wait_for_recorder(node, &truth)?;
        self.publish_tick(&truth)?;
        self.keep(truth);
        node.heart.beat(truth.sim_time_ns)?;
        if let Some(sb) = self.standby.as_mut() {
            match sb.lockstep(node, k, truth.sim_time_ns, self.timeout)? {
                Some(c) => self.s.plant.advance(&c),
                None => {
                    if self.lost_at.is_none() {
                        self.lost_at = Some(k);
                        self.failsafe_u = self.failsafe_input(self.s.plant.applied());
                        node.fault(
                            k,
                            truth.sim_time_ns,
                            fault_code::CONTROLLER_LOST,
                            &format!("no healthy controller: {}", self.policy.name()),
                        );
                    }
                    let u = self.failsafe_u;
                    self.s.plant.advance_input(&u);
                }
            }
            return Ok(Flow::Continue);
        }
        let cmd = self
            .cmd
            .as_ref()
            .expect("a plant without a standby subscribes its controller");
        if !self.lost {
            let why = match node.wait(cmd, truth.sim_time_ns, self.timeout, |c| c.plant_seq == k) {
                Ok(Some(c)) => {
                    let t = monotonic_ns();
                    self.s.plant.advance(&c);
                    self.integrate_ns += monotonic_ns() - t;
                    return Ok(Flow::Continue);
                }
                Ok(None) => format!("no cmd in {} ms", self.timeout.as_millis()),
                Err(NodeError::Bus(BusError::PublisherGone { how, .. })) => how.to_string(),
                Err(e) => return Err(e),
            };
            self.failsafe_u = self.failsafe_input(self.s.plant.applied());
            self.lost = true;
            self.answered_while_lost = 0;
            self.lost_at.get_or_insert(k);
            node.fault(
                k,
                truth.sim_time_ns,
                fault_code::CONTROLLER_LOST,
                &format!("controller lost: {why}; {}", self.policy.name()),
            );
        } else if self.recover_periods > 0 && cmd.publisher_count() > 0 {
            // A lost controller that answers again (it was late, or stalled and resumed)
            // is taken back after `recover_periods` answered ticks, as in real time; the
            // failsafe flies until then.
            match node.wait(cmd, truth.sim_time_ns, REJOIN_WAIT, |c| c.plant_seq == k) {
                Ok(Some(c)) => {
                    self.answered_while_lost += 1;
                    if self.answered_while_lost >= self.recover_periods {
                        self.lost = false;
                        node.fault(
                            k,
                            truth.sim_time_ns,
                            fault_code::CONTROLLER_RECOVERED,
                            &format!(
                                "controller recovered: answered {} ticks in a row; its commands apply again",
                                self.recover_periods
                            ),
                        );
                        self.s.plant.advance(&c);
                        return Ok(Flow::Continue);
                    }
                }
                Ok(None) | Err(NodeError::Bus(BusError::PublisherGone { .. })) => {
                    self.answered_while_lost = 0;
                }
                Err(e) => return Err(e),
            }
        }
        let u = self.failsafe_u;
        self.s.plant.advance_input(&u);
        Ok(Flow::Continue)
    }

    fn cadence(&self) -> Cadence {
        let r = self.rt.as_ref().expect("real-time state");
        Cadence {
            name: "plant integration",
            rate_hz: r.rate_hz,
            first: 0,
            end: self.ticks * r.substeps,
            // A little in the future so tick 0 is on time too.
            epoch_ns: monotonic_ns() + 2_000_000,
            phase_ns: 0,
        }
    }

    fn realtime(&mut self, node: &mut Node, t: Tick) -> Result<Flow, NodeError> {
        let now = t.now_ns;
        let (substeps, tick_start) = {
            let r = self.rt.as_ref().expect("real-time state");
            (r.substeps, t.j.is_multiple_of(r.substeps))
        };
        let k = t.j / substeps;
        if tick_start {
            let mut truth = self.rt.as_ref().expect("real-time state").st.truth();
            truth.seq = k;
            self.publish_tick(&truth)?;
            self.keep(truth);
            node.heart.beat(truth.sim_time_ns)?;
        }
        if let Some(sb) = self.standby.as_mut() {
            sb.poll(now)?;
            let r = self.rt.as_mut().expect("real-time state");
            let sim_ns = r.st.sim_time_ns();
            let decided = if tick_start {
                sb.realtime(node, k, sim_ns, now)?
            } else {
                match sb.active_latest() {
                    Some(c) => Verdict::Fly(c),
                    None => Verdict::NotYet,
                }
            };
            match decided {
                Verdict::Fly(c) => {
                    r.held = input_of(&c);
                    r.in_failsafe = false;
                }
                Verdict::NotYet => {}
                Verdict::Failsafe if tick_start && !r.in_failsafe => {
                    r.in_failsafe = true;
                    self.lost_at.get_or_insert(k);
                    let held = r.held;
                    self.failsafe_u = failsafe_input(self.policy, &self.s.trim_input, &held);
                }
                Verdict::Failsafe => {}
            }
            let u = if r.in_failsafe {
                self.failsafe_u
            } else {
                r.held
            };
            r.st.advance_input(&u);
            return Ok(Flow::Continue);
        }
        let r = self.rt.as_mut().expect("real-time state");
        let cmd = self
            .cmd
            .as_ref()
            .expect("a plant without a standby subscribes its controller");
        if let Some(c) = cmd.latest()? {
            cmd.drain_events()?;
            r.held = input_of(&c);
            r.controller.fresh(now);
        }
        let sim_ns = r.st.sim_time_ns();
        if tick_start && r.controller.check_recovery(now) == Transition::Recovered {
            r.in_failsafe = false;
            node.fault(
                k,
                sim_ns,
                fault_code::CONTROLLER_RECOVERED,
                &format!(
                    "controller recovered: on time for {} periods; its commands apply again",
                    node.scn.failsafe.recover_periods
                ),
            );
        }
        if r.controller.check_loss(now) == Transition::Lost {
            r.in_failsafe = true;
            let held = r.held;
            self.failsafe_u = failsafe_input(self.policy, &self.s.trim_input, &held);
            self.lost_at.get_or_insert(k);
            node.fault(
                k,
                sim_ns,
                fault_code::CONTROLLER_LOST,
                &format!(
                    "controller lost ({} periods): {}",
                    node.scn.failsafe.deadline_periods,
                    self.policy.name()
                ),
            );
        }
        let r = self.rt.as_mut().expect("real-time state");
        let u = if r.in_failsafe {
            self.failsafe_u
        } else {
            r.held
        };
        r.st.advance_input(&u);
        Ok(Flow::Continue)
    }
}

/// Runs the plant node.
pub fn run(args: &NodeArgs) -> Result<(), NodeError> {
    let mut node = Node::open(args)?;
    let scn = node.scn.clone();
    let s = setup_plant(&scn).map_err(|e| NodeError::Setup(e.to_string()))?;
    let state_pub = node.bus.publisher::<PlantState>()?;
    let meas_pub = node.bus.publisher::<Measurement>()?;
    let watch = Watch::new(
        s.plant.bus_period_ns(),
        scn.failsafe.deadline_periods,
        scn.failsafe.recover_periods,
        monotonic_ns() + 2_000_000,
    );
    let (cmd, mut standby) = match scn.backup() {
        None => (Some(node.bus.subscriber::<SurfaceCommand>()?), None),
        Some(_) => {
            let arbiter =
                Arbiter::new(scn.switching.health(), scn.rates.bus_hz, scn.events.clone());
            let rejoin = scn.failsafe.recover_periods.max(1);
            (None, Some(Slots::open(&node.bus, arbiter, watch, rejoin)?))
        }
    };
    // Subscribed before the RUNNING heartbeat, like every other port.
    let gate = if args.recorder {
        Some(RecorderGate::new(&node.bus)?)
    } else {
        None
    };
    wait_for_start(&mut node, args, standby.is_some())?;
    tracing::info!("clock started");
    if let Some(sb) = standby.as_mut() {
        // Silence is counted from the clock's start (its first deadline, 2 ms on), not
        // from when the ports opened: the start barrier may take seconds.
        sb.start_clock(monotonic_ns() + 2_000_000);
    }
    let trim_u = s.trim_input;
    let rt = realtime(&scn, &s, trim_u)?;
    let mut p = PlantNode {
        history: open_history(args)?,
        last: None,
        kept: 0,
        non_finite: false,
        s,
        state_pub,
        meas_pub,
        cmd,
        standby,
        gate,
        policy: scn.failsafe.policy,
        timeout: Duration::from_millis(scn.failsafe.lockstep_timeout_ms),
        ticks: scn.ticks(),
        lost_at: None,
        lost: false,
        answered_while_lost: 0,
        recover_periods: scn.failsafe.recover_periods,
        failsafe_u: trim_u,
        integrate_ns: 0,
        rt,
    };
    let t0 = Instant::now();
    let out = node.run(&mut p)?;
    p.publish_last()?;
    let wall = t0.elapsed().as_secs_f64();
    let sim_ns = p.last.map_or(0, |h| h.sim_time_ns);
    // STOPPING right after the last tick: the launcher times the flight by it.
    node.finish(sim_ns, &out)?;
    if p.lost_at.is_some() {
        // Release what a killed controller left behind so the next run starts clean.
        crate::node::cleanup(&node.bus);
    }
    summarize(&p, &node, wall);
    if let Some(w) = p.history.take() {
        let path = w.finish().map_err(|err| NodeError::Io {
            path: "history.csv".to_string(),
            err,
        })?;
        tracing::info!("history: {}", path.display());
    }
    if p.non_finite {
        return Err(NodeError::PeerLost(
            "the plant state became non-finite".to_string(),
        ));
    }
    if out.interrupted {
        return Err(NodeError::Interrupted);
    }
    Ok(())
}

/// The start barrier: RUNNING, then wait for the peers the clock needs (the controllers,
/// the guidance, and the launcher when it starts the clock).
fn wait_for_start(node: &mut Node, args: &NodeArgs, standby: bool) -> Result<(), NodeError> {
    let scn = &node.scn;
    let ready = format!(
        "ready: scenario {}, {:?}, {} ticks at {} Hz (integration {} Hz), prefix {}",
        scn.name,
        scn.mode,
        scn.ticks(),
        scn.rates.bus_hz,
        scn.rates.plant_integration_hz,
        args.prefix()
    );
    // Dropped once the run starts: nobody would drain its listener afterwards.
    let hb_sub = node.bus.subscriber::<Heartbeat>()?;
    node.ready()?;
    tracing::info!("{ready}");
    let mut need = vec![role::CONTROLLER, role::GUIDANCE];
    if standby {
        need.push(role::CONTROLLER_BACKUP);
    }
    if args.wait_start {
        need.push(role::SUPERVISOR);
    }
    node.wait_roles(&hb_sub, need)?;
    Ok(())
}

/// The real-time integration state (`None` in lockstep).
fn realtime(scn: &Scenario, s: &PlantSetup, trim_u: Input) -> Result<Option<Realtime>, NodeError> {
    let ihz = scn.rates.plant_integration_hz;
    Ok(match scn.mode {
        Mode::Lockstep => None,
        // One integration step per wall deadline: a stepper whose "bus" is the integration
        // rate runs exactly the same RK4 steps as the lockstep one, one at a time.
        Mode::Realtime => Some(Realtime {
            st: PlantStepper::new(s.plant.plant().clone(), *s.plant.state(), trim_u, ihz, ihz)
                .map_err(|e| NodeError::Setup(e.to_string()))?,
            rate_hz: ihz,
            substeps: u64::from(ihz / scn.rates.bus_hz),
            held: trim_u,
            controller: Watch::new(
                s.plant.bus_period_ns(),
                scn.failsafe.deadline_periods,
                scn.failsafe.recover_periods,
                // Counted from the first deadline, 2 ms after the epoch is taken.
                monotonic_ns() + 2_000_000,
            ),
            in_failsafe: false,
        }),
    })
}

/// The streamed `history.csv` in the output folder, if the node has one.
fn open_history(args: &NodeArgs) -> Result<Option<ghv_flight::history::Stream>, NodeError> {
    let dir = args.out();
    Ok(Some(ghv_flight::history::Stream::create(dir).map_err(
        |err| NodeError::Io {
            path: dir.join("history.csv.partial").display().to_string(),
            err,
        },
    )?))
}

/// The end-of-run lines: ticks, speed, the failsafe and where a lockstep tick went.
fn summarize(p: &PlantNode, node: &Node, wall: f64) {
    let sim_s = p.last.map_or(0.0, |h| h.sim_time_ns as f64 * 1e-9);
    tracing::info!(
        "done: {} ticks, {:.2} s simulated in {:.3} s wall ({:.1}x real time){}",
        p.kept.saturating_sub(1),
        sim_s,
        wall,
        sim_s / wall.max(1e-9),
        match p.lost_at {
            Some(k) => format!(
                "; controller lost at tick {k}, failsafe {} engaged",
                p.policy.name()
            ),
            None => String::new(),
        }
    );
    if node.scn.mode == Mode::Lockstep {
        let i = p.integrate_ns as f64 * 1e-9;
        // Where a lockstep tick goes: the plant's own integration, the rest is the bus and
        // the peers.
        tracing::info!(
            "lockstep: integration {i:.3} s ({:.0} % of the wall time), bus and peers {:.3} s",
            100.0 * i / wall.max(1e-9),
            (wall - i).max(0.0)
        );
    }
}
