//! The outer-loop compensators: the PID of eq. 6-6 (K1, K2) and the 2x2 MIMO PI of
//! eq. 6-7 (K3), discretized at the bus period, with output limits and back-calculation
//! anti-windup on every integrator.

use serde::Deserialize;

/// Gains of one PID loop, eq. 6-6: `kp + ki/s + kd * kn / (1 + kn/s)`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// Proportional gain (output unit per input unit).
    pub kp: f64,
    /// Integral gain (output unit per input unit per second).
    #[serde(default)]
    pub ki: f64,
    /// Derivative gain (output unit per input unit per 1/s).
    #[serde(default)]
    pub kd: f64,
    /// Derivative filter coefficient, rad/s (the pole of the filtered derivative).
    #[serde(default = "default_kn")]
    pub kn: f64,
    /// Output limit, symmetric, deg (K1 and K2 both command angles).
    pub limit_deg: f64,
    /// Back-calculation tracking time, s: how fast the integrator unwinds once the output
    /// is limited (Astrom's rule of thumb: between the integral and derivative times).
    #[serde(default = "default_tracking_time_s")]
    pub tracking_time_s: f64,
}

fn default_kn() -> f64 {
    10.0
}

fn default_tracking_time_s() -> f64 {
    5.0
}

impl PidGains {
    /// Checks the gains; `field` names the loop in the message.
    pub fn validate(&self, field: &str) -> Result<(), String> {
        for (n, v) in [
            ("kp", self.kp),
            ("ki", self.ki),
            ("kd", self.kd),
            ("kn", self.kn),
            ("limit_deg", self.limit_deg),
            ("tracking_time_s", self.tracking_time_s),
        ] {
            if !(v.is_finite() && v.abs() <= crate::MAX_GAIN) {
                return Err(format!(
                    "{field}.{n} = {}: must be finite and within {} in magnitude",
                    crate::show(v),
                    crate::MAX_GAIN
                ));
            }
        }
        if self.tracking_time_s > crate::MAX_TIME_S {
            return Err(format!(
                "{field}.tracking_time_s = {}: must be at most {} s",
                crate::show(self.tracking_time_s),
                crate::MAX_TIME_S
            ));
        }
        if self.kn <= 0.0 {
            return Err(format!("{field}.kn: must be positive, got {}", self.kn));
        }
        if self.limit_deg <= 0.0 {
            return Err(format!(
                "{field}.limit_deg: must be positive, got {}",
                self.limit_deg
            ));
        }
        if self.tracking_time_s <= 0.0 {
            return Err(format!(
                "{field}.tracking_time_s: must be positive, got {}",
                self.tracking_time_s
            ));
        }
        Ok(())
    }
}

/// A discrete PID (eq. 6-6) with a filtered derivative, an output limit and
/// back-calculation anti-windup. Errors and outputs are in rad; the gains are the same in
/// deg/deg.
#[derive(Debug, Clone, Copy)]
pub struct Pid {
    g: PidGains,
    integral: f64,
    /// Output of the filtered derivative and the error it last saw.
    deriv: f64,
    e_prev: f64,
    started: bool,
    limited: bool,
}

impl Pid {
    /// A PID at rest.
    pub fn new(g: PidGains) -> Self {
        Self {
            g,
            integral: 0.0,
            deriv: 0.0,
            e_prev: 0.0,
            started: false,
            limited: false,
        }
    }

    /// One step: the limited output for error `e` over a period `dt_s`. If a later stage
    /// (a rate limit, a reference limit) changes the output, report it with [`Self::track`].
    pub fn step(&mut self, e: f64, dt_s: f64) -> f64 {
        if !self.started {
            // Start the derivative on the first error so the first step has no kick.
            self.e_prev = e;
            self.started = true;
        }
        // kd*kn*s/(s+kn) by backward Euler: stable for any kn*dt, and exact for a ramp.
        let a = 1.0 / (1.0 + self.g.kn * dt_s);
        self.deriv = a * self.deriv + a * self.g.kd * self.g.kn * (e - self.e_prev);
        self.e_prev = e;
        let raw = self.g.kp * e + self.integral + self.deriv;
        let limit = self.g.limit_deg.to_radians();
        let out = raw.clamp(-limit, limit);
        self.limited = out != raw;
        self.integral += dt_s * (self.g.ki * e + (out - raw) / self.g.tracking_time_s);
        out
    }

    /// Feeds back a downstream limit that held the output `deficit` (applied minus
    /// wanted) away from what [`Self::step`] returned, so the integrator unwinds too.
    pub fn track(&mut self, deficit: f64, dt_s: f64) {
        if deficit != 0.0 {
            self.integral += dt_s * deficit / self.g.tracking_time_s;
            self.limited = true;
        }
    }

    /// Whether the last output was limited (here or downstream).
    pub fn limited(&self) -> bool {
        self.limited
    }

    /// The integrator's contribution to the output.
    pub fn integral(&self) -> f64 {
        self.integral
    }
}

/// Gains of the MIMO PI of eq. 6-7 (K3). Rows are the outputs (Mach reference, theta
/// reference in deg); columns are the errors (Mach error, altitude error in ft).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MimoPiGains {
    /// Proportional gains `[[P11, P12], [P21, P22]]`.
    pub p: [[f64; 2]; 2],
    /// Integral gains `[[I11, I12], [I21, I22]]`, per second.
    pub i: [[f64; 2]; 2],
    /// Output limits `[Mach, theta deg]`, symmetric, on K3's correction of each reference.
    pub limit: [f64; 2],
    /// Back-calculation tracking time, s.
    #[serde(default = "default_tracking_time_s")]
    pub tracking_time_s: f64,
}

impl MimoPiGains {
    /// Checks the gains; `field` names the loop in the message.
    pub fn validate(&self, field: &str) -> Result<(), String> {
        let all = self.p.iter().flatten().chain(self.i.iter().flatten());
        if let Some(v) = all
            .copied()
            .find(|v| !(v.is_finite() && v.abs() <= crate::MAX_GAIN))
        {
            return Err(format!(
                "{field}: gains must be finite and within {} in magnitude, got {}",
                crate::MAX_GAIN,
                crate::show(v)
            ));
        }
        for (k, l) in self.limit.iter().enumerate() {
            if !(l.is_finite() && *l > 0.0 && *l <= crate::MAX_GAIN) {
                return Err(format!("{field}.limit[{k}]: must be positive, got {l}"));
            }
        }
        if !(self.tracking_time_s.is_finite()
            && self.tracking_time_s > 0.0
            && self.tracking_time_s <= crate::MAX_TIME_S)
        {
            return Err(format!(
                "{field}.tracking_time_s: must be positive, got {}",
                self.tracking_time_s
            ));
        }
        Ok(())
    }
}

/// The MIMO PI of eq. 6-7. Each output keeps its own integrator of `I_row . e` (the same
/// transfer matrix as integrating each error) so that a limit on one output unwinds only
/// that output's integral.
#[derive(Debug, Clone, Copy)]
pub struct MimoPi {
    g: MimoPiGains,
    integral: [f64; 2],
    limited: [bool; 2],
}

impl MimoPi {
    /// A MIMO PI at rest.
    pub fn new(g: MimoPiGains) -> Self {
        Self {
            g,
            integral: [0.0; 2],
            limited: [false; 2],
        }
    }

    /// One step on the errors `e = [Mach error, altitude error ft]`: the limited outputs.
    pub fn step(&mut self, e: [f64; 2], dt_s: f64) -> [f64; 2] {
        let mut out = [0.0; 2];
        for (r, o) in out.iter_mut().enumerate() {
            let raw = self.g.p[r][0] * e[0] + self.g.p[r][1] * e[1] + self.integral[r];
            *o = raw.clamp(-self.g.limit[r], self.g.limit[r]);
            self.limited[r] = *o != raw;
            let i_e = self.g.i[r][0] * e[0] + self.g.i[r][1] * e[1];
            self.integral[r] += dt_s * (i_e + (*o - raw) / self.g.tracking_time_s);
        }
        out
    }

    /// Feeds back a downstream limit on output `r` (see [`Pid::track`]).
    pub fn track(&mut self, r: usize, deficit: f64, dt_s: f64) {
        if deficit != 0.0 {
            self.integral[r] += dt_s * deficit / self.g.tracking_time_s;
            self.limited[r] = true;
        }
    }

    /// Whether each output was limited on the last step.
    pub fn limited(&self) -> [bool; 2] {
        self.limited
    }

    /// The integrators' contributions to the outputs.
    pub fn integral(&self) -> [f64; 2] {
        self.integral
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(kp: f64, ki: f64, kd: f64, limit: f64) -> PidGains {
        PidGains {
            kp,
            ki,
            kd,
            kn: 5.0,
            limit_deg: limit.to_degrees(),
            tracking_time_s: 1.0,
        }
    }

    #[test]
    fn pi_integrates_a_constant_error_at_ki() {
        let mut c = Pid::new(gains(2.0, 0.5, 0.0, 100.0));
        let mut u = 0.0;
        for _ in 0..1000 {
            u = c.step(1.0, 0.01);
        }
        // kp*e + ki*e*t, with the step's integral taken after its output.
        assert!((u - (2.0 + 0.5 * 9.99)).abs() < 1e-9, "{u}");
    }

    #[test]
    fn filtered_derivative_of_a_ramp_settles_at_kd_times_slope() {
        let mut c = Pid::new(gains(0.0, 0.0, 3.0, 100.0));
        let mut u = 0.0;
        for k in 0..2000 {
            u = c.step(0.2 * k as f64 * 0.01, 0.01);
        }
        assert!((u - 3.0 * 0.2).abs() < 1e-9, "{u}");
    }

    #[test]
    fn output_is_limited_and_the_integrator_does_not_wind_up() {
        let mut c = Pid::new(gains(1.0, 1.0, 0.0, 2.0));
        for _ in 0..100_000 {
            assert!(c.step(5.0, 0.01).abs() <= 2.0 + 1e-12);
        }
        assert!(c.limited());
        // Back-calculation holds the integral at limit - kp*e + ki*e*Tt = 2, not at the
        // 5,000 a free integrator would reach in 1,000 s.
        assert!((c.integral() - 2.0).abs() < 1e-6, "{}", c.integral());
        // Once the error reverses, the output leaves the limit within a few seconds.
        let mut t = 0.0;
        while c.step(-0.5, 0.01) > 0.0 {
            t += 0.01;
            assert!(t < 10.0, "still wound up after {t} s");
        }
    }

    #[test]
    fn mimo_pi_applies_the_cross_terms() {
        let g = MimoPiGains {
            p: [[1.0, 0.0], [0.0, 0.0]],
            i: [[0.0, 0.0], [0.0, 2.0]],
            limit: [10.0, 10.0],
            tracking_time_s: 1.0,
        };
        let mut k = MimoPi::new(g);
        let mut y = [0.0; 2];
        for _ in 0..101 {
            y = k.step([0.5, 1.0], 0.01);
        }
        assert!((y[0] - 0.5).abs() < 1e-12);
        assert!((y[1] - 2.0).abs() < 1e-9, "{y:?}");
        let g2 = MimoPiGains {
            p: [[0.0, 3.0], [4.0, 0.0]],
            ..g
        };
        let mut k2 = MimoPi::new(MimoPiGains {
            i: [[0.0; 2]; 2],
            ..g2
        });
        assert_eq!(k2.step([0.5, 1.0], 0.01), [3.0, 2.0]);
    }

    #[test]
    fn mimo_limit_unwinds_only_the_limited_row() {
        let g = MimoPiGains {
            p: [[0.0; 2]; 2],
            i: [[1.0, 0.0], [1.0, 0.0]],
            limit: [0.5, 100.0],
            tracking_time_s: 0.5,
        };
        let mut k = MimoPi::new(g);
        for _ in 0..1000 {
            k.step([1.0, 0.0], 0.01);
        }
        assert_eq!(k.limited(), [true, false]);
        assert!(k.integral()[0] < 1.0);
        assert!((k.integral()[1] - 10.0).abs() < 1e-9);
    }

    #[test]
    fn bad_gains_name_the_field() {
        let mut g = gains(1.0, 0.0, 0.0, 1.0);
        g.kn = 0.0;
        assert!(g.validate("k1").unwrap_err().starts_with("k1.kn"));
        g.kn = 1.0;
        g.kp = f64::NAN;
        assert!(g.validate("k1").unwrap_err().starts_with("k1.kp"));
    }
}
