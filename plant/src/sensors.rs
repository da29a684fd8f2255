//! The sensor model between the plant's truth and the `Measurement` a controller sees:
//! seeded white noise and a low-frequency random output disturbance (the thesis's d(t) of
//! Figure 22, section 7.3), configurable per channel. One draw sequence per channel, so
//! the in-process runner and the plant process produce the same measurements bit for bit.

use bus_schema::{meas_flags, Measurement, PlantState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The channels noise and disturbance can be configured on, with the unit of their
/// settings (the name's suffix).
pub const CHANNELS: [&str; 11] = [
    "phi_deg",
    "theta_deg",
    "psi_deg",
    "beta_deg",
    "alpha_deg",
    "mach",
    "alt_ft",
    "vt_fps",
    "p_dps",
    "q_dps",
    "r_dps",
];

/// Largest noise, disturbance or |bias| of a channel, in its unit: 90 deg for angles, 360
/// deg/s for body rates, 5 for Mach, 10,000 ft for altitude, 5,000 ft/s for airspeed.
pub fn channel_max(name: &str) -> f64 {
    match name {
        "mach" => 5.0,
        "alt_ft" => 10_000.0,
        "vt_fps" => 5_000.0,
        "p_dps" | "q_dps" | "r_dps" => 360.0,
        _ => 90.0,
    }
}

/// The unit of a channel's settings (its name's suffix).
pub fn channel_unit(name: &str) -> &'static str {
    match name.rsplit('_').next() {
        Some("deg") => "deg",
        Some("dps") => "deg/s",
        Some("ft") => "ft",
        Some("fps") => "ft/s",
        _ => "",
    }
}

/// Settings of one channel, in the channel's unit.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelConfig {
    /// Standard deviation of the white sensor noise added every bus tick.
    #[serde(default)]
    pub noise: f64,
    /// Standard deviation of the stationary low-frequency disturbance.
    #[serde(default)]
    pub disturbance: f64,
    /// Corner frequency of the disturbance (first-order Gauss-Markov), Hz.
    #[serde(default = "default_corner_hz")]
    pub corner_hz: f64,
    /// Constant sensor bias added to every measurement.
    #[serde(default)]
    pub bias: f64,
}

fn default_corner_hz() -> f64 {
    0.5
}

/// The scenario's `[sensors]` section.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Seed of every draw: the same seed gives the same measurements.
    #[serde(default)]
    pub seed: u64,
    /// Per-channel settings, by the names in [`CHANNELS`].
    #[serde(default)]
    pub channels: BTreeMap<String, ChannelConfig>,
}

impl SensorConfig {
    /// Checks names and values; errors name the field under `field` (e.g. `sensors`).
    pub fn validate(&self, field: &str) -> Result<(), crate::ranges::FieldError> {
        for (name, c) in &self.channels {
            let f = format!("{field}.channels.{name}");
            if !CHANNELS.contains(&name.as_str()) {
                return Err(crate::ranges::FieldError::new(
                    f,
                    format!("unknown channel (available: {})", CHANNELS.join(", ")),
                ));
            }
            let max = channel_max(name);
            let unit = channel_unit(name);
            for (n, v) in [("noise", c.noise), ("disturbance", c.disturbance)] {
                crate::ranges::check(&format!("{f}.{n}"), v, 0.0, max, false, unit)?;
            }
            crate::ranges::check(&format!("{f}.bias"), c.bias, -max, max, false, unit)?;
            crate::ranges::check(
                &format!("{f}.corner_hz"),
                c.corner_hz,
                0.0,
                1000.0,
                true,
                "Hz",
            )?;
        }
        Ok(())
    }

    /// Whether any channel adds noise or disturbance.
    pub fn is_active(&self) -> bool {
        self.channels
            .values()
            .any(|c| c.noise > 0.0 || c.disturbance > 0.0 || c.bias != 0.0)
    }
}

#[derive(Debug, Clone)]
struct Channel {
    index: usize,
    /// Field scale from the configured unit to the Measurement's (deg -> rad).
    to_si: f64,
    noise: f64,
    /// Constant bias, in the configured unit.
    bias: f64,
    /// Gauss-Markov pole per tick and the drive that keeps the variance stationary.
    a: f64,
    drive: f64,
    state: f64,
    rng: ChaCha8Rng,
}

/// Turns truth into measurements, one call per bus tick.
#[derive(Debug, Clone)]
pub struct Sensors {
    channels: Vec<Channel>,
    flags: u64,
}

impl Sensors {
    /// A sensor model for a bus period of `dt_s` seconds.
    pub fn new(cfg: &SensorConfig, dt_s: f64) -> Self {
        let mut channels = Vec::new();
        let mut flags = 0;
        for (index, name) in CHANNELS.iter().enumerate() {
            let Some(c) = cfg.channels.get(*name) else {
                continue;
            };
            if c.noise == 0.0 && c.disturbance == 0.0 && c.bias == 0.0 {
                continue;
            }
            if c.noise > 0.0 {
                flags |= meas_flags::NOISE;
            }
            if c.disturbance > 0.0 {
                flags |= meas_flags::DISTURBANCE;
            }
            let a = (-std::f64::consts::TAU * c.corner_hz * dt_s).exp();
            let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
            // One stream per channel: configuring one channel leaves the others' draws alone.
            rng.set_stream(index as u64);
            channels.push(Channel {
                index,
                to_si: if name.ends_with("_deg") || name.ends_with("_dps") {
                    1f64.to_radians()
                } else {
                    1.0
                },
                noise: c.noise,
                bias: c.bias,
                a,
                drive: c.disturbance * (1.0 - a * a).sqrt(),
                state: 0.0,
                rng,
            });
        }
        Self { channels, flags }
    }

    /// The measurement of `truth`, advancing every channel's draws by one tick.
    pub fn measure(&mut self, truth: &PlantState) -> Measurement {
        let mut m = Measurement::from_truth(truth);
        m.flags = self.flags;
        for c in &mut self.channels {
            let w: f64 = StandardNormal.sample(&mut c.rng);
            let n: f64 = if c.noise > 0.0 {
                StandardNormal.sample(&mut c.rng)
            } else {
                0.0
            };
            // The disturbance starts at zero (the trim is undisturbed) and is stationary
            // after a few corner periods.
            let mut out = c.state + c.noise * n;
            if c.bias != 0.0 {
                out += c.bias;
            }
            c.state = c.a * c.state + c.drive * w;
            let field = match c.index {
                0 => &mut m.phi_rad,
                1 => &mut m.theta_rad,
                2 => &mut m.psi_rad,
                3 => &mut m.beta_rad,
                4 => &mut m.alpha_rad,
                5 => &mut m.mach,
                6 => &mut m.alt_ft,
                7 => &mut m.vt_fps,
                8 => &mut m.p_radps,
                9 => &mut m.q_radps,
                _ => &mut m.r_radps,
            };
            *field += out * c.to_si;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(text: &str) -> SensorConfig {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn no_config_measures_the_truth() {
        let mut s = Sensors::new(&SensorConfig::default(), 0.01);
        let t = PlantState {
            mach: 6.0,
            beta_rad: 1e-3,
            ..Default::default()
        };
        assert_eq!(s.measure(&t), Measurement::from_truth(&t));
    }

    #[test]
    fn noise_and_disturbance_have_the_configured_statistics_and_are_seeded() {
        let c = cfg("seed = 3\n[channels.beta_deg]\nnoise = 0.02\n[channels.mach]\ndisturbance = 0.01\ncorner_hz = 0.2\n");
        c.validate("sensors").unwrap();
        let t = PlantState::default();
        let mut s = Sensors::new(&c, 0.01);
        let n = 200_000;
        let (mut sb, mut sm, mut lag1) = (0.0, 0.0, 0.0);
        let mut prev = 0.0;
        for _ in 0..n {
            let m = s.measure(&t);
            assert_eq!(m.flags, meas_flags::NOISE | meas_flags::DISTURBANCE);
            sb += m.beta_rad.to_degrees().powi(2);
            sm += m.mach * m.mach;
            lag1 += m.mach * prev;
            prev = m.mach;
        }
        let sd_beta = (sb / n as f64).sqrt();
        let sd_mach = (sm / n as f64).sqrt();
        assert!((sd_beta - 0.02).abs() < 0.001, "{sd_beta}");
        // 2,000 s is ~400 correlation times: the sample sigma is within ~10 %.
        assert!((sd_mach - 0.01).abs() < 0.0015, "{sd_mach}");
        // Low frequency: the lag-one correlation is exp(-2 pi fc dt).
        let rho = lag1 / sm;
        assert!(
            (rho - (-std::f64::consts::TAU * 0.2 * 0.01).exp()).abs() < 1e-3,
            "{rho}"
        );
        // Same seed, same draws; another seed, other draws.
        let mut a = Sensors::new(&c, 0.01);
        let mut b = Sensors::new(&c, 0.01);
        let mut other = Sensors::new(
            &SensorConfig {
                seed: 4,
                ..c.clone()
            },
            0.01,
        );
        let (ma, mb, mo) = (a.measure(&t), b.measure(&t), other.measure(&t));
        assert_eq!(ma, mb);
        assert_ne!(ma.beta_rad, mo.beta_rad);
    }

    #[test]
    fn bad_channels_name_the_field() {
        let e = cfg("[channels.gamma_deg]\nnoise = 1\n")
            .validate("sensors")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("sensors.channels.gamma_deg: unknown channel"),
            "{e}"
        );
        let e = cfg("[channels.phi_deg]\nnoise = -1\n")
            .validate("sensors")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("sensors.channels.phi_deg.noise"), "{e}");
    }
}
