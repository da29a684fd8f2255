//! What a run recorded, from its MCAP log or the in-process runner, and the series
//! sampled-and-held onto the truth's ticks.

use crate::stream::{Tick, TickSink};
use bus_schema::{
    Arbitration, ControllerStatus, Fault, GuidanceCommand, InnerLoopRef, PlantState, SurfaceCommand,
};
use controller::schedule::Grid;
use ghv_flight::runner::RunOutput;
use std::collections::BTreeMap;
use std::path::Path;

/// Everything one run recorded, each series in time order.
#[derive(Debug, Default, Clone)]
pub struct FlightData {
    /// Plant truth, one per bus tick.
    pub truth: Vec<PlantState>,
    /// Guidance commands (every tick in-process, at the guidance rate on the bus).
    pub guidance: Vec<GuidanceCommand>,
    /// Inner-loop references.
    pub refs: Vec<InnerLoopRef>,
    /// Surface commands.
    pub commands: Vec<SurfaceCommand>,
    /// Controller status.
    pub status: Vec<ControllerStatus>,
    /// Faults the processes raised (failsafe engaged, peer lost or recovered).
    pub faults: Vec<Fault>,
    /// With a standby: the arbiter's verdict of every tick.
    pub arbitration: Vec<Arbitration>,
    /// The log's `ghv.flight` metadata (empty for an in-process run).
    pub metadata: BTreeMap<String, String>,
}

impl FlightData {
    /// The in-process runner's output.
    pub fn from_run(out: RunOutput) -> Self {
        Self {
            truth: out.history,
            guidance: out.guidance,
            refs: out.refs,
            commands: out.commands,
            status: out.status,
            faults: Vec::new(),
            arbitration: out.arbitration,
            metadata: BTreeMap::new(),
        }
    }

    /// Reads a run's MCAP log.
    pub fn from_mcap(path: &Path) -> Result<Self, String> {
        let mut d = Self::default();
        let (mut backup_commands, mut backup_status) = (Vec::new(), Vec::new());
        recorder::tools::read_payload_sets(
            path,
            &mut [
                &mut d.truth,
                &mut d.guidance,
                &mut d.refs,
                &mut d.commands,
                &mut d.status,
                &mut d.faults,
                &mut d.arbitration,
                &mut recorder::tools::OnTopic {
                    topic: bus_schema::services::SURFACE_CMD_BACKUP.topic,
                    into: &mut backup_commands,
                },
                &mut recorder::tools::OnTopic {
                    topic: bus_schema::services::CONTROLLER_STATUS_BACKUP.topic,
                    into: &mut backup_status,
                },
            ],
        )
        .map_err(|e| e.to_string())?;
        if !d.arbitration.is_empty() {
            // With a standby the flight is what the active controller commanded.
            d.commands = applied(&d.arbitration, &d.commands, &backup_commands, |c| {
                c.plant_seq
            });
            d.status = applied(&d.arbitration, &d.status, &backup_status, |s| s.plant_seq);
        }
        d.truth.sort_by_key(|x| x.sim_time_ns);
        d.guidance.sort_by_key(|x| x.sim_time_ns);
        d.refs.sort_by_key(|x| x.sim_time_ns);
        d.commands.sort_by_key(|x| x.sim_time_ns);
        d.status.sort_by_key(|x| x.sim_time_ns);
        d.arbitration.sort_by_key(|x| x.seq);
        if d.truth.is_empty() {
            return Err(format!("{}: no PlantState messages", path.display()));
        }
        d.metadata = recorder::tools::metadata(path)
            .map_err(|e| e.to_string())?
            .remove(recorder::tools::FLIGHT_METADATA)
            .unwrap_or_default();
        Ok(d)
    }

    /// The controller switches of the flight, from the arbiter's verdicts.
    pub fn switches(&self) -> Vec<SwitchEvent> {
        let mut out = Vec::new();
        let mut prev: Option<&Arbitration> = None;
        for a in &self.arbitration {
            if let Some(p) = prev {
                if a.switches > p.switches {
                    out.push(SwitchEvent {
                        tick: a.seq,
                        t_s: a.sim_time_ns as f64 * 1e-9,
                        from: p.active_slot,
                        to: a.active_slot,
                        reason: a.reason,
                        elevator_jump_deg: a.last_elevator_jump_deg,
                    });
                }
            }
            prev = Some(a);
        }
        out
    }

    /// The grid of the gain schedule the flight flew, as its log recorded it.
    pub fn schedule_grid(&self) -> Option<Grid> {
        schedule_grid(&self.metadata)
    }
}

/// The grid a log's `ghv.flight` metadata records.
pub(crate) fn schedule_grid(metadata: &BTreeMap<String, String>) -> Option<Grid> {
    metadata
        .get(controller::registry::SCHEDULE_GRID_KEY)
        .and_then(|j| serde_json::from_str(j).ok())
}

/// The samples of the controller the arbiter made active on each tick (none on a tick the
/// failsafe flew: the series holds its previous sample there, as the plant did).
fn applied<T: Copy>(
    arbitration: &[Arbitration],
    primary: &[T],
    backup: &[T],
    plant_seq: impl Fn(&T) -> u64,
) -> Vec<T> {
    let by_seq = |v: &[T]| -> BTreeMap<u64, T> { v.iter().map(|x| (plant_seq(x), *x)).collect() };
    let (p, b) = (by_seq(primary), by_seq(backup));
    arbitration
        .iter()
        .filter_map(|a| match a.active_slot {
            bus_schema::arbitration::PRIMARY => p.get(&a.seq).copied(),
            bus_schema::arbitration::BACKUP => b.get(&a.seq).copied(),
            _ => None,
        })
        .collect()
}

/// One controller switch, as the arbiter published it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchEvent {
    /// Tick of the switch.
    pub tick: u64,
    /// Simulated time, s.
    pub t_s: f64,
    /// From and to (`arbitration::PRIMARY`, `BACKUP`, `NONE`).
    pub from: u64,
    /// To.
    pub to: u64,
    /// Why (`arbitration::REASON_*`).
    pub reason: u64,
    /// Elevator command jump at the switch, deg.
    pub elevator_jump_deg: f64,
}

/// The other series sampled-and-held onto the truth's ticks.
#[derive(Debug, Clone, Default)]
pub struct Aligned {
    /// Simulated time of each tick, s.
    pub t_s: Vec<f64>,
    /// The truth.
    pub truth: Vec<PlantState>,
    /// Guidance commands held at each tick.
    pub guidance: Vec<GuidanceCommand>,
    /// Inner-loop references held at each tick.
    pub refs: Vec<InnerLoopRef>,
    /// Surface commands held at each tick.
    pub commands: Vec<SurfaceCommand>,
    /// Controller statuses held at each tick.
    pub status: Vec<ControllerStatus>,
}

/// The latest sample at or before each time in `at` (the first sample before it starts).
pub(crate) fn hold<T: Copy + Default>(
    series: &[T],
    time: impl Fn(&T) -> u64,
    at: &[u64],
) -> Vec<T> {
    let mut out = Vec::with_capacity(at.len());
    let mut j = 0;
    for &t in at {
        while j + 1 < series.len() && time(&series[j + 1]) <= t {
            j += 1;
        }
        out.push(series.get(j).copied().unwrap_or_default());
    }
    out
}

impl Aligned {
    /// A flight in memory, aligned.
    pub fn new(d: &FlightData) -> Self {
        let at: Vec<u64> = d.truth.iter().map(|x| x.sim_time_ns).collect();
        Self {
            t_s: at.iter().map(|t| *t as f64 * 1e-9).collect(),
            truth: d.truth.clone(),
            guidance: hold(&d.guidance, |x| x.sim_time_ns, &at),
            refs: hold(&d.refs, |x| x.sim_time_ns, &at),
            commands: hold(&d.commands, |x| x.sim_time_ns, &at),
            status: hold(&d.status, |x| x.sim_time_ns, &at),
        }
    }

    /// Appends one tick.
    pub(crate) fn push(&mut self, k: &Tick) {
        self.t_s.push(k.t_s());
        self.truth.push(k.truth);
        self.guidance.push(k.guidance);
        self.refs.push(k.refs);
        self.commands.push(k.command);
        self.status.push(k.status);
    }

    /// Keeps the rows of even index (a decimation in place).
    pub(crate) fn keep_every_other(&mut self) {
        fn halve<T>(v: &mut Vec<T>) {
            let mut i = 0;
            v.retain(|_| {
                i += 1;
                i % 2 == 1
            });
        }
        halve(&mut self.t_s);
        halve(&mut self.truth);
        halve(&mut self.guidance);
        halve(&mut self.refs);
        halve(&mut self.commands);
        halve(&mut self.status);
    }

    /// One truth column.
    pub fn col(&self, f: impl Fn(&PlantState) -> f64) -> Vec<f64> {
        self.truth.iter().map(f).collect()
    }
}

impl FlightData {
    /// Feeds the flight tick by tick to `sink`, each verdict of the arbiter before the
    /// truth of its time, as a log is streamed.
    pub(crate) fn feed(&self, sink: &mut dyn TickSink) {
        let a = Aligned::new(self);
        let mut arb = self.arbitration.iter().peekable();
        for i in 0..a.truth.len() {
            let t_ns = a.truth[i].sim_time_ns;
            while let Some(v) = arb.next_if(|v| v.sim_time_ns <= t_ns) {
                sink.arbitration(v);
            }
            sink.tick(&Tick {
                truth: a.truth[i],
                guidance: a.guidance[i],
                refs: a.refs[i],
                command: a.commands[i],
                status: a.status[i],
            });
        }
        arb.for_each(|v| sink.arbitration(v));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_samples_the_latest_value_at_each_time() {
        let s = [(0u64, 1.0), (10, 2.0), (30, 3.0)];
        let at = [0, 5, 10, 29, 30, 100];
        let v: Vec<f64> = hold(&s, |x| x.0, &at).iter().map(|x| x.1).collect();
        assert_eq!(v, [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]);
    }
}
