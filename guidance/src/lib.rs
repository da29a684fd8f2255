//! Guidance: turns the scenario's commands into guidance commands (Mach, altitude,
//! sideslip, heading) and inner-loop references (phi, theta, beta, Mach).
//!
//! [`OuterLoops`] is the thesis's guidance (Figure 31): K1, K2 and K3 following a
//! [`CommandProfile`]. [`HoldGuidance`] holds constant commands and the trim references
//! (no feedback), for baselines. The step is plain code with no IPC, shared by the
//! guidance process and the in-process runner. [`registry`] holds the laws a scenario's
//! `[guidance]` slot can name.

pub mod outer;
pub mod pid;
pub mod profile;
pub mod registry;
pub mod shaping;

pub use outer::{InitialTrim, OuterLoopConfig, OuterLoops};
pub use profile::{CommandProfile, Commands, Shape};

use bus_schema::{GuidanceCommand, InnerLoopRef, Measurement};

/// A guidance law stepped once per bus period.
pub trait Guidance: Send {
    /// Commands and references for the measurement of this tick.
    fn step(&mut self, m: &Measurement, dt_s: f64) -> (GuidanceCommand, InnerLoopRef);
}

/// Holds constant commands and trim references.
#[derive(Debug, Clone, Copy)]
pub struct HoldGuidance {
    cmd: GuidanceCommand,
    theta_trim_rad: f64,
}

impl HoldGuidance {
    /// Holds Mach `mach`, altitude `alt_ft`, zero sideslip and heading `heading_rad`;
    /// `theta_trim_rad` is the trim pitch attitude used as the theta reference.
    pub fn new(mach: f64, alt_ft: f64, heading_rad: f64, theta_trim_rad: f64) -> Self {
        Self {
            cmd: GuidanceCommand {
                mach_cmd: mach,
                alt_cmd_ft: alt_ft,
                beta_cmd_rad: 0.0,
                heading_cmd_rad: heading_rad,
                ..Default::default()
            },
            theta_trim_rad,
        }
    }
}

impl Guidance for HoldGuidance {
    fn step(&mut self, m: &Measurement, _dt_s: f64) -> (GuidanceCommand, InnerLoopRef) {
        let mut c = self.cmd;
        c.seq = m.seq;
        c.sim_time_ns = m.sim_time_ns;
        let r = InnerLoopRef {
            seq: m.seq,
            sim_time_ns: m.sim_time_ns,
            source_seq: m.source_seq,
            phi_ref_rad: 0.0,
            theta_ref_rad: self.theta_trim_rad,
            beta_ref_rad: c.beta_cmd_rad,
            mach_ref: c.mach_cmd,
            ..Default::default()
        };
        (c, r)
    }
}

pub use ghv_config::show;

/// Largest |gain| and largest limit a gains file may hold.
pub const MAX_GAIN: f64 = 1.0e6;
/// Longest time constant (filter lag, tracking time) a gains file may hold, s.
pub const MAX_TIME_S: f64 = 1.0e4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_guidance_stamps_the_tick_and_holds_the_commands() {
        let mut g = HoldGuidance::new(6.0, 80_000.0, 0.0, 0.033);
        let m = Measurement {
            seq: 7,
            source_seq: 7,
            sim_time_ns: 70_000_000,
            ..Default::default()
        };
        let (c, r) = g.step(&m, 0.01);
        assert_eq!((c.seq, c.sim_time_ns, r.source_seq), (7, 70_000_000, 7));
        assert_eq!(
            (c.mach_cmd, c.alt_cmd_ft, r.theta_ref_rad),
            (6.0, 80_000.0, 0.033)
        );
    }
}
