//! The GHV as the 3D panel draws it: a triangle mesh of the winged cone built from its
//! published geometry (NASA TM-102610 Table I, the thesis's Table 1: the reference span,
//! area and moment reference center of `configs/vehicle/ghv/vehicle.toml`, and the shapes
//! of the fuselage, wing, vertical tail, elevons and rudder), true to scale in metres, and
//! the two elevons and the rudder as separate meshes, each in a frame of its own whose
//! transform carries the surface's applied deflection.
//!
//! Frames (REP-103 axes, FLU: x forward, y left, z up): `mrc`, the moment reference
//! center on the body axis, 124.01 ft aft of the nose (the c.g. frame `base_link` is
//! `x_cg_ft` aft of it, so `base_link -> mrc` is a translation of `x_cg_ft` forward);
//! `left_elevon`, `right_elevon` and `rudder`, each at its hinge line, turned by the
//! deflection about the hinge axis. The meshes are written once; only the transforms move.
//!
//! Table I gives no fuselage stations for the wing and the tail: here the wing's trailing
//! edge and the tip of the vertical tail's trailing edge are at the body's aft end (the
//! vehicle is 200 ft long overall), the wing and tail in line with the body axis (the thesis: "the wings and
//! vertical tail are in line with the center axis"). The elevons are the aft 7.22 ft of the
//! wing between 15 and 27.78 ft of span, hinged perpendicular to the centreline; the rudder
//! is the aft 25 % of the tail's chord over its outer 22.8 ft, hinged on the 75 % chord
//! line. Airfoils are 4 % diamonds (double wedges).

/// Metres per foot.
pub const M_PER_FT: f64 = 0.3048;
use std::sync::OnceLock;

/// Wing reference area (theoretical, to the centreline), ft^2 (vehicle.toml `s_ref_ft2`).
pub const WING_AREA_FT2: f64 = 3603.0;
/// Wing span, ft (vehicle.toml `b_ref_ft`).
pub const WING_SPAN_FT: f64 = 60.0;
/// Moment reference center, ft aft of the nose (vehicle.toml `mrc_ft_from_nose`).
pub const MRC_FT_FROM_NOSE: f64 = 124.01;
/// Fuselage: theoretical length, ft.
pub const BODY_LENGTH_FT: f64 = 200.0;
/// Fuselage: cone half angle, deg.
pub const CONE_HALF_ANGLE_DEG: f64 = 5.0;
/// Fuselage: cylinder (maximum) radius, ft.
pub const CYLINDER_RADIUS_FT: f64 = 12.87;
/// Fuselage: cylinder length, ft.
pub const CYLINDER_LENGTH_FT: f64 = 12.88;
/// Fuselage: boattail half angle, deg.
pub const BOATTAIL_HALF_ANGLE_DEG: f64 = 9.0;
/// Fuselage: boattail length, ft.
pub const BOATTAIL_LENGTH_FT: f64 = 40.0;
/// Wing and tail airfoils: diamond, thickness over chord.
pub const THICKNESS_OVER_CHORD: f64 = 0.04;
/// Elevon chord, ft.
pub const ELEVON_CHORD_FT: f64 = 7.22;
/// Elevon inboard span location, ft from the centreline.
pub const ELEVON_INBOARD_FT: f64 = 15.0;
/// Elevon outboard span location, ft from the centreline (TM-102610; the thesis prints 27.28).
pub const ELEVON_OUTBOARD_FT: f64 = 27.78;
/// Vertical tail: theoretical area (to the centreline), ft^2.
pub const TAIL_AREA_FT2: f64 = 1248.8;
/// Vertical tail: span from the centreline, ft.
pub const TAIL_SPAN_FT: f64 = 32.48;
/// Vertical tail: leading-edge sweep, deg.
pub const TAIL_LE_SWEEP_DEG: f64 = 70.0;
/// Vertical tail: trailing-edge sweep, deg (TM-102610; the thesis prints 38.17).
pub const TAIL_TE_SWEEP_DEG: f64 = 38.13;
/// Rudder span (the tail's outer part), ft.
pub const RUDDER_SPAN_FT: f64 = 22.8;
/// Rudder chord over the local tail chord.
pub const RUDDER_CHORD_RATIO: f64 = 0.25;
/// Segments around the fuselage.
const BODY_SEGMENTS: usize = 32;

/// Frame of the airframe mesh: FLU at the moment reference center.
pub const FRAME_MRC: &str = "mrc";
/// Frame of the left elevon (at its hinge line).
pub const FRAME_LEFT_ELEVON: &str = "left_elevon";
/// Frame of the right elevon (at its hinge line).
pub const FRAME_RIGHT_ELEVON: &str = "right_elevon";
/// Frame of the rudder (at its hinge line).
pub const FRAME_RUDDER: &str = "rudder";

/// A triangle mesh: vertices (m) and one index triple per triangle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertices, m.
    pub points: Vec<[f64; 3]>,
    /// Vertex indices, three per triangle.
    pub indices: Vec<u32>,
}

impl Mesh {
    fn vertex(&mut self, p: [f64; 3]) -> u32 {
        self.points.push(p);
        (self.points.len() - 1) as u32
    }

    fn tri(&mut self, a: [f64; 3], b: [f64; 3], c: [f64; 3]) {
        let (a, b, c) = (self.vertex(a), self.vertex(b), self.vertex(c));
        self.indices.extend([a, b, c]);
    }

    fn quad(&mut self, a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) {
        let (a, b, c, d) = (
            self.vertex(a),
            self.vertex(b),
            self.vertex(c),
            self.vertex(d),
        );
        self.indices.extend([a, b, c, a, c, d]);
    }

    /// Triangles.
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }

    /// Surface area, m^2 (each triangle once).
    pub fn area_m2(&self) -> f64 {
        self.indices
            .chunks(3)
            .map(|t| {
                let [a, b, c] = [0, 1, 2].map(|k| self.points[t[k] as usize]);
                let u = sub(b, a);
                let v = sub(c, a);
                0.5 * norm(cross(u, v))
            })
            .sum()
    }
}

/// The hinge axis a surface turns about, in its own frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HingeAxis {
    /// +y (left): a positive angle moves the trailing edge up (elevons, trailing edge up
    /// positive as the data and the spec define it).
    Y,
    /// +z of the frame, the hinge line pointing up and aft: a positive angle moves the
    /// trailing edge to the right (the public `rudder_deg`, trailing edge right positive).
    Z,
}

/// A control surface: its frame's placement in `mrc` when undeflected, and its mesh in
/// that frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// Frame id.
    pub frame_id: &'static str,
    /// Hinge-frame origin in `mrc`, m.
    pub origin_m: [f64; 3],
    /// Hinge-frame orientation in `mrc` (undeflected), quaternion `(x, y, z, w)`.
    pub mount: [f64; 4],
    /// Axis of the deflection.
    pub axis: HingeAxis,
    /// The surface, in its frame.
    pub mesh: Mesh,
}

impl Surface {
    /// Rotation of the surface's frame in `mrc` at `deflection_deg`.
    pub fn rotation(&self, deflection_deg: f64) -> [f64; 4] {
        let (s, c) = (0.5 * deflection_deg.to_radians()).sin_cos();
        let turn = match self.axis {
            HingeAxis::Y => [0.0, s, 0.0, c],
            HingeAxis::Z => [0.0, 0.0, s, c],
        };
        quat_mul(self.mount, turn)
    }
}

/// The vehicle: the fixed airframe (fuselage, wing, fixed part of the tail) in `mrc` and
/// the three moving surfaces.
#[derive(Debug, Clone, PartialEq)]
pub struct Airframe {
    /// Fuselage, wing and fin, in `mrc`.
    pub body: Mesh,
    /// Left elevon, right elevon, rudder.
    pub surfaces: [Surface; 3],
}

/// Deflections of the left elevon, right elevon and rudder (deg) from the applied public
/// inputs: the elevon mix of eq. 2-20 (left = aileron + elevator, right = -aileron +
/// elevator) and the rudder as it is.
pub fn surface_deflections_deg(aileron_deg: f64, elevator_deg: f64, rudder_deg: f64) -> [f64; 3] {
    [
        aileron_deg + elevator_deg,
        -aileron_deg + elevator_deg,
        rudder_deg,
    ]
}

/// The airframe, built once.
pub fn airframe() -> &'static Airframe {
    static A: OnceLock<Airframe> = OnceLock::new();
    A.get_or_init(build)
}

/// Stations (ft aft of the nose) where the cone ends, the cylinder ends and the boattail
/// ends.
pub fn body_stations_ft() -> [f64; 3] {
    let cone = CYLINDER_RADIUS_FT / CONE_HALF_ANGLE_DEG.to_radians().tan();
    [
        cone,
        cone + CYLINDER_LENGTH_FT,
        cone + CYLINDER_LENGTH_FT + BOATTAIL_LENGTH_FT,
    ]
}

/// Root chord of the delta wing (theoretical, at the centreline), ft: its area is
/// span x root chord / 2.
pub fn wing_root_chord_ft() -> f64 {
    2.0 * WING_AREA_FT2 / WING_SPAN_FT
}

/// Root and tip chords of the vertical tail (theoretical trapezoid), ft.
pub fn tail_chords_ft() -> (f64, f64) {
    let taper = TAIL_SPAN_FT
        * (TAIL_LE_SWEEP_DEG.to_radians().tan() - TAIL_TE_SWEEP_DEG.to_radians().tan());
    // area = span (root + tip) / 2 with tip = root - taper.
    let root = (2.0 * TAIL_AREA_FT2 / TAIL_SPAN_FT + taper) / 2.0;
    (root, root - taper)
}

/// A point given by its station (ft aft of the nose), y (ft, left positive) and z (ft, up)
/// in `mrc` metres.
fn at(station_ft: f64, y_ft: f64, z_ft: f64) -> [f64; 3] {
    [
        (MRC_FT_FROM_NOSE - station_ft) * M_PER_FT,
        y_ft * M_PER_FT,
        z_ft * M_PER_FT,
    ]
}

fn build() -> Airframe {
    let mut body = Mesh::default();
    fuselage(&mut body);
    let [_, _, end] = body_stations_ft();
    let te = end.min(BODY_LENGTH_FT);
    let left = wing(&mut body, te, 1.0);
    let right = wing(&mut body, te, -1.0);
    let rudder = tail(&mut body, te);
    Airframe {
        body,
        surfaces: [left, right, rudder],
    }
}

/// The axisymmetric fuselage: cone, cylinder, boattail and the flat base.
fn fuselage(m: &mut Mesh) {
    let [s1, s2, s3] = body_stations_ft();
    let r_end =
        CYLINDER_RADIUS_FT - BOATTAIL_LENGTH_FT * BOATTAIL_HALF_ANGLE_DEG.to_radians().tan();
    let ring = |s: f64, r: f64, k: usize| {
        let a = std::f64::consts::TAU * k as f64 / BODY_SEGMENTS as f64;
        at(s, r * a.cos(), r * a.sin())
    };
    for k in 0..BODY_SEGMENTS {
        let k1 = k + 1;
        m.tri(
            at(0.0, 0.0, 0.0),
            ring(s1, CYLINDER_RADIUS_FT, k),
            ring(s1, CYLINDER_RADIUS_FT, k1),
        );
        m.quad(
            ring(s1, CYLINDER_RADIUS_FT, k),
            ring(s2, CYLINDER_RADIUS_FT, k),
            ring(s2, CYLINDER_RADIUS_FT, k1),
            ring(s1, CYLINDER_RADIUS_FT, k1),
        );
        m.quad(
            ring(s2, CYLINDER_RADIUS_FT, k),
            ring(s3, r_end, k),
            ring(s3, r_end, k1),
            ring(s2, CYLINDER_RADIUS_FT, k1),
        );
        m.tri(at(s3, 0.0, 0.0), ring(s3, r_end, k1), ring(s3, r_end, k));
    }
}

/// One half of the delta wing (`side` +1 left, -1 right) with its elevon cut out; returns
/// the elevon.
fn wing(m: &mut Mesh, te_ft: f64, side: f64) -> Surface {
    let c_root = wing_root_chord_ft();
    let half_span = WING_SPAN_FT / 2.0;
    let chord = |y: f64| c_root * (1.0 - y / half_span);
    let le = |y: f64| te_ft - chord(y);
    let hinge = te_ft - ELEVON_CHORD_FT;
    // Half-thickness of the diamond at station `s` of the chord at `y`.
    let half = |y: f64, s: f64| THICKNESS_OVER_CHORD * (s - le(y)).min(te_ft - s).max(0.0);
    // The ridge: mid chord, but never aft of the hinge (outboard, where the local chord is
    // less than twice the elevon's, the diamond's crest would be on the elevon) nor ahead of
    // the leading edge (at the tip).
    let ridge = |y: f64| (le(y) + chord(y) / 2.0).min(hinge).max(le(y));
    let spans = [0.0, ELEVON_INBOARD_FT, ELEVON_OUTBOARD_FT, half_span];
    for w in spans.windows(2) {
        let (y0, y1) = (w[0], w[1]);
        let elevon = y0 == ELEVON_INBOARD_FT;
        for up in [1.0, -1.0] {
            let l = |y: f64| at(le(y), side * y, 0.0);
            let r = |y: f64| at(ridge(y), side * y, up * half(y, ridge(y)));
            let aft = |y: f64| {
                if elevon {
                    at(hinge, side * y, up * half(y, hinge))
                } else {
                    at(te_ft, side * y, 0.0)
                }
            };
            m.quad(l(y0), l(y1), r(y1), r(y0));
            m.quad(r(y0), r(y1), aft(y1), aft(y0));
        }
        if elevon {
            // The cut-out's faces: the hinge face and the two side faces.
            m.quad(
                at(hinge, side * y0, half(y0, hinge)),
                at(hinge, side * y1, half(y1, hinge)),
                at(hinge, side * y1, -half(y1, hinge)),
                at(hinge, side * y0, -half(y0, hinge)),
            );
            for y in [y0, y1] {
                m.tri(
                    at(hinge, side * y, half(y, hinge)),
                    at(te_ft, side * y, 0.0),
                    at(hinge, side * y, -half(y, hinge)),
                );
            }
        }
    }
    // The elevon: a wedge from the hinge (the wing's thickness there) to the trailing edge,
    // in its hinge frame (origin mid-span on the hinge line).
    let (y0, y1) = (ELEVON_INBOARD_FT, ELEVON_OUTBOARD_FT);
    let origin = at(hinge, side * (y0 + y1) / 2.0, 0.0);
    let local = |s: f64, y: f64, up: f64| sub(at(s, side * y, up * half(y, s)), origin);
    let mut e = Mesh::default();
    for up in [1.0, -1.0] {
        e.quad(
            local(hinge, y0, up),
            local(hinge, y1, up),
            local(te_ft, y1, up),
            local(te_ft, y0, up),
        );
    }
    e.quad(
        local(hinge, y0, 1.0),
        local(hinge, y1, 1.0),
        local(hinge, y1, -1.0),
        local(hinge, y0, -1.0),
    );
    for y in [y0, y1] {
        e.tri(
            local(hinge, y, 1.0),
            local(te_ft, y, 0.0),
            local(hinge, y, -1.0),
        );
    }
    Surface {
        frame_id: if side > 0.0 {
            FRAME_LEFT_ELEVON
        } else {
            FRAME_RIGHT_ELEVON
        },
        origin_m: origin,
        mount: [0.0, 0.0, 0.0, 1.0],
        axis: HingeAxis::Y,
        mesh: e,
    }
}

/// The vertical tail (theoretical trapezoid from the centreline up, its root hidden in the
/// fuselage) with the rudder cut out; returns the rudder.
fn tail(m: &mut Mesh, te_ft: f64) -> Surface {
    let (c_root, c_tip) = tail_chords_ft();
    let z_rudder = TAIL_SPAN_FT - RUDDER_SPAN_FT;
    let tan_te = TAIL_TE_SWEEP_DEG.to_radians().tan();
    // The trailing edge at the tip sits at the body's end: nothing reaches past the
    // vehicle's 200 ft.
    let te = |z: f64| te_ft - (TAIL_SPAN_FT - z) * tan_te;
    let chord = |z: f64| c_root + (c_tip - c_root) * z / TAIL_SPAN_FT;
    let le = |z: f64| te(z) - chord(z);
    let hinge = |z: f64| te(z) - RUDDER_CHORD_RATIO * chord(z);
    // Half-thickness of the diamond at the hinge (linear from mid chord to the edge).
    let t_hinge = |z: f64| THICKNESS_OVER_CHORD * RUDDER_CHORD_RATIO * chord(z);
    let spans = [0.0, z_rudder, TAIL_SPAN_FT];
    for w in spans.windows(2) {
        let (z0, z1) = (w[0], w[1]);
        let rudder = z0 == z_rudder;
        for side in [1.0, -1.0] {
            let l = |z: f64| at(le(z), 0.0, z);
            let r = |z: f64| {
                at(
                    le(z) + chord(z) / 2.0,
                    side * THICKNESS_OVER_CHORD / 2.0 * chord(z),
                    z,
                )
            };
            let aft = |z: f64| {
                if rudder {
                    at(hinge(z), side * t_hinge(z), z)
                } else {
                    at(te(z), 0.0, z)
                }
            };
            m.quad(l(z0), l(z1), r(z1), r(z0));
            m.quad(r(z0), r(z1), aft(z1), aft(z0));
        }
        if rudder {
            m.quad(
                at(hinge(z0), t_hinge(z0), z0),
                at(hinge(z1), t_hinge(z1), z1),
                at(hinge(z1), -t_hinge(z1), z1),
                at(hinge(z0), -t_hinge(z0), z0),
            );
            m.tri(
                at(hinge(z0), t_hinge(z0), z0),
                at(te(z0), 0.0, z0),
                at(hinge(z0), -t_hinge(z0), z0),
            );
        }
    }
    // The rudder in its hinge frame: origin at the hinge line's lower end, z along the hinge
    // line (up and aft), x perpendicular to it in the tail's plane (forward and up).
    let origin = at(hinge(z_rudder), 0.0, z_rudder);
    let axis = sub(at(hinge(TAIL_SPAN_FT), 0.0, TAIL_SPAN_FT), origin);
    // The rotation about +y that takes +z onto the hinge line.
    let beta = axis[0].atan2(axis[2]);
    let mount = [0.0, (beta / 2.0).sin(), 0.0, (beta / 2.0).cos()];
    let inv = [-mount[0], -mount[1], -mount[2], mount[3]];
    let local = |s: f64, y: f64, z: f64| rotate(inv, sub(at(s, y, z), origin));
    let mut r = Mesh::default();
    let (z0, z1) = (z_rudder, TAIL_SPAN_FT);
    for side in [1.0, -1.0] {
        r.quad(
            local(hinge(z0), side * t_hinge(z0), z0),
            local(hinge(z1), side * t_hinge(z1), z1),
            local(te(z1), 0.0, z1),
            local(te(z0), 0.0, z0),
        );
    }
    r.quad(
        local(hinge(z0), t_hinge(z0), z0),
        local(hinge(z1), t_hinge(z1), z1),
        local(hinge(z1), -t_hinge(z1), z1),
        local(hinge(z0), -t_hinge(z0), z0),
    );
    r.tri(
        local(hinge(z0), t_hinge(z0), z0),
        local(te(z0), 0.0, z0),
        local(hinge(z0), -t_hinge(z0), z0),
    );
    Surface {
        frame_id: FRAME_RUDDER,
        origin_m: origin,
        mount,
        axis: HingeAxis::Z,
        mesh: r,
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Hamilton product `a b` of quaternions `(x, y, z, w)`: the rotation `b`, then `a`.
pub fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// `v` rotated by the unit quaternion `q` `(x, y, z, w)`.
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let u = [q[0], q[1], q[2]];
    let w = q[3];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let c = cross(u, v);
    let s = w * w - dot(u, u);
    [0, 1, 2].map(|i| 2.0 * dot(u, v) * u[i] + s * v[i] + 2.0 * w * c[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    const FT2_PER_M2: f64 = 1.0 / (M_PER_FT * M_PER_FT);

    /// The shared values agree with the plant's own vehicle data file.
    #[test]
    fn reference_geometry_is_the_vehicle_files() {
        let text = include_str!("../../configs/vehicle/ghv/vehicle.toml");
        let num = |key: &str| -> f64 {
            let line = text
                .lines()
                .find(|l| l.trim_start().starts_with(&format!("{key} =")))
                .unwrap_or_else(|| panic!("{key} in vehicle.toml"));
            line.split('=').nth(1).unwrap().trim().parse().unwrap()
        };
        assert_eq!(num("s_ref_ft2"), WING_AREA_FT2);
        assert_eq!(num("b_ref_ft"), WING_SPAN_FT);
        assert_eq!(num("mrc_ft_from_nose"), MRC_FT_FROM_NOSE);
        // A delta wing's mean aerodynamic chord is 2/3 of its root chord: c_ref.
        assert!((2.0 / 3.0 * wing_root_chord_ft() - num("c_ref_ft")).abs() < 0.1);
    }

    #[test]
    fn shapes_match_table_one() {
        // The three fuselage parts make the theoretical length.
        let [_, _, end] = body_stations_ft();
        assert!((end - BODY_LENGTH_FT).abs() < 0.05, "{end}");
        // The delta's leading-edge sweep (75.97 deg) follows from its span and area.
        let sweep = (wing_root_chord_ft() / (WING_SPAN_FT / 2.0))
            .atan()
            .to_degrees();
        assert!((sweep - 75.97).abs() < 0.02, "{sweep}");
        // The elevon's area (92.3 ft^2) and the rudder's (161.4 ft^2, 2 % apart: Table I's
        // rounding of the tail) from the planform.
        let elevon = ELEVON_CHORD_FT * (ELEVON_OUTBOARD_FT - ELEVON_INBOARD_FT);
        assert!((elevon - 92.3).abs() < 0.1, "{elevon}");
        let (root, tip) = tail_chords_ft();
        let chord = |z: f64| root + (tip - root) * z / TAIL_SPAN_FT;
        let z0 = TAIL_SPAN_FT - RUDDER_SPAN_FT;
        let rudder = RUDDER_CHORD_RATIO * RUDDER_SPAN_FT * (chord(z0) + chord(TAIL_SPAN_FT)) / 2.0;
        assert!((rudder - 161.4).abs() / 161.4 < 0.03, "{rudder}");
        assert!(tip > 0.0);
    }

    #[test]
    fn the_mesh_is_true_to_scale() {
        let a = airframe();
        let xs: Vec<f64> = a.body.points.iter().map(|p| p[0]).collect();
        let ys: Vec<f64> = a.body.points.iter().map(|p| p[1]).collect();
        let zs: Vec<f64> = a.body.points.iter().map(|p| p[2]).collect();
        let span = |v: &[f64]| {
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        // 200 ft long (nose to base), 60 ft span, nose 124.01 ft ahead of the MRC.
        assert!((span(&xs) / M_PER_FT - 200.0).abs() < 0.05);
        assert!((span(&ys) / M_PER_FT - 60.0).abs() < 1e-9);
        let nose = xs.iter().cloned().fold(f64::MIN, f64::max);
        assert!((nose / M_PER_FT - MRC_FT_FROM_NOSE).abs() < 1e-9);
        // The fin's tip stands 32.48 ft above the axis.
        let top = zs.iter().cloned().fold(f64::MIN, f64::max);
        assert!((top / M_PER_FT - TAIL_SPAN_FT).abs() < 1e-9);
        for s in &a.surfaces {
            assert!(s.mesh.triangles() >= 6 && s.mesh.indices.len() % 3 == 0);
            // Top and bottom of each wedge: twice the planform (within the thin faces).
            let planform = if s.frame_id == FRAME_RUDDER {
                165.0
            } else {
                92.3
            };
            let both = s.mesh.area_m2() * FT2_PER_M2;
            assert!(
                both > 2.0 * planform * 0.98 && both < 2.0 * planform * 1.1,
                "{} {both}",
                s.frame_id
            );
        }
        assert!(a.body.points.iter().flatten().all(|v| v.is_finite()));
    }

    #[test]
    fn deflections_turn_trailing_edges_the_documented_way() {
        let a = airframe();
        // Where a surface's aftmost vertex (on its trailing edge) is in `mrc` at `deg`.
        let te = |s: &Surface, deg: f64| {
            let in_mrc = |q: [f64; 4], p: [f64; 3]| {
                let r = rotate(q, p);
                [
                    r[0] + s.origin_m[0],
                    r[1] + s.origin_m[1],
                    r[2] + s.origin_m[2],
                ]
            };
            let p = s
                .mesh
                .points
                .iter()
                .copied()
                .min_by(|a, b| in_mrc(s.mount, *a)[0].total_cmp(&in_mrc(s.mount, *b)[0]))
                .unwrap();
            in_mrc(s.rotation(deg), p)
        };
        for s in &a.surfaces[..2] {
            // Trailing edge up for a positive elevon deflection, by chord x sin(10 deg).
            let up = te(s, 10.0)[2] - te(s, 0.0)[2];
            let want = ELEVON_CHORD_FT * M_PER_FT * 10f64.to_radians().sin();
            assert!((up - want).abs() < 0.02, "{} {up} {want}", s.frame_id);
            assert!(te(s, -10.0)[2] < te(s, 0.0)[2] - 0.3);
        }
        // Trailing edge right (-y) for a positive rudder; undeflected it is on the fin's
        // plane, and the hinge line points up and aft.
        let r = &a.surfaces[2];
        assert!(te(r, 0.0)[1].abs() < 1e-9);
        assert!(te(r, 10.0)[1] < -0.03, "{:?}", te(r, 10.0));
        assert!(te(r, -10.0)[1] > 0.03);
        let axis = rotate(r.mount, [0.0, 0.0, 1.0]);
        assert!(axis[0] < -0.5 && axis[2] > 0.5, "{axis:?}");
        assert_eq!(surface_deflections_deg(1.0, -5.0, 2.0), [-4.0, -6.0, 2.0]);
    }
}
