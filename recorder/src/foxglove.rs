//! Foxglove well-known messages (JSON encoding with their `foxglove.*` schema names):
//! the world -> vehicle transform for the 3D panel, the position fix for the Map panel,
//! log lines, and a scene entity that draws the vehicle.
//!
//! Frames: `world` is north-west-up (x north, y west, z up, metres) so Foxglove's z-up
//! camera sees the vehicle upright; `vehicle` is forward-left-up at the c.g. Both are
//! the NED / FRD frames of the plant turned 180 deg about x.

use bus_schema::PlantState;
use serde_json::{json, Value};

/// Metres per foot.
pub const M_PER_FT: f64 = 0.3048;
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

/// World (NWU) -> vehicle (FLU) rotation: conjugating by a half turn about x flips y and z.
pub fn quat_world_vehicle(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    let [x, y, z, w] = quat_ned_frd(phi, theta, psi);
    [x, -y, -z, w]
}

/// The vehicle's position in `world` (north, west, up; m).
pub fn world_position_m(s: &PlantState) -> [f64; 3] {
    [
        s.north_ft * M_PER_FT,
        -s.east_ft * M_PER_FT,
        s.alt_ft * M_PER_FT,
    ]
}

/// `foxglove.FrameTransforms` for one plant state.
pub fn frame_transforms(s: &PlantState) -> Value {
    let [qx, qy, qz, qw] = quat_world_vehicle(s.phi_rad, s.theta_rad, s.psi_rad);
    let [x, y, z] = world_position_m(s);
    json!({"transforms": [{
        "timestamp": stamp(s.sim_time_ns),
        "parent_frame_id": "world",
        "child_frame_id": "vehicle",
        "translation": {"x": x, "y": y, "z": z},
        "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
    }]})
}

/// Latitude and longitude (deg) of a north/east offset (ft) from `origin` (deg).
pub fn lat_lon(north_ft: f64, east_ft: f64, origin: (f64, f64)) -> (f64, f64) {
    let lat0 = origin.0.to_radians();
    let lat = lat0 + north_ft * M_PER_FT / EARTH_RADIUS_M;
    let lon = origin.1.to_radians() + east_ft * M_PER_FT / (EARTH_RADIUS_M * lat0.cos());
    (lat.to_degrees(), lon.to_degrees())
}

/// `foxglove.LocationFix` for one plant state around `origin` (lat, lon deg).
pub fn location_fix(s: &PlantState, origin: (f64, f64)) -> Value {
    let (lat, lon) = lat_lon(s.north_ft, s.east_ft, origin);
    json!({
        "timestamp": stamp(s.sim_time_ns),
        "frame_id": "vehicle",
        "latitude": lat,
        "longitude": lon,
        "altitude": s.alt_ft * M_PER_FT,
        "position_covariance": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "position_covariance_type": 0,
    })
}

/// `foxglove.Log` line.
pub fn log(sim_time_ns: u64, level: Level, name: &str, message: &str) -> Value {
    json!({
        "timestamp": stamp(sim_time_ns),
        "level": level as u8,
        "message": message,
        "name": name,
        "file": "",
        "line": 0,
    })
}

/// `foxglove.SceneUpdate` drawing the vehicle as a 200 ft x 60 ft x 25 ft box at the c.g.
pub fn vehicle_scene(sim_time_ns: u64) -> Value {
    let ft = |v: f64| v * M_PER_FT;
    json!({
        "deletions": [],
        "entities": [{
            "timestamp": stamp(sim_time_ns),
            "frame_id": "vehicle",
            "id": "ghv",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": true,
            "metadata": [],
            "arrows": [], "spheres": [], "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": [],
            "cubes": [{
                "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                "size": {"x": ft(200.0), "y": ft(60.0), "z": ft(25.0)},
                "color": {"r": 0.8, "g": 0.35, "b": 0.1, "a": 1.0}
            }]
        }]
    })
}

/// `foxglove.SceneUpdate` drawing the path flown so far as a line strip in `world`.
pub fn trail_scene<'a>(sim_time_ns: u64, points_m: impl Iterator<Item = &'a [f64; 3]>) -> Value {
    let points: Vec<Value> = points_m
        .map(|p| json!({"x": p[0], "y": p[1], "z": p[2]}))
        .collect();
    json!({
        "deletions": [],
        "entities": [{
            "timestamp": stamp(sim_time_ns),
            "frame_id": "world",
            "id": "trail",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": false,
            "metadata": [],
            "arrows": [], "spheres": [], "cylinders": [], "cubes": [], "triangles": [], "texts": [], "models": [],
            "lines": [{
                "type": 0,
                "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                "thickness": 3.0,
                "scale_invariant": true,
                "points": points,
                "color": {"r": 0.1, "g": 0.45, "b": 0.9, "a": 1.0},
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

    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = q;
        let u = [x, y, z];
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let c = cross(u, v);
        let s = w * w - dot(u, u);
        [0, 1, 2].map(|i| 2.0 * dot(u, v) * u[i] + s * v[i] + 2.0 * w * c[i])
    }

    #[test]
    fn world_vehicle_rotation_matches_the_plant_dcm() {
        let (phi, theta, psi) = (0.3, -0.2, 1.1);
        let c = plant::eom::body_to_ned(phi, theta, psi);
        let q = quat_world_vehicle(phi, theta, psi);
        // Body forward (FLU x) must map to the NED forward axis expressed in NWU.
        let f = rotate(q, [1.0, 0.0, 0.0]);
        let want = [c[0][0], -c[1][0], -c[2][0]];
        for i in 0..3 {
            assert!((f[i] - want[i]).abs() < 1e-12, "{f:?} vs {want:?}");
        }
        let l = rotate(q, [0.0, 1.0, 0.0]); // FLU left = -FRD right
        let want = [-c[0][1], c[1][1], c[2][1]];
        for i in 0..3 {
            assert!((l[i] - want[i]).abs() < 1e-12);
        }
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
