//! GHV bus contract, the messages: every payload that crosses the bus, its layout, the
//! service names, limits and rates. Plain data and constants, no IPC: the algorithms
//! (`plant`, `controller`, `guidance`) depend on this crate only, and the transport
//! (`bus-transport`, iceoryx2) carries these types without them knowing it.
//!
//! * [`payloads`] – `#[repr(C)]` plain-old-data messages (`f64`/`u64`/fixed arrays only).
//! * [`layout`] – the per-payload field table, fingerprint and versioned type name.
//! * [`services`] – service names, limits and rates, all in one place.
//! * [`process`] – the process contract: roles and the environment every process gets.
//! * [`doc`] – renders the README tables from the field tables and the contract.
//!
//! The README (`bus-schema/README.md`) is the cross-language contract; `tests/layout_doc.rs`
//! fails when it no longer matches the compiled layout.

pub mod bindings;
pub mod doc;
pub mod layout;
pub mod payloads;
pub mod process;
pub mod services;

/// Re-export so the [`bus_payload!`] macro and downstream crates use the same bytemuck.
pub use bytemuck;

pub use layout::{FieldDesc, FieldKind, ScalarType};
pub use payloads::*;
pub use services::ServiceSpec;

/// Bus-wide schema version; part of every type name. Bump it on any layout or meaning change.
pub const SCHEMA_VERSION: u32 = 2;

/// A message that may cross the bus: plain data with a field table and a versioned type name.
///
/// Implemented by [`bus_payload!`]; implementing it by hand is possible but then the
/// field table must be kept exact by hand too.
pub trait BusPayload:
    bytemuck::Pod + Copy + core::fmt::Debug + Default + PartialEq + Send + 'static
{
    /// Base name inside the type name, e.g. `PlantState`.
    const BASE_NAME: &'static str;
    /// Schema version this Rust type speaks.
    const VERSION: u32;
    /// Field table: name, unit, offset, size, type and meaning of every byte.
    const FIELDS: &'static [FieldDesc];
    /// FNV-1a 64 layout fingerprint over [`Self::FIELDS`], size and alignment.
    const FINGERPRINT: u64;
    /// The service this payload is published on.
    const SERVICE: ServiceSpec;
    /// One-paragraph description of the payload.
    const DOC: &'static str;

    /// Bus type name: `ghv.<BASE_NAME>.v<VERSION>.<FINGERPRINT as 16 hex>` (what iceoryx2
    /// matches peers by, with size and alignment).
    fn bus_type_name() -> &'static str;
    /// Sequence number (header field `seq`).
    fn seq(&self) -> u64;
    /// Simulation time in ns (header field `sim_time_ns`).
    fn sim_time_ns(&self) -> u64;
    /// CLOCK_MONOTONIC publish stamp in ns (header field `mono_ns`).
    fn mono_ns(&self) -> u64;
    /// Overwrites the publish stamp; the transport calls this on every publish.
    fn set_mono_ns(&mut self, ns: u64);
}

/// Defines a bus payload: the `#[repr(C)]` struct with the common header
/// (`seq`, `sim_time_ns`, `mono_ns`), its `Default`, its `bytemuck::Pod` impl (byte views),
/// its [`BusPayload`] impl with the field table and versioned type name, and a
/// compile-time check that the table covers the struct without padding.
///
/// Every field must be written as `/// doc` then `pub name: Type => "unit"`; `Type` must
/// implement [`FieldKind`].
///
/// ```
/// bus_schema::bus_payload! {
///     /// Dense: every byte belongs to a field.
///     pub struct Dense as "Dense", version 1, service bus_schema::services::FAULT;
///     {
///         /// A code.
///         pub a: u64 => "-",
///         /// A value.
///         pub b: f64 => "ft",
///     }
/// }
/// assert_eq!(<Dense as bus_schema::BusPayload>::FIELDS.len(), 5);
/// ```
///
/// The same struct with a `u32` before an `f64` has 4 bytes of hidden padding, which a
/// foreign peer would not know about, so it does not compile:
///
/// ```compile_fail
/// bus_schema::bus_payload! {
///     /// Padded: 4 bytes after `a` belong to no field.
///     pub struct Padded as "Padded", version 1, service bus_schema::services::FAULT;
///     {
///         /// A code.
///         pub a: u32 => "-",
///         /// A value.
///         pub b: f64 => "ft",
///     }
/// }
/// ```
#[macro_export]
macro_rules! bus_payload {
    (
        $(#[doc = $sdoc:literal])+
        pub struct $name:ident as $base:literal, version $ver:expr, service $spec:expr;
        {
            $(
                $(#[doc = $fdoc:literal])+
                pub $field:ident : $ty:ty => $unit:literal
            ),* $(,)?
        }
    ) => {
        $(#[doc = $sdoc])+
        #[repr(C)]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $name {
            /// Message sequence number; in lockstep the plant tick `k`.
            pub seq: u64,
            /// Simulation time the content refers to, ns since run start.
            pub sim_time_ns: u64,
            /// CLOCK_MONOTONIC at publish, ns; stamped by the transport.
            pub mono_ns: u64,
            $( $(#[doc = $fdoc])+ pub $field: $ty, )*
        }

        impl ::core::default::Default for $name {
            fn default() -> Self {
                Self {
                    seq: 0,
                    sim_time_ns: 0,
                    mono_ns: 0,
                    $( $field: <$ty as $crate::layout::FieldKind>::ZERO, )*
                }
            }
        }

        // SAFETY: `#[repr(C)]`, every field is a `FieldKind` (plain numbers or arrays of them,
        // no pointers, every bit pattern valid, all-zero a valid value) and the const
        // assertion below proves the field table covers every byte (no padding), which is
        // exactly what `Zeroable` and `Pod` require.
        unsafe impl $crate::bytemuck::Zeroable for $name {}
        // SAFETY: as above.
        unsafe impl $crate::bytemuck::Pod for $name {}

        impl $crate::BusPayload for $name {
            const BASE_NAME: &'static str = $base;
            const VERSION: u32 = $ver;
            const FIELDS: &'static [$crate::layout::FieldDesc] = &[
                $crate::layout::FieldDesc {
                    name: "seq",
                    unit: "-",
                    offset: ::core::mem::offset_of!($name, seq),
                    size: 8,
                    scalar: $crate::layout::ScalarType::U64,
                    count: 1,
                    doc: "Message sequence number; in lockstep the plant tick k.",
                },
                $crate::layout::FieldDesc {
                    name: "sim_time_ns",
                    unit: "ns",
                    offset: ::core::mem::offset_of!($name, sim_time_ns),
                    size: 8,
                    scalar: $crate::layout::ScalarType::U64,
                    count: 1,
                    doc: "Simulation time the content refers to, since run start.",
                },
                $crate::layout::FieldDesc {
                    name: "mono_ns",
                    unit: "ns",
                    offset: ::core::mem::offset_of!($name, mono_ns),
                    size: 8,
                    scalar: $crate::layout::ScalarType::U64,
                    count: 1,
                    doc: "CLOCK_MONOTONIC at publish, stamped by the transport (system-wide clock).",
                },
                $(
                    $crate::layout::FieldDesc {
                        name: stringify!($field),
                        unit: $unit,
                        offset: ::core::mem::offset_of!($name, $field),
                        size: ::core::mem::size_of::<$ty>(),
                        scalar: <$ty as $crate::layout::FieldKind>::SCALAR,
                        count: <$ty as $crate::layout::FieldKind>::COUNT,
                        doc: concat!($($fdoc),+),
                    },
                )*
            ];
            const FINGERPRINT: u64 = $crate::layout::layout_fingerprint(
                <$name as $crate::BusPayload>::FIELDS,
                ::core::mem::size_of::<$name>(),
                ::core::mem::align_of::<$name>(),
            );
            const SERVICE: $crate::services::ServiceSpec = $spec;
            const DOC: &'static str = concat!($($sdoc),+);

            fn bus_type_name() -> &'static str {
                static NAME: $crate::layout::TypeNameBuf = $crate::layout::TypeNameBuf::new(
                    $base,
                    $ver,
                    <$name as $crate::BusPayload>::FINGERPRINT,
                );
                NAME.as_str()
            }
            fn seq(&self) -> u64 {
                self.seq
            }
            fn sim_time_ns(&self) -> u64 {
                self.sim_time_ns
            }
            fn mono_ns(&self) -> u64 {
                self.mono_ns
            }
            fn set_mono_ns(&mut self, ns: u64) {
                self.mono_ns = ns;
            }
        }

        const _: () = assert!(
            $crate::layout::layout_is_dense(
                <$name as $crate::BusPayload>::FIELDS,
                ::core::mem::size_of::<$name>(),
            ),
            concat!(stringify!($name), ": field table does not cover the struct densely")
        );
    };
}
