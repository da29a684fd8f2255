//! The outer loops of Figure 31: K1 (PID, sideslip error -> beta reference), K2 (PI,
//! heading error -> roll reference) and K3 (MIMO PI of eq. 6-7, Mach and altitude errors
//! -> Mach and theta references), following a [`CommandProfile`], with feedforward of the
//! commanded Mach and climb angle and shaped references.

use crate::pid::{MimoPi, MimoPiGains, Pid, PidGains};
use crate::profile::{CommandProfile, Commands};
use crate::shaping::{Shaper, ShaperConfig};
use crate::Guidance;
use bus_schema::{GuidanceCommand, InnerLoopRef, Measurement};
use ghv_config::ConfigError;
use serde::Deserialize;
use std::path::Path;

/// Embedded default gains (`configs/guidance/outer_loops.toml`).
pub const DEFAULT_OUTER_LOOPS: &str = include_str!("../../configs/guidance/outer_loops.toml");

/// What the outer loops add ahead of their PI terms.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Feedforward {
    /// Add the Mach command to K3's Mach output (else the trim Mach).
    pub mach: bool,
    /// Add the commanded climb angle, asin(hdot_cmd / V), to the theta reference.
    pub climb: bool,
}

/// Shaping of each inner-loop reference, in the unit its name carries.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shaping {
    /// Roll reference, deg.
    pub phi_ref_deg: ShaperConfig,
    /// Pitch reference, deg.
    pub theta_ref_deg: ShaperConfig,
    /// Sideslip reference, deg.
    pub beta_ref_deg: ShaperConfig,
    /// Mach reference.
    pub mach_ref: ShaperConfig,
}

/// Gains and shaping of the outer loops (`configs/guidance/*.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OuterLoopConfig {
    /// K1: sideslip error -> beta reference (PID).
    pub k1: PidGains,
    /// K2: heading error -> roll reference (PI).
    pub k2: PidGains,
    /// K3: [Mach error, altitude error ft] -> [Mach, theta deg] corrections (MIMO PI).
    pub k3: MimoPiGains,
    /// Feedforward terms.
    pub feedforward: Feedforward,
    /// Reference shaping.
    pub shaping: Shaping,
}

impl OuterLoopConfig {
    /// Parses and validates gains text; `file` names it in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, ConfigError> {
        let c: Self = ghv_config::parse_toml(text, file)?;
        c.validate().map_err(|e| ConfigError::file(file, e))?;
        Ok(c)
    }

    /// Reads a gains file (bounded: never `/dev/zero`).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = ghv_config::read_text(path)
            .map_err(|e| ConfigError::file(&file, e.trim_start_matches(&format!("{file}: "))))?;
        Self::from_toml(&text, &file)
    }

    /// The embedded default gains.
    pub fn default_gains() -> Self {
        Self::from_toml(DEFAULT_OUTER_LOOPS, "<embedded outer_loops.toml>")
            .expect("the embedded outer-loop gains are checked by a test")
    }

    fn validate(&self) -> Result<(), String> {
        self.k1.validate("k1")?;
        self.k2.validate("k2")?;
        self.k3.validate("k3")?;
        let s = &self.shaping;
        s.phi_ref_deg.validate("shaping.phi_ref_deg")?;
        s.theta_ref_deg.validate("shaping.theta_ref_deg")?;
        s.beta_ref_deg.validate("shaping.beta_ref_deg")?;
        s.mach_ref.validate("shaping.mach_ref")?;
        Ok(())
    }
}

/// The trim the outer loops start from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialTrim {
    /// Trim Mach.
    pub mach: f64,
    /// Trim altitude, ft.
    pub alt_ft: f64,
    /// Initial heading, rad.
    pub heading_rad: f64,
    /// Trim pitch attitude, rad.
    pub theta_rad: f64,
}

/// K1, K2 and K3 following a command profile.
#[derive(Debug, Clone)]
pub struct OuterLoops {
    cfg: OuterLoopConfig,
    profile: CommandProfile,
    trim: InitialTrim,
    k1: Pid,
    k2: Pid,
    k3: MimoPi,
    phi: Shaper,
    theta: Shaper,
    beta: Shaper,
    mach: Shaper,
    last: Commands,
}

/// Wraps an angle to (-pi, pi].
fn wrap_pi(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a.rem_euclid(t);
    if w > std::f64::consts::PI {
        w - t
    } else {
        w
    }
}

impl OuterLoops {
    /// Outer loops at rest at `trim`, following `profile`.
    pub fn new(cfg: OuterLoopConfig, profile: CommandProfile, trim: InitialTrim) -> Self {
        let s = &cfg.shaping;
        Self {
            k1: Pid::new(cfg.k1),
            k2: Pid::new(cfg.k2),
            k3: MimoPi::new(cfg.k3),
            phi: Shaper::new(s.phi_ref_deg, 0.0),
            theta: Shaper::new(s.theta_ref_deg, trim.theta_rad.to_degrees()),
            beta: Shaper::new(s.beta_ref_deg, 0.0),
            mach: Shaper::new(s.mach_ref, trim.mach),
            cfg,
            profile,
            trim,
            last: Commands::default(),
        }
    }

    /// The commands of the last step.
    pub fn commands(&self) -> Commands {
        self.last
    }
}

impl Guidance for OuterLoops {
    fn step(&mut self, m: &Measurement, dt_s: f64) -> (GuidanceCommand, InnerLoopRef) {
        let t_s = m.sim_time_ns as f64 * 1e-9;
        let c = self
            .profile
            .at(t_s, self.trim.mach, self.trim.alt_ft, self.trim.heading_rad);
        self.last = c;

        // K1 and K2: the lateral-directional loops.
        let beta_raw = self.k1.step(c.beta_rad - m.beta_rad, dt_s);
        let beta_ref = self.beta.step(beta_raw.to_degrees(), dt_s).to_radians();
        self.k1.track(self.beta.deficit().to_radians(), dt_s);
        let phi_raw = self.k2.step(wrap_pi(c.heading_rad - m.psi_rad), dt_s);
        let phi_ref = self.phi.step(phi_raw.to_degrees(), dt_s).to_radians();
        self.k2.track(self.phi.deficit().to_radians(), dt_s);

        // K3: Mach and altitude, with the commanded Mach and climb angle ahead of it.
        let [d_mach, d_theta_deg] = self.k3.step([c.mach - m.mach, c.alt_ft - m.alt_ft], dt_s);
        let ff = self.cfg.feedforward;
        let mach_base = if ff.mach { c.mach } else { self.trim.mach };
        let gamma_ff_deg = if ff.climb && m.vt_fps > 1.0 {
            (c.alt_rate_fps / m.vt_fps)
                .clamp(-1.0, 1.0)
                .asin()
                .to_degrees()
        } else {
            0.0
        };
        let mach_ref = self.mach.step(mach_base + d_mach, dt_s);
        self.k3.track(0, self.mach.deficit(), dt_s);
        let theta_raw_deg = self.trim.theta_rad.to_degrees() + gamma_ff_deg + d_theta_deg;
        let theta_ref = self.theta.step(theta_raw_deg, dt_s).to_radians();
        self.k3.track(1, self.theta.deficit(), dt_s);

        let cmd = GuidanceCommand {
            seq: m.seq,
            sim_time_ns: m.sim_time_ns,
            mach_cmd: c.mach,
            alt_cmd_ft: c.alt_ft,
            beta_cmd_rad: c.beta_rad,
            heading_cmd_rad: c.heading_rad,
            ..Default::default()
        };
        let r = InnerLoopRef {
            seq: m.seq,
            sim_time_ns: m.sim_time_ns,
            source_seq: m.source_seq,
            phi_ref_rad: phi_ref,
            theta_ref_rad: theta_ref,
            beta_ref_rad: beta_ref,
            mach_ref,
            ..Default::default()
        };
        (cmd, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_gains_parse() {
        let c = OuterLoopConfig::default_gains();
        assert!(c.k3.limit[1] > 0.0);
    }

    #[test]
    fn bad_gains_files_name_the_field() {
        let e = OuterLoopConfig::from_toml(
            &DEFAULT_OUTER_LOOPS.replacen("kn =", "kn = -", 1),
            "g.toml",
        );
        // Either a parse error or a validation error, always naming the file.
        assert!(e.unwrap_err().to_string().starts_with("g.toml: "));
        let e = OuterLoopConfig::from_toml("[k1]\nkp = 1\n", "g.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("g.toml: line") && e.contains("limit_deg"),
            "{e}"
        );
        assert_eq!(e.lines().count(), 1, "{e}");
    }

    #[test]
    fn at_trim_with_no_error_the_references_are_the_trim() {
        let trim = InitialTrim {
            mach: 5.0,
            alt_ft: 70_000.0,
            heading_rad: 0.2,
            theta_rad: 0.03,
        };
        let mut g = OuterLoops::new(
            OuterLoopConfig::default_gains(),
            CommandProfile::hold(5.0, 70_000.0, 0.2f64.to_degrees()),
            trim,
        );
        let m = Measurement {
            mach: 5.0,
            alt_ft: 70_000.0,
            psi_rad: 0.2,
            theta_rad: 0.03,
            vt_fps: 4800.0,
            ..Default::default()
        };
        for k in 0..100 {
            let (c, r) = g.step(
                &Measurement {
                    seq: k,
                    sim_time_ns: k * 10_000_000,
                    ..m
                },
                0.01,
            );
            assert!((r.theta_ref_rad - 0.03).abs() < 1e-12);
            assert!((r.mach_ref - 5.0).abs() < 1e-12);
            assert!(r.phi_ref_rad.abs() < 1e-12 && r.beta_ref_rad.abs() < 1e-12);
            assert!((c.heading_cmd_rad - 0.2).abs() < 1e-12);
        }
    }

    #[test]
    fn heading_error_takes_the_short_way_round() {
        assert!((wrap_pi(350f64.to_radians()) + 10f64.to_radians()).abs() < 1e-12);
        assert!((wrap_pi(-190f64.to_radians()) - 170f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn a_low_altitude_raises_the_theta_reference_within_its_rate_limit() {
        let cfg = OuterLoopConfig::default_gains();
        let trim = InitialTrim {
            mach: 6.0,
            alt_ft: 80_000.0,
            heading_rad: 0.0,
            theta_rad: 0.02,
        };
        let mut g = OuterLoops::new(cfg, CommandProfile::hold(6.0, 80_000.0, 0.0), trim);
        let m = Measurement {
            mach: 6.0,
            alt_ft: 79_000.0,
            theta_rad: 0.02,
            vt_fps: 5800.0,
            ..Default::default()
        };
        let mut prev = 0.02;
        for k in 0..500u64 {
            let (_, r) = g.step(
                &Measurement {
                    seq: k,
                    sim_time_ns: k * 10_000_000,
                    ..m
                },
                0.01,
            );
            let rate = (r.theta_ref_rad - prev).to_degrees() / 0.01;
            assert!(rate <= cfg.shaping.theta_ref_deg.rate_limit_per_s + 1e-9);
            prev = r.theta_ref_rad;
        }
        assert!(prev > 0.02, "theta reference did not rise: {prev}");
    }
}
