//! Foreign-language bindings generated from the field tables: a Python module of `ctypes`
//! structures (with the `type_name()` that PyPI `iceoryx2` reads) and a C/C++ header (with
//! `IOX2_TYPE_NAME`). The committed files are `bindings/python/ghv_bus/messages.py` and
//! `bindings/c/ghv_bus.h`; `tests/bindings.rs` fails when they differ from what the compiled
//! layout generates (`BLESS=1` rewrites them) and checks both against the compiled offsets.

use crate::doc::{all_payloads, PayloadInfo};
use crate::layout::ScalarType;
use crate::payloads::CODES;
use crate::services::{
    self, ServiceSpec, EVENT_ID_MAX, EVENT_PUBLISHER_DEAD, EVENT_PUBLISHER_DROPPED, EVENT_SAMPLE,
};
use crate::SCHEMA_VERSION;
use std::fmt::Write as _;

/// Where the generated Python module lives, relative to the workspace root.
pub const PYTHON_PATH: &str = "bindings/python/ghv_bus/messages.py";
/// Where the generated C/C++ header lives, relative to the workspace root.
pub const C_PATH: &str = "bindings/c/ghv_bus.h";

const NOTICE: &str = "Generated from the bus-schema field tables by `cargo test -p bus-schema --test bindings` (BLESS=1 rewrites it). Do not edit.";

fn py_scalar(s: ScalarType) -> &'static str {
    match s {
        ScalarType::F64 => "ctypes.c_double",
        ScalarType::U64 => "ctypes.c_uint64",
        ScalarType::I64 => "ctypes.c_int64",
        ScalarType::U32 => "ctypes.c_uint32",
        ScalarType::U8 => "ctypes.c_uint8",
    }
}

/// Every service a payload travels on.
fn services_of(p: &PayloadInfo) -> Vec<ServiceSpec> {
    services::ALL
        .iter()
        .filter(|s| services::primary_topic(s) == p.service.topic)
        .copied()
        .collect()
}

fn py_service(s: &ServiceSpec) -> String {
    format!(
        "Service(topic={:?}, kind={:?}, max_publishers={}, max_subscribers={}, subscriber_max_buffer_size={}, subscriber_buffer_size={}, history_size={})",
        s.topic,
        s.kind.as_str(),
        s.max_publishers,
        s.max_subscribers,
        s.max_queue(),
        s.subscriber_buffer,
        s.history
    )
}

/// The Python module: one `ctypes.Structure` per payload, the services and the codes.
pub fn python_module() -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# {NOTICE}");
    let _ = writeln!(
        o,
        "\"\"\"GHV bus messages (schema version {SCHEMA_VERSION}) as ctypes structures for PyPI `iceoryx2`.\"\"\"\n"
    );
    o.push_str("import ctypes\nfrom typing import NamedTuple\n\n");
    let _ = writeln!(o, "SCHEMA_VERSION = {SCHEMA_VERSION}\n");
    let _ = writeln!(o, "# Event ids of every event service.");
    let _ = writeln!(o, "EVENT_SAMPLE = {EVENT_SAMPLE}");
    let _ = writeln!(o, "EVENT_PUBLISHER_DROPPED = {EVENT_PUBLISHER_DROPPED}");
    let _ = writeln!(o, "EVENT_PUBLISHER_DEAD = {EVENT_PUBLISHER_DEAD}");
    let _ = writeln!(o, "EVENT_ID_MAX = {EVENT_ID_MAX}\n");
    o.push_str(
        "\nclass Service(NamedTuple):\n    \"\"\"Settings of one publish-subscribe service (and its event service).\"\"\"\n\n    topic: str\n    kind: str\n    max_publishers: int\n    max_subscribers: int\n    subscriber_max_buffer_size: int\n    subscriber_buffer_size: int\n    history_size: int\n\n",
    );
    for p in all_payloads() {
        let _ = writeln!(o, "\nclass {}(ctypes.Structure):", p.base);
        let _ = writeln!(o, "    \"\"\"{}\"\"\"\n", p.doc.trim().replace('"', "'"));
        o.push_str("    _fields_ = [\n");
        for f in p.fields {
            let ty = if f.count > 1 {
                format!("{} * {}", py_scalar(f.scalar), f.count)
            } else {
                py_scalar(f.scalar).to_string()
            };
            let _ = writeln!(o, "        ({:?}, {ty}),  # {}", f.name, f.unit);
        }
        o.push_str("    ]\n");
        let _ = writeln!(o, "    SIZE = {}", p.size);
        let services = services_of(&p);
        let _ = writeln!(o, "    SERVICE = {}", py_service(&p.service));
        o.push_str("    SERVICES = (\n");
        for s in &services {
            let _ = writeln!(o, "        {},", py_service(s));
        }
        o.push_str("    )\n\n");
        o.push_str("    @staticmethod\n    def type_name() -> str:\n");
        o.push_str("        \"\"\"The iceoryx2 type name (with size and alignment, what peers are matched by).\"\"\"\n");
        let _ = writeln!(o, "        return {:?}", p.type_name);
        o.push('\n');
    }
    let mut last = "";
    for c in CODES {
        let (module, name) = c.name.split_once("::").unwrap_or(("codes", c.name));
        if module != last {
            let _ = writeln!(o, "\nclass {module}:");
            let _ = writeln!(o, "    \"\"\"Values of `{}`.\"\"\"\n", c.field);
            last = module;
        }
        let _ = writeln!(o, "    {name} = {}", c.value);
    }
    o.push_str(
        "\n\nclass EnvVar(NamedTuple):\n    \"\"\"One variable of the process contract (bus-schema/README.md, \"External processes\").\"\"\"\n\n    name: str\n    applies: str  # \"every process\" or \"controllers\"\n    meaning: str\n\n",
    );
    o.push_str("\n# What the launcher sets for every process it starts (bus_schema::process::ENV).\nENVIRONMENT = (\n");
    for v in crate::process::ENV {
        let _ = writeln!(
            o,
            "    EnvVar({:?}, {:?}, {:?}),",
            v.name,
            v.applies.describe(),
            v.meaning
        );
    }
    o.push_str(")\n");
    o
}

/// The C/C++ header: one struct per payload with `IOX2_TYPE_NAME` (C++) and a
/// `GHV_<BASE>_TYPE_NAME` macro (C), the services and the codes.
pub fn c_header() -> String {
    let mut o = String::new();
    let _ = writeln!(o, "/* {NOTICE} */");
    o.push_str("#ifndef GHV_BUS_H\n#define GHV_BUS_H\n\n#include <stdint.h>\n\n");
    let _ = writeln!(o, "#define GHV_SCHEMA_VERSION {SCHEMA_VERSION}");
    let _ = writeln!(o, "#define GHV_EVENT_SAMPLE {EVENT_SAMPLE}");
    let _ = writeln!(
        o,
        "#define GHV_EVENT_PUBLISHER_DROPPED {EVENT_PUBLISHER_DROPPED}"
    );
    let _ = writeln!(o, "#define GHV_EVENT_PUBLISHER_DEAD {EVENT_PUBLISHER_DEAD}");
    let _ = writeln!(o, "#define GHV_EVENT_ID_MAX {EVENT_ID_MAX}\n");
    for p in all_payloads() {
        let upper = p.base.to_ascii_uppercase();
        let _ = writeln!(o, "/* {} */", p.doc.trim().replace("*/", "* /"));
        let _ = writeln!(o, "#define GHV_{upper}_TYPE_NAME {:?}", p.type_name);
        let _ = writeln!(o, "#define GHV_{upper}_SIZE {}", p.size);
        let _ = writeln!(o, "#define GHV_{upper}_TOPIC {:?}", p.service.topic);
        let _ = writeln!(o, "typedef struct ghv_{} {{", p.base);
        let _ = writeln!(
            o,
            "#ifdef __cplusplus\n    static constexpr const char* IOX2_TYPE_NAME = {:?};\n#endif",
            p.type_name
        );
        for f in p.fields {
            let arr = if f.count > 1 {
                format!("[{}]", f.count)
            } else {
                String::new()
            };
            let _ = writeln!(
                o,
                "    {} {}{arr}; /* {} @ {} */",
                f.scalar.c_name(),
                f.name,
                f.unit,
                f.offset
            );
        }
        let _ = writeln!(o, "}} ghv_{};\n", p.base);
    }
    for c in CODES {
        let name = c.name.replace("::", "_").to_ascii_uppercase();
        let _ = writeln!(o, "#define GHV_{name} {}ULL", c.value);
    }
    o.push_str("\n#endif /* GHV_BUS_H */\n");
    o
}
