//! Renders the README contract tables from the field tables (the single source of truth).

use crate::layout::FieldDesc;
use crate::payloads::{
    Arbitration, ControllerStatus, Fault, GuidanceCommand, Heartbeat, InnerLoopRef, LogLine,
    Measurement, PlantState, RecorderProgress, SurfaceCommand, SwitchRequest, CODES,
};
use crate::services::{self, ServiceSpec};
use crate::{BusPayload, SCHEMA_VERSION};

/// Marker line that starts the generated part of the README.
pub const BEGIN_MARKER: &str =
    "<!-- BEGIN GENERATED: cargo test -p bus-schema --test layout_doc (BLESS=1 rewrites) -->";
/// Marker line that ends the generated part of the README.
pub const END_MARKER: &str = "<!-- END GENERATED -->";

/// Everything a tool or a foreign peer needs to know about one payload type.
#[derive(Debug, Clone, Copy)]
pub struct PayloadInfo {
    /// Base name, e.g. `PlantState`.
    pub base: &'static str,
    /// Full iceoryx2 type name.
    pub type_name: &'static str,
    /// Size in bytes.
    pub size: usize,
    /// Alignment in bytes.
    pub align: usize,
    /// Layout fingerprint.
    pub fingerprint: u64,
    /// Schema version.
    pub version: u32,
    /// Field table.
    pub fields: &'static [FieldDesc],
    /// Service it travels on.
    pub service: ServiceSpec,
    /// Description.
    pub doc: &'static str,
}

/// [`PayloadInfo`] of one payload type.
pub fn info<T: BusPayload>() -> PayloadInfo {
    PayloadInfo {
        base: T::BASE_NAME,
        type_name: T::bus_type_name(),
        size: core::mem::size_of::<T>(),
        align: core::mem::align_of::<T>(),
        fingerprint: T::FINGERPRINT,
        version: T::VERSION,
        fields: T::FIELDS,
        service: T::SERVICE,
        doc: T::DOC,
    }
}

/// Every payload type of the bus, in README order.
pub fn all_payloads() -> Vec<PayloadInfo> {
    vec![
        info::<PlantState>(),
        info::<Measurement>(),
        info::<GuidanceCommand>(),
        info::<InnerLoopRef>(),
        info::<SurfaceCommand>(),
        info::<ControllerStatus>(),
        info::<Arbitration>(),
        info::<SwitchRequest>(),
        info::<Heartbeat>(),
        info::<Fault>(),
        info::<LogLine>(),
        info::<RecorderProgress>(),
    ]
}

/// The generated README section (between the markers, markers excluded).
pub fn render_generated() -> String {
    let payloads = all_payloads();
    let mut s = String::new();
    s.push_str(&format!(
        "\n### Schema version\n\n`SCHEMA_VERSION = {SCHEMA_VERSION}` (bus-wide; part of every type name).\n"
    ));

    s.push_str("\n### Services\n\n");
    s.push_str(&format!(
        "Bus rate {} Hz, plant integration {} Hz, heartbeats {} Hz, guidance {} Hz. \
         Full name = `<prefix>/<topic>`, default prefix `{}`.\n\n",
        services::BUS_RATE_HZ,
        services::PLANT_INTEGRATION_HZ,
        services::HEARTBEAT_RATE_HZ,
        services::GUIDANCE_RATE_HZ,
        services::DEFAULT_PREFIX
    ));
    s.push_str("Create or open each service with exactly these settings. `subscriber_max_buffer_size` is the service's limit (every service allows a recorder-sized queue); `subscriber buffer` is what the Rust nodes ask for their own subscribers (`buffer_size` of a subscriber, at most the limit).\n\n");
    s.push_str("| Topic | Payload | Kind | Rate (Hz) | max_publishers | max_subscribers | subscriber_max_buffer_size | subscriber buffer | history_size |\n");
    s.push_str("|---|---|---|---:|---:|---:|---:|---:|---:|\n");
    for sp in services::ALL {
        let payload = payloads
            .iter()
            .find(|p| p.service.topic == services::primary_topic(sp))
            .map(|p| p.base)
            .unwrap_or("-");
        let rate = if sp.rate_hz == 0 {
            "on event".to_string()
        } else {
            sp.rate_hz.to_string()
        };
        s.push_str(&format!(
            "| `{}` | `{}` | {} | {} | {} | {} | {} | {} | {} |\n",
            sp.topic,
            payload,
            sp.kind.as_str(),
            rate,
            sp.max_publishers,
            sp.max_subscribers,
            sp.max_queue(),
            sp.subscriber_buffer,
            sp.history
        ));
    }

    s.push_str("\n### Payloads\n");
    for p in &payloads {
        s.push_str(&format!("\n#### `{}`\n\n{}\n\n", p.base, p.doc.trim()));
        s.push_str(&format!(
            "- type name: `{}`\n- size {} bytes, alignment {}, fingerprint `{:016x}`, service topic `{}`\n\n",
            p.type_name, p.size, p.align, p.fingerprint, p.service.topic
        ));
        s.push_str("| Offset | Field | Type | C type | Unit | Meaning |\n");
        s.push_str("|---:|---|---|---|---|---|\n");
        for f in p.fields {
            let c_type = if f.count == 1 {
                f.scalar.c_name().to_string()
            } else {
                format!("{}[{}]", f.scalar.c_name(), f.count)
            };
            s.push_str(&format!(
                "| {} | `{}` | `{}` | `{}` | {} | {} |\n",
                f.offset,
                f.name,
                f.type_string(),
                c_type,
                f.unit,
                f.doc.trim()
            ));
        }
    }

    s.push_str("\n### Codes and bits\n\n| Field | Name | Value |\n|---|---|---:|\n");
    for c in CODES {
        s.push_str(&format!("| {} | `{}` | {} |\n", c.field, c.name, c.value));
    }
    s
}

/// Replaces the generated section of `readme` (between the markers) with a fresh rendering.
/// `None` if the markers are missing or out of order.
pub fn splice_readme(readme: &str) -> Option<String> {
    let r = splice(
        readme,
        BEGIN_MARKER,
        END_MARKER,
        &format!("{}\n", render_generated()),
    )?;
    splice(
        &r,
        ENV_BEGIN_MARKER,
        END_MARKER,
        &format!("\n{}", crate::process::env_table()),
    )
}

/// Marker line that starts the generated table of the process contract's variables.
pub const ENV_BEGIN_MARKER: &str =
    "<!-- BEGIN GENERATED ENV: bus_schema::process::ENV, cargo test -p bus-schema --test layout_doc (BLESS=1 rewrites) -->";

/// `text` with what lies between `begin` and the next `end` replaced by `body`.
fn splice(text: &str, begin: &str, end: &str, body: &str) -> Option<String> {
    let b = text.find(begin)?;
    let after = b + begin.len();
    let e = after + text[after..].find(end)?;
    Some(format!("{}{body}{}", &text[..after], &text[e..]))
}
