//! The plant's side of a hot standby: both controllers' command and status ports, their
//! supervision (lost, rejoined), operator requests, and the [`Arbiter`] between them. The
//! plant node asks it for each tick's command and publishes its verdict (`Arbitration`).

use crate::node::{Node, NodeError, Watch, REJOIN_WAIT};
use bus_schema::services::{
    CONTROLLER_STATUS, CONTROLLER_STATUS_BACKUP, SURFACE_CMD, SURFACE_CMD_BACKUP,
};
use bus_schema::{
    arbitration, fault_code, Arbitration, ControllerStatus, SurfaceCommand, SwitchRequest,
};
use bus_transport::{Bus, BusError, BusPublisher, BusSubscriber};
use ghv_flight::arbiter::{describe, Answer, Arbiter, Decision, Slot};
use ghv_flight::runner::arbitration_of;
use std::time::Duration;

/// One controller slot as the plant sees it.
struct SlotPorts {
    cmd: BusSubscriber<SurfaceCommand>,
    status: BusSubscriber<ControllerStatus>,
    /// Lockstep: lost (killed, timed out); real time: see `watch`.
    lost: bool,
    /// Lockstep: consecutive answers of a lost slot, towards rejoining.
    streak: u32,
    watch: Watch,
    latest: Option<(SurfaceCommand, ControllerStatus)>,
}

impl SlotPorts {
    fn open(bus: &Bus, slot: Slot, watch: Watch) -> Result<Self, BusError> {
        let (c, s) = match slot {
            Slot::Primary => (SURFACE_CMD, CONTROLLER_STATUS),
            Slot::Backup => (SURFACE_CMD_BACKUP, CONTROLLER_STATUS_BACKUP),
        };
        Ok(Self {
            cmd: bus.subscriber_on::<SurfaceCommand>(&c)?,
            status: bus.subscriber_on::<ControllerStatus>(&s)?,
            lost: false,
            streak: 0,
            watch,
            latest: None,
        })
    }

    /// Lockstep: the slot's command and status for tick `k`, `None` if it did not answer
    /// in `timeout` (or its publisher is gone).
    fn answer(
        &mut self,
        node: &mut Node,
        k: u64,
        sim_ns: u64,
        timeout: Duration,
    ) -> Result<Option<(SurfaceCommand, ControllerStatus)>, NodeError> {
        let c = match node.wait(&self.cmd, sim_ns, timeout, |c| c.plant_seq == k) {
            Ok(Some(c)) => c,
            Ok(None) | Err(NodeError::Bus(BusError::PublisherGone { .. })) => return Ok(None),
            Err(e) => return Err(e),
        };
        // The status follows its command at once; a controller without one (an external
        // peer may leave it out) is judged by its command alone.
        let st = match node.wait(&self.status, sim_ns, Duration::from_millis(20), |s| {
            s.plant_seq == k
        }) {
            Ok(Some(s)) => s,
            Ok(None) | Err(NodeError::Bus(BusError::PublisherGone { .. })) => ControllerStatus {
                plant_seq: k,
                ..Default::default()
            },
            Err(e) => return Err(e),
        };
        Ok(Some((c, st)))
    }
}

/// What the plant applies at a real-time tick with a standby.
pub(crate) enum Verdict {
    /// The chosen controller's command.
    Fly(SurfaceCommand),
    /// No healthy controller: the failsafe's input.
    Failsafe,
    /// No controller has answered yet (the first ticks): the plant's trim, no failsafe.
    NotYet,
}

/// Both slots, the arbiter, the operator's requests and the verdict publisher.
pub(crate) struct Slots {
    primary: SlotPorts,
    backup: SlotPorts,
    pub arbiter: Arbiter,
    requests: BusSubscriber<SwitchRequest>,
    arb_pub: BusPublisher<Arbitration>,
    last_request: (u64, u64),
    rejoin_after: u32,
    /// Real time: how long a slot may be silent, ns.
    deadline_ns: u64,
}

impl Slots {
    /// Opens every port (before the plant's RUNNING heartbeat, like every other port).
    pub fn open(
        bus: &Bus,
        arbiter: Arbiter,
        watch: Watch,
        rejoin_after: u32,
    ) -> Result<Self, BusError> {
        Ok(Self {
            primary: SlotPorts::open(bus, Slot::Primary, watch)?,
            backup: SlotPorts::open(bus, Slot::Backup, watch)?,
            arbiter,
            requests: bus.subscriber::<SwitchRequest>()?,
            arb_pub: bus.publisher::<Arbitration>()?,
            last_request: (0, arbitration::RESULT_NONE),
            rejoin_after: rejoin_after.max(1),
            deadline_ns: watch.allowed_ns(),
        })
    }

    /// The clock starts now (`now_ns`): both slots' real-time silence counts from here.
    pub fn start_clock(&mut self, now_ns: u64) {
        self.primary.watch.fresh(now_ns);
        self.backup.watch.fresh(now_ns);
    }

    fn slot_mut(&mut self, s: Slot) -> &mut SlotPorts {
        match s {
            Slot::Primary => &mut self.primary,
            Slot::Backup => &mut self.backup,
        }
    }

    /// The newest operator request, if one arrived.
    fn request(&mut self) -> Result<Option<(u64, Slot)>, BusError> {
        let mut last = None;
        while let Some(r) = self.requests.try_recv()? {
            if let Some(s) = Slot::from_code(r.target_slot) {
                last = Some((r.request_id, s));
            }
        }
        self.requests.drain_events()?;
        Ok(last)
    }

    /// Lockstep: waits for both slots' answers to tick `k`, decides, and returns the
    /// command to apply (`None`: the failsafe).
    pub fn lockstep(
        &mut self,
        node: &mut Node,
        k: u64,
        sim_ns: u64,
        timeout: Duration,
    ) -> Result<Option<SurfaceCommand>, NodeError> {
        let mut answers = [Answer::Lost, Answer::Lost];
        for (i, s) in [Slot::Primary, Slot::Backup].into_iter().enumerate() {
            let p = self.slot_mut(s);
            let wait = if !p.lost {
                timeout
            } else if p.cmd.publisher_count() > 0 {
                REJOIN_WAIT
            } else {
                Duration::ZERO
            };
            let a = if wait.is_zero() {
                None
            } else {
                p.answer(node, k, sim_ns, wait)?
            };
            answers[i] = self.note(node, s, k, sim_ns, a);
        }
        self.decide(node, k, sim_ns, answers)
    }

    /// Tracks a slot's loss and rejoining from this tick's answer (lockstep).
    fn note(
        &mut self,
        node: &Node,
        s: Slot,
        k: u64,
        sim_ns: u64,
        a: Option<(SurfaceCommand, ControllerStatus)>,
    ) -> Answer {
        let rejoin_after = self.rejoin_after;
        let p = self.slot_mut(s);
        match a {
            Some((c, st)) if !p.lost => Answer::Command(c, st),
            Some((c, st)) => {
                p.streak += 1;
                if p.streak < rejoin_after {
                    return Answer::Lost;
                }
                p.lost = false;
                p.streak = 0;
                node.fault(
                    k,
                    sim_ns,
                    fault_code::CONTROLLER_REJOINED,
                    &format!("{} controller answers again; it stands by", s.name()),
                );
                Answer::Command(c, st)
            }
            None => {
                if !p.lost {
                    p.lost = true;
                    node.fault(
                        k,
                        sim_ns,
                        fault_code::CONTROLLER_LOST,
                        &format!("{} controller lost: no answer to tick {k}", s.name()),
                    );
                }
                p.streak = 0;
                Answer::Lost
            }
        }
    }

    /// Real time, every integration step: takes each slot's newest command and status.
    pub fn poll(&mut self, now_ns: u64) -> Result<(), BusError> {
        for p in [&mut self.primary, &mut self.backup] {
            if let Some(c) = p.cmd.latest()? {
                p.cmd.drain_events()?;
                let st = match p.status.latest()? {
                    Some(s) => s,
                    None => p.latest.map_or_else(ControllerStatus::default, |l| l.1),
                };
                p.status.drain_events()?;
                p.latest = Some((c, st));
                p.watch.fresh(now_ns);
            }
        }
        Ok(())
    }

    /// The active slot's newest command (real time, between decisions).
    pub fn active_latest(&self) -> Option<SurfaceCommand> {
        let p = match self.arbiter.active() {
            Slot::Primary => &self.primary,
            Slot::Backup => &self.backup,
        };
        if p.watch.is_lost() {
            return None;
        }
        p.latest.map(|l| l.0)
    }

    /// Real time, once per bus tick: supervises both slots and decides. Before the active
    /// slot's first command (the controllers answer half a period after the plant's first
    /// tick, one on another host later still) nothing is decided while its deadline runs:
    /// the plant holds its trim, as it does without a standby, and the start is no
    /// failsafe. A standby that answers first is no reason to switch.
    pub fn realtime(
        &mut self,
        node: &mut Node,
        k: u64,
        sim_ns: u64,
        now_ns: u64,
    ) -> Result<Verdict, NodeError> {
        let active = match self.arbiter.active() {
            Slot::Primary => &self.primary,
            Slot::Backup => &self.backup,
        };
        let first_pending = active.latest.is_none() && !active.watch.is_lost();
        if first_pending && active.watch.silent_ns(now_ns) <= self.deadline_ns {
            self.arb_pub.publish(&Arbitration {
                seq: k,
                sim_time_ns: sim_ns,
                active_slot: self.arbiter.active().code(),
                reason: arbitration::REASON_START,
                primary_state: self.arbiter.state_of(Slot::Primary),
                backup_state: self.arbiter.state_of(Slot::Backup),
                request_id: self.last_request.0,
                request_result: self.last_request.1,
                ..Default::default()
            })?;
            return Ok(Verdict::NotYet);
        }
        let mut answers = [Answer::Lost, Answer::Lost];
        for (i, s) in [Slot::Primary, Slot::Backup].into_iter().enumerate() {
            let p = self.slot_mut(s);
            if p.watch.check_recovery(now_ns) == crate::node::Transition::Recovered {
                node.fault(
                    k,
                    sim_ns,
                    fault_code::CONTROLLER_REJOINED,
                    &format!("{} controller on time again; it stands by", s.name()),
                );
            }
            let p = self.slot_mut(s);
            if p.watch.check_loss(now_ns) == crate::node::Transition::Lost {
                node.fault(
                    k,
                    sim_ns,
                    fault_code::CONTROLLER_LOST,
                    &format!(
                        "{} controller lost: silent for {} periods",
                        s.name(),
                        node.scn.failsafe.deadline_periods
                    ),
                );
            }
            let p = self.slot_mut(s);
            answers[i] = match (p.watch.is_lost(), p.latest) {
                (false, Some((c, st))) => Answer::Command(c, st),
                _ => Answer::Lost,
            };
        }
        Ok(match self.decide(node, k, sim_ns, answers)? {
            Some(c) => Verdict::Fly(c),
            None => Verdict::Failsafe,
        })
    }

    fn decide(
        &mut self,
        node: &mut Node,
        k: u64,
        sim_ns: u64,
        answers: [Answer; 2],
    ) -> Result<Option<SurfaceCommand>, NodeError> {
        let req = self.request()?;
        let d: Decision = self
            .arbiter
            .decide(k, sim_ns, answers[0], answers[1], req.map(|r| r.1));
        if let Some(s) = &d.switch {
            node.fault(k, sim_ns, fault_code::CONTROLLER_SWITCHED, &describe(s));
        }
        if let Some((to, why)) = d.skipped {
            node.fault(
                k,
                sim_ns,
                fault_code::SWITCH_REFUSED,
                &format!(
                    "scheduled switch to {} at t = {:.2} s not made: {why}",
                    to.name(),
                    sim_ns as f64 * 1e-9
                ),
            );
        }
        if let Some((id, target)) = req {
            let result = match (&d.switch, d.refused) {
                (Some(_), _) => arbitration::RESULT_DONE,
                (None, Some("already active")) => arbitration::RESULT_ALREADY_ACTIVE,
                _ => arbitration::RESULT_REFUSED,
            };
            if let Some(why) = d.refused {
                node.fault(
                    k,
                    sim_ns,
                    fault_code::SWITCH_REFUSED,
                    &format!("switch to {} refused: {why}", target.name()),
                );
            }
            self.last_request = (id, result);
        }
        let mut a = arbitration_of(&self.arbiter, &d, k, sim_ns);
        a.request_id = self.last_request.0;
        a.request_result = self.last_request.1;
        self.arb_pub.publish(&a)?;
        Ok(d.command)
    }
}
