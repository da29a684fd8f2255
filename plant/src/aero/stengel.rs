//! Wang & Stengel longitudinal Mach-15 fits (shared/ghv-data/stengel_mach15.json), used
//! only to validate the equations of motion against the spec's Table 3.

use super::{AeroCoefficients, AeroInput};
use crate::units::deg_to_rad;

/// Stengel's elevator effectiveness c_e.
pub const C_E: f64 = 0.0292;

/// The longitudinal fits; lateral-directional coefficients are zero (the data set has none).
#[derive(Debug, Clone, Copy, Default)]
pub struct StengelAero;

impl StengelAero {
    /// Totals at `inp` (alpha and elevator converted to rad as the fits expect).
    pub fn coefficients(&self, inp: &AeroInput) -> AeroCoefficients {
        let a = deg_to_rad(inp.alpha_deg);
        let de = deg_to_rad(inp.elevator_deg);
        // q_hat = Q c / (2V), the same nondimensional rate as (cbar/2V) q in the fits.
        let cm_q = inp.q_hat * (-6.796 * a * a + 0.3015 * a - 0.2289);
        AeroCoefficients {
            cl_lift: 0.6203 * a,
            cd: 0.6450 * a * a + 0.0043378 * a + 0.003772,
            cy: 0.0,
            cl_roll: 0.0,
            cm: -0.035 * a * a + 0.036617 * a + 5.3261e-6 + cm_q + C_E * (de - a),
            cn: 0.0,
        }
    }
}
