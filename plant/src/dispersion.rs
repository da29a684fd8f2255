//! Dispersions of the plant: scale factors and offsets on the aerodynamics, mass
//! properties, propulsion and atmosphere that the derivative applies, and the actuator
//! errors (gain, bias, time delay, rate limit) that the stepper's applied-input path
//! applies. A scenario's `[dispersion]` section; Monte Carlo campaigns draw one per run.
//!
//! The identity (every scale 1, every offset 0, no delay, no rate limit) is not stored:
//! [`Dispersion::active`] is `None` for it, and the plant then evaluates exactly the
//! operations it did before dispersions existed (bit-identical histories).

use serde::{Deserialize, Serialize};

/// Aerodynamic coefficient scale factors by group (multiplying the component
/// coefficients before they are summed, eqs. 3-1 and 3-4).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct AeroDispersion {
    /// Basic lift `CL_a`.
    pub lift: f64,
    /// Basic drag `CD_a`.
    pub drag: f64,
    /// Basic pitching moment and pitch damping (`Cm_a`, `Cm_q`).
    pub pitch: f64,
    /// Lateral-directional stability and damping (`CY_b`, `Cl_b`, `Cn_b`, `Cl_p`, `Cl_r`,
    /// `Cn_p`, `Cn_r`).
    pub lateral: f64,
    /// Control effectiveness of the right elevon (every `*_dre` component).
    pub right_elevon: f64,
    /// Control effectiveness of the left elevon (every `*_dle` component).
    pub left_elevon: f64,
    /// Control effectiveness of the rudder (every `*_dr` component).
    pub rudder: f64,
}

impl Default for AeroDispersion {
    fn default() -> Self {
        Self {
            lift: 1.0,
            drag: 1.0,
            pitch: 1.0,
            lateral: 1.0,
            right_elevon: 1.0,
            left_elevon: 1.0,
            rudder: 1.0,
        }
    }
}

/// Mass-property dispersions (inertias scaled, c.g. moved).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MassDispersion {
    /// Roll inertia scale.
    pub ixx_scale: f64,
    /// Pitch inertia scale.
    pub iyy_scale: f64,
    /// Yaw inertia scale.
    pub izz_scale: f64,
    /// C.g. offset, ft (positive aft).
    pub x_cg_offset_ft: f64,
}

impl Default for MassDispersion {
    fn default() -> Self {
        Self {
            ixx_scale: 1.0,
            iyy_scale: 1.0,
            izz_scale: 1.0,
            x_cg_offset_ft: 0.0,
        }
    }
}

/// Propulsion dispersions.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PropulsionDispersion {
    /// Thrust scale (fuel flow follows the thrust).
    pub thrust_scale: f64,
    /// Specific-impulse scale (fuel flow = thrust / Isp).
    pub isp_scale: f64,
}

impl Default for PropulsionDispersion {
    fn default() -> Self {
        Self {
            thrust_scale: 1.0,
            isp_scale: 1.0,
        }
    }
}

/// Atmosphere dispersions.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct AtmosphereDispersion {
    /// Density scale.
    pub density_scale: f64,
    /// Temperature offset, K (changes the speed of sound, hence the Mach number).
    pub temperature_offset_k: f64,
}

impl Default for AtmosphereDispersion {
    fn default() -> Self {
        Self {
            density_scale: 1.0,
            temperature_offset_k: 0.0,
        }
    }
}

/// Actuator errors between the command and the surface position.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorDispersion {
    /// Aileron gain (position = gain x command + bias, then the position limits).
    pub aileron_gain: f64,
    /// Elevator gain.
    pub elevator_gain: f64,
    /// Rudder gain.
    pub rudder_gain: f64,
    /// Aileron bias, deg.
    pub aileron_bias_deg: f64,
    /// Elevator bias, deg.
    pub elevator_bias_deg: f64,
    /// Rudder bias, deg.
    pub rudder_bias_deg: f64,
    /// Transport delay of the three surfaces, s (rounded to whole integration steps).
    pub delay_s: f64,
    /// Surface rate limit, deg/s (0: none).
    pub rate_limit_dps: f64,
}

impl Default for ActuatorDispersion {
    fn default() -> Self {
        Self {
            aileron_gain: 1.0,
            elevator_gain: 1.0,
            rudder_gain: 1.0,
            aileron_bias_deg: 0.0,
            elevator_bias_deg: 0.0,
            rudder_bias_deg: 0.0,
            delay_s: 0.0,
            rate_limit_dps: 0.0,
        }
    }
}

impl ActuatorDispersion {
    /// Whether anything differs from an ideal actuator.
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }
}

/// A scenario's `[dispersion]` section.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Dispersion {
    /// Aerodynamic scale factors.
    pub aero: AeroDispersion,
    /// Mass properties.
    pub mass: MassDispersion,
    /// Propulsion.
    pub propulsion: PropulsionDispersion,
    /// Atmosphere.
    pub atmosphere: AtmosphereDispersion,
    /// Actuators.
    pub actuator: ActuatorDispersion,
}

/// One dispersable value: its path in the `[dispersion]` section, its allowed range
/// and its nominal (identity) value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// `group.name`, e.g. `aero.lift`.
    pub path: &'static str,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// The identity value.
    pub nominal: f64,
}

const fn p(path: &'static str, min: f64, max: f64, nominal: f64) -> Param {
    Param {
        path,
        min,
        max,
        nominal,
    }
}

/// Every field of [`Dispersion`] with its allowed range: scale factors within 0.2..5 (a
/// scale of zero would remove the physics), offsets within physically sensible bounds.
pub const PARAMS: [Param; 23] = [
    p("aero.lift", 0.2, 5.0, 1.0),
    p("aero.drag", 0.2, 5.0, 1.0),
    p("aero.pitch", 0.2, 5.0, 1.0),
    p("aero.lateral", 0.2, 5.0, 1.0),
    p("aero.right_elevon", 0.2, 5.0, 1.0),
    p("aero.left_elevon", 0.2, 5.0, 1.0),
    p("aero.rudder", 0.2, 5.0, 1.0),
    p("mass.ixx_scale", 0.2, 5.0, 1.0),
    p("mass.iyy_scale", 0.2, 5.0, 1.0),
    p("mass.izz_scale", 0.2, 5.0, 1.0),
    p("mass.x_cg_offset_ft", -10.0, 10.0, 0.0),
    p("propulsion.thrust_scale", 0.2, 5.0, 1.0),
    p("propulsion.isp_scale", 0.2, 5.0, 1.0),
    p("atmosphere.density_scale", 0.2, 5.0, 1.0),
    p("atmosphere.temperature_offset_k", -100.0, 100.0, 0.0),
    p("actuator.aileron_gain", 0.2, 5.0, 1.0),
    p("actuator.elevator_gain", 0.2, 5.0, 1.0),
    p("actuator.rudder_gain", 0.2, 5.0, 1.0),
    p("actuator.aileron_bias_deg", -10.0, 10.0, 0.0),
    p("actuator.elevator_bias_deg", -10.0, 10.0, 0.0),
    p("actuator.rudder_bias_deg", -10.0, 10.0, 0.0),
    p("actuator.delay_s", 0.0, 0.5, 0.0),
    // 0 means no limit; otherwise at least 1 deg/s.
    p("actuator.rate_limit_dps", 0.0, 10_000.0, 0.0),
];

impl Dispersion {
    /// The value at `path` (one of [`PARAMS`]), for setting it.
    pub fn field_mut(&mut self, path: &str) -> Option<&mut f64> {
        Some(match path {
            "aero.lift" => &mut self.aero.lift,
            "aero.drag" => &mut self.aero.drag,
            "aero.pitch" => &mut self.aero.pitch,
            "aero.lateral" => &mut self.aero.lateral,
            "aero.right_elevon" => &mut self.aero.right_elevon,
            "aero.left_elevon" => &mut self.aero.left_elevon,
            "aero.rudder" => &mut self.aero.rudder,
            "mass.ixx_scale" => &mut self.mass.ixx_scale,
            "mass.iyy_scale" => &mut self.mass.iyy_scale,
            "mass.izz_scale" => &mut self.mass.izz_scale,
            "mass.x_cg_offset_ft" => &mut self.mass.x_cg_offset_ft,
            "propulsion.thrust_scale" => &mut self.propulsion.thrust_scale,
            "propulsion.isp_scale" => &mut self.propulsion.isp_scale,
            "atmosphere.density_scale" => &mut self.atmosphere.density_scale,
            "atmosphere.temperature_offset_k" => &mut self.atmosphere.temperature_offset_k,
            "actuator.aileron_gain" => &mut self.actuator.aileron_gain,
            "actuator.elevator_gain" => &mut self.actuator.elevator_gain,
            "actuator.rudder_gain" => &mut self.actuator.rudder_gain,
            "actuator.aileron_bias_deg" => &mut self.actuator.aileron_bias_deg,
            "actuator.elevator_bias_deg" => &mut self.actuator.elevator_bias_deg,
            "actuator.rudder_bias_deg" => &mut self.actuator.rudder_bias_deg,
            "actuator.delay_s" => &mut self.actuator.delay_s,
            "actuator.rate_limit_dps" => &mut self.actuator.rate_limit_dps,
            _ => return None,
        })
    }

    /// The value at `path`.
    pub fn field(&self, path: &str) -> Option<f64> {
        let mut c = *self;
        c.field_mut(path).map(|v| *v)
    }

    /// The dispersable parameters (the section's fields).
    pub fn params() -> &'static [Param] {
        &PARAMS
    }

    /// Checks every field against its range; errors name `field.path`.
    pub fn validate(&self, field: &str) -> Result<(), crate::ranges::FieldError> {
        for prm in Self::params() {
            let v = self.field(prm.path).unwrap_or(prm.nominal);
            if !(v.is_finite() && v >= prm.min && v <= prm.max) {
                return Err(crate::ranges::FieldError::new(
                    format!("{field}.{}", prm.path),
                    format!("must be within {}..={}, got {v}", prm.min, prm.max),
                ));
            }
        }
        let r = self.actuator.rate_limit_dps;
        if r != 0.0 && r < 1.0 {
            return Err(crate::ranges::FieldError::new(
                format!("{field}.actuator.rate_limit_dps"),
                format!("must be 0 (no limit) or at least 1 deg/s, got {r}"),
            ));
        }
        Ok(())
    }

    /// The dispersion a flight is trimmed with: the elevons' effectiveness set to their
    /// mean, because straight-and-level trim solves alpha, elevator and throttle only and
    /// cannot null the rolling and yawing moments of asymmetric elevons. The flight then
    /// starts with that small lateral imbalance, which the controller must take out.
    pub fn for_trim(&self) -> Self {
        let mut d = *self;
        let m = 0.5 * (d.aero.right_elevon + d.aero.left_elevon);
        if d.aero.right_elevon != d.aero.left_elevon {
            d.aero.right_elevon = m;
            d.aero.left_elevon = m;
        }
        d
    }

    /// Whether this is the identity (nothing dispersed).
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// The plant-side part ([`PlantDispersion`]) unless it is the identity.
    pub fn active(&self) -> Option<PlantDispersion> {
        let d = PlantDispersion::new(self);
        (!d.is_identity()).then_some(d)
    }
}

/// What the derivative applies, precomputed: one scale per aerodynamic component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantDispersion {
    /// Scale of each of the 28 components ([`crate::aero::Coef::ALL`] order).
    pub aero_scale: [f64; 28],
    /// Group scales on the totals, for models without components (Stengel):
    /// lift, drag, pitch.
    pub total_scale: [f64; 3],
    /// Inertia scales.
    pub inertia_scale: [f64; 3],
    /// C.g. offset, ft.
    pub x_cg_offset_ft: f64,
    /// Thrust scale.
    pub thrust_scale: f64,
    /// Fuel-flow scale (thrust scale / Isp scale).
    pub fuel_flow_scale: f64,
    /// Density scale.
    pub density_scale: f64,
    /// Temperature offset, degR.
    pub temperature_offset_r: f64,
}

impl PlantDispersion {
    /// Precomputes the scales of `d`.
    pub fn new(d: &Dispersion) -> Self {
        use crate::aero::{Coef, Surface};
        let a = &d.aero;
        let mut aero_scale = [1.0; 28];
        for c in Coef::ALL {
            aero_scale[c.index()] = match c.surface() {
                Surface::RightElevon => a.right_elevon,
                Surface::LeftElevon => a.left_elevon,
                Surface::Rudder => a.rudder,
                Surface::None => match c {
                    Coef::CL_a => a.lift,
                    Coef::CD_a => a.drag,
                    Coef::Cm_a | Coef::Cm_q => a.pitch,
                    _ => a.lateral,
                },
            };
        }
        Self {
            aero_scale,
            total_scale: [a.lift, a.drag, a.pitch],
            inertia_scale: [d.mass.ixx_scale, d.mass.iyy_scale, d.mass.izz_scale],
            x_cg_offset_ft: d.mass.x_cg_offset_ft,
            thrust_scale: d.propulsion.thrust_scale,
            fuel_flow_scale: d.propulsion.thrust_scale / d.propulsion.isp_scale,
            density_scale: d.atmosphere.density_scale,
            temperature_offset_r: d.atmosphere.temperature_offset_k * 1.8,
        }
    }

    /// Dispersed air data.
    #[inline]
    pub fn air(&self, mut a: crate::atmosphere::AirData) -> crate::atmosphere::AirData {
        a.rho_slugft3 *= self.density_scale;
        if self.temperature_offset_r != 0.0 {
            let t = a.temperature_r + self.temperature_offset_r;
            a.sound_speed_fps *= (t / a.temperature_r).sqrt();
            a.temperature_r = t;
        }
        a
    }

    /// Dispersed mass properties.
    #[inline]
    pub fn mass(&self, mp: &mut crate::vehicle::MassProperties) {
        let [sx, sy, sz] = self.inertia_scale;
        mp.ixx_slug_ft2 *= sx;
        mp.iyy_slug_ft2 *= sy;
        mp.izz_slug_ft2 *= sz;
        mp.dixx_dw *= sx;
        mp.diyy_dw *= sy;
        mp.dizz_dw *= sz;
        mp.x_cg_ft += self.x_cg_offset_ft;
    }

    /// Whether it changes nothing.
    pub fn is_identity(&self) -> bool {
        self.aero_scale.iter().all(|&s| s == 1.0)
            && self.inertia_scale.iter().all(|&s| s == 1.0)
            && self.x_cg_offset_ft == 0.0
            && self.thrust_scale == 1.0
            && self.fuel_flow_scale == 1.0
            && self.density_scale == 1.0
            && self.temperature_offset_r == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_param_has_a_field_and_the_default_is_the_identity() {
        let mut d = Dispersion::default();
        assert!(d.is_identity() && d.active().is_none());
        for prm in Dispersion::params() {
            assert_eq!(d.field(prm.path), Some(prm.nominal), "{}", prm.path);
            *d.field_mut(prm.path).unwrap() = prm.nominal;
        }
        assert!(d.is_identity());
        d.aero.lift = 1.1;
        assert!(d.active().is_some());
        let mut d = Dispersion::default();
        d.actuator.delay_s = 0.01;
        // Actuator errors live in the stepper, not the derivative.
        assert!(d.active().is_none() && !d.actuator.is_identity());
    }

    #[test]
    fn the_section_parses_and_bad_fields_are_named() {
        let d: Dispersion =
            toml::from_str("[aero]\nlift = 1.1\n[actuator]\ndelay_s = 0.02\n").unwrap();
        assert_eq!(d.aero.lift, 1.1);
        assert_eq!(d.aero.drag, 1.0);
        assert_eq!(d.actuator.delay_s, 0.02);
        d.validate("dispersion").unwrap();
        let e = toml::from_str::<Dispersion>("[aero]\nlfit = 1.1\n").unwrap_err();
        assert!(e.to_string().contains("unknown field `lfit`"), "{e}");
        let mut d = Dispersion::default();
        d.aero.lift = 0.0;
        let e = d.validate("dispersion").unwrap_err().to_string();
        assert!(e.starts_with("dispersion.aero.lift: must be within"), "{e}");
        let mut d = Dispersion::default();
        d.actuator.rate_limit_dps = 0.5;
        let e = d.validate("dispersion").unwrap_err().to_string();
        assert!(e.starts_with("dispersion.actuator.rate_limit_dps"), "{e}");
    }
}
