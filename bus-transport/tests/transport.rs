//! Real iceoryx2 services in shared memory: publisher limits, schema refusal, round trips,
//! lockstep wake-ups, WaitSet multiplexing and dead-node cleanup across processes.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bus_schema::layout::ScalarType;
use bus_schema::{
    services, BusPayload, ControllerStatus, Fault, GuidanceCommand, Heartbeat, InnerLoopRef,
    Measurement, PlantState, SurfaceCommand,
};
use bus_transport::iceoryx2::prelude::*;
use bus_transport::{cleanup_dead_nodes, BusError};

// The versions below are the current schema (2) and the next one (3).
const _: () = assert!(bus_schema::SCHEMA_VERSION == 2);

bus_schema::bus_payload! {
    /// SurfaceCommand as a future v3 peer defines it (one more field).
    pub struct SurfaceCommandV2 as "SurfaceCommand", version 3, service services::SURFACE_CMD;
    {
        /// Tick answered.
        pub plant_seq: u64 => "-",
        /// Aileron.
        pub aileron_deg: f64 => "deg",
        /// Elevator.
        pub elevator_deg: f64 => "deg",
        /// Rudder.
        pub rudder_deg: f64 => "deg",
        /// Equivalence ratio.
        pub equivalence_ratio: f64 => "-",
        /// Left elevon.
        pub left_elevon_deg: f64 => "deg",
        /// Right elevon.
        pub right_elevon_deg: f64 => "deg",
        /// Speed brake (new in v3).
        pub speed_brake_deg: f64 => "deg",
    }
}

bus_schema::bus_payload! {
    /// SurfaceCommand changed (rudder in rad) without bumping the version: same size, new fingerprint.
    pub struct SurfaceCommandSilentChange as "SurfaceCommand", version 2, service services::SURFACE_CMD;
    {
        /// Tick answered.
        pub plant_seq: u64 => "-",
        /// Aileron.
        pub aileron_deg: f64 => "deg",
        /// Elevator.
        pub elevator_deg: f64 => "deg",
        /// Rudder, now in radians.
        pub rudder_rad: f64 => "rad",
        /// Equivalence ratio.
        pub equivalence_ratio: f64 => "-",
        /// Left elevon.
        pub left_elevon_deg: f64 => "deg",
        /// Right elevon.
        pub right_elevon_deg: f64 => "deg",
    }
}

/// A value of `T` where every element of every field holds a distinct, non-zero value.
fn patterned<T: BusPayload>(salt: u64) -> T {
    let mut v = T::default();
    let bytes = bytemuck::bytes_of_mut(&mut v);
    for (i, f) in T::FIELDS.iter().enumerate() {
        for e in 0..f.count {
            let off = f.offset + e * f.scalar.size();
            let x = salt * 10_000 + i as u64 * 100 + e as u64 + 1;
            let at = &mut bytes[off..off + f.scalar.size()];
            match f.scalar {
                ScalarType::F64 => at.copy_from_slice(&(x as f64 + 0.25).to_le_bytes()),
                ScalarType::U64 => at.copy_from_slice(&x.to_le_bytes()),
                ScalarType::I64 => at.copy_from_slice(&(-(x as i64)).to_le_bytes()),
                ScalarType::U32 => at.copy_from_slice(&(x as u32).to_le_bytes()),
                ScalarType::U8 => at[0] = (x % 250) as u8 + 1,
            }
        }
    }
    v
}

fn bytes_of<T: BusPayload>(v: &T) -> Vec<u8> {
    bytemuck::bytes_of(v).to_vec()
}

fn round_trip<T: BusPayload>(bus: &bus_transport::Bus, salt: u64) {
    let sub = bus.subscriber::<T>().expect("subscriber");
    let publ = bus.publisher::<T>().expect("publisher");
    let sent = patterned::<T>(salt);
    let info = publ.publish(&sent).expect("publish");
    assert_eq!(info.receivers, 1, "{}", T::BASE_NAME);
    let got = sub
        .recv_timeout(Duration::from_secs(2))
        .expect("recv")
        .unwrap_or_else(|| panic!("{}: no sample", T::BASE_NAME));
    assert_eq!(
        got.mono_ns(),
        info.mono_ns,
        "{}: publish stamp",
        T::BASE_NAME
    );
    let mut expected = sent;
    expected.set_mono_ns(info.mono_ns);
    assert_eq!(
        bytes_of(&got),
        bytes_of(&expected),
        "{}: bytes differ",
        T::BASE_NAME
    );
    assert_eq!(got, expected, "{}", T::BASE_NAME);
    assert!(
        sub.try_recv().expect("recv").is_none(),
        "{}: duplicate",
        T::BASE_NAME
    );
}

#[test]
fn round_trip_preserves_every_field_of_every_payload() {
    let (iox, prefix) = common::unique("rt");
    let bus = common::bus("rt", &iox, &prefix);
    round_trip::<PlantState>(&bus, 1);
    round_trip::<Measurement>(&bus, 2);
    round_trip::<GuidanceCommand>(&bus, 3);
    round_trip::<InnerLoopRef>(&bus, 4);
    round_trip::<SurfaceCommand>(&bus, 5);
    round_trip::<ControllerStatus>(&bus, 6);
    round_trip::<Heartbeat>(&bus, 7);
    round_trip::<Fault>(&bus, 8);
}

#[test]
fn second_command_publisher_is_refused() {
    let (iox, prefix) = common::unique("pl");
    let a = common::bus("ctrl_a", &iox, &prefix);
    let b = common::bus("ctrl_b", &iox, &prefix);

    let _first = a.publisher::<SurfaceCommand>().expect("first publisher");
    match b.publisher::<SurfaceCommand>() {
        Err(BusError::PublisherLimit { service, max, kind }) => {
            assert_eq!(service, format!("{prefix}/surface_cmd"));
            assert_eq!(max, 1);
            assert_eq!(kind, "command");
        }
        other => panic!("second surface publisher not refused: {other:?}"),
    }
    // Same process, same node: still refused.
    assert!(matches!(
        a.publisher::<SurfaceCommand>(),
        Err(BusError::PublisherLimit { .. })
    ));
    // The other command services too.
    let _g = a.publisher::<GuidanceCommand>().expect("guidance");
    assert!(matches!(
        b.publisher::<GuidanceCommand>(),
        Err(BusError::PublisherLimit { .. })
    ));
    let _r = a.publisher::<InnerLoopRef>().expect("inner ref");
    assert!(matches!(
        b.publisher::<InnerLoopRef>(),
        Err(BusError::PublisherLimit { .. })
    ));
    // Broadcast services accept several publishers.
    let _h1 = a.publisher::<Heartbeat>().expect("hb a");
    let _h2 = b.publisher::<Heartbeat>().expect("hb b");
}

#[test]
fn publisher_slot_is_released_on_drop() {
    let (iox, prefix) = common::unique("rel");
    let bus = common::bus("rel", &iox, &prefix);
    let first = bus.publisher::<SurfaceCommand>().expect("first");
    drop(first);
    bus.publisher::<SurfaceCommand>()
        .expect("publisher after the first one was dropped");
}

#[test]
fn schema_version_mismatch_is_refused_naming_both_versions() {
    let (iox, prefix) = common::unique("ver");
    let v1 = common::bus("v1", &iox, &prefix);
    let v2 = common::bus("v2", &iox, &prefix);
    let service = format!("{prefix}/surface_cmd");

    let _sub = v1.subscriber::<SurfaceCommand>().expect("v1 subscriber");
    let err = v2
        .publisher::<SurfaceCommandV2>()
        .expect_err("v2 publisher must be refused");
    let msg = err.to_string();
    let BusError::SchemaMismatch(m) = &err else {
        panic!("wrong error: {err:?}");
    };
    let theirs = m.theirs.as_ref().expect("existing type read");
    assert_eq!(theirs.parsed.as_ref().map(|p| p.version), Some(2));
    assert_eq!(m.ours.parsed.as_ref().map(|p| p.version), Some(3));
    let expected = format!(
        "service '{service}' carries ghv.SurfaceCommand v2 (fingerprint {:016x}, {} bytes) \
         but this peer speaks ghv.SurfaceCommand v3 (fingerprint {:016x}, {} bytes)",
        SurfaceCommand::FINGERPRINT,
        core::mem::size_of::<SurfaceCommand>(),
        SurfaceCommandV2::FINGERPRINT,
        core::mem::size_of::<SurfaceCommandV2>(),
    );
    assert_eq!(msg, expected);

    // Subscribers are refused the same way.
    assert!(matches!(
        v2.subscriber::<SurfaceCommandV2>(),
        Err(BusError::SchemaMismatch(_))
    ));
}

#[test]
fn older_peer_is_refused_by_newer_service() {
    let (iox, prefix) = common::unique("old");
    let v2 = common::bus("v2", &iox, &prefix);
    let v1 = common::bus("v1", &iox, &prefix);
    let _p = v2.publisher::<SurfaceCommandV2>().expect("v2 creates");
    let msg = v1
        .subscriber::<SurfaceCommand>()
        .expect_err("v1 refused")
        .to_string();
    assert!(msg.contains("carries ghv.SurfaceCommand v3"), "{msg}");
    assert!(
        msg.contains("this peer speaks ghv.SurfaceCommand v2"),
        "{msg}"
    );
}

#[test]
fn same_version_different_layout_is_called_out() {
    let (iox, prefix) = common::unique("fp");
    let a = common::bus("a", &iox, &prefix);
    let b = common::bus("b", &iox, &prefix);
    assert_eq!(
        core::mem::size_of::<SurfaceCommand>(),
        core::mem::size_of::<SurfaceCommandSilentChange>()
    );
    assert_ne!(
        SurfaceCommand::FINGERPRINT,
        SurfaceCommandSilentChange::FINGERPRINT
    );
    let _p = a.publisher::<SurfaceCommand>().expect("create");
    let msg = b
        .subscriber::<SurfaceCommandSilentChange>()
        .expect_err("refused")
        .to_string();
    assert!(msg.contains("without bumping SCHEMA_VERSION"), "{msg}");
}

#[test]
fn foreign_type_on_our_service_is_named() {
    let (iox, prefix) = common::unique("for");
    let bus = common::bus("ours", &iox, &prefix);
    let name = ServiceName::new(&format!("{prefix}/plant_state")).expect("name");
    let _foreign = bus
        .node()
        .service_builder(&name)
        .publish_subscribe::<u64>()
        .create()
        .expect("foreign service");
    let msg = bus
        .subscriber::<PlantState>()
        .expect_err("refused")
        .to_string();
    assert!(
        msg.contains("foreign type 'u64' (8 bytes, align 8)"),
        "{msg}"
    );
    assert!(msg.contains("ghv.PlantState v2"), "{msg}");
}

#[test]
fn command_service_created_with_several_publishers_is_refused() {
    let (iox, prefix) = common::unique("pol");
    let bus = common::bus("pol", &iox, &prefix);
    let name = ServiceName::new(&format!("{prefix}/surface_cmd")).expect("name");
    // A peer that forgot max_publishers(1) creates the service first.
    let _rogue = bus
        .node()
        .service_builder(&name)
        .publish_subscribe::<bus_transport::Wire<SurfaceCommand>>()
        .max_publishers(4)
        .subscriber_max_buffer_size(services::SURFACE_CMD.max_queue())
        .enable_safe_overflow(true)
        .create()
        .expect("rogue service");
    match bus.publisher::<SurfaceCommand>() {
        Err(BusError::Policy { what, .. }) => {
            assert!(what.contains("allows 4 publishers"), "{what}")
        }
        other => panic!("expected policy refusal, got {other:?}"),
    }
}

#[test]
fn a_service_created_with_smaller_limits_is_refused_naming_the_limit_and_both_values() {
    let (iox, prefix) = common::unique("lim");
    let bus = common::bus("lim", &iox, &prefix);
    let name = ServiceName::new(&format!("{prefix}/inner_ref")).expect("name");
    // A peer that took a subscriber's own queue length for the service's limit.
    let _small = bus
        .node()
        .service_builder(&name)
        .publish_subscribe::<bus_transport::Wire<InnerLoopRef>>()
        .max_publishers(1)
        .max_subscribers(8)
        .subscriber_max_buffer_size(4)
        .history_size(0)
        .enable_safe_overflow(true)
        .create()
        .expect("small service");
    match bus.subscriber::<InnerLoopRef>() {
        Err(BusError::Policy { what, .. }) => assert_eq!(
            what,
            format!(
                "subscriber_max_buffer_size is 4, the contract requires at least {}",
                services::INNER_REF.max_queue()
            )
        ),
        other => panic!("expected policy refusal, got {other:?}"),
    }
}

#[test]
fn service_carries_informational_attributes() {
    let (iox, prefix) = common::unique("attr");
    let bus = common::bus("attr", &iox, &prefix);
    let _p = bus.publisher::<SurfaceCommand>().expect("publisher");
    let name = ServiceName::new(&format!("{prefix}/surface_cmd")).expect("name");
    let details = <ipc::Service as bus_transport::iceoryx2::service::Service>::details(
        &name,
        bus.node().config(),
        MessagingPattern::PublishSubscribe,
    )
    .expect("details")
    .expect("exists");
    let attrs = details.static_details.attributes();
    let get = |k: &str| {
        let key =
            bus_transport::iceoryx2::service::attribute::AttributeKey::try_from(k).expect("key");
        attrs.key_value(&key, 0).map(|v| v.to_string())
    };
    assert_eq!(
        get("ghv.type_name").as_deref(),
        Some(SurfaceCommand::bus_type_name())
    );
    assert_eq!(get("ghv.schema_version").as_deref(), Some("2"));
    assert_eq!(
        get("ghv.fingerprint"),
        Some(format!("{:016x}", SurfaceCommand::FINGERPRINT))
    );
}

#[test]
fn lockstep_plant_waits_for_command_of_each_tick() {
    const TICKS: u64 = 300;
    let (iox, prefix) = common::unique("ls");
    let cfg = common::config(&iox, true);
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();

    let ctrl_cfg = cfg.clone();
    let ctrl_prefix = prefix.clone();
    let controller = std::thread::spawn(move || -> Result<u64, BusError> {
        let bus = bus_transport::Bus::with_config("controller", &ctrl_prefix, &ctrl_cfg)?;
        let states = bus.subscriber::<PlantState>()?;
        let cmds = bus.publisher::<SurfaceCommand>()?;
        ready_tx.send(()).ok();
        let mut served = 0;
        for k in 0..TICKS {
            let s = states
                .wait_for(Duration::from_secs(5), |s| s.seq == k)?
                .ok_or(BusError::Policy {
                    service: "test".into(),
                    what: format!("controller timed out at tick {k}"),
                })?;
            let c = SurfaceCommand::mixed(s.seq, s.alt_ft * 1e-3, -s.alt_ft * 1e-3, 0.0, 0.5);
            cmds.publish(&c)?;
            served += 1;
        }
        Ok(served)
    });

    let bus = bus_transport::Bus::with_config("plant", &prefix, &cfg).expect("bus");
    let cmds = bus.subscriber::<SurfaceCommand>().expect("cmd sub");
    let states = bus.publisher::<PlantState>().expect("state pub");
    ready_rx
        .recv_timeout(Duration::from_secs(5))
        .expect("controller ready");
    let start = Instant::now();
    for k in 0..TICKS {
        let s = PlantState {
            seq: k,
            sim_time_ns: k * 10_000_000,
            alt_ft: 80_000.0 + k as f64,
            ..Default::default()
        };
        states.publish(&s).expect("publish");
        let c = cmds
            .wait_for(Duration::from_secs(5), |c| c.plant_seq == k)
            .expect("wait")
            .unwrap_or_else(|| panic!("no command for tick {k}"));
        assert_eq!(c.aileron_deg, s.alt_ft * 1e-3);
        assert_eq!(c.mixing_error_deg(), 0.0);
    }
    let elapsed = start.elapsed();
    assert_eq!(controller.join().expect("join").expect("controller"), TICKS);
    // Blocking wake-ups, not timeouts: 300 round trips take far less than one timeout.
    assert!(elapsed < Duration::from_secs(5), "{elapsed:?}");
}

#[test]
fn waitset_multiplexes_subscribers_and_blocks_until_data() {
    let (iox, prefix) = common::unique("ws");
    let cfg = common::config(&iox, true);
    let bus = bus_transport::Bus::with_config("ctrl", &prefix, &cfg).expect("bus");
    let meas = bus.subscriber::<Measurement>().expect("meas");
    let guid = bus.subscriber::<GuidanceCommand>().expect("guid");

    let pub_cfg = cfg.clone();
    let pub_prefix = prefix.clone();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let publisher = std::thread::spawn(move || {
        let bus = bus_transport::Bus::with_config("plant", &pub_prefix, &pub_cfg).expect("bus");
        let p = bus.publisher::<Measurement>().expect("pub");
        ready_tx.send(()).ok();
        std::thread::sleep(Duration::from_millis(100));
        p.publish(&Measurement {
            seq: 42,
            mach: 6.0,
            ..Default::default()
        })
        .expect("publish");
        // Keep the publisher alive until the waiter is done.
        std::thread::sleep(Duration::from_millis(300));
    });
    ready_rx.recv().expect("ready");

    let ws = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("waitset");
    let g_meas = ws.attach_notification(meas.listener()).expect("attach");
    let g_guid = ws.attach_notification(guid.listener()).expect("attach");
    let start = Instant::now();
    let mut got = None;
    let mut guidance_woke = false;
    ws.wait_and_process_once_with_timeout(
        |id| {
            if id.has_event_from(&g_meas) {
                meas.drain_events().expect("drain");
                got = meas.try_recv().expect("recv");
            }
            if id.has_event_from(&g_guid) {
                guidance_woke = true;
            }
            CallbackProgression::Continue
        },
        Duration::from_secs(3),
    )
    .expect("wait");
    let waited = start.elapsed();
    publisher.join().expect("join");
    let m = got.expect("measurement delivered through the WaitSet");
    assert_eq!((m.seq, m.mach), (42, 6.0));
    assert!(!guidance_woke);
    assert!(
        waited >= Duration::from_millis(80),
        "returned before data: {waited:?}"
    );
}

#[test]
fn waiting_subscriber_learns_its_publisher_shut_down() {
    let (iox, prefix) = common::unique("gone");
    let bus = common::bus("plant", &iox, &prefix);
    let sub = bus.subscriber::<SurfaceCommand>().expect("sub");
    let publ = bus.publisher::<SurfaceCommand>().expect("pub");
    publ.publish(&SurfaceCommand::mixed(0, 0.0, 0.0, 0.0, 0.0))
        .expect("publish");
    // Receiving once maps the publisher's data segment into the subscriber.
    let first = sub
        .recv_timeout(Duration::from_secs(1))
        .expect("recv")
        .expect("sample");
    assert_eq!(first.plant_seq, 0);
    publ.publish(&SurfaceCommand::mixed(1, 0.0, 0.0, 0.0, 0.0))
        .expect("publish");
    drop(publ);
    // A sample sent just before the drop is still delivered (expired connection)...
    let last = sub
        .recv_timeout(Duration::from_secs(1))
        .expect("recv")
        .expect("last sample");
    assert_eq!(last.plant_seq, 1);
    // ...then the wait ends with a typed error instead of sleeping until the timeout.
    let start = Instant::now();
    match sub.recv_timeout(Duration::from_secs(5)) {
        Err(BusError::PublisherGone { how, .. }) => assert_eq!(how, "shut down"),
        other => panic!("expected PublisherGone, got {other:?}"),
    }
    assert!(start.elapsed() < Duration::from_secs(1));
}

const CHILD_ENV: &str = "GHV_BUS_TEST_CHILD";

/// Not a test: the body of the child process spawned by the stale-resource tests.
/// It opens the surface-command publisher, says READY and waits to be killed.
#[test]
#[ignore = "helper process for stale_resource tests, run only as a child"]
fn child_holds_surface_publisher() {
    let Ok(spec) = std::env::var(CHILD_ENV) else {
        return;
    };
    let (iox, prefix) = spec.split_once('|').expect("iox|prefix");
    let cfg = common::config(iox, true);
    let bus = bus_transport::Bus::with_config("doomed_controller", prefix, &cfg).expect("bus");
    let p = bus.publisher::<SurfaceCommand>().expect("child publisher");
    p.publish(&SurfaceCommand::mixed(1, 1.0, 1.0, 0.0, 0.3))
        .expect("publish");
    println!("GHV_CHILD_READY");
    std::thread::sleep(Duration::from_secs(60));
}

/// Spawns the child process that holds the v1 surface-command publisher; returns once it
/// is READY.
fn spawn_child(iox: &str, prefix: &str) -> std::process::Child {
    let mut child = Command::new(std::env::current_exe().expect("exe"))
        .args([
            "--exact",
            "child_holds_surface_publisher",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, format!("{iox}|{prefix}"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn child");
    let stdout = child.stdout.take().expect("stdout");
    let mut ready = false;
    for line in BufReader::new(stdout).lines() {
        // libtest prints "test <name> ... " on the same line first.
        if line.expect("read").contains("GHV_CHILD_READY") {
            ready = true;
            break;
        }
    }
    assert!(ready, "child never became ready");
    child
}

/// Spawns the child, checks the live child blocks a second publisher, then SIGKILLs it.
/// Returns its pid.
fn spawn_and_kill_child(iox: &str, prefix: &str, probe: &bus_transport::Bus) -> u32 {
    let mut child = spawn_child(iox, prefix);
    let pid = child.id();
    // Cross-process: the live child's publisher blocks ours.
    assert!(
        matches!(
            probe.publisher::<SurfaceCommand>(),
            Err(BusError::PublisherLimit { .. })
        ),
        "second publisher (other process) not refused"
    );
    child.kill().expect("SIGKILL child");
    child.wait().expect("reap child");
    pid
}

#[test]
fn schema_mismatch_across_processes_names_both_versions() {
    let (iox, prefix) = common::unique("xver");
    let mut child = spawn_child(&iox, &prefix);
    let bus = common::bus("v2_plant", &iox, &prefix);
    let res = bus.subscriber::<SurfaceCommandV2>();
    child.kill().expect("kill");
    child.wait().expect("reap");
    let msg = res.expect_err("v2 subscriber must be refused").to_string();
    assert!(
        msg.starts_with(&format!(
            "service '{prefix}/surface_cmd' carries ghv.SurfaceCommand v2"
        )),
        "{msg}"
    );
    assert!(
        msg.contains("this peer speaks ghv.SurfaceCommand v3"),
        "{msg}"
    );
    // Leave no dead node behind for the next run.
    bus.cleanup_dead_nodes().expect("cleanup");
}

#[test]
fn stale_publisher_of_killed_process_is_removed_by_cleanup() {
    // Own iceoryx2 prefix: a cleanup here must not see other tests' nodes, and theirs not ours.
    let iox = "ghvtstale1_".to_string();
    let (_, prefix) = common::unique("stale");
    // Auto-cleanup off: only our explicit call may release the dead child's resources.
    let cfg = common::config(&iox, false);
    let bus = bus_transport::Bus::with_config("next_run", &prefix, &cfg).expect("bus");
    let pid = spawn_and_kill_child(&iox, &prefix, &bus);

    // The dead child's publisher still occupies the only slot...
    assert!(
        matches!(
            bus.publisher::<SurfaceCommand>(),
            Err(BusError::PublisherLimit { .. })
        ),
        "stale publisher did not block; the test would prove nothing"
    );
    // ...until the dead node is cleaned up.
    let report = cleanup_dead_nodes(&cfg, Duration::from_secs(2)).expect("cleanup");
    assert!(report.failed.is_empty(), "{report:?}");
    assert!(
        report.removed.iter().any(|d| d.pid == Some(i64::from(pid))),
        "child {pid} not in {report:?}"
    );
    let p = bus
        .publisher::<SurfaceCommand>()
        .expect("publisher after cleanup");
    // And the service is usable end to end again.
    let sub = bus.subscriber::<SurfaceCommand>().expect("sub");
    p.publish(&SurfaceCommand::mixed(9, 0.0, 1.0, 0.0, 0.2))
        .expect("publish");
    let got = sub
        .recv_timeout(Duration::from_secs(1))
        .expect("recv")
        .expect("sample");
    assert_eq!(got.plant_seq, 9);
    // A second cleanup finds the child gone for good.
    let again = cleanup_dead_nodes(&cfg, Duration::from_secs(1)).expect("cleanup");
    assert!(
        !again.removed.iter().any(|d| d.pid == Some(i64::from(pid))),
        "{again:?}"
    );
}

#[test]
fn next_run_starts_after_killed_run_with_startup_cleanup() {
    let iox = "ghvtstale2_".to_string();
    let (_, prefix) = common::unique("next");
    let cfg = common::config(&iox, false);
    let probe = bus_transport::Bus::with_config("probe", &prefix, &cfg).expect("bus");
    let pid = spawn_and_kill_child(&iox, &prefix, &probe);
    drop(probe);
    // What a real process does at start-up: new node, cleanup, open its ports.
    let bus = bus_transport::Bus::with_config("controller", &prefix, &cfg).expect("bus");
    let report = bus.cleanup_dead_nodes().expect("cleanup");
    assert!(
        report.removed.iter().any(|d| d.pid == Some(i64::from(pid))),
        "child {pid} not in {report:?}"
    );
    bus.publisher::<SurfaceCommand>()
        .expect("publisher in the next run");
}
