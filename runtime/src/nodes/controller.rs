//! `ghv-controller`: hosts the inner-loop controller. Every tick it takes the plant's
//! `Measurement` and the guidance's `InnerLoopRef`, calls `Controller::step` (the same call
//! as the in-process runner) and publishes the `SurfaceCommand` and `ControllerStatus`.
//!
//! A guidance that stops publishing is detected (lockstep: wall timeout; realtime:
//! `deadline_periods` bus periods); the controller then holds the last references and
//! raises a fault.

use super::rt::{self, LoopStats};
use super::{check_plant, wait_sample, Heart, NodeArgs, NodeError, FAULT_GUIDANCE_LOST};
use crate::runner::setup_plant;
use crate::scenario::Mode;
use bus_schema::clock::monotonic_ns;
use bus_schema::{hb_state, role, Bus, BusError, BusSubscriber};
use bus_schema::{ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
use std::time::Duration;

/// Runs the controller process.
pub fn run(args: &NodeArgs) -> Result<(), NodeError> {
    let scn = args.scenario()?;
    super::apply_affinity(role::CONTROLLER, &scn, &args.prefix);
    let s = setup_plant(&scn).map_err(NodeError::Setup)?;
    let mut ctrl = controller::control::build_controller(&scn.controller, s.plant.plant())
        .map_err(|e| NodeError::Setup(e.to_string()))?;
    let dt_s = s.plant.bus_period_ns() as f64 * 1e-9;
    let bus_ns = s.plant.bus_period_ns();
    let bus = Bus::new("ghv-controller", &args.prefix)?;
    super::cleanup(&bus);
    // The command publisher first: a second controller must be refused before it does
    // anything else.
    let cmd_pub = bus.publisher::<SurfaceCommand>()?;
    let status_pub = bus.publisher::<ControllerStatus>()?;
    let meas_sub = bus.subscriber::<Measurement>()?;
    let ref_sub = bus.subscriber::<InnerLoopRef>()?;
    let mut heart = Heart::new(&bus, role::CONTROLLER)?;
    heart.set_state(hb_state::RUNNING, 0)?;
    tracing::info!(
        "ready: controller {}, {:?}, prefix {}",
        ctrl.name(),
        scn.mode,
        args.prefix
    );
    let ticks = scn.ticks();
    let lockstep_timeout = Duration::from_millis(scn.failsafe.lockstep_timeout_ms);
    // The plant is the clock: wait for its first tick for as long as the start may take.
    let first = wait_sample(&meas_sub, &mut heart, 0, args.start_timeout(), |_| true)?.ok_or_else(
        || NodeError::StartTimeout {
            secs: args.start_timeout_s,
            what: "the plant's first measurement".to_string(),
        },
    )?;
    let mut refs = InnerLoopRef::default();
    let mut guidance_ok = true;
    let mut steps = 0u64;
    let mut misses = 0u64;
    let publish = |c: &SurfaceCommand, st: &ControllerStatus| -> Result<(), BusError> {
        cmd_pub.publish(c)?;
        status_pub.publish(st)?;
        Ok(())
    };
    match scn.mode {
        Mode::Lockstep => {
            let plant_timeout = lockstep_timeout * 10;
            let mut m = first;
            let mut k = first.seq;
            loop {
                if guidance_ok {
                    // The reference of tick k exists only after measurement k, so waking on the
                    // reference alone gives one wake-up per tick; the measurement is queued.
                    let mut r = wait_ref(&ref_sub, &mut heart, k, lockstep_timeout)?;
                    if r.is_none() {
                        // Late guidance or late plant? Only a guidance that stays silent once
                        // measurement k is in is lost.
                        if m.seq < k {
                            m = next_measurement(&meas_sub, &mut heart, k, plant_timeout)?;
                        }
                        r = wait_ref(&ref_sub, &mut heart, k, lockstep_timeout)?;
                    }
                    match r {
                        Some(r) => {
                            refs = r;
                            k = r.source_seq;
                        }
                        None => {
                            guidance_ok = false;
                            heart.fault(
                                k,
                                m.sim_time_ns,
                                FAULT_GUIDANCE_LOST,
                                "guidance lost; holding the last references",
                            );
                        }
                    }
                }
                if m.seq < k {
                    m = next_measurement(&meas_sub, &mut heart, k, plant_timeout)?;
                }
                // The measurements' wake-ups are left pending on purpose: the reference is
                // what this loop blocks on, and a listener already notified costs the
                // plant's notifier no system call. A later wait on measurements just wakes
                // once early.
                let t = monotonic_ns();
                let c = ctrl.step(&m, &refs, dt_s);
                let mut st = ctrl.status();
                st.loop_time_ns = monotonic_ns() - t;
                publish(&c, &st)?;
                steps += 1;
                heart.beat(m.sim_time_ns)?;
                if m.seq + 1 >= ticks {
                    break;
                }
                k = m.seq + 1;
            }
        }
        Mode::Realtime => {
            super::enter_realtime(&scn);
            // The plant's tick k is published at epoch + k * period; run half a period
            // later so the measurement and the guidance's reference (a quarter period after
            // the tick) are both in.
            let epoch = first.mono_ns.saturating_sub(first.sim_time_ns);
            let allowed = u64::from(scn.failsafe.deadline_periods) * bus_ns;
            let mut stats =
                LoopStats::new("controller", f64::from(scn.rates.bus_hz), ticks as usize);
            let mut m = first;
            let mut last_meas_ns = monotonic_ns();
            let mut plant_late = false;
            let mut last_ref_ns = last_meas_ns;
            let mut have_ref = false;
            let mut recovery = super::Recovery::new(scn.failsafe.recover_periods);
            let k0 = first.seq;
            for k in k0..ticks {
                if super::stop_requested() {
                    return Err(NodeError::Interrupted);
                }
                let deadline = epoch + k * bus_ns + bus_ns / 2;
                rt::sleep_until_ns(deadline);
                let now = monotonic_ns();
                stats.woke(deadline, now);
                if let Some(x) = meas_sub.latest()? {
                    meas_sub.drain_events()?;
                    m = x;
                    last_meas_ns = now;
                }
                if let Some(r) = ref_sub.latest()? {
                    ref_sub.drain_events()?;
                    last_ref_ns = now;
                    if guidance_ok {
                        refs = r;
                        have_ref = true;
                    } else if recovery.on_time(true) {
                        guidance_ok = true;
                        refs = r;
                        heart.fault(
                            k,
                            m.sim_time_ns,
                            super::FAULT_GUIDANCE_RECOVERED,
                            &format!(
                                "guidance recovered: on time for {} periods; its references apply again",
                                scn.failsafe.recover_periods
                            ),
                        );
                    }
                } else if !guidance_ok {
                    recovery.on_time(false);
                }
                check_plant(
                    &meas_sub,
                    now.saturating_sub(last_meas_ns) > allowed,
                    &mut plant_late,
                    k,
                    scn.failsafe.deadline_periods,
                )?;
                if guidance_ok && now.saturating_sub(last_ref_ns) > allowed {
                    guidance_ok = false;
                    recovery = super::Recovery::new(scn.failsafe.recover_periods);
                    heart.fault(
                        k,
                        m.sim_time_ns,
                        FAULT_GUIDANCE_LOST,
                        "guidance lost; holding the last references",
                    );
                }
                if !have_ref && guidance_ok {
                    // Nothing to track yet (first period); the plant holds trim meanwhile.
                    stats.finished(deadline + bus_ns, monotonic_ns());
                    continue;
                }
                let t = monotonic_ns();
                let c = ctrl.step(&m, &refs, dt_s);
                let mut st = ctrl.status();
                let end = monotonic_ns();
                st.loop_time_ns = end - t;
                if end > deadline + bus_ns {
                    misses += 1;
                }
                st.deadline_misses = misses;
                publish(&c, &st)?;
                steps += 1;
                heart.beat(m.sim_time_ns)?;
                stats.finished(deadline + bus_ns, monotonic_ns());
            }
            rt::report(args.out.as_deref(), "controller", &[stats.summary()])?;
        }
    }
    let _ = heart.set_state(hb_state::STOPPING, ctrl.status().sim_time_ns);
    tracing::info!(
        "done: {steps} control steps{}",
        if guidance_ok {
            ""
        } else {
            " (guidance was lost)"
        }
    );
    Ok(())
}

/// The reference computed from tick `k` (or later); `None` if the guidance stayed silent for
/// `timeout` or left.
fn wait_ref(
    sub: &BusSubscriber<InnerLoopRef>,
    heart: &mut Heart,
    k: u64,
    timeout: Duration,
) -> Result<Option<InnerLoopRef>, NodeError> {
    match wait_sample(sub, heart, 0, timeout, |r| r.source_seq >= k) {
        Err(NodeError::Bus(BusError::PublisherGone { .. })) => Ok(None),
        r => r,
    }
}

/// Measurement `k` (or later); the plant being gone is an error the controller cannot
/// work around.
fn next_measurement(
    sub: &BusSubscriber<Measurement>,
    heart: &mut Heart,
    k: u64,
    timeout: Duration,
) -> Result<Measurement, NodeError> {
    match wait_sample(sub, heart, 0, timeout, |x| x.seq >= k) {
        Ok(Some(x)) => Ok(x),
        Ok(None) => Err(NodeError::PeerLost(format!(
            "plant lost: no measurement of tick {k} for {} ms",
            timeout.as_millis()
        ))),
        Err(NodeError::Bus(BusError::PublisherGone { how, .. })) => {
            Err(NodeError::PeerLost(format!("plant {how} before tick {k}")))
        }
        Err(e) => Err(e),
    }
}
