//! Building a [`Plant`] from a named aero model and a vehicle data folder (or the
//! defaults embedded in the binary, which are the files of `configs/vehicle/ghv/`).

use crate::aero::poly::AeroPolynomials;
use crate::aero::stengel::StengelAero;
use crate::aero::tables::{AeroTables, TableGrid};
use crate::aero::AeroModel;
use crate::atmosphere::Atmosphere;
use crate::eom::Plant;
use crate::units::G0_FTPS2;
use crate::vehicle::{
    DataError, MassModel, MassProperties, PropulsionModel, TableInterpolation, Vehicle,
};
use std::path::Path;

/// Embedded `configs/vehicle/ghv/vehicle.toml`.
pub const DEFAULT_VEHICLE_TOML: &str = include_str!("../../configs/vehicle/ghv/vehicle.toml");
/// Embedded `configs/vehicle/ghv/aero_polynomials.json`.
pub const DEFAULT_POLYNOMIALS_JSON: &str =
    include_str!("../../configs/vehicle/ghv/aero_polynomials.json");

/// Which aerodynamic model to fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AeroKind {
    /// Spline tables (default).
    Ghv,
    /// Published polynomial fits with linear propulsion/mass tables (reference).
    GhvPoly,
    /// Stengel Mach-15 longitudinal validation model.
    StengelM15,
}

impl std::str::FromStr for AeroKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "ghv" => Ok(Self::Ghv),
            "ghv-poly" => Ok(Self::GhvPoly),
            "stengel-m15" => Ok(Self::StengelM15),
            other => Err(format!(
                "unknown aero model `{other}` (expected ghv, ghv-poly or stengel-m15)"
            )),
        }
    }
}

impl AeroKind {
    /// Command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ghv => "ghv",
            Self::GhvPoly => "ghv-poly",
            Self::StengelM15 => "stengel-m15",
        }
    }
}

/// Stengel data set constants (shared/ghv-data/stengel_mach15.json).
pub mod stengel_constants {
    /// Mass, slug.
    pub const MASS_SLUG: f64 = 9375.0;
    /// Pitch inertia, slug ft^2.
    pub const IYY_SLUG_FT2: f64 = 7.0e6;
    /// Roll inertia, slug ft^2 (not in the data set; the value of a public transcription).
    pub const IXX_SLUG_FT2: f64 = 1.0e6;
    /// Yaw inertia, slug ft^2 (as Iyy, same transcription).
    pub const IZZ_SLUG_FT2: f64 = 7.0e6;
}

/// Builds the plant for `kind` from `vehicle_dir` (`vehicle.toml`, `aero/*.csv`,
/// `aero_polynomials.json`), or from the embedded defaults when `None`.
pub fn build_plant(kind: AeroKind, vehicle_dir: Option<&Path>) -> Result<Plant, DataError> {
    let interp = match kind {
        AeroKind::Ghv => TableInterpolation::Spline,
        _ => TableInterpolation::Linear,
    };
    let vehicle = match vehicle_dir {
        Some(d) => Vehicle::load(&d.join("vehicle.toml"), interp)?,
        None => Vehicle::from_toml(DEFAULT_VEHICLE_TOML, "<embedded vehicle.toml>", interp)?,
    };
    let polys = || match vehicle_dir {
        Some(d) => {
            let p = d.join("aero_polynomials.json");
            let text = std::fs::read_to_string(&p)
                .map_err(|e| DataError::new(p.display().to_string(), "", e.to_string()))?;
            AeroPolynomials::from_json(&text, &p.display().to_string())
        }
        None => {
            AeroPolynomials::from_json(DEFAULT_POLYNOMIALS_JSON, "<embedded aero_polynomials.json>")
        }
    };
    Ok(match kind {
        AeroKind::Ghv => {
            let tables = match vehicle_dir {
                Some(d) => AeroTables::load_dir(&d.join("aero"))?,
                // The shipped CSV files are exactly these samples (a test keeps them so).
                None => AeroTables::from_polynomials(&polys()?, &TableGrid::default_grid())?,
            };
            Plant::new(
                vehicle,
                AeroModel::Tables(Box::new(tables)),
                Atmosphere::Spec,
            )
        }
        AeroKind::GhvPoly => Plant::new(
            vehicle,
            AeroModel::Poly(Box::new(polys()?)),
            Atmosphere::Spec,
        ),
        AeroKind::StengelM15 => {
            use stengel_constants::*;
            let mut v = vehicle;
            let weight = MASS_SLUG * G0_FTPS2;
            v.mass = MassModel::Constant(MassProperties {
                ixx_slug_ft2: IXX_SLUG_FT2,
                iyy_slug_ft2: IYY_SLUG_FT2,
                izz_slug_ft2: IZZ_SLUG_FT2,
                x_cg_ft: 0.0,
                ..Default::default()
            });
            v.propulsion = PropulsionModel::Stengel {
                s_ref_ft2: v.geometry.s_ref_ft2,
            };
            v.empty_weight_lb = weight * 0.5;
            Plant::new(
                v,
                AeroModel::Stengel(StengelAero),
                Atmosphere::StengelExponential,
            )
        }
    })
}
