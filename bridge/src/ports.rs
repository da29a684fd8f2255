//! The iceoryx2 side of a link: one port per carried service, typed by the service's
//! payload, handing the payload's bytes over unchanged (`repr(C)`, no re-encoding; only
//! `mono_ns`, a per-host clock, is stamped again by the publisher on each host).

use crate::BridgeError;
use bus_schema::services::{primary_topic, ServiceSpec};
use bus_schema::BusPayload;
use bus_transport::iceoryx2::port::listener::Listener;
use bus_transport::iceoryx2::prelude::*;
use bus_transport::{Bus, BusPublisher, BusSubscriber, Ipc};
use std::time::Duration;

/// Calls `$body` with `$T` the payload type of `$topic` (a primary topic), or evaluates
/// `$other` for a topic the bridge does not carry.
macro_rules! with_payload {
    ($topic:expr, $T:ident => $body:expr, $other:expr) => {
        match $topic {
            "plant_state" => {
                type $T = bus_schema::PlantState;
                $body
            }
            "measurement" => {
                type $T = bus_schema::Measurement;
                $body
            }
            "guidance_cmd" => {
                type $T = bus_schema::GuidanceCommand;
                $body
            }
            "inner_ref" => {
                type $T = bus_schema::InnerLoopRef;
                $body
            }
            "surface_cmd" => {
                type $T = bus_schema::SurfaceCommand;
                $body
            }
            "controller_status" => {
                type $T = bus_schema::ControllerStatus;
                $body
            }
            "arbitration" => {
                type $T = bus_schema::Arbitration;
                $body
            }
            "heartbeat" => {
                type $T = bus_schema::Heartbeat;
                $body
            }
            "fault" => {
                type $T = bus_schema::Fault;
                $body
            }
            "log" => {
                type $T = bus_schema::LogLine;
                $body
            }
            _ => $other,
        }
    };
}

/// The role code a broadcast payload carries (heartbeats, faults, log lines); the
/// bridge carries those of its role only, so a peer cannot speak for another process.
fn role_of(topic: &str, bytes: &[u8]) -> Option<u64> {
    fn get<T: BusPayload>(bytes: &[u8], f: fn(&T) -> u64) -> Option<u64> {
        bytemuck::try_pod_read_unaligned::<T>(bytes)
            .ok()
            .map(|t| f(&t))
    }
    match topic {
        "heartbeat" => get::<bus_schema::Heartbeat>(bytes, |h| h.role),
        "fault" => get::<bus_schema::Fault>(bytes, |f| f.role),
        "log" => get::<bus_schema::LogLine>(bytes, |l| l.role),
        _ => None,
    }
}

/// The bus type name (`ghv.<Base>.v<version>.<fingerprint>`) of a service's payload.
pub fn type_name(spec: &ServiceSpec) -> Option<&'static str> {
    with_payload!(primary_topic(spec), T => Some(T::bus_type_name()), None)
}

/// Whether a message of `spec` from the far end may be published here: the payload's
/// exact size and, for broadcast services, the role the link belongs to.
pub fn admissible(spec: &ServiceSpec, bytes: &[u8], role: u64) -> bool {
    let topic = primary_topic(spec);
    let size = with_payload!(topic, T => Some(core::mem::size_of::<T>()), None);
    size == Some(bytes.len()) && role_of(topic, bytes).is_none_or(|r| r == role)
}

/// A service read from this host's bus and sent over the link.
pub trait Outbound {
    /// The service.
    fn spec(&self) -> &ServiceSpec;
    /// Its listener, to wake the bridge.
    fn listener(&self) -> &Listener<Ipc>;
    /// Hands every queued sample's bytes to `send`; returns how many.
    fn drain(&self, send: &mut dyn FnMut(&[u8])) -> Result<usize, BridgeError>;
}

struct Out<T: BusPayload> {
    spec: ServiceSpec,
    sub: BusSubscriber<T>,
}

impl<T: BusPayload> Outbound for Out<T> {
    fn spec(&self) -> &ServiceSpec {
        &self.spec
    }
    fn listener(&self) -> &Listener<Ipc> {
        self.sub.listener()
    }
    fn drain(&self, send: &mut dyn FnMut(&[u8])) -> Result<usize, BridgeError> {
        self.sub.drain_events()?;
        let mut n = 0;
        while let Some(s) = self.sub.try_recv()? {
            send(bytemuck::bytes_of(&s));
            n += 1;
        }
        Ok(n)
    }
}

/// The outbound loop of both ends of a link: wakes on every port's listener (or after
/// `period`), hands each queued sample of `outs[i]` to `send(i, bytes)`, and goes on while
/// `tick` (called once per wake, before the wait) says so; a last pass then drains what was
/// queued before the end.
pub fn forward(
    outs: &[Box<dyn Outbound>],
    period: Duration,
    mut tick: impl FnMut() -> Result<bool, BridgeError>,
    mut send: impl FnMut(usize, &[u8]) -> Result<(), BridgeError>,
) -> Result<(), BridgeError> {
    let wait_err = |e: &dyn core::fmt::Debug| BridgeError::Link(format!("waitset: {e:?}"));
    let ws = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| wait_err(&e))?;
    let mut guards = Vec::new();
    for o in outs {
        guards.push(
            ws.attach_notification(o.listener())
                .map_err(|e| wait_err(&e))?,
        );
    }
    let _period = ws.attach_interval(period).map_err(|e| wait_err(&e))?;
    loop {
        let more = tick()?;
        ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Stop, period)
            .map_err(|e| wait_err(&e))?;
        let mut err = None;
        for (i, o) in outs.iter().enumerate() {
            o.drain(&mut |bytes| {
                if err.is_none() {
                    err = send(i, bytes).err();
                }
            })?;
        }
        if let Some(e) = err {
            return Err(e);
        }
        if !more {
            return Ok(());
        }
    }
}

/// A service received over the link and published on this host's bus.
pub trait Inbound {
    /// The service.
    fn spec(&self) -> &ServiceSpec;
    /// Publishes one message of the far end (already found [`admissible`]).
    fn publish(&self, bytes: &[u8]) -> Result<(), BridgeError>;
}

struct In<T: BusPayload> {
    spec: ServiceSpec,
    publ: BusPublisher<T>,
}

impl<T: BusPayload> Inbound for In<T> {
    fn spec(&self) -> &ServiceSpec {
        &self.spec
    }
    fn publish(&self, bytes: &[u8]) -> Result<(), BridgeError> {
        let t: T = bytemuck::try_pod_read_unaligned(bytes).map_err(|_| {
            BridgeError::Link(format!(
                "{}: a message of {} bytes",
                self.spec.topic,
                bytes.len()
            ))
        })?;
        self.publ.publish(&t)?;
        Ok(())
    }
}

fn unsupported(spec: &ServiceSpec) -> BridgeError {
    BridgeError::Usage(format!("the bridge does not carry `{}`", spec.topic))
}

/// Subscribes to `spec` on `bus`, for sending over the link.
pub fn outbound(bus: &Bus, spec: &ServiceSpec) -> Result<Box<dyn Outbound>, BridgeError> {
    with_payload!(
        primary_topic(spec),
        T => Ok(Box::new(Out::<T> {
            spec: *spec,
            sub: bus.subscriber_on::<T>(spec)?,
        }) as Box<dyn Outbound>),
        Err(unsupported(spec))
    )
}

/// Opens the publisher of `spec` on `bus`, for what comes over the link.
pub fn inbound(bus: &Bus, spec: &ServiceSpec) -> Result<Box<dyn Inbound>, BridgeError> {
    with_payload!(
        primary_topic(spec),
        T => Ok(Box::new(In::<T> {
            spec: *spec,
            publ: bus.publisher_on::<T>(spec)?,
        }) as Box<dyn Inbound>),
        Err(unsupported(spec))
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus_schema::process::Role;

    #[test]
    fn every_service_a_remote_role_uses_is_carried() {
        for r in Role::ALL.into_iter().filter(|r| r.may_be_remote()) {
            for s in r.reads().iter().chain(&r.writes()) {
                assert!(type_name(s).is_some(), "{r:?} {}", s.topic);
            }
        }
    }

    #[test]
    fn broadcasts_of_another_role_and_wrong_sizes_are_not_admitted() {
        let spec = bus_schema::services::HEARTBEAT;
        let mut h = bus_schema::Heartbeat {
            role: bus_schema::role::CONTROLLER,
            ..Default::default()
        };
        assert!(admissible(
            &spec,
            bytemuck::bytes_of(&h),
            bus_schema::role::CONTROLLER
        ));
        h.role = bus_schema::role::PLANT;
        assert!(!admissible(
            &spec,
            bytemuck::bytes_of(&h),
            bus_schema::role::CONTROLLER
        ));
        assert!(!admissible(&spec, &[0u8; 3], bus_schema::role::CONTROLLER));
        let m = bus_schema::Measurement::default();
        let ms = bus_schema::services::MEASUREMENT;
        assert!(admissible(&ms, bytemuck::bytes_of(&m), 0));
        assert!(!admissible(&ms, &bytemuck::bytes_of(&m)[1..], 0));
    }
}
