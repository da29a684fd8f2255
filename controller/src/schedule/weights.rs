//! Mixed-sensitivity weights (thesis section 5.2) as read from `configs/weights/*.toml`.
//!
//! Per channel `i` (outputs phi, theta, beta, Mach; inputs aileron, elevator, rudder, ER):
//! `W1_i = k1 (s + z1) / (s + p1)` with `z1 > p1` (low pass on the error),
//! `W2_i = k2` (static, on the control), `W3_i = k3 (s + z3) / (s + p3)` with `z3 < p3`
//! (high pass on the plant output): the seven parameters per channel of section 5.3.
//!
//! The design works in scaled units: `u_phys = input_scale * u`, `y = y_phys / output_scale`,
//! so a weight of 1 means "one scale unit".

use super::ScheduleError;
use crate::synthesis::{diag_weight, StateSpace, Tf};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `gain (s + zero) / (s + pole)`, all three positive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FirstOrder {
    /// High-frequency gain `k`.
    pub gain: f64,
    /// Zero location (rad/s, the zero is at `-zero`).
    pub zero: f64,
    /// Pole location (rad/s, the pole is at `-pole`).
    pub pole: f64,
}

impl FirstOrder {
    /// The transfer function.
    pub fn tf(&self) -> Tf {
        Tf::new(vec![self.gain, self.gain * self.zero], vec![1.0, self.pole])
    }
    /// Gain at s = 0.
    pub fn dc_gain(&self) -> f64 {
        self.gain * self.zero / self.pole
    }
}

/// Weights of one input/output channel pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// Label (`phi`, `theta`, `beta`, `mach`).
    pub name: String,
    /// Low-pass error weight.
    pub w1: FirstOrder,
    /// Static control weight.
    pub w2: f64,
    /// High-pass output weight.
    pub w3: FirstOrder,
}

/// Which generalized plant the weights define.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Formulation {
    /// The thesis's exact arrangement, eq. 5-5: `w -> [W1 e; W2 u; W3 yG]`.
    ThreeBlock,
    /// Eq. 5-5 plus an input disturbance `d` entering at the actuators (`u_G = u + Wd d`)
    /// with the control penalty on the total actuator signal (`z2 = W2 (u + Wd d)`), so that
    /// `d -> z2` is `W2 (I + K G)^-1 Wd`: a bound on the input sensitivity, i.e. on the
    /// loop broken at the actuators (a four-block problem).
    InputChannel,
}

/// One weights file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// Short name (recorded in the artifact).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Generalized-plant formulation.
    pub formulation: Formulation,
    /// Physical size of one scaled input unit: `[aileron_deg, elevator_deg, rudder_deg, ER]`.
    pub input_scale: [f64; 4],
    /// Physical size of one scaled output unit: `[phi_rad, theta_rad, beta_rad, mach]`.
    pub output_scale: [f64; 4],
    /// Gamma policy: the whole grid uses `gamma = gamma_backoff * max_node(gamma_opt)`.
    pub gamma_backoff: f64,
    /// Input-disturbance weight `Wd` per actuator (used by `input-channel` only).
    #[serde(default)]
    pub input_weight: Option<[f64; 4]>,
    /// The four channels, in output order phi, theta, beta, Mach.
    pub channels: Vec<Channel>,
}

impl Weights {
    /// Parses TOML text; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScheduleError> {
        let w: Weights = toml::from_str(text).map_err(|e| {
            ScheduleError::Weights(format!(
                "{origin}: {}",
                e.to_string().lines().collect::<Vec<_>>().join(" ")
            ))
        })?;
        w.validate(origin)?;
        Ok(w)
    }

    /// Reads and validates a weights file.
    pub fn load(path: &Path) -> Result<Self, ScheduleError> {
        let text = plant::ranges::read_text(path).map_err(ScheduleError::Weights)?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// TOML text of these weights.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# serialization failed: {e}\n"))
    }

    /// Checks shapes, signs and the formulation's required fields.
    pub fn validate(&self, origin: &str) -> Result<(), ScheduleError> {
        let bad = |field: String, why: &str| {
            Err(ScheduleError::Weights(format!(
                "{origin}: field `{field}`: {why}"
            )))
        };
        if self.channels.len() != 4 {
            return bad(
                "channels".into(),
                &format!("expected 4 channels, got {}", self.channels.len()),
            );
        }
        for (i, v) in self.input_scale.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                return bad(format!("input_scale[{i}]"), "must be positive and finite");
            }
        }
        for (i, v) in self.output_scale.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                return bad(format!("output_scale[{i}]"), "must be positive and finite");
            }
        }
        if !(self.gamma_backoff.is_finite() && self.gamma_backoff >= 1.0) {
            return bad("gamma_backoff".into(), "must be finite and at least 1");
        }
        for (i, c) in self.channels.iter().enumerate() {
            for (n, f) in [("w1", &c.w1), ("w3", &c.w3)] {
                for (p, v) in [("gain", f.gain), ("zero", f.zero), ("pole", f.pole)] {
                    if !(v.is_finite() && v > 0.0) {
                        return bad(
                            format!("channels[{i}].{n}.{p}"),
                            "must be positive and finite",
                        );
                    }
                }
            }
            if !(c.w2.is_finite() && c.w2 > 0.0) {
                return bad(format!("channels[{i}].w2"), "must be positive and finite");
            }
            if c.w1.zero <= c.w1.pole {
                return bad(
                    format!("channels[{i}].w1"),
                    "a low-pass W1 needs zero > pole",
                );
            }
            if c.w3.zero >= c.w3.pole {
                return bad(
                    format!("channels[{i}].w3"),
                    "a high-pass W3 needs zero < pole",
                );
            }
        }
        match (self.formulation, &self.input_weight) {
            (Formulation::InputChannel, None) => {
                return bad(
                    "input_weight".into(),
                    "required by formulation = \"input-channel\"",
                )
            }
            (Formulation::InputChannel, Some(wd)) => {
                for (i, v) in wd.iter().enumerate() {
                    if !(v.is_finite() && *v > 0.0) {
                        return bad(format!("input_weight[{i}]"), "must be positive and finite");
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// `W1`, `W2`, `W3` as diagonal state-space systems.
    pub fn realize(&self) -> Result<(StateSpace, StateSpace, StateSpace), ScheduleError> {
        let w1: Vec<Tf> = self.channels.iter().map(|c| c.w1.tf()).collect();
        let w2: Vec<Tf> = self
            .channels
            .iter()
            .map(|c| Tf::new(vec![c.w2], vec![1.0]))
            .collect();
        let w3: Vec<Tf> = self.channels.iter().map(|c| c.w3.tf()).collect();
        Ok((diag_weight(&w1)?, diag_weight(&w2)?, diag_weight(&w3)?))
    }
}

/// Embedded `configs/weights/thesis.toml` (the thesis's three-block arrangement).
pub const THESIS_WEIGHTS_TOML: &str = include_str!("../../../configs/weights/thesis.toml");
/// Embedded `configs/weights/default.toml` (the shipped default).
pub const DEFAULT_WEIGHTS_TOML: &str = include_str!("../../../configs/weights/default.toml");

/// The shipped default weights.
pub fn default_weights() -> Weights {
    Weights::from_toml(DEFAULT_WEIGHTS_TOML, "configs/weights/default.toml").unwrap_or_else(|e| {
        unreachable!("the embedded default weights are valid (a test checks): {e}")
    })
}

/// The thesis-style (three-block) weights.
pub fn thesis_weights() -> Weights {
    Weights::from_toml(THESIS_WEIGHTS_TOML, "configs/weights/thesis.toml").unwrap_or_else(|e| {
        unreachable!("the embedded thesis weights are valid (a test checks): {e}")
    })
}
