//! Reference shaping between the outer loops and the inner loop: a first-order prefilter
//! followed by a rate limit and a position limit, so that a reference never asks the
//! inner loop for more than its surfaces can give (a 1 deg theta step asks ~13 deg of
//! elevator on this plant).

use serde::Deserialize;

/// Settings of one shaped reference, in the reference's unit (as the field name says).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShaperConfig {
    /// Prefilter time constant, s (0: no prefilter).
    #[serde(default)]
    pub lag_s: f64,
    /// Rate limit, unit per second.
    pub rate_limit_per_s: f64,
    /// Position limits `[min, max]`.
    pub range: [f64; 2],
}

impl ShaperConfig {
    /// Checks the settings; `field` names the reference in the message.
    pub fn validate(&self, field: &str) -> Result<(), String> {
        if !(self.lag_s.is_finite() && self.lag_s >= 0.0 && self.lag_s <= crate::MAX_TIME_S) {
            return Err(format!(
                "{field}.lag_s: must be zero or positive, got {}",
                self.lag_s
            ));
        }
        if !(self.rate_limit_per_s.is_finite()
            && self.rate_limit_per_s > 0.0
            && self.rate_limit_per_s <= crate::MAX_GAIN)
        {
            return Err(format!(
                "{field}.rate_limit_per_s: must be positive, got {}",
                self.rate_limit_per_s
            ));
        }
        let [lo, hi] = self.range;
        if !(lo.is_finite()
            && hi.is_finite()
            && lo < hi
            && lo.abs().max(hi.abs()) <= crate::MAX_GAIN)
        {
            return Err(format!(
                "{field}.range: must be finite with min < max, got [{lo}, {hi}]"
            ));
        }
        Ok(())
    }
}

/// One shaped reference.
#[derive(Debug, Clone, Copy)]
pub struct Shaper {
    c: ShaperConfig,
    lagged: f64,
    out: f64,
    deficit: f64,
}

impl Shaper {
    /// A shaper resting at `initial` (the trim value of the reference).
    pub fn new(c: ShaperConfig, initial: f64) -> Self {
        let v = initial.clamp(c.range[0], c.range[1]);
        Self {
            c,
            lagged: v,
            out: v,
            deficit: 0.0,
        }
    }

    /// The shaped reference for the raw reference `x`, one period `dt_s` later.
    pub fn step(&mut self, x: f64, dt_s: f64) -> f64 {
        let xc = x.clamp(self.c.range[0], self.c.range[1]);
        self.lagged = if self.c.lag_s > 0.0 {
            self.lagged + (1.0 - (-dt_s / self.c.lag_s).exp()) * (xc - self.lagged)
        } else {
            xc
        };
        let d = self.c.rate_limit_per_s * dt_s;
        self.out += (self.lagged - self.out).clamp(-d, d);
        // The lag is intended shaping; only the limits count against the loop upstream.
        self.deficit = (xc - x) + (self.out - self.lagged);
        self.out
    }

    /// How far the position and rate limits held the last output from the input (output
    /// minus input, the lag excluded); the upstream integrator unwinds by it.
    pub fn deficit(&self) -> f64 {
        self.deficit
    }

    /// The current output.
    pub fn value(&self) -> f64 {
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_comes_out_rate_limited_then_settles() {
        let c = ShaperConfig {
            lag_s: 0.0,
            rate_limit_per_s: 0.5,
            range: [-10.0, 10.0],
        };
        let mut s = Shaper::new(c, 0.0);
        let mut prev = 0.0;
        for k in 0..400 {
            let y = s.step(1.0, 0.01);
            assert!(y - prev <= 0.5 * 0.01 + 1e-15, "tick {k}");
            prev = y;
        }
        assert_eq!(prev, 1.0);
        assert_eq!(s.step(20.0, 1000.0), 10.0);
    }

    #[test]
    fn the_prefilter_is_a_first_order_lag() {
        let c = ShaperConfig {
            lag_s: 2.0,
            rate_limit_per_s: 1e9,
            range: [-10.0, 10.0],
        };
        let mut s = Shaper::new(c, 0.0);
        let mut y = 0.0;
        for _ in 0..200 {
            y = s.step(1.0, 0.01);
        }
        assert!((y - (1.0 - (-1.0f64).exp())).abs() < 1e-12, "{y}");
    }
}
