//! `ghv-plant`: integrates the vehicle, publishes `PlantState` and `Measurement` every bus
//! tick, applies the surface commands, supervises the controller and applies the failsafe.
//!
//! Lockstep: publish tick k, wait (listener wake-ups) for the `SurfaceCommand` with
//! `plant_seq == k`, advance to k+1: the same calls as [`crate::runner::run_in_process`].
//! Realtime: a 1 kHz (configurable) integration loop on absolute deadlines that samples and
//! holds the newest command and publishes every `integration_hz / bus_hz` steps.

use super::rt::{self, LoopStats};
use super::{
    cleanup, wait_sample, write_output, Heart, NodeArgs, NodeError, FAULT_CONTROLLER_LOST,
    FAULT_RECORDER_LOST,
};
use crate::runner::{history_csv, setup_plant, PlantSetup};
use crate::scenario::{FailsafePolicy, Mode, Scenario};
use bus_schema::clock::monotonic_ns;
use bus_schema::transport::RecorderGate;
use bus_schema::{hb_state, role, Bus, BusError, BusPublisher, BusSubscriber};
use bus_schema::{Heartbeat, Measurement, PlantState, SurfaceCommand};
use plant::eom::Input;
use plant::sensors::Sensors;
use plant::sim::PlantStepper;
use std::time::{Duration, Instant};

struct Ports {
    state: BusPublisher<PlantState>,
    meas: BusPublisher<Measurement>,
    cmd: BusSubscriber<SurfaceCommand>,
}

/// How the run ended.
struct PlantRun {
    history: Vec<PlantState>,
    lost_at: Option<u64>,
    interrupted: bool,
    loops: Vec<rt::LoopSummary>,
    /// Wall time spent integrating (lockstep), ns: the rest of the run is the bus.
    integrate_ns: u64,
}

/// Runs the plant process.
pub fn run(args: &NodeArgs) -> Result<(), NodeError> {
    let scn = args.scenario()?;
    super::apply_affinity(role::PLANT, &scn, &args.prefix);
    let mut s = setup_plant(&scn).map_err(NodeError::Setup)?;
    let bus = Bus::new("ghv-plant", &args.prefix)?;
    cleanup(&bus);
    let ports = Ports {
        state: bus.publisher::<PlantState>()?,
        meas: bus.publisher::<Measurement>()?,
        cmd: bus.subscriber::<SurfaceCommand>()?,
    };
    let mut heart = Heart::new(&bus, role::PLANT)?;
    // Subscribed before the RUNNING heartbeat, like every other port.
    let mut gate = if args.recorder {
        Some(RecorderGate::new(&bus)?)
    } else {
        None
    };
    {
        // Dropped once the run starts: nobody would drain its listener afterwards.
        let hb_sub = bus.subscriber::<Heartbeat>()?;
        heart.set_state(hb_state::RUNNING, 0)?;
        tracing::info!(
            "ready: scenario {}, {:?}, {} ticks at {} Hz (integration {} Hz), prefix {}",
            scn.name,
            scn.mode,
            scn.ticks(),
            scn.rates.bus_hz,
            scn.rates.plant_integration_hz,
            args.prefix
        );
        wait_start(&hb_sub, &mut heart, args)?;
    }
    tracing::info!("clock started");
    let t0 = Instant::now();
    let r = match scn.mode {
        Mode::Lockstep => lockstep(&mut s, &scn, &ports, &mut heart, &mut gate)?,
        Mode::Realtime => realtime(&mut s, &scn, &ports, &mut heart)?,
    };
    let wall = t0.elapsed().as_secs_f64();
    let _ = heart.set_state(hb_state::STOPPING, s.plant.sim_time_ns());
    if r.lost_at.is_some() {
        // Release what a killed controller left behind so the next run starts clean.
        cleanup(&bus);
    }
    let sim_s = r
        .history
        .last()
        .map_or(0.0, |h| h.sim_time_ns as f64 * 1e-9);
    tracing::info!(
        "done: {} ticks, {:.2} s simulated in {:.3} s wall ({:.1}x real time){}",
        r.history.len().saturating_sub(1),
        sim_s,
        wall,
        sim_s / wall.max(1e-9),
        match r.lost_at {
            Some(k) => format!(
                "; controller lost at tick {k}, failsafe {} engaged",
                policy_name(scn.failsafe.policy)
            ),
            None => String::new(),
        }
    );
    if scn.mode == Mode::Lockstep {
        let i = r.integrate_ns as f64 * 1e-9;
        // Where a lockstep tick goes: the plant's own integration, the rest is the bus and
        // the peers.
        tracing::info!(
            "lockstep: integration {i:.3} s ({:.0} % of the wall time), bus and peers {:.3} s",
            100.0 * i / wall.max(1e-9),
            (wall - i).max(0.0)
        );
    }
    if let Some(dir) = &args.out {
        let p = write_output(dir, "history.csv", &history_csv(&r.history))?;
        tracing::info!("history: {}", p.display());
        if scn.mode == Mode::Realtime {
            rt::report(Some(dir), "plant", &r.loops)?;
        }
    } else if scn.mode == Mode::Realtime {
        rt::report(None, "plant", &r.loops)?;
    }
    if r.history
        .iter()
        .any(|h| h.state_vector().iter().any(|v| !v.is_finite()))
    {
        return Err(NodeError::PeerLost(
            "the plant state became non-finite".to_string(),
        ));
    }
    if r.interrupted {
        return Err(NodeError::Interrupted);
    }
    Ok(())
}

fn policy_name(p: FailsafePolicy) -> &'static str {
    match p {
        FailsafePolicy::HoldTrim => "hold-trim",
        FailsafePolicy::HoldLast => "hold-last",
    }
}

/// Waits until the controller and the guidance (and with `--wait-start` the supervisor)
/// advertise RUNNING.
fn wait_start(
    hb: &BusSubscriber<Heartbeat>,
    heart: &mut Heart,
    args: &NodeArgs,
) -> Result<(), NodeError> {
    let mut need = vec![role::CONTROLLER, role::GUIDANCE];
    if args.wait_start {
        need.push(role::SUPERVISOR);
    }
    let timeout = args.start_timeout();
    let end = Instant::now() + timeout;
    while !need.is_empty() {
        let left = end.saturating_duration_since(Instant::now());
        match wait_sample(hb, heart, 0, left, |h| {
            h.state == hb_state::RUNNING && need.contains(&h.role)
        })? {
            Some(h) => need.retain(|&r| r != h.role),
            None => {
                let missing: Vec<_> = need.iter().map(|&r| bus_schema::role::name(r)).collect();
                return Err(NodeError::StartTimeout {
                    secs: timeout.as_secs_f64(),
                    what: missing.join(", "),
                });
            }
        }
    }
    Ok(())
}

fn input_of(c: &SurfaceCommand) -> Input {
    [
        c.aileron_deg,
        c.elevator_deg,
        c.rudder_deg,
        c.equivalence_ratio,
    ]
}

fn publish_tick(ports: &Ports, sensors: &mut Sensors, truth: &PlantState) -> Result<(), BusError> {
    // Measurement first: it is what the peers wait for.
    ports.meas.publish(&sensors.measure(truth))?;
    ports.state.publish(truth)?;
    Ok(())
}

fn lockstep(
    s: &mut PlantSetup,
    scn: &Scenario,
    ports: &Ports,
    heart: &mut Heart,
    gate: &mut Option<RecorderGate>,
) -> Result<PlantRun, NodeError> {
    let ticks = scn.ticks();
    let trim_u = *s.plant.applied();
    let timeout = Duration::from_millis(scn.failsafe.lockstep_timeout_ms);
    let mut history = Vec::with_capacity(ticks as usize + 1);
    let mut lost_at = None;
    let mut failsafe_u = trim_u;
    let mut interrupted = false;
    let mut integrate_ns = 0u64;
    for _ in 0..ticks {
        if super::stop_requested() {
            interrupted = true;
            break;
        }
        let truth = s.plant.truth();
        let k = truth.seq;
        if let Some(g) = gate.as_mut() {
            if !g.wait_room(k, timeout)? {
                heart.fault(
                    k,
                    truth.sim_time_ns,
                    FAULT_RECORDER_LOST,
                    "recorder stopped acknowledging; running on unrecorded",
                );
                *gate = None;
            }
        }
        publish_tick(ports, &mut s.sensors, &truth)?;
        history.push(truth);
        heart.beat(truth.sim_time_ns)?;
        if lost_at.is_none() {
            let why = match wait_sample(&ports.cmd, heart, truth.sim_time_ns, timeout, |c| {
                c.plant_seq == k
            }) {
                Ok(Some(c)) => {
                    let t = monotonic_ns();
                    s.plant.advance(&c);
                    integrate_ns += monotonic_ns() - t;
                    continue;
                }
                Ok(None) => format!("no cmd in {} ms", timeout.as_millis()),
                Err(NodeError::Bus(BusError::PublisherGone { how, .. })) => how.to_string(),
                Err(NodeError::Interrupted) => {
                    interrupted = true;
                    break;
                }
                Err(e) => return Err(e),
            };
            failsafe_u = match scn.failsafe.policy {
                FailsafePolicy::HoldTrim => trim_u,
                FailsafePolicy::HoldLast => *s.plant.applied(),
            };
            lost_at = Some(k);
            heart.fault(
                k,
                truth.sim_time_ns,
                FAULT_CONTROLLER_LOST,
                &format!(
                    "controller lost: {why}; {}",
                    policy_name(scn.failsafe.policy)
                ),
            );
        }
        s.plant.advance_input(&failsafe_u);
    }
    let last = s.plant.truth();
    // The final state has no command to answer; telemetry only (for the recorder).
    ports.state.publish(&last)?;
    history.push(last);
    Ok(PlantRun {
        history,
        lost_at,
        interrupted,
        loops: Vec::new(),
        integrate_ns,
    })
}

fn realtime(
    s: &mut PlantSetup,
    scn: &Scenario,
    ports: &Ports,
    heart: &mut Heart,
) -> Result<PlantRun, NodeError> {
    super::enter_realtime(scn);
    let ticks = scn.ticks();
    let ihz = scn.rates.plant_integration_hz;
    let substeps = u64::from(ihz / scn.rates.bus_hz);
    let trim_u = *s.plant.applied();
    // One integration step per wall deadline: a stepper whose "bus" is the integration rate
    // runs exactly the same RK4 steps as the lockstep one, one at a time.
    let mut st = PlantStepper::new(s.plant.plant().clone(), *s.plant.state(), trim_u, ihz, ihz)
        .map_err(|e| NodeError::Setup(e.to_string()))?;
    let step_ns = 1_000_000_000 / u64::from(ihz);
    let bus_ns = 1_000_000_000 / u64::from(scn.rates.bus_hz);
    let allowed_ns = u64::from(scn.failsafe.deadline_periods) * bus_ns;
    let steps = ticks * substeps;
    let mut stats = LoopStats::new("plant integration", f64::from(ihz), steps as usize);
    let mut history = Vec::with_capacity(ticks as usize + 1);
    let mut held = trim_u;
    let mut failsafe_u = trim_u;
    let mut lost_at = None;
    let mut in_failsafe = false;
    let mut recovery = super::Recovery::new(scn.failsafe.recover_periods);
    let mut interrupted = false;
    // A little in the future so tick 0 is on time too.
    let epoch = monotonic_ns() + 2_000_000;
    let mut last_cmd_ns = epoch;
    for j in 0..steps {
        if super::stop_requested() {
            interrupted = true;
            break;
        }
        let deadline = epoch + j * step_ns;
        rt::sleep_until_ns(deadline);
        let now = monotonic_ns();
        stats.woke(deadline, now);
        let k = j / substeps;
        if j % substeps == 0 {
            let mut truth = st.truth();
            truth.seq = k;
            publish_tick(ports, &mut s.sensors, &truth)?;
            history.push(truth);
            heart.beat(truth.sim_time_ns)?;
        }
        if let Some(c) = ports.cmd.latest()? {
            ports.cmd.drain_events()?;
            held = input_of(&c);
            last_cmd_ns = now;
        }
        if in_failsafe
            && j % substeps == 0
            && recovery.on_time(now.saturating_sub(last_cmd_ns) <= bus_ns)
        {
            in_failsafe = false;
            heart.fault(
                k,
                st.sim_time_ns(),
                super::FAULT_CONTROLLER_RECOVERED,
                &format!(
                    "controller recovered: on time for {} periods; its commands apply again",
                    scn.failsafe.recover_periods
                ),
            );
        }
        if !in_failsafe && now.saturating_sub(last_cmd_ns) > allowed_ns {
            in_failsafe = true;
            recovery = super::Recovery::new(scn.failsafe.recover_periods);
            failsafe_u = match scn.failsafe.policy {
                FailsafePolicy::HoldTrim => trim_u,
                FailsafePolicy::HoldLast => held,
            };
            lost_at.get_or_insert(k);
            heart.fault(
                k,
                st.sim_time_ns(),
                FAULT_CONTROLLER_LOST,
                &format!(
                    "controller lost ({} periods): {}",
                    scn.failsafe.deadline_periods,
                    policy_name(scn.failsafe.policy)
                ),
            );
        }
        st.advance_input(if in_failsafe { &failsafe_u } else { &held });
        stats.finished(deadline + step_ns, monotonic_ns());
    }
    let mut last = st.truth();
    last.seq = st.seq() / substeps;
    ports.state.publish(&last)?;
    history.push(last);
    Ok(PlantRun {
        history,
        lost_at,
        interrupted,
        loops: vec![stats.summary()],
        integrate_ns: 0,
    })
}
