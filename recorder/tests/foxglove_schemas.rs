//! Every embedded JSON schema is complete the way Foxglove's JSON-schema parser needs it
//! (`parseJsonSchema` of Foxglove Studio 1.48 and of Lichtblick): objects have `properties`,
//! every field has a type it supports (or a `oneOf` of numeric constants), and every array
//! declares `items` of a supported type. A gap there drops the whole channel in the viewer
//! ("Error in topic /vehicle_model: Cannot read properties of undefined (reading 'type')").
//! And every message the recorder writes only uses fields its schema declares, with their types.
//!
//! `GHV_DUMP_SCHEMAS=DIR cargo test -p recorder --test foxglove_schemas` also writes each schema
//! to `DIR/<name>.json` (used to rewrite an old log's schema records; see tests/foxglove/README.md).

use bus_schema::PlantState;
use recorder::foxglove::{self, Level};
use serde_json::Value;

/// The checks of Foxglove's `parseJsonSchema`, returning every problem with its key path.
fn parser_problems(schema: &Value, path: &str, out: &mut Vec<String>) {
    if schema.get("type").and_then(Value::as_str) != Some("object") {
        out.push(format!("{path}: expected \"type\": \"object\""));
        return;
    }
    let Some(props) = schema.get("properties").and_then(Value::as_object) else {
        out.push(format!("{path}: object without \"properties\""));
        return;
    };
    for (name, field) in props {
        let here = format!("{path}.{name}");
        if let Some(alts) = field.get("oneOf") {
            let ok = alts.as_array().is_some_and(|a| {
                !a.is_empty()
                    && a.iter().all(|x| {
                        x.get("const").is_some_and(Value::is_number)
                            && x.get("title").is_some_and(Value::is_string)
                    })
            });
            if !ok {
                out.push(format!(
                    "{here}: oneOf alternatives must be titled numeric constants"
                ));
            }
            continue;
        }
        match field.get("type").and_then(Value::as_str) {
            Some("boolean" | "number" | "integer") => {}
            Some("string") => match field.get("contentEncoding").and_then(Value::as_str) {
                None | Some("base64") => {}
                Some(e) => out.push(format!("{here}: unsupported contentEncoding {e}")),
            },
            Some("object") => parser_problems(field, &here, out),
            Some("array") => {
                let Some(items) = field.get("items") else {
                    out.push(format!("{here}: array without \"items\""));
                    continue;
                };
                match items.get("type").and_then(Value::as_str) {
                    Some("boolean" | "number" | "integer") => {}
                    Some("string") if items.get("contentEncoding").is_none() => {}
                    Some("object") => parser_problems(items, &format!("{here}[]"), out),
                    other => out.push(format!("{here}[]: unsupported array item type {other:?}")),
                }
            }
            other => out.push(format!("{here}: unsupported type {other:?}")),
        }
    }
}

/// Every array in `schema`, anywhere (not only where the parser looks), declares `items`.
fn arrays_without_items(schema: &Value, path: &str, out: &mut Vec<String>) {
    match schema {
        Value::Object(m) => {
            if m.get("type").and_then(Value::as_str) == Some("array") && !m.contains_key("items") {
                out.push(path.to_string());
            }
            for (k, v) in m {
                arrays_without_items(v, &format!("{path}/{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                arrays_without_items(v, &format!("{path}/{i}"), out);
            }
        }
        _ => {}
    }
}

/// Every field of `msg` is declared in `schema` with a matching JSON type.
fn undeclared(msg: &Value, schema: &Value, path: &str, out: &mut Vec<String>) {
    if let Some(alts) = schema.get("oneOf").and_then(Value::as_array) {
        if !alts.iter().any(|a| a.get("const") == Some(msg)) {
            out.push(format!("{path}: {msg} is none of the oneOf constants"));
        }
        return;
    }
    let ty = schema.get("type").and_then(Value::as_str);
    match (msg, ty) {
        (Value::Object(m), Some("object")) => {
            let props = schema.get("properties").and_then(Value::as_object);
            for (k, v) in m {
                match props.and_then(|p| p.get(k)) {
                    Some(s) => undeclared(v, s, &format!("{path}.{k}"), out),
                    None => out.push(format!("{path}.{k}: not declared in the schema")),
                }
            }
        }
        (Value::Array(a), Some("array")) => {
            if let Some(items) = schema.get("items") {
                for (i, v) in a.iter().enumerate() {
                    undeclared(v, items, &format!("{path}[{i}]"), out);
                }
            }
        }
        (Value::Number(n), Some("integer")) if n.is_u64() || n.is_i64() => {}
        (Value::Number(_), Some("number"))
        | (Value::String(_), Some("string"))
        | (Value::Bool(_), Some("boolean")) => {}
        _ => out.push(format!("{path}: {msg} does not match type {ty:?}")),
    }
}

#[test]
fn every_embedded_schema_parses_the_way_foxglove_reads_it() {
    let schemas = foxglove::json_schemas();
    assert_eq!(schemas.len(), 4);
    let mut problems = Vec::new();
    for (name, schema) in &schemas {
        assert_eq!(schema["title"], *name);
        parser_problems(schema, name, &mut problems);
        let mut arrays = Vec::new();
        arrays_without_items(schema, name, &mut arrays);
        problems.extend(
            arrays
                .into_iter()
                .map(|p| format!("{p}: array without \"items\"")),
        );
    }
    assert!(problems.is_empty(), "schema gaps:\n{}", problems.join("\n"));
    if let Some(dir) = std::env::var_os("GHV_DUMP_SCHEMAS") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, schema) in &schemas {
            std::fs::write(dir.join(format!("{name}.json")), schema.to_string()).unwrap();
        }
    }
}

#[test]
fn the_old_scene_update_gap_is_caught() {
    // The schema the recorder shipped before: `deletions` without `items`.
    let old = serde_json::json!({"title": "foxglove.SceneUpdate", "type": "object",
        "properties": {"deletions": {"type": "array"}, "entities": {"type": "array", "items": {"type": "object", "properties": {}}}}});
    let mut problems = Vec::new();
    parser_problems(&old, "foxglove.SceneUpdate", &mut problems);
    assert_eq!(
        problems,
        ["foxglove.SceneUpdate.deletions: array without \"items\""]
    );
}

#[test]
fn every_written_message_uses_only_declared_fields() {
    let s = PlantState {
        sim_time_ns: 1_500_000_000,
        north_ft: 1000.0,
        east_ft: -20.0,
        alt_ft: 80_000.0,
        phi_rad: 0.1,
        theta_rad: 0.02,
        psi_rad: 1.0,
        ..Default::default()
    };
    let schemas: std::collections::HashMap<_, _> = foxglove::json_schemas().into_iter().collect();
    let msgs = [
        (
            "foxglove.FrameTransforms",
            foxglove::frame_transforms(&s, s.sim_time_ns),
        ),
        (
            "foxglove.LocationFix",
            foxglove::location_fix(&s, (34.0, -118.0), s.sim_time_ns),
        ),
        (
            "foxglove.Log",
            foxglove::log(s.sim_time_ns, Level::Warning, "plant", "hello"),
        ),
        (
            "foxglove.SceneUpdate",
            foxglove::vehicle_scene(s.sim_time_ns),
        ),
    ];
    let mut problems = Vec::new();
    for (name, msg) in &msgs {
        undeclared(msg, &schemas[name], name, &mut problems);
    }
    assert!(
        problems.is_empty(),
        "messages vs schemas:\n{}",
        problems.join("\n")
    );
}
