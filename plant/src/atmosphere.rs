//! Atmosphere models: the spec's eqs. 2-18/2-19 and the Stengel validation model's exponential.

use crate::units::{GAMMA_AIR, R_AIR_FTLB_PER_SLUG_R};

/// Sea-level density of eq. 2-19, slug/ft^3.
pub const RHO0_SLUGFT3: f64 = 2.377e-3;
/// Sea-level temperature of eq. 2-18, degR.
pub const T0_R: f64 = 518.7;
/// Tropopause altitude, ft.
pub const TROPOPAUSE_FT: f64 = 36_089.0;

/// Air properties at one altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirData {
    /// Density, slug/ft^3.
    pub rho_slugft3: f64,
    /// Temperature, degR.
    pub temperature_r: f64,
    /// Speed of sound, ft/s.
    pub sound_speed_fps: f64,
}

/// Which atmosphere a plant uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Atmosphere {
    /// Eqs. 2-18 and 2-19 of the spec (standard troposphere, isothermal stratosphere).
    Spec,
    /// rho = 0.00238 exp(-h/24000) (Wang & Stengel), temperature as in [`Atmosphere::Spec`].
    StengelExponential,
}

impl Atmosphere {
    /// Air data at `alt_ft`.
    #[inline]
    pub fn at(self, alt_ft: f64) -> AirData {
        let temperature_r = if alt_ft < TROPOPAUSE_FT {
            T0_R * (1.0 - 6.875e-6 * alt_ft)
        } else {
            389.99
        };
        let rho_slugft3 = match self {
            Atmosphere::Spec => {
                if alt_ft < TROPOPAUSE_FT {
                    RHO0_SLUGFT3 * (1.0 - 6.875e-6 * alt_ft).powf(4.2561)
                } else {
                    0.2971 * RHO0_SLUGFT3 * (-(alt_ft - TROPOPAUSE_FT) / 20_806.7).exp()
                }
            }
            Atmosphere::StengelExponential => 0.00238 * (-alt_ft / 24_000.0).exp(),
        };
        AirData {
            rho_slugft3,
            temperature_r,
            sound_speed_fps: (GAMMA_AIR * R_AIR_FTLB_PER_SLUG_R * temperature_r).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_atmosphere_is_continuous_at_the_tropopause_and_matches_known_values() {
        let below = Atmosphere::Spec.at(TROPOPAUSE_FT - 1e-6);
        let above = Atmosphere::Spec.at(TROPOPAUSE_FT);
        assert!((below.rho_slugft3 - above.rho_slugft3).abs() / above.rho_slugft3 < 2e-3);
        assert!((below.temperature_r - above.temperature_r).abs() < 0.1);
        // 80,000 ft: 1976 US standard atmosphere density is 8.55e-5 slug/ft^3.
        let a = Atmosphere::Spec.at(80_000.0);
        assert!(
            (a.rho_slugft3 - 8.55e-5).abs() / 8.55e-5 < 0.02,
            "{}",
            a.rho_slugft3
        );
        assert!((a.sound_speed_fps - 968.1).abs() < 0.5);
        let sea = Atmosphere::Spec.at(0.0);
        assert!((sea.sound_speed_fps - 1116.4).abs() < 0.5);
    }
}
