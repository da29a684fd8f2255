//! A flight as a stream of ticks, read from its log in one pass with bounded memory: the
//! truth of each tick with the latest guidance command, inner-loop reference, surface
//! command and controller status at or before it (sampled and held, as
//! [`Aligned`](crate::data::Aligned) does for a flight in memory), the command and status
//! of the controller the arbiter made active when there is a standby.
//!
//! The recorder writes samples in the order it receives them, which is the simulated
//! order up to a short lag between topics; a reorder window of [`REORDER_WINDOW_NS`] of
//! simulated time puts them back in order, and a log further out of order is refused
//! rather than judged on the wrong samples.

use bus_schema::{
    arbitration, Arbitration, ControllerStatus, Fault, GuidanceCommand, InnerLoopRef, PlantState,
    SurfaceCommand,
};
use recorder::tools::PayloadSink;
use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::path::Path;

/// How far out of simulated-time order the log's samples may be, ns (30 s).
pub const REORDER_WINDOW_NS: u64 = 30_000_000_000;

/// Commands and statuses kept for the arbiter's verdicts, ticks behind the newest verdict
/// (a verdict finds its tick's samples released before it; older ones are never asked for).
const JOIN_WINDOW_TICKS: u64 = 16;

/// One tick of the flight: the truth and what the other series held at it.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tick {
    /// The plant's truth.
    pub truth: PlantState,
    /// The guidance command held at the tick.
    pub guidance: GuidanceCommand,
    /// The inner-loop reference held at the tick.
    pub refs: InnerLoopRef,
    /// The applied surface command held at the tick.
    pub command: SurfaceCommand,
    /// The applied controller's status held at the tick.
    pub status: ControllerStatus,
}

impl Tick {
    /// Simulated time, s.
    pub fn t_s(&self) -> f64 {
        self.truth.sim_time_ns as f64 * 1e-9
    }
}

/// What a digest of the flight is fed, in simulated-time order.
pub(crate) trait TickSink {
    /// An arbiter's verdict (before the truth of the same time).
    fn arbitration(&mut self, a: &Arbitration);
    /// One tick.
    fn tick(&mut self, t: &Tick);
}

/// One recorded sample.
#[derive(Debug, Clone, Copy)]
enum Ev {
    Cmd(SurfaceCommand),
    BackupCmd(SurfaceCommand),
    Status(ControllerStatus),
    BackupStatus(ControllerStatus),
    Arb(Arbitration),
    Guid(GuidanceCommand),
    Ref(InnerLoopRef),
    Truth(PlantState),
}

impl Ev {
    /// Order at one simulated time: the samples a tick holds come before its truth (held
    /// means "at or before"), the commands before the verdict that picks one of them.
    fn key(&self) -> (u64, u8) {
        match self {
            Ev::Cmd(c) | Ev::BackupCmd(c) => (c.sim_time_ns, 0),
            Ev::Status(s) | Ev::BackupStatus(s) => (s.sim_time_ns, 0),
            Ev::Arb(a) => (a.sim_time_ns, 1),
            Ev::Guid(g) => (g.sim_time_ns, 2),
            Ev::Ref(r) => (r.sim_time_ns, 2),
            Ev::Truth(x) => (x.sim_time_ns, 3),
        }
    }
}

/// The first sample of each held series (what a tick before the series starts holds).
#[derive(Debug, Clone, Copy, Default)]
struct Firsts {
    guidance: Option<GuidanceCommand>,
    refs: Option<InnerLoopRef>,
    plain_cmd: Option<SurfaceCommand>,
    plain_status: Option<ControllerStatus>,
    applied_cmd: Option<SurfaceCommand>,
    applied_status: Option<ControllerStatus>,
}

/// Samples in, ticks out: the reorder window, the standby's join and the sample-and-hold.
struct Pipeline<'s> {
    heap: BinaryHeap<Reverse<(u64, u8, u64, usize)>>,
    slots: Vec<Option<Ev>>,
    free: Vec<usize>,
    arrivals: u64,
    newest_ns: u64,
    released: Option<(u64, u8)>,
    out_of_order: Option<String>,
    with_standby: bool,
    primary: (
        BTreeMap<u64, SurfaceCommand>,
        BTreeMap<u64, ControllerStatus>,
    ),
    backup: (
        BTreeMap<u64, SurfaceCommand>,
        BTreeMap<u64, ControllerStatus>,
    ),
    held: Tick,
    firsts: Firsts,
    saw_arbitration: bool,
    faults: Vec<Fault>,
    truths: u64,
    sink: Option<&'s mut dyn TickSink>,
}

impl<'s> Pipeline<'s> {
    fn new(with_standby: bool, seed: Tick, sink: Option<&'s mut dyn TickSink>) -> Self {
        Self {
            heap: BinaryHeap::new(),
            slots: Vec::new(),
            free: Vec::new(),
            arrivals: 0,
            newest_ns: 0,
            released: None,
            out_of_order: None,
            with_standby,
            primary: Default::default(),
            backup: Default::default(),
            held: seed,
            firsts: Firsts::default(),
            saw_arbitration: false,
            faults: Vec::new(),
            truths: 0,
            sink,
        }
    }

    fn push(&mut self, ev: Ev) {
        let (t, rank) = ev.key();
        if let Some(r) = self.released {
            if (t, rank) < r && self.out_of_order.is_none() {
                self.out_of_order = Some(format!(
                    "a sample at {:.3} s is recorded after the samples of {:.3} s, more than the {} s the report reorders",
                    t as f64 * 1e-9,
                    self.newest_ns as f64 * 1e-9,
                    REORDER_WINDOW_NS / 1_000_000_000
                ));
            }
        }
        let slot = match self.free.pop() {
            Some(i) => {
                self.slots[i] = Some(ev);
                i
            }
            None => {
                self.slots.push(Some(ev));
                self.slots.len() - 1
            }
        };
        self.heap.push(Reverse((t, rank, self.arrivals, slot)));
        self.arrivals += 1;
        self.newest_ns = self.newest_ns.max(t);
        while let Some(Reverse((t0, _, _, _))) = self.heap.peek() {
            if t0.saturating_add(REORDER_WINDOW_NS) > self.newest_ns {
                break;
            }
            self.release_one();
        }
    }

    fn flush(&mut self) {
        while !self.heap.is_empty() {
            self.release_one();
        }
    }

    fn release_one(&mut self) {
        let Some(Reverse((t, rank, _, slot))) = self.heap.pop() else {
            return;
        };
        let ev = self.slots[slot].take().expect("a queued sample");
        self.free.push(slot);
        self.released = Some((t, rank));
        self.apply(ev);
    }

    fn apply(&mut self, ev: Ev) {
        let f = &mut self.firsts;
        match ev {
            Ev::Cmd(c) => {
                f.plain_cmd.get_or_insert(c);
                if self.with_standby {
                    self.primary.0.insert(c.plant_seq, c);
                } else {
                    self.held.command = c;
                }
            }
            Ev::Status(s) => {
                f.plain_status.get_or_insert(s);
                if self.with_standby {
                    self.primary.1.insert(s.plant_seq, s);
                } else {
                    self.held.status = s;
                }
            }
            Ev::BackupCmd(c) => {
                self.backup.0.insert(c.plant_seq, c);
            }
            Ev::BackupStatus(s) => {
                self.backup.1.insert(s.plant_seq, s);
            }
            Ev::Arb(a) => {
                self.saw_arbitration = true;
                let from = match a.active_slot {
                    arbitration::PRIMARY => Some(&self.primary),
                    arbitration::BACKUP => Some(&self.backup),
                    _ => None,
                };
                if let Some((cmds, stats)) = from {
                    if let Some(c) = cmds.get(&a.seq) {
                        f.applied_cmd.get_or_insert(*c);
                        if self.with_standby {
                            self.held.command = *c;
                        }
                    }
                    if let Some(s) = stats.get(&a.seq) {
                        f.applied_status.get_or_insert(*s);
                        if self.with_standby {
                            self.held.status = *s;
                        }
                    }
                }
                let keep = a.seq.saturating_sub(JOIN_WINDOW_TICKS);
                for m in [&mut self.primary, &mut self.backup] {
                    m.0 = m.0.split_off(&keep);
                    m.1 = m.1.split_off(&keep);
                }
                if let Some(s) = self.sink.as_deref_mut() {
                    s.arbitration(&a);
                }
            }
            Ev::Guid(g) => {
                f.guidance.get_or_insert(g);
                self.held.guidance = g;
            }
            Ev::Ref(r) => {
                f.refs.get_or_insert(r);
                self.held.refs = r;
            }
            Ev::Truth(x) => {
                self.truths += 1;
                self.held.truth = x;
                if let Some(s) = self.sink.as_deref_mut() {
                    s.tick(&self.held);
                }
            }
        }
    }
}

/// Hands each decoded sample of one channel to the pipeline.
struct Feed<'p, 's, T> {
    topic: &'static str,
    pipe: &'p RefCell<Pipeline<'s>>,
    wrap: fn(T) -> Ev,
}

impl<T: bus_schema::BusPayload> PayloadSink for Feed<'_, '_, T> {
    fn channel(&self) -> (String, String) {
        (
            format!("/{}", self.topic),
            recorder::proto::schema_name::<T>(),
        )
    }

    fn push(&mut self, data: &[u8]) -> Result<(), String> {
        let v = recorder::tools::decode_payload::<T>(data)?;
        self.pipe.borrow_mut().push((self.wrap)(v));
        Ok(())
    }
}

/// Collects the faults in log order (they are few and are not held onto ticks).
struct Faults<'p, 's> {
    pipe: &'p RefCell<Pipeline<'s>>,
}

impl PayloadSink for Faults<'_, '_> {
    fn channel(&self) -> (String, String) {
        (
            format!("/{}", <Fault as bus_schema::BusPayload>::SERVICE.topic),
            recorder::proto::schema_name::<Fault>(),
        )
    }

    fn push(&mut self, data: &[u8]) -> Result<(), String> {
        let f = recorder::tools::decode_payload::<Fault>(data)?;
        self.pipe.borrow_mut().faults.push(f);
        Ok(())
    }
}

/// What one pass over a log found besides the ticks.
pub(crate) struct Pass {
    /// The faults, in log order.
    pub faults: Vec<Fault>,
}

/// One pass over the log at `path` through a pipeline.
fn pass(path: &Path, pipe: &RefCell<Pipeline<'_>>) -> Result<(), String> {
    use bus_schema::services as sv;
    fn topic<T: bus_schema::BusPayload>() -> &'static str {
        T::SERVICE.topic
    }
    let mut sinks = (
        Feed {
            topic: topic::<PlantState>(),
            pipe,
            wrap: Ev::Truth,
        },
        Feed {
            topic: topic::<GuidanceCommand>(),
            pipe,
            wrap: Ev::Guid,
        },
        Feed {
            topic: topic::<InnerLoopRef>(),
            pipe,
            wrap: Ev::Ref,
        },
        Feed {
            topic: topic::<SurfaceCommand>(),
            pipe,
            wrap: Ev::Cmd,
        },
        Feed {
            topic: topic::<ControllerStatus>(),
            pipe,
            wrap: Ev::Status,
        },
        Feed {
            topic: topic::<Arbitration>(),
            pipe,
            wrap: Ev::Arb,
        },
        Feed {
            topic: sv::SURFACE_CMD_BACKUP.topic,
            pipe,
            wrap: Ev::BackupCmd,
        },
        Feed {
            topic: sv::CONTROLLER_STATUS_BACKUP.topic,
            pipe,
            wrap: Ev::BackupStatus,
        },
        Faults { pipe },
    );
    recorder::tools::read_payload_sets(
        path,
        &mut [
            &mut sinks.0,
            &mut sinks.1,
            &mut sinks.2,
            &mut sinks.3,
            &mut sinks.4,
            &mut sinks.5,
            &mut sinks.6,
            &mut sinks.7,
            &mut sinks.8,
        ],
    )
    .map_err(|e| e.to_string())?;
    let mut p = pipe.borrow_mut();
    p.flush();
    match p.out_of_order.take() {
        Some(e) => Err(format!("{}: {e}", path.display())),
        None => Ok(()),
    }
}

/// Streams the log at `path` into `sink` in two passes (the first finds what each series
/// starts with, which the ticks before its first sample hold).
pub(crate) fn stream_log(path: &Path, sink: &mut dyn TickSink) -> Result<Pass, String> {
    let first = RefCell::new(Pipeline::new(false, Tick::default(), None));
    pass(path, &first)?;
    let p1 = first.into_inner();
    if p1.truths == 0 {
        return Err(format!("{}: no PlantState messages", path.display()));
    }
    let f = p1.firsts;
    let standby = p1.saw_arbitration;
    let seed = Tick {
        truth: PlantState::default(),
        guidance: f.guidance.unwrap_or_default(),
        refs: f.refs.unwrap_or_default(),
        command: if standby { f.applied_cmd } else { f.plain_cmd }.unwrap_or_default(),
        status: if standby {
            f.applied_status
        } else {
            f.plain_status
        }
        .unwrap_or_default(),
    };
    let second = RefCell::new(Pipeline::new(standby, seed, Some(sink)));
    pass(path, &second)?;
    let p2 = second.into_inner();
    Ok(Pass { faults: p2.faults })
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Collect(Vec<Tick>, Vec<u64>);
    impl TickSink for Collect {
        fn arbitration(&mut self, a: &Arbitration) {
            self.1.push(a.seq);
        }
        fn tick(&mut self, t: &Tick) {
            self.0.push(*t);
        }
    }

    fn truth(t_ns: u64) -> Ev {
        Ev::Truth(PlantState {
            sim_time_ns: t_ns,
            ..Default::default()
        })
    }

    fn guid(t_ns: u64, mach: f64) -> Ev {
        Ev::Guid(GuidanceCommand {
            sim_time_ns: t_ns,
            mach_cmd: mach,
            ..Default::default()
        })
    }

    #[test]
    fn samples_out_of_order_within_the_window_are_held_as_if_sorted() {
        let mut c = Collect(Vec::new(), Vec::new());
        {
            let seed = Tick {
                guidance: GuidanceCommand {
                    mach_cmd: 5.0,
                    ..Default::default()
                },
                ..Default::default()
            };
            let mut p = Pipeline::new(false, seed, Some(&mut c));
            // The truth of t = 10 ms is logged before the guidance of the same time.
            for ev in [truth(0), truth(10), guid(10, 6.0), truth(20), guid(30, 7.0)] {
                p.push(ev);
            }
            p.flush();
            assert!(p.out_of_order.is_none());
        }
        let m: Vec<f64> = c.0.iter().map(|t| t.guidance.mach_cmd).collect();
        assert_eq!(m, [5.0, 6.0, 6.0]);
    }

    #[test]
    fn a_log_further_out_of_order_than_the_window_is_refused() {
        let mut p = Pipeline::new(false, Tick::default(), None);
        p.push(truth(0));
        p.push(truth(REORDER_WINDOW_NS + 1));
        p.push(guid(0, 6.0));
        assert!(p.out_of_order.unwrap().contains("more than the 30 s"));
    }
}
