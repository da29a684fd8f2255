//! Physical constants and unit conversions (imperial, as in the spec). The one home for them.

/// Standard gravity, ft/s^2 (flat earth, constant g).
pub const G0_FTPS2: f64 = 32.174;
/// Degrees per radian.
pub const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;
/// Radians per degree.
pub const RAD_PER_DEG: f64 = std::f64::consts::PI / 180.0;
/// Specific gas constant of air, ft*lb/(slug*degR).
pub const R_AIR_FTLB_PER_SLUG_R: f64 = 1716.49;
/// Ratio of specific heats of air.
pub const GAMMA_AIR: f64 = 1.4;

/// Converts degrees to radians.
#[inline]
pub fn deg_to_rad(deg: f64) -> f64 {
    deg * RAD_PER_DEG
}

/// Converts radians to degrees.
#[inline]
pub fn rad_to_deg(rad: f64) -> f64 {
    rad * DEG_PER_RAD
}

/// Mass in slug of a weight in lb.
#[inline]
pub fn slug_of_lb(weight_lb: f64) -> f64 {
    weight_lb / G0_FTPS2
}
