//! Command profiles: the Mach, altitude, sideslip and heading commands as functions of
//! simulated time, with their rates (the outer loops use the altitude rate as a
//! flight-path feedforward).

use serde::{Deserialize, Serialize};

/// How a transition moves from its initial to its final value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// Constant rate (rate steps at both ends).
    Linear,
    /// Half cosine: continuous rate, acceleration steps at the ends.
    #[default]
    Cosine,
    /// Quintic smootherstep: continuous rate and acceleration.
    Quintic,
}

impl Shape {
    /// Fraction done and its derivative (per unit of normalized time) at normalized time `s`.
    fn eval(self, s: f64) -> (f64, f64) {
        if s <= 0.0 {
            return (0.0, 0.0);
        }
        if s >= 1.0 {
            return (1.0, 0.0);
        }
        match self {
            Shape::Linear => (s, 1.0),
            Shape::Cosine => {
                let a = std::f64::consts::PI * s;
                (0.5 - 0.5 * a.cos(), 0.5 * std::f64::consts::PI * a.sin())
            }
            Shape::Quintic => (
                s * s * s * (10.0 + s * (-15.0 + 6.0 * s)),
                30.0 * s * s * (1.0 - s) * (1.0 - s),
            ),
        }
    }
}

/// The scenario's `[profile]`: from the initial trim, a transition to the final Mach and
/// altitude starting at `start_s`; sideslip and heading are held at their commands.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CommandProfile {
    /// When both transitions start, s.
    pub start_s: f64,
    /// Final Mach.
    pub mach: f64,
    /// Duration of the Mach transition, s.
    pub mach_duration_s: f64,
    /// Final altitude, ft.
    pub alt_ft: f64,
    /// Duration of the altitude transition, s.
    pub alt_duration_s: f64,
    /// Sideslip command, deg.
    #[serde(default)]
    pub beta_deg: f64,
    /// Heading command, deg (default: the initial heading).
    #[serde(default)]
    pub heading_deg: Option<f64>,
    /// Shape of both transitions.
    #[serde(default)]
    pub shape: Shape,
}

/// The commands at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Commands {
    /// Mach command.
    pub mach: f64,
    /// Rate of the Mach command, 1/s.
    pub mach_rate_ps: f64,
    /// Altitude command, ft.
    pub alt_ft: f64,
    /// Rate of the altitude command, ft/s.
    pub alt_rate_fps: f64,
    /// Sideslip command, rad.
    pub beta_rad: f64,
    /// Heading command, rad.
    pub heading_rad: f64,
}

impl CommandProfile {
    /// A profile that holds the initial condition.
    pub fn hold(mach: f64, alt_ft: f64, heading_deg: f64) -> Self {
        Self {
            start_s: 0.0,
            mach,
            mach_duration_s: 1.0,
            alt_ft,
            alt_duration_s: 1.0,
            beta_deg: 0.0,
            heading_deg: Some(heading_deg),
            shape: Shape::Linear,
        }
    }

    /// Checks the profile against its ranges; errors name the field under `field` (e.g.
    /// `profile`): times in [0, 100000] s (durations above 0), Mach in (0, 25], altitude in
    /// [0, 200000] ft, sideslip within 30 deg, heading within 360 deg.
    pub fn validate(&self, field: &str) -> Result<(), ghv_config::FieldError> {
        let hd = self.heading_deg.unwrap_or(0.0);
        for (n, v, lo, hi, open, unit) in [
            ("start_s", self.start_s, 0.0, 100_000.0, false, "s"),
            ("mach", self.mach, 0.0, 25.0, true, ""),
            (
                "mach_duration_s",
                self.mach_duration_s,
                0.0,
                100_000.0,
                true,
                "s",
            ),
            ("alt_ft", self.alt_ft, 0.0, 200_000.0, false, "ft"),
            (
                "alt_duration_s",
                self.alt_duration_s,
                0.0,
                100_000.0,
                true,
                "s",
            ),
            ("beta_deg", self.beta_deg, -30.0, 30.0, false, "deg"),
            ("heading_deg", hd, -360.0, 360.0, false, "deg"),
        ] {
            ghv_config::check(&format!("{field}.{n}"), v, lo, hi, open, unit)?;
        }
        Ok(())
    }

    /// When the last transition ends, s.
    pub fn end_s(&self) -> f64 {
        self.start_s + self.mach_duration_s.max(self.alt_duration_s)
    }

    /// The commands at simulated time `t_s`, starting from the initial Mach, altitude and
    /// heading.
    pub fn at(&self, t_s: f64, mach0: f64, alt0_ft: f64, heading0_rad: f64) -> Commands {
        let (fm, dm) = self.shape.eval((t_s - self.start_s) / self.mach_duration_s);
        let (fh, dh) = self.shape.eval((t_s - self.start_s) / self.alt_duration_s);
        Commands {
            mach: mach0 + fm * (self.mach - mach0),
            mach_rate_ps: dm * (self.mach - mach0) / self.mach_duration_s,
            alt_ft: alt0_ft + fh * (self.alt_ft - alt0_ft),
            alt_rate_fps: dh * (self.alt_ft - alt0_ft) / self.alt_duration_s,
            beta_rad: self.beta_deg.to_radians(),
            heading_rad: self
                .heading_deg
                .map(f64::to_radians)
                .unwrap_or(heading0_rad),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn climb(shape: Shape) -> CommandProfile {
        CommandProfile {
            start_s: 10.0,
            mach: 7.0,
            mach_duration_s: 90.0,
            alt_ft: 90_000.0,
            alt_duration_s: 140.0,
            beta_deg: 0.0,
            heading_deg: None,
            shape,
        }
    }

    #[test]
    fn transitions_start_and_end_on_time_with_consistent_rates() {
        for shape in [Shape::Linear, Shape::Cosine, Shape::Quintic] {
            let p = climb(shape);
            let at = |t| p.at(t, 5.0, 70_000.0, 0.1);
            assert_eq!(at(0.0).mach, 5.0);
            assert_eq!(at(10.0).alt_ft, 70_000.0);
            assert_eq!(at(100.0).mach, 7.0);
            assert_eq!(at(150.0).alt_ft, 90_000.0);
            assert_eq!(at(500.0).alt_rate_fps, 0.0);
            assert_eq!(at(50.0).heading_rad, 0.1);
            assert_eq!(p.end_s(), 150.0);
            // The rate is the derivative of the command.
            for t in [12.0, 40.0, 77.7, 99.0, 140.0] {
                let h = 1e-4;
                let d = (at(t + h).alt_ft - at(t - h).alt_ft) / (2.0 * h);
                assert!((d - at(t).alt_rate_fps).abs() < 1e-3, "{shape:?} t={t}");
                let d = (at(t + h).mach - at(t - h).mach) / (2.0 * h);
                assert!((d - at(t).mach_rate_ps).abs() < 1e-7, "{shape:?} t={t}");
            }
        }
    }

    #[test]
    fn commands_never_overshoot() {
        let p = climb(Shape::Quintic);
        for k in 0..2000 {
            let c = p.at(k as f64 * 0.1, 5.0, 70_000.0, 0.0);
            assert!((5.0..=7.0).contains(&c.mach) && (70_000.0..=90_000.0).contains(&c.alt_ft));
        }
    }
}
