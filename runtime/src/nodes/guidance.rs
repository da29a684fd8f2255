//! `ghv-guidance`: steps the guidance law on the plant's `Measurement` (the same
//! `Guidance::step` as the in-process runner) and publishes the `InnerLoopRef` every bus
//! tick and the `GuidanceCommand` at the guidance rate.

use super::rt::{self, LoopStats};
use super::{check_plant, wait_sample, Heart, NodeArgs, NodeError};
use crate::runner::{build_guidance, setup_plant};
use crate::scenario::Mode;
use bus_schema::clock::monotonic_ns;
use bus_schema::services::GUIDANCE_RATE_HZ;
use bus_schema::{hb_state, role, Bus, BusError};
use bus_schema::{GuidanceCommand, InnerLoopRef, Measurement};
use std::time::Duration;

/// Runs the guidance process.
pub fn run(args: &NodeArgs) -> Result<(), NodeError> {
    let scn = args.scenario()?;
    super::apply_affinity(role::GUIDANCE, &scn, &args.prefix);
    // The plant model only for the trim the outer loops start from; no controller here.
    let s = setup_plant(&scn).map_err(NodeError::Setup)?;
    let mut g = build_guidance(&scn, &s.plant);
    let dt_s = s.plant.bus_period_ns() as f64 * 1e-9;
    let bus_ns = s.plant.bus_period_ns();
    // Guidance commands go out at the (slower) guidance rate, every `cmd_every` ticks.
    let cmd_every = u64::from((scn.rates.bus_hz / GUIDANCE_RATE_HZ).max(1));
    let bus = Bus::new("ghv-guidance", &args.prefix)?;
    super::cleanup(&bus);
    let ref_pub = bus.publisher::<InnerLoopRef>()?;
    let cmd_pub = bus.publisher::<GuidanceCommand>()?;
    let meas_sub = bus.subscriber::<Measurement>()?;
    let mut heart = Heart::new(&bus, role::GUIDANCE)?;
    heart.set_state(hb_state::RUNNING, 0)?;
    tracing::info!("ready: {:?}, prefix {}", scn.mode, args.prefix);
    let ticks = scn.ticks();
    let plant_timeout = Duration::from_millis(scn.failsafe.lockstep_timeout_ms) * 10;
    let first = wait_sample(&meas_sub, &mut heart, 0, args.start_timeout(), |_| true)?.ok_or_else(
        || NodeError::StartTimeout {
            secs: args.start_timeout_s,
            what: "the plant's first measurement".to_string(),
        },
    )?;
    let publish =
        |m: &Measurement, c: &GuidanceCommand, r: &InnerLoopRef| -> Result<(), BusError> {
            ref_pub.publish(r)?;
            if m.seq.is_multiple_of(cmd_every) {
                cmd_pub.publish(c)?;
            }
            Ok(())
        };
    let mut steps = 0u64;
    match scn.mode {
        Mode::Lockstep => {
            let mut m = first;
            loop {
                let (c, r) = g.step(&m, dt_s);
                publish(&m, &c, &r)?;
                steps += 1;
                heart.beat(m.sim_time_ns)?;
                if m.seq + 1 >= ticks {
                    break;
                }
                let k = m.seq + 1;
                m = match wait_sample(&meas_sub, &mut heart, m.sim_time_ns, plant_timeout, |x| {
                    x.seq >= k
                }) {
                    Ok(Some(x)) => x,
                    Ok(None) => {
                        return Err(NodeError::PeerLost(format!(
                            "plant lost: no measurement of tick {k} for {} ms",
                            plant_timeout.as_millis()
                        )))
                    }
                    Err(NodeError::Bus(BusError::PublisherGone { how, .. })) => {
                        return Err(NodeError::PeerLost(format!("plant {how} before tick {k}")))
                    }
                    Err(e) => return Err(e),
                };
            }
        }
        Mode::Realtime => {
            super::enter_realtime(&scn);
            // A quarter period after the plant's tick: the measurement is in, and the
            // controller (half a period after the tick) finds this reference.
            let epoch = first.mono_ns.saturating_sub(first.sim_time_ns);
            let allowed = u64::from(scn.failsafe.deadline_periods) * bus_ns;
            let mut stats = LoopStats::new("guidance", f64::from(scn.rates.bus_hz), ticks as usize);
            let mut m = first;
            let mut last_meas_ns = monotonic_ns();
            let mut plant_late = false;
            for k in first.seq..ticks {
                if super::stop_requested() {
                    return Err(NodeError::Interrupted);
                }
                let deadline = epoch + k * bus_ns + bus_ns / 4;
                rt::sleep_until_ns(deadline);
                let now = monotonic_ns();
                stats.woke(deadline, now);
                if let Some(x) = meas_sub.latest()? {
                    meas_sub.drain_events()?;
                    m = x;
                    last_meas_ns = now;
                }
                check_plant(
                    &meas_sub,
                    now.saturating_sub(last_meas_ns) > allowed,
                    &mut plant_late,
                    k,
                    scn.failsafe.deadline_periods,
                )?;
                let (c, r) = g.step(&m, dt_s);
                publish(&m, &c, &r)?;
                steps += 1;
                heart.beat(m.sim_time_ns)?;
                stats.finished(deadline + bus_ns, monotonic_ns());
            }
            rt::report(args.out.as_deref(), "guidance", &[stats.summary()])?;
        }
    }
    let _ = heart.set_state(hb_state::STOPPING, 0);
    tracing::info!("done: {steps} guidance steps");
    Ok(())
}
