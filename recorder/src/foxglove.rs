//! Foxglove well-known messages (JSON encoding with their `foxglove.*` schema names):
//! the transforms for the 3D panel, the position fix for the Map panel, log lines, and the
//! scene entities that draw the vehicle (the winged cone of [`crate::airframe`]) and its
//! trail.
//!
//! Frames follow ROS REP-103/REP-105, what Foxglove, ROS 2 and PX4-ROS users expect on
//! these channels: `map` is east-north-up (x east, y north, z up, metres, from the
//! north/east origin at sea level), `base_link` is forward-left-up at the c.g.; `mrc` (FLU at the
//! moment reference center) carries the airframe mesh, and `left_elevon`, `right_elevon`
//! and `rudder` the surfaces at their hinges. The `ghv.*` bus payloads stay in the
//! aerospace convention of the plant: NED position and Euler angles of the FRD body
//! (`north_ft`, `east_ft`, `phi_rad`, ...); the conversion is here and only here
//! ([`quat_map_base_link`], [`map_position_m`]).
//!
//! Every time stamp inside these messages is the message's log time (see
//! [`crate::logtime`]): the transforms and the entities must agree with the clock the
//! viewer plays on.

use crate::airframe::{self, Mesh};
use bus_schema::PlantState;
use serde_json::{json, Value};

/// The world frame of the `foxglove.*` channels: east-north-up (REP-103/REP-105 `map`).
pub const FRAME_MAP: &str = "map";
/// The body frame of the `foxglove.*` channels: forward-left-up at the c.g. (`base_link`).
pub const FRAME_BASE_LINK: &str = "base_link";

pub use crate::airframe::M_PER_FT;
/// Mean earth radius used for the north/east -> latitude/longitude map, m.
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Foxglove log levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Debug.
    Debug = 1,
    /// Info.
    Info = 2,
    /// Warning.
    Warning = 3,
    /// Error.
    Error = 4,
    /// Fatal.
    Fatal = 5,
}

/// `{sec, nsec}` of a nanosecond time.
pub fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// Quaternion `(x, y, z, w)` of the body (FRD) in NED from 3-2-1 Euler angles.
pub fn quat_ned_frd(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    let (sr, cr) = (phi / 2.0).sin_cos();
    let (sp, cp) = (theta / 2.0).sin_cos();
    let (sy, cy) = (psi / 2.0).sin_cos();
    let w = cr * cp * cy + sr * sp * sy;
    let x = sr * cp * cy - cr * sp * sy;
    let y = cr * sp * cy + sr * cp * sy;
    let z = cr * cp * sy - sr * sp * cy;
    [x, y, z, w]
}

/// Rotation of the FLU body in the ENU `map` (the `map -> base_link` quaternion) from the
/// 3-2-1 Euler angles of the FRD body in NED: ENU <- NED (x and y swapped, z negated: a
/// half turn about (1, 1, 0)/sqrt 2), then NED <- FRD, then FRD <- FLU (a half turn about x).
pub fn quat_map_base_link(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    const H: f64 = std::f64::consts::FRAC_1_SQRT_2;
    let enu_ned = [H, H, 0.0, 0.0];
    let frd_flu = [1.0, 0.0, 0.0, 0.0];
    airframe::quat_mul(
        airframe::quat_mul(enu_ned, quat_ned_frd(phi, theta, psi)),
        frd_flu,
    )
}

/// The vehicle's c.g. in `map` (east, north, up; m).
pub fn map_position_m(s: &PlantState) -> [f64; 3] {
    [
        s.east_ft * M_PER_FT,
        s.north_ft * M_PER_FT,
        s.alt_ft * M_PER_FT,
    ]
}

/// A JSON number (what serde_json writes for a non-finite one: null).
fn num(out: &mut String, v: f64) {
    use std::fmt::Write as _;
    if v.is_finite() {
        let _ = write!(out, "{v:?}");
    } else {
        out.push_str("null");
    }
}

/// `{"sec": .., "nsec": ..}` of `ns`, as JSON text.
fn stamp_text(out: &mut String, ns: u64) {
    use std::fmt::Write as _;
    let _ = write!(
        out,
        r#"{{"sec":{},"nsec":{}}}"#,
        ns / 1_000_000_000,
        ns % 1_000_000_000
    );
}

/// One `foxglove.FrameTransform` as JSON text (frame ids are plain identifiers here: no
/// escaping needed).
fn transform_text(
    out: &mut String,
    time_ns: u64,
    parent: &str,
    child: &str,
    t: [f64; 3],
    q: [f64; 4],
) {
    out.push_str(r#"{"timestamp":"#);
    stamp_text(out, time_ns);
    out.push_str(r#","parent_frame_id":""#);
    out.push_str(parent);
    out.push_str(r#"","child_frame_id":""#);
    out.push_str(child);
    out.push_str(r#"","translation":{"x":"#);
    num(out, t[0]);
    out.push_str(r#","y":"#);
    num(out, t[1]);
    out.push_str(r#","z":"#);
    num(out, t[2]);
    out.push_str(r#"},"rotation":{"x":"#);
    num(out, q[0]);
    out.push_str(r#","y":"#);
    num(out, q[1]);
    out.push_str(r#","z":"#);
    num(out, q[2]);
    out.push_str(r#","w":"#);
    num(out, q[3]);
    out.push_str("}}");
}

/// `foxglove.FrameTransforms` for one plant state at log time `time_ns`, as JSON text
/// appended to `out` (written every tick: text directly, a value tree costs the recorder
/// several times the CPU): `map -> base_link` (position and attitude), `base_link -> mrc`
/// (the c.g. is `x_cg_ft` aft of the moment reference center) and `mrc -> left_elevon /
/// right_elevon / rudder`, each turned by the deflection applied in this tick (elevons
/// mixed from aileron and elevator, eq. 2-20).
pub fn frame_transforms_text(out: &mut String, s: &PlantState, time_ns: u64) {
    let q = quat_map_base_link(s.phi_rad, s.theta_rad, s.psi_rad);
    let deflections = airframe::surface_deflections_deg(
        s.applied_aileron_deg,
        s.applied_elevator_deg,
        s.applied_rudder_deg,
    );
    out.push_str(r#"{"transforms":["#);
    transform_text(
        out,
        time_ns,
        FRAME_MAP,
        FRAME_BASE_LINK,
        map_position_m(s),
        q,
    );
    out.push(',');
    transform_text(
        out,
        time_ns,
        FRAME_BASE_LINK,
        airframe::FRAME_MRC,
        [s.x_cg_ft * M_PER_FT, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    );
    for (surface, deg) in airframe::airframe().surfaces.iter().zip(deflections) {
        out.push(',');
        transform_text(
            out,
            time_ns,
            airframe::FRAME_MRC,
            surface.frame_id,
            surface.origin_m,
            surface.rotation(deg),
        );
    }
    out.push_str("]}");
}

/// [`frame_transforms_text`] as a JSON value.
pub fn frame_transforms(s: &PlantState, time_ns: u64) -> Value {
    let mut t = String::new();
    frame_transforms_text(&mut t, s, time_ns);
    serde_json::from_str(&t).unwrap_or(Value::Null)
}

/// Latitude and longitude (deg) of a north/east offset (ft) from `origin` (deg).
pub fn lat_lon(north_ft: f64, east_ft: f64, origin: (f64, f64)) -> (f64, f64) {
    let lat0 = origin.0.to_radians();
    let lat = lat0 + north_ft * M_PER_FT / EARTH_RADIUS_M;
    let lon = origin.1.to_radians() + east_ft * M_PER_FT / (EARTH_RADIUS_M * lat0.cos());
    (lat.to_degrees(), lon.to_degrees())
}

/// `foxglove.LocationFix` for one plant state around `origin` (lat, lon deg) at log time
/// `time_ns`, as JSON text appended to `out` (every tick, like the transforms).
pub fn location_fix_text(out: &mut String, s: &PlantState, origin: (f64, f64), time_ns: u64) {
    let (lat, lon) = lat_lon(s.north_ft, s.east_ft, origin);
    out.push_str(r#"{"timestamp":"#);
    stamp_text(out, time_ns);
    out.push_str(r#","frame_id":""#);
    out.push_str(FRAME_BASE_LINK);
    out.push_str(r#"","latitude":"#);
    num(out, lat);
    out.push_str(r#","longitude":"#);
    num(out, lon);
    out.push_str(r#","altitude":"#);
    num(out, s.alt_ft * M_PER_FT);
    out.push_str(r#","position_covariance":[0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0],"position_covariance_type":0}"#);
}

/// [`location_fix_text`] as a JSON value.
pub fn location_fix(s: &PlantState, origin: (f64, f64), time_ns: u64) -> Value {
    let mut t = String::new();
    location_fix_text(&mut t, s, origin, time_ns);
    serde_json::from_str(&t).unwrap_or(Value::Null)
}

/// `foxglove.Log` line at log time `time_ns`.
pub fn log(time_ns: u64, level: Level, name: &str, message: &str) -> Value {
    json!({
        "timestamp": stamp(time_ns),
        "level": level as u8,
        "message": message,
        "name": name,
        "file": "",
        "line": 0,
    })
}

/// Colour of the airframe (fuselage, wing, fin): a blue-grey.
pub const AIRFRAME_RGBA: [f64; 4] = [0.50, 0.58, 0.72, 1.0];
/// Colour of the moving surfaces (elevons, rudder): orange, to stand out from the airframe.
pub const SURFACE_RGBA: [f64; 4] = [0.95, 0.45, 0.10, 1.0];
/// Colour of the trail: purple (the map's track is red, the airframe blue-grey).
pub const TRAIL_RGBA: [f64; 4] = [0.60, 0.25, 0.85, 1.0];

fn color(c: [f64; 4]) -> Value {
    json!({"r": c[0], "g": c[1], "b": c[2], "a": c[3]})
}

fn identity_pose() -> Value {
    json!({"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
}

/// Millimetres are plenty for a 61 m vehicle, and a third of the message's bytes.
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// A scene entity `id` in `frame_id` drawn by one triangle list (indexed) of colour `c`.
fn mesh_entity(time_ns: u64, id: &str, frame_id: &str, mesh: &Mesh, c: [f64; 4]) -> Value {
    let points: Vec<Value> = mesh
        .points
        .iter()
        .map(|p| json!({"x": mm(p[0]), "y": mm(p[1]), "z": mm(p[2])}))
        .collect();
    json!({
        "timestamp": stamp(time_ns),
        "frame_id": frame_id,
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": true,
        "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [], "texts": [], "models": [],
        "triangles": [{
            "pose": identity_pose(),
            "points": points,
            "color": color(c),
            "colors": [],
            "indices": mesh.indices,
        }]
    })
}

/// `foxglove.SceneUpdate` drawing the vehicle at log time `time_ns`, true to scale: the
/// airframe in `mrc` and the elevons and rudder each in its hinge frame, so that the
/// transforms of every `/tf` message move them (written once; nothing here changes).
pub fn vehicle_scene(time_ns: u64) -> Value {
    let a = airframe::airframe();
    let mut entities = vec![mesh_entity(
        time_ns,
        "ghv/airframe",
        airframe::FRAME_MRC,
        &a.body,
        AIRFRAME_RGBA,
    )];
    for s in &a.surfaces {
        entities.push(mesh_entity(
            time_ns,
            &format!("ghv/{}", s.frame_id),
            s.frame_id,
            &s.mesh,
            SURFACE_RGBA,
        ));
    }
    json!({"deletions": [], "entities": entities})
}

/// `foxglove.SceneUpdate` drawing the path flown so far (points in `map`, m) as a line
/// strip, at log time `time_ns`.
pub fn trail_scene<'a>(time_ns: u64, points_m: impl Iterator<Item = &'a [f64; 3]>) -> Value {
    let points: Vec<Value> = points_m
        .map(|p| json!({"x": p[0], "y": p[1], "z": p[2]}))
        .collect();
    json!({
        "deletions": [],
        "entities": [{
            "timestamp": stamp(time_ns),
            "frame_id": FRAME_MAP,
            "id": "trail",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": false,
            "metadata": [],
            "arrows": [], "spheres": [], "cylinders": [], "cubes": [], "triangles": [], "texts": [], "models": [],
            "lines": [{
                "type": 0,
                "pose": identity_pose(),
                "thickness": 3.0,
                "scale_invariant": true,
                "points": points,
                "color": color(TRAIL_RGBA),
                "colors": [],
                "indices": []
            }]
        }]
    })
}

fn time_schema() -> Value {
    json!({"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}})
}

fn vec3() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}})
}

fn quat() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}})
}

/// JSON schema of `foxglove.FrameTransforms`.
pub fn frame_transforms_schema() -> Value {
    json!({
        "title": "foxglove.FrameTransforms", "type": "object",
        "properties": {"transforms": {"type": "array", "items": {
            "title": "foxglove.FrameTransform", "type": "object",
            "properties": {
                "timestamp": time_schema(), "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
                "translation": vec3(), "rotation": quat()
            }
        }}}
    })
}

/// JSON schema of `foxglove.LocationFix`.
pub fn location_fix_schema() -> Value {
    json!({
        "title": "foxglove.LocationFix", "type": "object",
        "properties": {
            "timestamp": time_schema(), "frame_id": {"type": "string"},
            "latitude": {"type": "number"}, "longitude": {"type": "number"}, "altitude": {"type": "number"},
            "position_covariance": {"type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9},
            "position_covariance_type": {"type": "integer", "enum": [0, 1, 2, 3]}
        }
    })
}

/// JSON schema of `foxglove.Log`.
pub fn log_schema() -> Value {
    json!({
        "title": "foxglove.Log", "type": "object",
        "properties": {
            "timestamp": time_schema(), "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5]},
            "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"}, "line": {"type": "integer", "minimum": 0}
        }
    })
}

fn number() -> Value {
    json!({"type": "number"})
}

fn color_schema() -> Value {
    json!({"title": "foxglove.Color", "type": "object", "properties": {
        "r": number(), "g": number(), "b": number(), "a": number()
    }})
}

fn point3() -> Value {
    json!({"title": "foxglove.Point3", "type": "object", "properties": {"x": number(), "y": number(), "z": number()}})
}

fn pose_schema() -> Value {
    json!({"title": "foxglove.Pose", "type": "object", "properties": {"position": vec3(), "orientation": quat()}})
}

/// An array whose items follow `items` (Foxglove's JSON schema parser reads `items.type` of
/// every array unguarded: an array without `items` drops the whole channel).
fn array_of(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

/// A primitive of a scene entity: `title`, a pose, and `fields`.
fn primitive(title: &str, fields: Value) -> Value {
    let mut props = serde_json::Map::new();
    props.insert("pose".into(), pose_schema());
    if let Value::Object(f) = fields {
        props.extend(f);
    }
    json!({"title": title, "type": "object", "properties": props})
}

/// JSON schema of `foxglove.SceneUpdate`: the whole message as `@foxglove/schemas` defines it
/// (deletions and every primitive list of an entity), so each field the recorder writes,
/// empty lists included, is declared with its item type.
pub fn scene_update_schema() -> Value {
    let deletion = json!({"title": "foxglove.SceneEntityDeletion", "type": "object", "properties": {
        "timestamp": time_schema(),
        "type": {"title": "foxglove.SceneEntityDeletionType", "oneOf": [
            {"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}
        ]},
        "id": {"type": "string"}
    }});
    let arrow = primitive(
        "foxglove.ArrowPrimitive",
        json!({
            "shaft_length": number(), "shaft_diameter": number(), "head_length": number(),
            "head_diameter": number(), "color": color_schema()
        }),
    );
    let cube = primitive(
        "foxglove.CubePrimitive",
        json!({"size": vec3(), "color": color_schema()}),
    );
    let sphere = primitive(
        "foxglove.SpherePrimitive",
        json!({"size": vec3(), "color": color_schema()}),
    );
    let cylinder = primitive(
        "foxglove.CylinderPrimitive",
        json!({
            "size": vec3(), "bottom_scale": number(), "top_scale": number(), "color": color_schema()
        }),
    );
    let line = primitive(
        "foxglove.LinePrimitive",
        json!({
            "type": {"title": "foxglove.LineType", "oneOf": [
                {"title": "LINE_STRIP", "const": 0}, {"title": "LINE_LOOP", "const": 1}, {"title": "LINE_LIST", "const": 2}
            ]},
            "thickness": number(), "scale_invariant": {"type": "boolean"},
            "points": array_of(point3()), "color": color_schema(), "colors": array_of(color_schema()),
            "indices": array_of(json!({"type": "integer", "minimum": 0}))
        }),
    );
    let triangles = primitive(
        "foxglove.TriangleListPrimitive",
        json!({
            "points": array_of(point3()), "color": color_schema(), "colors": array_of(color_schema()),
            "indices": array_of(json!({"type": "integer", "minimum": 0}))
        }),
    );
    let text = primitive(
        "foxglove.TextPrimitive",
        json!({
            "billboard": {"type": "boolean"}, "font_size": number(), "scale_invariant": {"type": "boolean"},
            "color": color_schema(), "text": {"type": "string"}
        }),
    );
    let model = primitive(
        "foxglove.ModelPrimitive",
        json!({
            "scale": vec3(), "color": color_schema(), "override_color": {"type": "boolean"},
            "url": {"type": "string"}, "media_type": {"type": "string"},
            "data": {"type": "string", "contentEncoding": "base64"}
        }),
    );
    let entity = json!({"title": "foxglove.SceneEntity", "type": "object", "properties": {
        "timestamp": time_schema(), "frame_id": {"type": "string"}, "id": {"type": "string"},
        "lifetime": time_schema(), "frame_locked": {"type": "boolean"},
        "metadata": array_of(json!({"title": "foxglove.KeyValuePair", "type": "object", "properties": {
            "key": {"type": "string"}, "value": {"type": "string"}
        }})),
        "arrows": array_of(arrow), "cubes": array_of(cube), "spheres": array_of(sphere),
        "cylinders": array_of(cylinder), "lines": array_of(line), "triangles": array_of(triangles),
        "texts": array_of(text), "models": array_of(model)
    }});
    json!({
        "title": "foxglove.SceneUpdate", "type": "object",
        "properties": {"deletions": array_of(deletion), "entities": array_of(entity)}
    })
}

/// Every embedded JSON schema, by schema name.
pub fn json_schemas() -> Vec<(&'static str, Value)> {
    vec![
        ("foxglove.FrameTransforms", frame_transforms_schema()),
        ("foxglove.LocationFix", location_fix_schema()),
        ("foxglove.Log", log_schema()),
        ("foxglove.SceneUpdate", scene_update_schema()),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::airframe::rotate;

    #[test]
    fn map_base_link_rotation_matches_the_plant_dcm() {
        for (phi, theta, psi) in [(0.3, -0.2, 1.1), (0.0, 0.0, 0.0), (-1.2, 0.7, -2.5)] {
            let c = plant::eom::body_to_ned(phi, theta, psi);
            let q = quat_map_base_link(phi, theta, psi);
            // A NED vector (n, e, d) is (e, n, -d) in ENU; FLU (f, l, u) is FRD (f, -l, -u).
            let enu = |ned: [f64; 3]| [ned[1], ned[0], -ned[2]];
            let col = |j: usize| [c[0][j], c[1][j], c[2][j]];
            let want_fwd = enu(col(0));
            let want_left = enu(col(1)).map(|v| -v);
            let want_up = enu(col(2)).map(|v| -v);
            for (flu, want) in [
                ([1.0, 0.0, 0.0], want_fwd),
                ([0.0, 1.0, 0.0], want_left),
                ([0.0, 0.0, 1.0], want_up),
            ] {
                let got = rotate(q, flu);
                for i in 0..3 {
                    assert!((got[i] - want[i]).abs() < 1e-12, "{got:?} vs {want:?}");
                }
            }
        }
        // Level, heading north: the nose points along map +y (north), the left wing west (-x).
        let q = quat_map_base_link(0.0, 0.0, 0.0);
        let f = rotate(q, [1.0, 0.0, 0.0]);
        let l = rotate(q, [0.0, 1.0, 0.0]);
        assert!((f[1] - 1.0).abs() < 1e-12 && (l[0] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn transforms_chain_map_to_every_surface() {
        let s = PlantState {
            north_ft: 1000.0,
            east_ft: -500.0,
            alt_ft: 80_000.0,
            x_cg_ft: 12.0,
            applied_elevator_deg: -8.0,
            applied_aileron_deg: 1.0,
            applied_rudder_deg: 2.0,
            ..Default::default()
        };
        let v = frame_transforms(&s, 1_700_000_000_250_000_000);
        let tf = v["transforms"].as_array().unwrap();
        let pairs: Vec<(String, String)> = tf
            .iter()
            .map(|t| {
                (
                    t["parent_frame_id"].as_str().unwrap().into(),
                    t["child_frame_id"].as_str().unwrap().into(),
                )
            })
            .collect();
        assert_eq!(pairs[0], ("map".into(), "base_link".into()));
        assert_eq!(pairs[1], ("base_link".into(), "mrc".into()));
        assert_eq!(
            &pairs[2..].iter().map(|p| p.1.as_str()).collect::<Vec<_>>(),
            &["left_elevon", "right_elevon", "rudder"]
        );
        assert!(tf
            .iter()
            .all(|t| t["timestamp"] == json!({"sec": 1_700_000_000u64, "nsec": 250_000_000u64})));
        assert!((tf[0]["translation"]["x"].as_f64().unwrap() + 500.0 * M_PER_FT).abs() < 1e-9);
        assert!((tf[0]["translation"]["y"].as_f64().unwrap() - 1000.0 * M_PER_FT).abs() < 1e-9);
        assert!((tf[1]["translation"]["x"].as_f64().unwrap() - 12.0 * M_PER_FT).abs() < 1e-12);
        // Left elevon = aileron + elevator = -7 deg, a turn of -7 deg about +y.
        let qy = tf[2]["rotation"]["y"].as_f64().unwrap();
        assert!((2.0 * qy.asin() - (-7.0f64).to_radians()).abs() < 1e-12);
    }

    #[test]
    fn the_vehicle_scene_is_the_airframe_and_three_surfaces() {
        let v = vehicle_scene(5);
        let e = v["entities"].as_array().unwrap();
        let frames: Vec<&str> = e.iter().map(|x| x["frame_id"].as_str().unwrap()).collect();
        assert_eq!(frames, ["mrc", "left_elevon", "right_elevon", "rudder"]);
        for x in e {
            let t = &x["triangles"][0];
            let n = t["points"].as_array().unwrap().len() as u64;
            let idx = t["indices"].as_array().unwrap();
            assert!(idx.len() % 3 == 0 && idx.iter().all(|i| i.as_u64().unwrap() < n));
        }
        // Written once, it must stay a modest message.
        assert!(v.to_string().len() < 120_000, "{}", v.to_string().len());
    }

    #[test]
    fn north_offset_moves_latitude_only() {
        let (lat, lon) = lat_lon(364_829.0, 0.0, (34.0, -118.0));
        assert!(
            (lat - 35.0).abs() < 0.001 && (lon + 118.0).abs() < 1e-12,
            "{lat} {lon}"
        );
    }
}
