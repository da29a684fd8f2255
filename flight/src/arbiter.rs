//! Which controller flies: the hot-standby arbiter. Plain code, no IPC: the plant node and
//! the in-process runner call the same `decide` every tick, so a lockstep history with a
//! standby is the same in both.
//!
//! Two slots, the primary (`[controller]`) and the standby (`[backup_controller]`), answer
//! every tick. The arbiter applies the active slot's command and switches when
//! - the active slot is lost (no answer: killed, stalled past the deadline) or unhealthy
//!   (non-finite command or health `FAILED`, schedule clamped when the policy says so,
//!   saturated for longer than the policy allows) and the other one is healthy;
//! - a scheduled event (`[[events]] t_s, switch_to`) falls due;
//! - an operator asks (`ghv ctl switch`), refused with a reason when the target is not
//!   healthy.
//!
//! With no healthy slot left the plant's failsafe takes over, as without a standby.

use bus_schema::{arbitration, health, ControllerStatus, SurfaceCommand};

/// A controller slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Slot {
    /// `[controller]`.
    Primary,
    /// `[backup_controller]`.
    Backup,
}

impl std::str::FromStr for Slot {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "primary" => Ok(Slot::Primary),
            "backup" => Ok(Slot::Backup),
            o => Err(format!(
                "unknown controller slot `{o}` (expected primary or backup)"
            )),
        }
    }
}

impl Slot {
    /// Its code on the bus (`arbitration::PRIMARY`, `BACKUP`).
    pub fn code(self) -> u64 {
        match self {
            Slot::Primary => arbitration::PRIMARY,
            Slot::Backup => arbitration::BACKUP,
        }
    }

    /// The other slot.
    pub fn other(self) -> Slot {
        match self {
            Slot::Primary => Slot::Backup,
            Slot::Backup => Slot::Primary,
        }
    }

    /// `primary` or `backup`.
    pub fn name(self) -> &'static str {
        match self {
            Slot::Primary => "primary",
            Slot::Backup => "backup",
        }
    }

    /// The slot of a bus code.
    pub fn from_code(c: u64) -> Option<Slot> {
        match c {
            arbitration::PRIMARY => Some(Slot::Primary),
            arbitration::BACKUP => Some(Slot::Backup),
            _ => None,
        }
    }
}

/// What makes a controller unhealthy, from the scenario's `[switching]`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HealthPolicy {
    /// A clamped gain schedule (the flight left the schedule's envelope) is unhealthy.
    pub schedule_clamped: bool,
    /// Saturation of any channel for longer than this is unhealthy, s (0: never).
    pub saturation_s: f64,
}

impl Default for HealthPolicy {
    fn default() -> Self {
        Self {
            schedule_clamped: false,
            saturation_s: 0.0,
        }
    }
}

/// What one slot answered this tick.
#[derive(Debug, Clone, Copy)]
pub enum Answer {
    /// Its command and status for this tick.
    Command(SurfaceCommand, ControllerStatus),
    /// No answer: the slot is lost (or was never there).
    Lost,
}

/// One switch, for the log and the report's switch table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Switch {
    /// Tick of the switch (the new slot's command flies from this tick).
    pub tick: u64,
    /// Simulated time, s.
    pub t_s: f64,
    /// From.
    pub from: Slot,
    /// To.
    pub to: Slot,
    /// Why (`arbitration::REASON_*`).
    pub reason: u64,
    /// Elevator command jump at the switch, deg (new slot's command minus the command
    /// applied the tick before).
    pub elevator_jump_deg: f64,
}

/// The verdict for one tick.
#[derive(Debug, Clone, Copy)]
pub struct Decision {
    /// The command to apply (`None`: no healthy slot, the failsafe applies).
    pub command: Option<SurfaceCommand>,
    /// The active slot after this tick's decision.
    pub active: Slot,
    /// The switch made this tick, if any.
    pub switch: Option<Switch>,
    /// An operator request refused this tick, with the reason.
    pub refused: Option<&'static str>,
    /// A scheduled switch that fell due this tick and was not made: its target and why (a
    /// scenario's event must never pass unnoticed).
    pub skipped: Option<(Slot, &'static str)>,
}

/// A scheduled switch.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// When, simulated s.
    pub t_s: f64,
    /// To which slot.
    pub switch_to: Slot,
}

#[derive(Debug, Clone, Copy, Default)]
struct SlotState {
    lost: bool,
    saturated_ticks: u64,
    last_health: u64,
}

/// The arbiter of one flight.
#[derive(Debug, Clone)]
pub struct Arbiter {
    active: Slot,
    policy: HealthPolicy,
    bus_hz: u32,
    events: Vec<Event>,
    next_event: usize,
    slots: [SlotState; 2],
    last_applied: Option<SurfaceCommand>,
    switches: Vec<Switch>,
}

impl Arbiter {
    /// Starts with the primary active; `events` are the scheduled switches.
    pub fn new(policy: HealthPolicy, bus_hz: u32, mut events: Vec<Event>) -> Self {
        events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        Self {
            active: Slot::Primary,
            policy,
            bus_hz,
            events,
            next_event: 0,
            slots: [SlotState::default(); 2],
            last_applied: None,
            switches: Vec::new(),
        }
    }

    fn idx(s: Slot) -> usize {
        match s {
            Slot::Primary => 0,
            Slot::Backup => 1,
        }
    }

    /// The active slot.
    pub fn active(&self) -> Slot {
        self.active
    }

    /// Every switch so far.
    pub fn switches(&self) -> &[Switch] {
        &self.switches
    }

    /// Why a slot is unhealthy now (`None`: healthy), from its answer this tick.
    fn assess(&mut self, s: Slot, a: &Answer) -> Option<u64> {
        let st = &mut self.slots[Self::idx(s)];
        match a {
            Answer::Lost => {
                st.lost = true;
                Some(arbitration::REASON_LOST)
            }
            Answer::Command(c, status) => {
                st.lost = false;
                st.last_health = status.health;
                let finite = c.inputs_finite();
                st.saturated_ticks = if status.saturation_flags != 0 {
                    st.saturated_ticks + 1
                } else {
                    0
                };
                if !finite || status.health == health::FAILED {
                    Some(arbitration::REASON_FAILED)
                } else if self.policy.schedule_clamped && status.sched_clamped != 0 {
                    Some(arbitration::REASON_CLAMPED)
                } else if self.policy.saturation_s > 0.0
                    && st.saturated_ticks as f64 > self.policy.saturation_s * f64::from(self.bus_hz)
                {
                    Some(arbitration::REASON_SATURATED)
                } else {
                    None
                }
            }
        }
    }

    /// One tick: the slots' answers, and an operator's request if one arrived. Returns the
    /// command to apply and what changed.
    pub fn decide(
        &mut self,
        tick: u64,
        sim_time_ns: u64,
        primary: Answer,
        backup: Answer,
        request: Option<Slot>,
    ) -> Decision {
        let sick = [
            self.assess(Slot::Primary, &primary),
            self.assess(Slot::Backup, &backup),
        ];
        // A slot's command when it is healthy this tick.
        let healthy = |s: Slot| match (s, sick[Self::idx(s)]) {
            (Slot::Primary, None) => match primary {
                Answer::Command(c, _) => Some(c),
                Answer::Lost => None,
            },
            (Slot::Backup, None) => match backup {
                Answer::Command(c, _) => Some(c),
                Answer::Lost => None,
            },
            _ => None,
        };
        let t_s = sim_time_ns as f64 * 1e-9;
        let mut want: Option<(Slot, u64)> = None;
        let mut refused = None;
        // Scheduled events fall due by simulated time: lockstep-deterministic.
        while let Some(e) = self.events.get(self.next_event).copied() {
            if e.t_s > t_s + 1e-12 {
                break;
            }
            self.next_event += 1;
            if e.switch_to != self.active {
                want = Some((e.switch_to, arbitration::REASON_SCHEDULED));
            }
        }
        if let Some(target) = request {
            if target == self.active {
                refused = Some("already active");
            } else {
                want = Some((target, arbitration::REASON_OPERATOR));
            }
        }
        if let Some(reason) = sick[Self::idx(self.active)] {
            want = Some((self.active.other(), reason));
        }
        let mut switch = None;
        let mut skipped = None;
        if let Some((to, reason)) = want {
            match healthy(to) {
                Some(new) => {
                    let jump = self
                        .last_applied
                        .map_or(0.0, |p| new.elevator_deg - p.elevator_deg);
                    let s = Switch {
                        tick,
                        t_s,
                        from: self.active,
                        to,
                        reason,
                        elevator_jump_deg: jump,
                    };
                    self.switches.push(s);
                    self.active = to;
                    switch = Some(s);
                }
                None => {
                    let why = if self.slots[Self::idx(to)].lost {
                        "the target is lost"
                    } else {
                        "the target is unhealthy"
                    };
                    match reason {
                        arbitration::REASON_OPERATOR => refused = Some(why),
                        arbitration::REASON_SCHEDULED => skipped = Some((to, why)),
                        // The active slot is sick and so is the other: the failsafe
                        // decides (a lost slot is reported by its watch).
                        _ => {}
                    }
                }
            }
        }
        let command = healthy(self.active);
        if command.is_some() {
            self.last_applied = command;
        }
        Decision {
            command,
            active: self.active,
            switch,
            refused,
            skipped,
        }
    }

    /// The bus state of a slot (`arbitration::STATE_*`).
    pub fn state_of(&self, s: Slot) -> u64 {
        let st = &self.slots[Self::idx(s)];
        if st.lost {
            arbitration::STATE_LOST
        } else if st.last_health == health::OK {
            arbitration::STATE_OK
        } else {
            arbitration::STATE_DEGRADED
        }
    }
}

/// One line for the log: `switch at t = 120.00 s (tick 12000): primary -> backup (lost), elevator jump +0.012 deg`.
pub fn describe(s: &Switch) -> String {
    format!(
        "switch at t = {:.2} s (tick {}): {} -> {} ({}), elevator jump {:+.4} deg",
        s.t_s,
        s.tick,
        s.from.name(),
        s.to.name(),
        arbitration::reason_name(s.reason),
        s.elevator_jump_deg
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(elev: f64) -> Answer {
        Answer::Command(
            SurfaceCommand::mixed(0, 0.0, elev, 0.0, 0.2),
            ControllerStatus::default(),
        )
    }

    #[test]
    fn a_lost_primary_hands_over_to_a_healthy_backup_at_once() {
        let mut a = Arbiter::new(HealthPolicy::default(), 100, vec![]);
        let d = a.decide(0, 0, cmd(1.0), cmd(1.1), None);
        assert_eq!(
            (d.active, d.command.unwrap().elevator_deg),
            (Slot::Primary, 1.0)
        );
        let d = a.decide(1, 10_000_000, Answer::Lost, cmd(1.2), None);
        let s = d.switch.expect("switch");
        assert_eq!(
            (s.from, s.to, s.reason),
            (Slot::Primary, Slot::Backup, arbitration::REASON_LOST)
        );
        assert!((s.elevator_jump_deg - 0.2).abs() < 1e-12);
        assert_eq!(
            d.command.unwrap().elevator_deg,
            1.2,
            "the backup's command of this tick"
        );
        // Both lost: the failsafe, no command.
        let d = a.decide(2, 20_000_000, Answer::Lost, Answer::Lost, None);
        assert!(d.command.is_none() && d.switch.is_none());
    }

    #[test]
    fn scheduled_switches_fall_due_by_simulated_time_and_operator_requests_can_be_refused() {
        let ev = vec![
            Event {
                t_s: 0.02,
                switch_to: Slot::Backup,
            },
            Event {
                t_s: 0.04,
                switch_to: Slot::Primary,
            },
        ];
        let mut a = Arbiter::new(HealthPolicy::default(), 100, ev);
        assert!(a
            .decide(1, 10_000_000, cmd(1.0), cmd(2.0), None)
            .switch
            .is_none());
        let d = a.decide(2, 20_000_000, cmd(1.0), cmd(2.0), None);
        assert_eq!(d.switch.unwrap().reason, arbitration::REASON_SCHEDULED);
        assert_eq!(d.active, Slot::Backup);
        let d = a.decide(4, 40_000_000, cmd(1.0), cmd(2.0), None);
        assert_eq!(d.active, Slot::Primary);
        // An operator asking for a lost backup is refused, the primary flies on.
        let d = a.decide(5, 50_000_000, cmd(1.0), Answer::Lost, Some(Slot::Backup));
        assert_eq!(d.refused, Some("the target is lost"));
        assert_eq!(d.active, Slot::Primary);
        let d = a.decide(6, 60_000_000, cmd(1.0), cmd(2.0), Some(Slot::Backup));
        assert_eq!(d.switch.unwrap().reason, arbitration::REASON_OPERATOR);
        assert_eq!(a.switches().len(), 3);
    }

    #[test]
    fn a_scheduled_switch_to_an_unfit_target_is_reported_not_dropped() {
        let ev = vec![Event {
            t_s: 0.01,
            switch_to: Slot::Backup,
        }];
        let mut a = Arbiter::new(HealthPolicy::default(), 100, ev);
        let d = a.decide(1, 10_000_000, cmd(1.0), Answer::Lost, None);
        assert!(d.switch.is_none());
        assert_eq!(d.skipped, Some((Slot::Backup, "the target is lost")));
        assert_eq!(d.active, Slot::Primary);
        // Reported once: the event is spent.
        let d = a.decide(2, 20_000_000, cmd(1.0), cmd(2.0), None);
        assert!(d.skipped.is_none() && d.switch.is_none());
    }

    #[test]
    fn unhealthy_outputs_switch_by_policy() {
        let policy = HealthPolicy {
            schedule_clamped: true,
            saturation_s: 0.03,
        };
        let mut a = Arbiter::new(policy, 100, vec![]);
        let nan = Answer::Command(
            SurfaceCommand::mixed(0, 0.0, f64::NAN, 0.0, 0.2),
            ControllerStatus::default(),
        );
        assert_eq!(
            a.decide(0, 0, nan, cmd(1.0), None).switch.unwrap().reason,
            arbitration::REASON_FAILED
        );
        let sat = Answer::Command(
            SurfaceCommand::mixed(0, 0.0, 1.0, 0.0, 0.2),
            ControllerStatus {
                saturation_flags: 2,
                ..Default::default()
            },
        );
        // The backup saturates: 3 ticks are allowed (0.03 s at 100 Hz), the 4th is not.
        for k in 1..4 {
            assert!(a
                .decide(k, k * 10_000_000, cmd(1.0), sat, None)
                .switch
                .is_none());
        }
        let d = a.decide(4, 40_000_000, cmd(1.0), sat, None);
        assert_eq!(d.switch.unwrap().reason, arbitration::REASON_SATURATED);
        assert_eq!(d.active, Slot::Primary);
    }
}
