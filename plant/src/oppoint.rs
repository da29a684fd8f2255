//! Operating-point files: JSON `{"state": {13 named states}, "input": {4 named inputs}}`.
//! `ghv trim --json` prints the same keys, so its output is itself an operating point.

use crate::eom::{Input, Plant, State};
use serde::{Deserialize, Serialize};

/// The 13 states by name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct NamedState {
    pub north_ft: f64,
    pub east_ft: f64,
    pub alt_ft: f64,
    pub u_fps: f64,
    pub v_fps: f64,
    pub w_fps: f64,
    pub phi_rad: f64,
    pub theta_rad: f64,
    pub psi_rad: f64,
    pub p_radps: f64,
    pub q_radps: f64,
    pub r_radps: f64,
    pub weight_lb: f64,
}

/// The 4 inputs by name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct NamedInput {
    pub aileron_deg: f64,
    pub elevator_deg: f64,
    pub rudder_deg: f64,
    pub equivalence_ratio: f64,
}

/// Ranges of the 13 states `(min, max, min excluded, unit)`: position within 1e8 ft,
/// altitude 0 to 200,000 ft, body velocities within 30,000 ft/s, roll and heading within
/// 2 pi, pitch within pi/2, body rates within 10 rad/s, weight above 0 and up to 1e6 lb.
pub const STATE_RANGES: [(f64, f64, bool, &str); 13] = {
    use std::f64::consts::{FRAC_PI_2, TAU};
    [
        (-1e8, 1e8, false, "ft"),
        (-1e8, 1e8, false, "ft"),
        (
            crate::ranges::ALT_FT.0,
            crate::ranges::ALT_FT.1,
            false,
            "ft",
        ),
        (-30_000.0, 30_000.0, false, "ft/s"),
        (-30_000.0, 30_000.0, false, "ft/s"),
        (-30_000.0, 30_000.0, false, "ft/s"),
        (-TAU, TAU, false, "rad"),
        (-FRAC_PI_2, FRAC_PI_2, false, "rad"),
        (-TAU, TAU, false, "rad"),
        (-10.0, 10.0, false, "rad/s"),
        (-10.0, 10.0, false, "rad/s"),
        (-10.0, 10.0, false, "rad/s"),
        (
            crate::ranges::WEIGHT_LB.0,
            crate::ranges::WEIGHT_LB.1,
            true,
            "lb",
        ),
    ]
};

/// Ranges of the 4 inputs `(min, max, unit)`: surfaces within 90 deg, equivalence ratio 0
/// to 10 (the vehicle's limits, narrower, are applied by the plant).
pub const INPUT_RANGES: [(f64, f64, &str); 4] = [
    (-90.0, 90.0, "deg"),
    (-90.0, 90.0, "deg"),
    (-90.0, 90.0, "deg"),
    (0.0, 10.0, ""),
];

/// An operating point as stored in a file. The trim figures `ghv trim --json` adds are
/// accepted (so its output is an operating-point file); any other key is an error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPoint {
    /// State.
    pub state: NamedState,
    /// Input.
    pub input: NamedInput,
    /// Trim angle of attack, deg (informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_deg: Option<f64>,
    /// Trim residual (informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_norm: Option<f64>,
    /// Trim iterations (informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u64>,
}

impl From<&State> for NamedState {
    fn from(x: &State) -> Self {
        Self {
            north_ft: x[0],
            east_ft: x[1],
            alt_ft: x[2],
            u_fps: x[3],
            v_fps: x[4],
            w_fps: x[5],
            phi_rad: x[6],
            theta_rad: x[7],
            psi_rad: x[8],
            p_radps: x[9],
            q_radps: x[10],
            r_radps: x[11],
            weight_lb: x[12],
        }
    }
}

impl From<&NamedState> for State {
    fn from(s: &NamedState) -> Self {
        [
            s.north_ft,
            s.east_ft,
            s.alt_ft,
            s.u_fps,
            s.v_fps,
            s.w_fps,
            s.phi_rad,
            s.theta_rad,
            s.psi_rad,
            s.p_radps,
            s.q_radps,
            s.r_radps,
            s.weight_lb,
        ]
    }
}

impl From<&Input> for NamedInput {
    fn from(u: &Input) -> Self {
        Self {
            aileron_deg: u[0],
            elevator_deg: u[1],
            rudder_deg: u[2],
            equivalence_ratio: u[3],
        }
    }
}

impl From<&NamedInput> for Input {
    fn from(u: &NamedInput) -> Self {
        [
            u.aileron_deg,
            u.elevator_deg,
            u.rudder_deg,
            u.equivalence_ratio,
        ]
    }
}

impl OperatingPoint {
    /// Builds one from arrays.
    pub fn new(x: &State, u: &Input) -> Self {
        Self {
            state: x.into(),
            input: u.into(),
            alpha_deg: None,
            residual_norm: None,
            iterations: None,
        }
    }

    /// Parses and validates JSON text; `file` names it in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Self, String> {
        let op: Self = serde_json::from_str(text)
            .map_err(|e| format!("{file}: {}", crate::ranges::escape_controls(&e.to_string())))?;
        op.validate().map_err(|e| format!("{file}: {e}"))?;
        Ok(op)
    }

    /// Checks every field against its range ([`STATE_RANGES`], [`INPUT_RANGES`]); the
    /// error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let x: State = (&self.state).into();
        let u: Input = (&self.input).into();
        for (i, v) in x.iter().enumerate() {
            let (lo, hi, open, unit) = STATE_RANGES[i];
            let f = format!("state.{}", crate::eom::STATE_NAMES[i]);
            crate::ranges::check(&f, *v, lo, hi, open, unit)?;
        }
        for (i, v) in u.iter().enumerate() {
            let (lo, hi, unit) = INPUT_RANGES[i];
            let f = format!("input.{}", crate::eom::INPUT_NAMES[i]);
            crate::ranges::check(&f, *v, lo, hi, false, unit)?;
        }
        if let Some(a) = self.alpha_deg {
            crate::ranges::check("alpha_deg", a, -90.0, 90.0, false, "deg")?;
        }
        if let Some(r) = self.residual_norm {
            crate::ranges::check("residual_norm", r, 0.0, f64::MAX, false, "")?;
        }
        Ok(())
    }

    /// The state and input arrays.
    pub fn arrays(&self) -> (State, Input) {
        ((&self.state).into(), (&self.input).into())
    }
}

/// Checks that `x` is inside what `plant` has data for; the error names the quantity.
pub fn check_envelope(plant: &Plant, x: &State) -> Result<(), String> {
    let [lo, hi] = plant.aero.mach_range();
    let mach = plant.outputs(x)[3];
    if !(mach >= lo && mach <= hi) {
        return Err(format!(
            "Mach {mach:.3} is outside the aero data ({lo} to {hi})"
        ));
    }
    if x[12] < plant.vehicle.empty_weight_lb {
        return Err(format!(
            "weight_lb {} is below the empty weight {} lb",
            x[12], plant.vehicle.empty_weight_lb
        ));
    }
    if x[2] < 0.0 {
        return Err(format!("alt_ft {} is negative", x[2]));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn op_json(edit: impl Fn(&mut OperatingPoint)) -> String {
        let mut x = [0.0; 13];
        x[2] = 80_000.0;
        x[3] = 5_800.0;
        x[12] = 200_000.0;
        let mut op = OperatingPoint::new(&x, &[0.0, -2.0, 0.0, 0.2]);
        edit(&mut op);
        serde_json::to_string(&op).unwrap()
    }

    #[test]
    fn absurd_operating_points_are_refused_naming_the_field() {
        assert!(OperatingPoint::from_json(&op_json(|_| ()), "op.json").is_ok());
        for (edit, needle) in [
            (
                Box::new(|o: &mut OperatingPoint| o.state.q_radps = 1e308)
                    as Box<dyn Fn(&mut OperatingPoint)>,
                "op.json: state.q_radps = 1e308: must be finite and in [-10, 10] rad/s",
            ),
            (
                Box::new(|o: &mut OperatingPoint| o.input.equivalence_ratio = -0.5),
                "op.json: input.equivalence_ratio = -0.5",
            ),
            (
                Box::new(|o: &mut OperatingPoint| o.state.alt_ft = -50_000.0),
                "op.json: state.alt_ft = -50000",
            ),
            (
                Box::new(|o: &mut OperatingPoint| o.state.weight_lb = 0.0),
                "op.json: state.weight_lb = 0",
            ),
        ] {
            let e = OperatingPoint::from_json(&op_json(edit), "op.json").unwrap_err();
            assert!(e.starts_with(needle), "{e}");
        }
    }
}
