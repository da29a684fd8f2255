//! Vehicle data as configuration: geometry, mass-property model, propulsion model, limits.
//!
//! Loaded from `vehicle.toml` (see `configs/vehicle/ghv/`). Every problem names the file
//! and the field.

use crate::spline::{linear_1d, Spline1};
use serde::Deserialize;
use std::path::Path;
use thiserror::Error;

/// A problem with a vehicle data file.
#[derive(Debug, Error)]
#[error("{file}: {field}: {message}")]
pub struct DataError {
    /// File that holds the problem.
    pub file: String,
    /// Field (or row) at fault.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl DataError {
    /// Builds an error for `file`/`field`.
    pub fn new(
        file: impl Into<String>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            file: file.into(),
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Reference geometry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Reference (wing) area, ft^2.
    pub s_ref_ft2: f64,
    /// Span, ft.
    pub b_ref_ft: f64,
    /// Mean aerodynamic chord, ft.
    pub c_ref_ft: f64,
    /// Moment reference center, ft aft of the nose.
    pub mrc_ft_from_nose: f64,
}

/// Mass properties versus weight, as tabulated.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassTable {
    /// Weights of the samples, lb.
    pub weight_lb: Vec<f64>,
    /// Roll inertia, slug ft^2.
    pub ixx_slug_ft2: Vec<f64>,
    /// Pitch inertia, slug ft^2.
    pub iyy_slug_ft2: Vec<f64>,
    /// Yaw inertia, slug ft^2.
    pub izz_slug_ft2: Vec<f64>,
    /// C.g. aft of the MRC, ft.
    pub x_cg_ft: Vec<f64>,
    /// Weight with all fuel burnt, lb.
    pub empty_weight_lb: f64,
}

/// Thrust coefficient curve at one Mach.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustCurve {
    /// Mach of this curve.
    pub mach: f64,
    /// Equivalence ratio samples.
    pub equivalence_ratio: Vec<f64>,
    /// Thrust coefficient C_T, ft^2 (thrust = qbar C_T).
    pub ct_ft2: Vec<f64>,
}

/// Specific impulse curve at one Mach.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IspCurve {
    /// Mach of this curve.
    pub mach: f64,
    /// Equivalence ratio samples.
    pub equivalence_ratio: Vec<f64>,
    /// Specific impulse, s.
    pub isp_s: Vec<f64>,
}

/// Propulsion tables.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PropulsionTables {
    /// C_T(ER) at each tabulated Mach.
    pub thrust_coefficient: Vec<ThrustCurve>,
    /// Isp(ER) at each tabulated Mach.
    pub specific_impulse: Vec<IspCurve>,
}

/// Position limits `[min, max]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Aileron, deg.
    pub aileron_deg: [f64; 2],
    /// Elevator, deg.
    pub elevator_deg: [f64; 2],
    /// Rudder, deg.
    pub rudder_deg: [f64; 2],
    /// Equivalence ratio.
    pub equivalence_ratio: [f64; 2],
    /// Each elevon after mixing, deg.
    pub elevon_deg: [f64; 2],
}

/// Switches for terms of the equations of motion.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsSwitches {
    /// Include mdot*V on the left of eq. 2-11.
    pub mass_rate_term: bool,
    /// Include Idot*omega (Idot = dI/dW * Wdot) in eq. 2-16.
    pub inertia_rate_term: bool,
}

/// Contents of `vehicle.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleFile {
    /// Reference geometry.
    pub geometry: Geometry,
    /// Mass table.
    pub mass: MassTable,
    /// Propulsion tables.
    pub propulsion: PropulsionTables,
    /// Actuator position limits.
    pub limits: Limits,
    /// Equation-of-motion switches.
    pub dynamics: DynamicsSwitches,
}

/// How the tabulated mass and propulsion data are interpolated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableInterpolation {
    /// Linear, as TM-102610 states (the reference path).
    Linear,
    /// Cubic not-a-knot splines (smooth in Mach and weight; linear in ER, where the data is).
    Spline,
}

/// Mass properties at one weight.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MassProperties {
    /// Roll inertia, slug ft^2.
    pub ixx_slug_ft2: f64,
    /// Pitch inertia, slug ft^2.
    pub iyy_slug_ft2: f64,
    /// Yaw inertia, slug ft^2.
    pub izz_slug_ft2: f64,
    /// C.g. aft of the MRC, ft.
    pub x_cg_ft: f64,
    /// dIxx/dW, slug ft^2 per lb.
    pub dixx_dw: f64,
    /// dIyy/dW, slug ft^2 per lb.
    pub diyy_dw: f64,
    /// dIzz/dW, slug ft^2 per lb.
    pub dizz_dw: f64,
}

/// Mass-property model: inertias and c.g. as functions of weight.
#[derive(Debug, Clone)]
pub enum MassModel {
    /// Tabulated (linear or spline in weight).
    Table {
        /// The table.
        table: MassTable,
        /// Splines of Ixx, Iyy, Izz, x_cg (used when `interp` is Spline).
        splines: Box<[Spline1; 4]>,
        /// Interpolation rule.
        interp: TableInterpolation,
    },
    /// Fixed properties (validation model: c.g. at the MRC, constant mass).
    Constant(MassProperties),
}

impl MassModel {
    /// Mass properties at `weight_lb`.
    #[inline]
    pub fn at(&self, weight_lb: f64) -> MassProperties {
        match self {
            MassModel::Constant(m) => *m,
            MassModel::Table {
                table,
                splines,
                interp,
            } => match interp {
                TableInterpolation::Spline => {
                    // All four splines sit on the table's one weight axis: one basis
                    // evaluation serves them all.
                    let (w, dw) = splines[0].axes()[0].weights_with_slope(weight_lb);
                    MassProperties {
                        ixx_slug_ft2: splines[0].at_weights(&w),
                        iyy_slug_ft2: splines[1].at_weights(&w),
                        izz_slug_ft2: splines[2].at_weights(&w),
                        x_cg_ft: splines[3].at_weights(&w),
                        dixx_dw: splines[0].at_weights(&dw),
                        diyy_dw: splines[1].at_weights(&dw),
                        dizz_dw: splines[2].at_weights(&dw),
                    }
                }
                TableInterpolation::Linear => {
                    let w = &table.weight_lb;
                    let slope = |y: &[f64]| {
                        let i = w.iter().position(|&v| v > weight_lb).unwrap_or(w.len() - 1);
                        let i = i.clamp(1, w.len() - 1);
                        (y[i] - y[i - 1]) / (w[i] - w[i - 1])
                    };
                    MassProperties {
                        ixx_slug_ft2: linear_1d(w, &table.ixx_slug_ft2, weight_lb),
                        iyy_slug_ft2: linear_1d(w, &table.iyy_slug_ft2, weight_lb),
                        izz_slug_ft2: linear_1d(w, &table.izz_slug_ft2, weight_lb),
                        x_cg_ft: linear_1d(w, &table.x_cg_ft, weight_lb),
                        dixx_dw: slope(&table.ixx_slug_ft2),
                        diyy_dw: slope(&table.iyy_slug_ft2),
                        dizz_dw: slope(&table.izz_slug_ft2),
                    }
                }
            },
        }
    }
}

/// Thrust and fuel flow at one condition.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PropulsionOutput {
    /// Net thrust along body x, lbf.
    pub thrust_lbf: f64,
    /// Fuel flow, lb/s (weight decreases at this rate).
    pub fuel_flow_lbps: f64,
}

/// Most Mach curves a propulsion table may have (keeps evaluation allocation-free).
pub const MAX_PROPULSION_MACHS: usize = 32;

/// A propulsion table resampled on a common ER grid, one Mach spline per ER sample.
#[derive(Debug, Clone)]
pub struct MachSplinesOverEr {
    er: Vec<f64>,
    splines: Vec<Spline1>,
    machs: Vec<f64>,
    /// The raw curves (Mach, ER samples, values), for the linear reference path.
    curves: Vec<Curve>,
}

impl MachSplinesOverEr {
    fn build(curves: Vec<Curve>, file: &str, field: &str) -> Result<Self, DataError> {
        let mut er: Vec<f64> = curves.iter().flat_map(|c| c.1.iter().copied()).collect();
        er.sort_by(f64::total_cmp);
        er.dedup();
        let machs: Vec<f64> = curves.iter().map(|c| c.0).collect();
        if machs.len() > MAX_PROPULSION_MACHS {
            return Err(DataError::new(
                file,
                field,
                format!("at most {MAX_PROPULSION_MACHS} Mach curves are supported"),
            ));
        }
        let mut splines = Vec::with_capacity(er.len());
        for &e in &er {
            // Each curve is linear between its own ER samples, so sampling it on the union
            // grid and interpolating linearly in ER reproduces it exactly.
            let vals: Vec<f64> = curves.iter().map(|c| linear_1d(&c.1, &c.2, e)).collect();
            splines.push(
                Spline1::new_1d(&machs, &vals)
                    .map_err(|err| DataError::new(file, field, err.to_string()))?,
            );
        }
        Ok(Self {
            er,
            splines,
            machs,
            curves,
        })
    }

    fn eval(&self, mach: f64, er: f64, interp: TableInterpolation) -> f64 {
        match interp {
            TableInterpolation::Spline => {
                let n = self.er.len();
                let i = self
                    .er
                    .iter()
                    .position(|&v| v > er)
                    .unwrap_or(n - 1)
                    .clamp(1, n - 1)
                    - 1;
                let t = (er - self.er[i]) / (self.er[i + 1] - self.er[i]);
                // Every ER sample's spline is on the same Mach axis.
                let w = self.splines[i].axes()[0].weights(mach);
                let a = self.splines[i].at_weights(&w);
                let b = self.splines[i + 1].at_weights(&w);
                a + t * (b - a)
            }
            TableInterpolation::Linear => {
                let mut vals = [0.0; MAX_PROPULSION_MACHS];
                for (v, c) in vals.iter_mut().zip(&self.curves) {
                    *v = linear_1d(&c.1, &c.2, er);
                }
                linear_1d(&self.machs, &vals[..self.machs.len()], mach)
            }
        }
    }
}

/// Propulsion model: thrust coefficient and specific impulse tables, or Stengel's C_T.
#[derive(Debug, Clone)]
pub enum PropulsionModel {
    /// TM-102610 tables.
    Table {
        /// C_T(Mach, ER).
        ct: Box<MachSplinesOverEr>,
        /// Isp(Mach, ER).
        isp: Box<MachSplinesOverEr>,
        /// Interpolation rule.
        interp: TableInterpolation,
    },
    /// Wang & Stengel: T = qbar S C_T(beta), no fuel flow (constant mass).
    Stengel {
        /// Reference area, ft^2.
        s_ref_ft2: f64,
    },
}

impl PropulsionModel {
    /// Thrust and fuel flow at `mach`, dynamic pressure `qbar_psf` and throttle `er`.
    pub fn at(&self, mach: f64, qbar_psf: f64, er: f64) -> PropulsionOutput {
        match self {
            PropulsionModel::Table { ct, isp, interp } => {
                let thrust_lbf = qbar_psf * ct.eval(mach, er, *interp);
                let isp_s = isp.eval(mach, er, *interp);
                PropulsionOutput {
                    thrust_lbf,
                    fuel_flow_lbps: thrust_lbf / isp_s,
                }
            }
            PropulsionModel::Stengel { s_ref_ft2 } => {
                let ct = if er < 1.0 {
                    0.02576 * er
                } else {
                    0.0224 + 0.00336 * er
                };
                PropulsionOutput {
                    thrust_lbf: qbar_psf * s_ref_ft2 * ct,
                    fuel_flow_lbps: 0.0,
                }
            }
        }
    }
}

/// A validated vehicle: geometry, mass model, propulsion model, limits, switches.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// Reference geometry.
    pub geometry: Geometry,
    /// Mass-property model.
    pub mass: MassModel,
    /// Propulsion model.
    pub propulsion: PropulsionModel,
    /// Actuator limits.
    pub limits: Limits,
    /// EOM switches.
    pub dynamics: DynamicsSwitches,
    /// Lowest weight accepted, lb.
    pub empty_weight_lb: f64,
}

fn check_axis(file: &str, field: &str, v: &[f64], min_len: usize) -> Result<(), DataError> {
    if v.len() < min_len {
        return Err(DataError::new(
            file,
            field,
            format!("needs at least {min_len} values, has {}", v.len()),
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(DataError::new(
            file,
            format!("{field}[{i}]"),
            "not a finite number",
        ));
    }
    if let Some(i) = (1..v.len()).find(|&i| v[i] <= v[i - 1]) {
        return Err(DataError::new(
            file,
            format!("{field}[{i}]"),
            format!("axis must increase strictly ({} then {})", v[i - 1], v[i]),
        ));
    }
    Ok(())
}

fn check_values(
    file: &str,
    field: &str,
    v: &[f64],
    len: usize,
    positive: bool,
) -> Result<(), DataError> {
    if v.len() != len {
        return Err(DataError::new(
            file,
            field,
            format!("has {} values, its axis has {len}", v.len()),
        ));
    }
    if let Some(i) = v
        .iter()
        .position(|x| !x.is_finite() || (positive && *x <= 0.0))
    {
        let what = if positive {
            "not a positive finite number"
        } else {
            "not a finite number"
        };
        return Err(DataError::new(file, format!("{field}[{i}]"), what));
    }
    Ok(())
}

/// One tabulated curve: Mach, equivalence-ratio samples, values.
type Curve = (f64, Vec<f64>, Vec<f64>);

/// Checks one propulsion table (per-Mach ER curves) and returns it as `(Mach, ER, values)`.
fn validated_curves<'a>(
    file: &str,
    base: &str,
    values_field: &str,
    positive: bool,
    curves: impl Iterator<Item = (f64, &'a Vec<f64>, &'a Vec<f64>)>,
) -> Result<Vec<Curve>, DataError> {
    let mut out = Vec::new();
    for (i, (mach, er, values)) in curves.enumerate() {
        let f = format!("{base}[{i}]");
        check_axis(file, &format!("{f}.equivalence_ratio"), er, 2)?;
        check_values(
            file,
            &format!("{f}.{values_field}"),
            values,
            er.len(),
            positive,
        )?;
        out.push((mach, er.clone(), values.clone()));
    }
    let machs: Vec<f64> = out.iter().map(|c| c.0).collect();
    check_axis(file, &format!("{base}[].mach"), &machs, 2)?;
    Ok(out)
}

impl Vehicle {
    /// Parses and validates `vehicle.toml` text; `file` names it in errors.
    pub fn from_toml(
        text: &str,
        file: &str,
        interp: TableInterpolation,
    ) -> Result<Self, DataError> {
        let vf: VehicleFile = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let span = e
                .span()
                .map(|s| format!("at byte {}", s.start))
                .unwrap_or_default();
            DataError::new(file, span, msg)
        })?;
        Self::from_file_data(vf, file, interp)
    }

    /// Reads `vehicle.toml` from disk.
    pub fn load(path: &Path, interp: TableInterpolation) -> Result<Self, DataError> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| DataError::new(&file, "", e.to_string()))?;
        Self::from_toml(&text, &file, interp)
    }

    fn from_file_data(
        vf: VehicleFile,
        file: &str,
        interp: TableInterpolation,
    ) -> Result<Self, DataError> {
        let g = &vf.geometry;
        for (name, v) in [
            ("geometry.s_ref_ft2", g.s_ref_ft2),
            ("geometry.b_ref_ft", g.b_ref_ft),
            ("geometry.c_ref_ft", g.c_ref_ft),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(DataError::new(
                    file,
                    name,
                    "must be a positive finite number",
                ));
            }
        }
        let m = &vf.mass;
        check_axis(file, "mass.weight_lb", &m.weight_lb, 2)?;
        let n = m.weight_lb.len();
        check_values(file, "mass.ixx_slug_ft2", &m.ixx_slug_ft2, n, true)?;
        check_values(file, "mass.iyy_slug_ft2", &m.iyy_slug_ft2, n, true)?;
        check_values(file, "mass.izz_slug_ft2", &m.izz_slug_ft2, n, true)?;
        check_values(file, "mass.x_cg_ft", &m.x_cg_ft, n, false)?;
        if !(m.empty_weight_lb.is_finite() && m.empty_weight_lb > 0.0) {
            return Err(DataError::new(
                file,
                "mass.empty_weight_lb",
                "must be a positive finite number",
            ));
        }
        let spl = |y: &Vec<f64>, field: &str| {
            Spline1::new_1d(&m.weight_lb, y).map_err(|e| DataError::new(file, field, e.to_string()))
        };
        let splines = Box::new([
            spl(&m.ixx_slug_ft2, "mass.ixx_slug_ft2")?,
            spl(&m.iyy_slug_ft2, "mass.iyy_slug_ft2")?,
            spl(&m.izz_slug_ft2, "mass.izz_slug_ft2")?,
            spl(&m.x_cg_ft, "mass.x_cg_ft")?,
        ]);

        let p = &vf.propulsion;
        let ct_curves = validated_curves(
            file,
            "propulsion.thrust_coefficient",
            "ct_ft2",
            false,
            p.thrust_coefficient
                .iter()
                .map(|c| (c.mach, &c.equivalence_ratio, &c.ct_ft2)),
        )?;
        let isp_curves = validated_curves(
            file,
            "propulsion.specific_impulse",
            "isp_s",
            true,
            p.specific_impulse
                .iter()
                .map(|c| (c.mach, &c.equivalence_ratio, &c.isp_s)),
        )?;
        let ct = MachSplinesOverEr::build(ct_curves, file, "propulsion.thrust_coefficient")?;
        let isp = MachSplinesOverEr::build(isp_curves, file, "propulsion.specific_impulse")?;

        let l = &vf.limits;
        for (name, v) in [
            ("limits.aileron_deg", l.aileron_deg),
            ("limits.elevator_deg", l.elevator_deg),
            ("limits.rudder_deg", l.rudder_deg),
            ("limits.equivalence_ratio", l.equivalence_ratio),
            ("limits.elevon_deg", l.elevon_deg),
        ] {
            if !(v[0].is_finite() && v[1].is_finite() && v[0] < v[1]) {
                return Err(DataError::new(
                    file,
                    name,
                    "must be [min, max] with min < max",
                ));
            }
        }
        Ok(Self {
            geometry: vf.geometry.clone(),
            empty_weight_lb: m.empty_weight_lb,
            mass: MassModel::Table {
                table: vf.mass.clone(),
                splines,
                interp,
            },
            propulsion: PropulsionModel::Table {
                ct: Box::new(ct),
                isp: Box::new(isp),
                interp,
            },
            limits: vf.limits,
            dynamics: vf.dynamics,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GHV: &str = include_str!("../../configs/vehicle/ghv/vehicle.toml");

    #[test]
    fn default_vehicle_loads_and_reproduces_its_samples() {
        for interp in [TableInterpolation::Linear, TableInterpolation::Spline] {
            let v = Vehicle::from_toml(GHV, "vehicle.toml", interp).unwrap();
            let m = v.mass.at(233_000.0);
            assert!((m.iyy_slug_ft2 - 8.38e6).abs() < 1.0);
            assert!((m.x_cg_ft - 10.92).abs() < 1e-9);
            assert!(m.diyy_dw > 0.0);
            // M 6, ER 1: C_T 218 ft^2, Isp 2828 s.
            let p = v.propulsion.at(6.0, 1000.0, 1.0);
            assert!(
                (p.thrust_lbf - 218_000.0).abs() < 1e-6,
                "{interp:?} {}",
                p.thrust_lbf
            );
            assert!((p.fuel_flow_lbps - 218_000.0 / 2828.0).abs() < 1e-6);
            // Linear in ER between samples at a tabulated Mach.
            let half = v.propulsion.at(6.0, 1000.0, 0.25);
            assert!((half.thrust_lbf - 59_500.0).abs() < 1e-6);
        }
    }

    #[test]
    fn bad_vehicle_files_name_the_field() {
        let bad = GHV.replace("x_cg_ft      = [14.68,", "x_cg_ft      = [14.68, 1.0,");
        let e = Vehicle::from_toml(&bad, "v.toml", TableInterpolation::Linear).unwrap_err();
        assert!(e.to_string().contains("mass.x_cg_ft"), "{e}");
        let bad = GHV.replace(
            "weight_lb    = [140000.0, 170000.0",
            "weight_lb    = [170000.0, 140000.0",
        );
        let e = Vehicle::from_toml(&bad, "v.toml", TableInterpolation::Linear).unwrap_err();
        assert!(e.to_string().contains("mass.weight_lb[1]"), "{e}");
        let bad = GHV.replace("s_ref_ft2 = 3603.0", "s_ref_ft2 = 3603.0\nbogus = 1");
        let e = Vehicle::from_toml(&bad, "v.toml", TableInterpolation::Linear).unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        let bad = GHV.replace("aileron_deg = [-10.0, 10.0]", "aileron_deg = [10.0, -10.0]");
        let e = Vehicle::from_toml(&bad, "v.toml", TableInterpolation::Linear).unwrap_err();
        assert!(e.to_string().contains("limits.aileron_deg"), "{e}");
    }
}
