//! The GHV bus transport: the `bus-schema` payloads on iceoryx2 zero-copy shared memory,
//! enforcing the bus contract. The only crate that links iceoryx2.
//!
//! One lockstep tick as the plant sees it:
//!
//! ```no_run
//! use bus_schema::{services::DEFAULT_PREFIX, PlantState, SurfaceCommand};
//! use bus_transport::Bus;
//! use std::time::Duration;
//!
//! let bus = Bus::new("plant", DEFAULT_PREFIX)?;
//! bus.cleanup_dead_nodes()?; // a killed predecessor must not block our ports
//! let state_pub = bus.publisher::<PlantState>()?;
//! let cmd_sub = bus.subscriber::<SurfaceCommand>()?;
//! let k = 0;
//! state_pub.publish(&PlantState { seq: k, ..Default::default() })?;
//! let cmd = cmd_sub.wait_for(Duration::from_millis(50), |c| c.plant_seq == k)?;
//! # let _ = cmd;
//! # Ok::<(), bus_transport::BusError>(())
//! ```
//!
//! Pattern: every payload `T` lives on the publish-subscribe service `<prefix>/<topic>` and
//! on an event service with the same name. [`BusPublisher::publish`] sends the sample and
//! then notifies [`EVENT_SAMPLE`]; [`BusSubscriber::recv_timeout`] drains samples and,
//! when there are none, blocks in `Listener::timed_wait` (no spinning). The listener is
//! exposed so several subscribers can be multiplexed with an iceoryx2 `WaitSet`.
//!
//! Contract enforcement:
//! * the iceoryx2 type name is `ghv.<Base>.v<version>.<fingerprint>`; iceoryx2 refuses a
//!   peer with another name/size/alignment, and we turn that refusal into
//!   [`BusError::SchemaMismatch`] naming both sides by reading the existing service's
//!   static config;
//! * command services are created with `max_publishers(1)`; a second publisher fails with
//!   [`BusError::PublisherLimit`], and a command service someone else created with a
//!   looser limit is refused with [`BusError::Policy`];
//! * [`cleanup_dead_nodes`] removes resources of crashed processes through iceoryx2's
//!   dead-node API; nothing under `/dev/shm` is ever deleted by hand.

use core::time::Duration;
use std::time::Instant;

use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError,
};
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as StaticPattern;

use bus_schema::layout::ParsedTypeName;
use bus_schema::services::{
    ServiceKind, ServiceSpec, EVENT_ID_MAX, EVENT_PUBLISHER_DEAD, EVENT_PUBLISHER_DROPPED,
    EVENT_SAMPLE,
};
use bus_schema::BusPayload;
use ghv_sys::monotonic_ns;

/// Re-export, so tools and tests use the same iceoryx2 as the transport.
pub use iceoryx2;

/// A payload as iceoryx2 carries it. `bus-schema` knows nothing of iceoryx2 (the
/// algorithms depend on it alone), so the transport gives each payload its bus type name
/// through this transparent wrapper: same size, alignment and bytes as `T`.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wire<T>(pub T);

// SAFETY: `Wire<T>` is `repr(transparent)` over a `BusPayload`, which is `Pod` (plain
// numbers, no pointers, no padding, proven by `bus_payload!`'s compile-time check), and its
// type name carries the layout fingerprint, so every peer that iceoryx2 matches by name,
// size and alignment has the same memory layout.
unsafe impl<T: BusPayload> ZeroCopySend for Wire<T> {
    unsafe fn type_name() -> &'static str {
        T::bus_type_name()
    }
}

/// The iceoryx2 service flavour used on the bus (inter-process, single-threaded ports).
pub type Ipc = ipc::Service;

/// The port factory of payload `T`'s publish-subscribe service.
type PubSubFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, Wire<T>, ()>;

/// Service attribute holding the full type name, for tools and foreign peers.
pub const ATTR_TYPE_NAME: &str = "ghv.type_name";
/// Service attribute holding the schema version as decimal text.
pub const ATTR_SCHEMA_VERSION: &str = "ghv.schema_version";
/// Service attribute holding the layout fingerprint as 16 hex digits.
pub const ATTR_FINGERPRINT: &str = "ghv.fingerprint";

/// How often create/open is retried when another process is creating the same service.
const OPEN_RETRIES: usize = 50;

/// One side of a type mismatch: what a peer put on (or expects from) a service.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeerType {
    /// Raw iceoryx2 type name.
    pub type_name: String,
    /// Parsed GHV name, `None` for a foreign or legacy name.
    pub parsed: Option<ParsedTypeName>,
    /// Payload size in bytes.
    pub size: usize,
    /// Payload alignment in bytes.
    pub align: usize,
}

impl core::fmt::Display for PeerType {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match &self.parsed {
            Some(p) => write!(
                f,
                "ghv.{} v{} (fingerprint {:016x}, {} bytes)",
                p.base, p.version, p.fingerprint, self.size
            ),
            None => write!(
                f,
                "foreign type '{}' ({} bytes, align {})",
                self.type_name, self.size, self.align
            ),
        }
    }
}

/// A peer was refused because the service carries another payload type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaMismatch {
    /// Full service name.
    pub service: String,
    /// What the existing service carries (`None` if it vanished before it could be read).
    pub theirs: Option<PeerType>,
    /// What this process speaks.
    pub ours: PeerType,
}

impl core::fmt::Display for SchemaMismatch {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match &self.theirs {
            Some(t) => {
                write!(
                    f,
                    "service '{}' carries {} but this peer speaks {}",
                    self.service, t, self.ours
                )?;
                if let (Some(a), Some(b)) = (&t.parsed, &self.ours.parsed) {
                    if a.version == b.version && a.fingerprint != b.fingerprint {
                        write!(
                            f,
                            "; same version, different layout: one side changed the schema \
                             without bumping SCHEMA_VERSION"
                        )?;
                    }
                }
                Ok(())
            }
            None => write!(
                f,
                "service '{}' carries a type incompatible with {} (the service vanished before \
                 its type could be read)",
                self.service, self.ours
            ),
        }
    }
}

/// Everything that can go wrong on the bus, with enough context to act on it.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// A node or service name is not acceptable to iceoryx2.
    #[error("invalid name '{name}': {reason}")]
    InvalidName {
        /// The rejected name.
        name: String,
        /// Why iceoryx2 rejected it.
        reason: String,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create iceoryx2 node '{node}': {reason}")]
    Node {
        /// Node name.
        node: String,
        /// iceoryx2 failure.
        reason: String,
    },
    /// The service carries another schema version or layout.
    #[error("{0}")]
    SchemaMismatch(Box<SchemaMismatch>),
    /// The service already has its maximum number of publishers.
    #[error(
        "service '{service}' refused another publisher: it allows at most {max} \
         ({kind} service)"
    )]
    PublisherLimit {
        /// Full service name.
        service: String,
        /// The service's `max_publishers`.
        max: usize,
        /// Service kind from the spec.
        kind: &'static str,
    },
    /// The existing service violates the bus contract (e.g. a command service that allows
    /// several publishers because a foreign peer created it with defaults).
    #[error("service '{service}' violates the bus contract: {what}")]
    Policy {
        /// Full service name.
        service: String,
        /// What is wrong.
        what: String,
    },
    /// The single publisher of a command/telemetry service went away while we waited.
    #[error("service '{service}': the publisher {how} while waiting for data")]
    PublisherGone {
        /// Full service name.
        service: String,
        /// `"shut down"` or `"died"`.
        how: &'static str,
    },
    /// Any other iceoryx2 failure, with the operation that failed.
    #[error("service '{service}': {op} failed: {reason}")]
    Iceoryx {
        /// Full service name (or node name for node-level operations).
        service: String,
        /// Operation, e.g. `"create publisher"`.
        op: &'static str,
        /// iceoryx2 error.
        reason: String,
    },
}

impl BusError {
    fn iox(service: &str, op: &'static str, e: impl core::fmt::Debug) -> Self {
        BusError::Iceoryx {
            service: service.to_string(),
            op,
            reason: format!("{e:?}"),
        }
    }
}

pub use bus_schema::services::RECORDER_BUFFER;

/// A bus endpoint: one iceoryx2 node plus the service-name prefix.
///
/// `ipc::Service` ports are single-threaded; use one `Bus` per thread.
pub struct Bus {
    node: Node<Ipc>,
    prefix: String,
}

impl core::fmt::Debug for Bus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Bus")
            .field("node", self.node.name())
            .field("prefix", &self.prefix)
            .finish()
    }
}

/// An iceoryx2 config whose shared-memory files all start with `iox_prefix` (e.g.
/// `ghvtest123_`), so tests and benchmarks are invisible to a production run and to each
/// other, including for dead-node cleanup.
pub fn isolated_config(iox_prefix: &str) -> Result<Config, BusError> {
    let mut config = bus_config().clone();
    config.global.prefix =
        FileName::new(iox_prefix.as_bytes()).map_err(|e| BusError::InvalidName {
            name: iox_prefix.to_string(),
            reason: format!("{e:?}"),
        })?;
    Ok(config)
}

/// The iceoryx2 configuration of every GHV process: iceoryx2's defaults, set in code. No
/// config file is looked up, so every process of a run agrees whatever folder it starts
/// in, and no log carries iceoryx2's "no config file was loaded" warning. A foreign peer
/// uses iceoryx2's defaults too (bus-schema/README.md).
pub fn bus_config() -> &'static Config {
    static CONFIG: std::sync::OnceLock<Config> = std::sync::OnceLock::new();
    CONFIG.get_or_init(Config::default)
}

impl Bus {
    /// Opens a bus endpoint with [`bus_config`]; `prefix` is usually
    /// [`DEFAULT_PREFIX`](bus_schema::services::DEFAULT_PREFIX).
    pub fn new(node_name: &str, prefix: &str) -> Result<Self, BusError> {
        Self::with_config(node_name, prefix, bus_config())
    }

    /// Opens a bus endpoint with an explicit iceoryx2 config (see [`isolated_config`]).
    pub fn with_config(node_name: &str, prefix: &str, config: &Config) -> Result<Self, BusError> {
        let name = NodeName::new(node_name).map_err(|e| BusError::InvalidName {
            name: node_name.to_string(),
            reason: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(config)
            // A library must not install SIGINT/SIGTERM handlers behind the application's back.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| BusError::Node {
                node: node_name.to_string(),
                reason: e.to_string(),
            })?;
        Ok(Self {
            node,
            prefix: prefix.to_string(),
        })
    }

    /// The underlying iceoryx2 node (for WaitSets, listing, custom services).
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }

    /// Service-name prefix of this endpoint.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Full service name of payload `T` on this bus.
    pub fn service_name_of<T: BusPayload>(&self) -> String {
        T::SERVICE.service_name(&self.prefix)
    }

    /// Removes stale resources of dead nodes under this node's config; call at start-up.
    pub fn cleanup_dead_nodes(&self) -> Result<CleanupReport, BusError> {
        cleanup_dead_nodes(self.node.config(), Duration::from_millis(500))
    }

    fn service_name(&self, full: &str) -> Result<ServiceName, BusError> {
        ServiceName::new(full).map_err(|e| BusError::InvalidName {
            name: full.to_string(),
            reason: format!("{e:?}"),
        })
    }

    fn open_pubsub<T: BusPayload>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<(PubSubFactory<T>, String), BusError> {
        let spec = *spec;
        let full = spec.service_name(&self.prefix);
        let name = self.service_name(&full)?;
        let attrs =
            creation_attributes::<T>().map_err(|e| BusError::iox(&full, "define attributes", e))?;
        let builder = || {
            self.node
                .service_builder(&name)
                .publish_subscribe::<Wire<T>>()
                .max_publishers(spec.max_publishers)
                .max_subscribers(spec.max_subscribers)
                .subscriber_max_buffer_size(spec.max_queue())
                .history_size(spec.history)
                // Newest data wins: a slow reader must never stall the 1 kHz plant.
                .enable_safe_overflow(true)
        };
        // open() then create() instead of open_or_create(): attributes are written on
        // creation but not required on open, so a foreign peer that created the service
        // with the right type name but no attributes is still accepted.
        for _ in 0..OPEN_RETRIES {
            match builder().open() {
                Ok(f) => {
                    check_policy(&spec, &full, f.static_config().max_publishers())?;
                    return Ok((f, full));
                }
                Err(PublishSubscribeOpenError::DoesNotExist) => {}
                Err(PublishSubscribeOpenError::IncompatibleTypes) => {
                    return Err(self.mismatch::<T>(&name, &full));
                }
                Err(PublishSubscribeOpenError::DoesNotSupportRequestedAmountOfPublishers)
                | Err(PublishSubscribeOpenError::DoesNotSupportRequestedAmountOfSubscribers)
                | Err(PublishSubscribeOpenError::DoesNotSupportRequestedMinBufferSize)
                | Err(PublishSubscribeOpenError::DoesNotSupportRequestedMinHistorySize)
                | Err(PublishSubscribeOpenError::IncompatibleOverflowBehavior) => {
                    return Err(BusError::Policy {
                        what: self.limit_mismatch(&name, &spec),
                        service: full,
                    });
                }
                Err(PublishSubscribeOpenError::IsMarkedForDestruction)
                | Err(PublishSubscribeOpenError::ServiceInCorruptedState) => {
                    // Being torn down or half-built by another process: try again shortly.
                    std::thread::sleep(Duration::from_millis(2));
                    continue;
                }
                Err(e) => return Err(BusError::iox(&full, "open publish-subscribe service", e)),
            }
            match builder().create_with_attributes(&attrs) {
                Ok(f) => return Ok((f, full)),
                Err(PublishSubscribeCreateError::AlreadyExists)
                | Err(PublishSubscribeCreateError::IsBeingCreatedByAnotherInstance) => {
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(e) => return Err(BusError::iox(&full, "create publish-subscribe service", e)),
            }
        }
        Err(BusError::iox(
            &full,
            "open or create publish-subscribe service",
            "another process kept creating/destroying it",
        ))
    }

    /// Names the limits in which the existing service differs from the contract, with both
    /// values (read from the service's static config).
    fn limit_mismatch(&self, name: &ServiceName, spec: &ServiceSpec) -> String {
        let details = <Ipc as iceoryx2::service::Service>::details(
            name,
            self.node.config(),
            MessagingPattern::PublishSubscribe,
        )
        .ok()
        .flatten();
        let Some(StaticPattern::PublishSubscribe(ps)) = details
            .as_ref()
            .map(|d| d.static_details.messaging_pattern())
        else {
            return "the existing service has other limits (it vanished before they could be read)"
                .into();
        };
        let mut diffs = Vec::new();
        let mut check = |what: &str, theirs: usize, ours: usize, at_least: bool| {
            let bad = if at_least {
                theirs < ours
            } else {
                theirs != ours
            };
            if bad {
                diffs.push(format!(
                    "{what} is {theirs}, the contract requires {}{ours}",
                    if at_least { "at least " } else { "" }
                ));
            }
        };
        check(
            "max_publishers",
            ps.max_publishers(),
            spec.max_publishers,
            true,
        );
        check(
            "max_subscribers",
            ps.max_subscribers(),
            spec.max_subscribers,
            true,
        );
        check(
            "subscriber_max_buffer_size",
            ps.subscriber_max_buffer_size(),
            spec.max_queue(),
            true,
        );
        check("history_size", ps.history_size(), spec.history, true);
        if !ps.has_safe_overflow() {
            diffs.push("safe overflow is off, the contract requires it on".into());
        }
        if diffs.is_empty() {
            "the existing service has other limits than the contract".into()
        } else {
            diffs.join("; ")
        }
    }

    /// Builds the mismatch error by reading what the existing service really carries.
    fn mismatch<T: BusPayload>(&self, name: &ServiceName, full: &str) -> BusError {
        let ours = PeerType {
            type_name: T::bus_type_name().to_string(),
            parsed: ParsedTypeName::parse(T::bus_type_name()),
            size: core::mem::size_of::<T>(),
            align: core::mem::align_of::<T>(),
        };
        let theirs = <Ipc as iceoryx2::service::Service>::details(
            name,
            self.node.config(),
            MessagingPattern::PublishSubscribe,
        )
        .ok()
        .flatten()
        .and_then(|d| match d.static_details.messaging_pattern() {
            StaticPattern::PublishSubscribe(ps) => {
                let p = &ps.message_type_details().payload;
                let type_name = p.type_name().to_string();
                Some(PeerType {
                    parsed: ParsedTypeName::parse(&type_name),
                    type_name,
                    size: p.size(),
                    align: p.alignment(),
                })
            }
            _ => None,
        });
        BusError::SchemaMismatch(Box::new(SchemaMismatch {
            service: full.to_string(),
            theirs,
            ours,
        }))
    }

    fn open_event(
        &self,
        spec: &ServiceSpec,
        full: &str,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, BusError> {
        let name = self.service_name(full)?;
        self.node
            .service_builder(&name)
            .event()
            .max_notifiers(spec.max_publishers)
            .max_listeners(spec.max_subscribers)
            // Let a waiting subscriber learn that its single publisher is gone instead of
            // sleeping until its timeout.
            .notifier_dropped_event(EventId::new(EVENT_PUBLISHER_DROPPED))
            .notifier_dead_event(EventId::new(EVENT_PUBLISHER_DEAD))
            // Every wait and drain scans one counter per possible event id: the default 256
            // cost several microseconds per drain, on every hop. Ours go up to 3.
            .event_id_max_value(EVENT_ID_MAX)
            .open_or_create()
            .map_err(|e| BusError::iox(full, "open or create event service", e))
    }

    /// Opens the publisher (and its notifier) of `T`'s service.
    ///
    /// Command services refuse a second publisher with [`BusError::PublisherLimit`].
    pub fn publisher<T: BusPayload>(&self) -> Result<BusPublisher<T>, BusError> {
        self.publisher_on::<T>(&T::SERVICE)
    }

    /// Opens a publisher of `T` on the service `spec` (one carrying `T` under another
    /// topic, e.g. the standby controller's `surface_cmd_backup`).
    pub fn publisher_on<T: BusPayload>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<BusPublisher<T>, BusError> {
        let spec = *spec;
        let (ps, full) = self.open_pubsub::<T>(&spec)?;
        let publisher = ps.publisher_builder().create().map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => BusError::PublisherLimit {
                service: full.clone(),
                max: ps.static_config().max_publishers(),
                kind: spec.kind.as_str(),
            },
            e => BusError::iox(&full, "create publisher", e),
        })?;
        // Created after the publisher so a refused publisher never occupies a notifier slot.
        let ev = self.open_event(&spec, &full)?;
        let notifier = ev
            .notifier_builder()
            .default_event_id(EventId::new(EVENT_SAMPLE))
            .create()
            .map_err(|e| BusError::iox(&full, "create notifier", e))?;
        Ok(BusPublisher {
            publisher,
            notifier,
            service: full,
        })
    }

    /// Opens a subscriber (and its listener) on `T`'s service.
    pub fn subscriber<T: BusPayload>(&self) -> Result<BusSubscriber<T>, BusError> {
        self.subscriber_with_buffer::<T>(T::SERVICE.subscriber_buffer)
    }

    /// Opens a subscriber of `T` on the service `spec` (see [`Self::publisher_on`]).
    pub fn subscriber_on<T: BusPayload>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<BusSubscriber<T>, BusError> {
        self.subscriber_on_with_buffer::<T>(spec, spec.subscriber_buffer)
    }

    /// Opens a subscriber that queues up to `buffer` samples (at most [`RECORDER_BUFFER`]):
    /// the recorder's, which must absorb bursts without losing a sample.
    pub fn subscriber_with_buffer<T: BusPayload>(
        &self,
        buffer: usize,
    ) -> Result<BusSubscriber<T>, BusError> {
        self.subscriber_on_with_buffer::<T>(&T::SERVICE, buffer)
    }

    /// [`Self::subscriber_with_buffer`] on the service `spec`.
    pub fn subscriber_on_with_buffer<T: BusPayload>(
        &self,
        spec: &ServiceSpec,
        buffer: usize,
    ) -> Result<BusSubscriber<T>, BusError> {
        let spec = *spec;
        let (ps, full) = self.open_pubsub::<T>(&spec)?;
        // Listener first: a sample published between the two creations then still wakes us
        // (the subscriber's history delivers the sample, the listener the wake-up).
        let ev = self.open_event(&spec, &full)?;
        let listener = ev
            .listener_builder()
            .create()
            .map_err(|e| BusError::iox(&full, "create listener", e))?;
        let subscriber = create_subscriber(&ps, &full, &spec, buffer)?;
        Ok(BusSubscriber {
            subscriber,
            listener,
            factory: ps,
            service: full,
            kind: spec.kind,
            saw_publisher_leave: core::cell::Cell::new(None),
        })
    }
}

impl Bus {
    /// Opens a subscriber without a listener: publishers then never signal it, and its
    /// owner drains it on its own schedule (the recorder polls every
    /// [`bus_schema::services::RECORDER_POLL`], so recording costs the control chain no
    /// wake-ups or notifier system calls).
    pub fn polled_subscriber<T: BusPayload>(
        &self,
        buffer: usize,
    ) -> Result<PolledSubscriber<T>, BusError> {
        self.polled_subscriber_on::<T>(&T::SERVICE, buffer)
    }

    /// [`Self::polled_subscriber`] on the service `spec`.
    pub fn polled_subscriber_on<T: BusPayload>(
        &self,
        spec: &ServiceSpec,
        buffer: usize,
    ) -> Result<PolledSubscriber<T>, BusError> {
        let spec = *spec;
        let (ps, full) = self.open_pubsub::<T>(&spec)?;
        let subscriber = create_subscriber(&ps, &full, &spec, buffer)?;
        Ok(PolledSubscriber {
            subscriber,
            service: full,
        })
    }
}

fn create_subscriber<T: BusPayload>(
    ps: &PubSubFactory<T>,
    full: &str,
    spec: &ServiceSpec,
    buffer: usize,
) -> Result<Subscriber<Ipc, Wire<T>, ()>, BusError> {
    ps.subscriber_builder()
        .buffer_size(buffer.clamp(1, spec.max_queue()))
        .create()
        .map_err(|e| BusError::iox(full, "create subscriber", e))
}

/// Subscriber of one payload type that nobody wakes: see [`Bus::polled_subscriber`].
pub struct PolledSubscriber<T: BusPayload> {
    subscriber: Subscriber<Ipc, Wire<T>, ()>,
    service: String,
}

impl<T: BusPayload> PolledSubscriber<T> {
    /// Takes the oldest queued sample, if any, without blocking.
    pub fn try_recv(&self) -> Result<Option<T>, BusError> {
        receive(&self.subscriber, &self.service)
    }
}

fn receive<T: BusPayload>(
    sub: &Subscriber<Ipc, Wire<T>, ()>,
    service: &str,
) -> Result<Option<T>, BusError> {
    match sub.receive() {
        Ok(Some(s)) => Ok(Some(s.payload().0)),
        Ok(None) => Ok(None),
        Err(e) => Err(BusError::iox(service, "receive", e)),
    }
}

fn creation_attributes<T: BusPayload>(
) -> Result<AttributeSpecifier, iceoryx2::service::attribute::AttributeDefinitionError> {
    let kv = |k: &str, v: &str| -> Option<(AttributeKey, AttributeValue)> {
        Some((
            AttributeKey::try_from(k).ok()?,
            AttributeValue::try_from(v).ok()?,
        ))
    };
    let version = T::VERSION.to_string();
    let fp = format!("{:016x}", T::FINGERPRINT);
    let mut v = AttributeSpecifier::new();
    for (k, val) in [
        (ATTR_TYPE_NAME, T::bus_type_name()),
        (ATTR_SCHEMA_VERSION, version.as_str()),
        (ATTR_FINGERPRINT, fp.as_str()),
    ] {
        // Keys and values are short ASCII constants, so conversion cannot fail; if it ever
        // did, the attribute is just omitted (it is informational, the type name is binding).
        if let Some((k, val)) = kv(k, val) {
            v = v.define(&k, &val)?;
        }
    }
    Ok(v)
}

fn check_policy(
    spec: &ServiceSpec,
    full: &str,
    found_max_publishers: usize,
) -> Result<(), BusError> {
    if spec.kind == ServiceKind::Command && found_max_publishers != 1 {
        return Err(BusError::Policy {
            service: full.to_string(),
            what: format!(
                "command service allows {found_max_publishers} publishers, the contract requires exactly 1"
            ),
        });
    }
    Ok(())
}

/// Publisher of one payload type, paired with the notifier that wakes subscribers.
pub struct BusPublisher<T: BusPayload> {
    publisher: Publisher<Ipc, Wire<T>, ()>,
    notifier: Notifier<Ipc>,
    service: String,
}

impl<T: BusPayload> core::fmt::Debug for BusPublisher<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("BusPublisher")
            .field("service", &self.service)
            .field("type", &T::bus_type_name())
            .finish()
    }
}

/// Result of one publish.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Published {
    /// The `mono_ns` stamp written into the message.
    pub mono_ns: u64,
    /// Number of subscribers the sample was delivered to.
    pub receivers: usize,
}

impl<T: BusPayload> BusPublisher<T> {
    /// Stamps `mono_ns`, sends a copy of `msg` through shared memory and notifies listeners.
    ///
    /// `seq` and `sim_time_ns` are left as the caller set them (the caller owns tick numbering).
    pub fn publish(&self, msg: &T) -> Result<Published, BusError> {
        let mut m = *msg;
        let stamp = monotonic_ns();
        m.set_mono_ns(stamp);
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| BusError::iox(&self.service, "loan sample", e))?;
        let receivers = sample
            .write_payload(Wire(m))
            .send()
            .map_err(|e| BusError::iox(&self.service, "send sample", e))?;
        self.notifier
            .notify()
            .map_err(|e| BusError::iox(&self.service, "notify", e))?;
        Ok(Published {
            mono_ns: stamp,
            receivers,
        })
    }

    /// Full service name.
    pub fn service_name(&self) -> &str {
        &self.service
    }
}

/// How often a wait looks at the publisher count after a publisher's death was announced
/// and before its port is gone.
const LEAVE_RECHECK: Duration = Duration::from_millis(5);

/// Why a subscriber's wait returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Wake {
    /// Sample notifications received.
    pub samples: u64,
    /// A publisher was dropped (clean shutdown).
    pub publisher_dropped: bool,
    /// A publisher was found dead (crash, reported by whoever cleaned it up).
    pub publisher_dead: bool,
}

/// Subscriber of one payload type, paired with the listener it blocks on.
pub struct BusSubscriber<T: BusPayload> {
    subscriber: Subscriber<Ipc, Wire<T>, ()>,
    listener: Listener<Ipc>,
    // Kept for the dynamic config (live publisher count).
    factory: PubSubFactory<T>,
    service: String,
    kind: ServiceKind,
    // A drop/dead event may be consumed by a wait that also returned data, so remember it
    // until the queue is empty and we can decide whether the publisher is really gone.
    saw_publisher_leave: core::cell::Cell<Option<&'static str>>,
}

impl<T: BusPayload> core::fmt::Debug for BusSubscriber<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("BusSubscriber")
            .field("service", &self.service)
            .field("type", &T::bus_type_name())
            .finish()
    }
}

impl<T: BusPayload> BusSubscriber<T> {
    /// Takes the oldest queued sample, if any, without blocking.
    pub fn try_recv(&self) -> Result<Option<T>, BusError> {
        receive(&self.subscriber, &self.service)
    }

    /// Drains the queue and returns the newest sample, if any.
    pub fn latest(&self) -> Result<Option<T>, BusError> {
        let mut last = None;
        while let Some(s) = self.try_recv()? {
            last = Some(s);
        }
        Ok(last)
    }

    /// Blocks on the listener until an event arrives or `timeout` passes; consumes all
    /// pending events. Use before [`Self::try_recv`] in a custom loop. May return early
    /// with no event at all, so a caller must decide "timeout" by the clock.
    /// A signal (SIGINT/SIGTERM) interrupting the wait is a plain early wake-up: the caller
    /// decides by its own stop flag, so a Ctrl-C is a clean stop, not a bus error.
    pub fn wait_event(&self, timeout: Duration) -> Result<Wake, BusError> {
        // Block in poll(2) on the listener's socket, then drain it without blocking.
        // `Listener::timed_wait` switches the socket between blocking and non-blocking mode
        // and sets its receive timeout on every call: seven system calls per wake-up, which
        // on a lockstep hop cost more than the hop's work. This path is three (poll and
        // two receives), and the socket stays non-blocking.
        if !self.poll_listener(timeout)? {
            return Ok(Wake::default());
        }
        self.drain_events()
    }

    /// True when the listener's socket is readable, false on timeout or a signal.
    fn poll_listener(&self, timeout: Duration) -> Result<bool, BusError> {
        // SAFETY: the descriptor belongs to `self.listener`, which outlives the borrow made
        // here; poll only reads it.
        let fd = unsafe {
            std::os::fd::BorrowedFd::borrow_raw(self.listener.file_descriptor().native_handle())
        };
        ghv_sys::wait_readable(fd, timeout)
            .map_err(|e| BusError::iox(&self.service, "poll listener", e))
    }

    fn note_leave(&self, wake: &Wake) {
        if wake.publisher_dead {
            self.saw_publisher_leave.set(Some("died"));
        } else if wake.publisher_dropped {
            self.saw_publisher_leave.set(Some("shut down"));
        }
    }

    /// Number of publishers currently connected to the service.
    pub fn publisher_count(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// Returns the next sample, blocking on the listener for at most `timeout`.
    ///
    /// `Ok(None)` on timeout. On a single-publisher service, [`BusError::PublisherGone`]
    /// when the publisher shut down or died and no sample is pending.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<T>, BusError> {
        self.wait_for(timeout, |_| true)
    }

    /// Returns the first sample for which `accept` is true, discarding others, blocking on
    /// the listener for at most `timeout` in total. Lockstep uses it to wait for the command
    /// answering tick `k`: `wait_for(t, |c| c.plant_seq == k)`.
    pub fn wait_for(
        &self,
        timeout: Duration,
        mut accept: impl FnMut(&T) -> bool,
    ) -> Result<Option<T>, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(s) = self.try_recv()? {
                // A publisher answers again (a restarted one): nothing is gone.
                self.saw_publisher_leave.set(None);
                if accept(&s) {
                    return Ok(Some(s));
                }
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            // Queue is empty: if a publisher left and none is connected any more, waiting
            // is pointless. Broadcast services have many publishers, so one leaving says
            // nothing.
            let mut slice = deadline - now;
            if let Some(how) = self.saw_publisher_leave.get() {
                if self.kind == ServiceKind::Broadcast {
                    self.saw_publisher_leave.set(None);
                } else if self.publisher_count() == 0 {
                    self.saw_publisher_leave.set(None);
                    return Err(BusError::PublisherGone {
                        service: self.service.clone(),
                        how,
                    });
                } else {
                    // The death is announced while the cleanup is still removing the dead
                    // publisher's port: look again shortly instead of sleeping through the
                    // rest of the timeout for an event that has already come.
                    slice = slice.min(LEAVE_RECHECK);
                }
            }
            self.wait_event(slice)?;
        }
    }

    /// The listener, to attach to an iceoryx2 `WaitSet` (`waitset.attach_notification(..)`).
    /// After a wake-up call [`Self::drain_events`] then [`Self::try_recv`].
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    /// Consumes pending events without blocking (after a `WaitSet` wake-up).
    pub fn drain_events(&self) -> Result<Wake, BusError> {
        let mut wake = Wake::default();
        self.listener
            .try_wait(|ev| absorb(&mut wake, ev.id.as_value(), ev.count))
            .map_err(|e| BusError::iox(&self.service, "drain listener", e))?;
        self.note_leave(&wake);
        Ok(wake)
    }

    /// Full service name.
    pub fn service_name(&self) -> &str {
        &self.service
    }
}

fn absorb(wake: &mut Wake, id: usize, count: u64) {
    match id {
        EVENT_PUBLISHER_DROPPED => wake.publisher_dropped = true,
        EVENT_PUBLISHER_DEAD => wake.publisher_dead = true,
        // EVENT_SAMPLE, and any id a foreign peer may use, counts as "data may be there".
        _ => wake.samples += count.max(1),
    }
}

/// Names of the services (any messaging pattern) that exist under `prefix` (`<prefix>/...`):
/// after a run has ended, none should (nothing left behind in shared memory).
pub fn services_under(config: &Config, prefix: &str) -> Result<Vec<String>, BusError> {
    let head = format!("{prefix}/");
    let mut names = Vec::new();
    <Ipc as iceoryx2::service::Service>::list(config, |s| {
        let n = s.static_details.name().to_string();
        if n.starts_with(&head) {
            names.push(n);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| BusError::iox(prefix, "list services", e))?;
    names.sort();
    names.dedup();
    Ok(names)
}

/// The node name of a GHV process of the run on `prefix`: `<role>@<prefix>`, so the nodes
/// of one run can be told from another's.
pub fn node_name(role: &str, prefix: &str) -> String {
    format!("{role}@{prefix}")
}

/// Live nodes of the run on `prefix` (named by [`node_name`]), with their process ids: a
/// second run on a busy prefix is refused with them.
pub fn live_nodes_of_run(config: &Config, prefix: &str) -> Result<Vec<(String, u32)>, BusError> {
    let tail = format!("@{prefix}");
    let mut found = Vec::new();
    Node::<Ipc>::list(config, |state| {
        if let NodeState::Alive(v) = &state {
            if let Some(d) = v.details() {
                let n = d.name().to_string();
                if n.ends_with(&tail) {
                    found.push((n, v.id().pid::<Ipc>().map_or(0, |p| p.value() as u32)));
                }
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| BusError::iox(prefix, "list nodes", e))?;
    found.sort();
    Ok(found)
}

/// A node that was found dead (its process is gone but its resources remained).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeadNode {
    /// Process id it had, if its details were readable.
    pub pid: Option<i64>,
    /// Executable name, if readable.
    pub executable: Option<String>,
    /// Node name, if readable.
    pub node_name: Option<String>,
}

/// Outcome of [`cleanup_dead_nodes`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes whose stale resources were removed (by us or concurrently by another process).
    pub removed: Vec<DeadNode>,
    /// Dead nodes that could not be cleaned, with the reason (e.g. permissions).
    pub failed: Vec<(DeadNode, String)>,
}

/// Removes the stale resources (ports, services, shared memory) of every dead node under
/// `config` through iceoryx2's `Node::list` + `DeadNodeView::blocking_remove_stale_resources`.
///
/// This is how a run recovers from a `kill -9`'d predecessor: the dead publisher's slot on a
/// `max_publishers(1)` service is released, so the new publisher is accepted. Files are
/// never unlinked directly.
pub fn cleanup_dead_nodes(config: &Config, timeout: Duration) -> Result<CleanupReport, BusError> {
    let mut dead = Vec::new();
    Node::<Ipc>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| BusError::iox("<nodes>", "list nodes", e))?;

    let mut report = CleanupReport::default();
    for view in dead {
        let info = match view.details() {
            Some(d) => DeadNode {
                pid: Some(i64::from(d.process_id().value())),
                executable: Some(d.executable().to_string()),
                node_name: Some(d.name().to_string()),
            },
            None => DeadNode {
                pid: None,
                executable: None,
                node_name: None,
            },
        };
        match view.blocking_remove_stale_resources(timeout) {
            Ok(()) => report.removed.push(info),
            Err(e) => report.failed.push((info, format!("{e:?}"))),
        }
    }
    Ok(report)
}

/// Keeps a lockstep publisher within [`bus_schema::services::RECORDER_MAX_LAG_TICKS`] of the
/// recorder, so the recorder's queues cannot overflow however fast the loop runs.
pub struct RecorderGate {
    progress: BusSubscriber<bus_schema::RecorderProgress>,
    acked: Option<u64>,
}

impl RecorderGate {
    /// Subscribes to the recorder's progress.
    pub fn new(bus: &Bus) -> Result<Self, BusError> {
        Ok(Self {
            progress: bus.subscriber::<bus_schema::RecorderProgress>()?,
            acked: None,
        })
    }

    /// Blocks (event-driven) until publishing tick `seq` keeps within the allowed lag; gives
    /// up after `timeout` and returns false (the recorder is gone or stuck).
    pub fn wait_room(&mut self, seq: u64, timeout: Duration) -> Result<bool, BusError> {
        let lag = bus_schema::services::RECORDER_MAX_LAG_TICKS;
        let room = |a: Option<u64>| seq < lag || a.is_some_and(|a| a + lag >= seq);
        if let Some(p) = self.progress.latest()? {
            self.acked = Some(p.recorded_plant_seq);
        }
        if room(self.acked) {
            return Ok(true);
        }
        match self
            .progress
            .wait_for(timeout, |p| room(Some(p.recorded_plant_seq)))
        {
            Ok(Some(p)) => {
                self.acked = Some(p.recorded_plant_seq);
                Ok(true)
            }
            Ok(None) | Err(BusError::PublisherGone { .. }) => Ok(false),
            Err(e) => Err(e),
        }
    }
}

/// The contract's code examples (`bus-schema/README.md`), compiled as doctests of this crate
/// so that a snippet that no longer builds fails the suite.
#[cfg(doctest)]
#[doc = include_str!("../../bus-schema/README.md")]
pub struct ReadmeExamples;
