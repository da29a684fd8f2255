//! Scenario files (`configs/scenarios/*.toml`): what to fly, with which controller, at
//! which rates, in which mode. Every problem names the file and the field.

use guidance::{CommandProfile, OuterLoopConfig};
use plant::sensors::SensorConfig;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Embedded default scenario (`configs/scenarios/climb_m5_m7.toml`).
pub const DEFAULT_SCENARIO: &str = include_str!("../../configs/scenarios/climb_m5_m7.toml");
/// The LQR hold at Mach 6, 80,000 ft (`configs/scenarios/hold_m6.toml`): the runtime's tests.
pub const HOLD_SCENARIO: &str = include_str!("../../configs/scenarios/hold_m6.toml");
/// How errors name the embedded default scenario.
pub const DEFAULT_SCENARIO_NAME: &str = "<embedded climb_m5_m7.toml>";

/// Run mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Plant waits for the command of each tick: deterministic, as fast as possible.
    Lockstep,
    /// Every loop on absolute wall-clock deadlines.
    Realtime,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lockstep" => Ok(Mode::Lockstep),
            "realtime" => Ok(Mode::Realtime),
            o => Err(format!(
                "unknown mode `{o}` (expected lockstep or realtime)"
            )),
        }
    }
}

/// What the plant does when the controller stops publishing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailsafePolicy {
    /// Hold the trim command.
    HoldTrim,
    /// Hold the last command received.
    HoldLast,
}

/// Where the processes run (`[cpu] affinity`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CpuAffinity {
    /// Plant, controller and guidance share one CPU, the recorder another.
    #[default]
    Auto,
    /// Leave placement to the OS scheduler.
    None,
}

/// The `[cpu]` section.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CpuSection {
    /// Process placement policy.
    #[serde(default)]
    pub affinity: CpuAffinity,
    /// SCHED_FIFO priority of the real-time loops (plant, controller, guidance), 1..=99;
    /// 0 keeps normal scheduling. Refused without the privilege: the run warns and goes on.
    #[serde(default = "default_realtime_priority")]
    pub realtime_priority: u8,
}

impl Default for CpuSection {
    fn default() -> Self {
        Self {
            affinity: CpuAffinity::default(),
            realtime_priority: default_realtime_priority(),
        }
    }
}

fn default_realtime_priority() -> u8 {
    50
}

/// Bus and integration rates.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// Bus (controller, guidance, publication) rate, Hz.
    pub bus_hz: u32,
    /// Plant integration rate, Hz (a whole multiple of the bus rate).
    pub plant_integration_hz: u32,
}

/// Initial straight-and-level trim condition.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Mach.
    pub mach: f64,
    /// Altitude, ft.
    pub alt_ft: f64,
    /// Weight, lb.
    pub weight_lb: f64,
    /// Heading, deg.
    #[serde(default)]
    pub heading_deg: f64,
}

/// Supervision settings.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Failsafe {
    /// Policy once the controller is declared lost.
    pub policy: FailsafePolicy,
    /// Bus periods without a command before the controller is declared lost (realtime).
    pub deadline_periods: u32,
    /// Lockstep only: wall time to wait for the command of one tick before the controller is
    /// declared lost. Simulated periods mean nothing when the run is as fast as possible, and a
    /// wall timeout of a few periods would make the history depend on machine load.
    #[serde(default = "default_lockstep_timeout_ms")]
    pub lockstep_timeout_ms: u64,
    /// Real time only: consecutive on-time periods after which a lost controller (or
    /// guidance) is taken back into the loop; 0 latches the failsafe until the end.
    #[serde(default = "default_recover_periods")]
    pub recover_periods: u32,
}

fn default_recover_periods() -> u32 {
    10
}

fn default_lockstep_timeout_ms() -> u64 {
    1000
}

/// The scenario's `[guidance]` section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuidanceSection {
    /// Guidance law (`outer-loops` or `hold`).
    #[serde(default = "default_law")]
    pub law: String,
    /// Outer-loop gains file, relative to the scenario file (default: the embedded
    /// `configs/guidance/outer_loops.toml`).
    #[serde(default)]
    pub gains: Option<PathBuf>,
}

fn default_law() -> String {
    "outer-loops".into()
}

impl Default for GuidanceSection {
    fn default() -> Self {
        Self {
            law: default_law(),
            gains: None,
        }
    }
}

/// Pass criteria of the report (issue 7 defaults), overridable per scenario.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Criteria {
    /// Largest altitude overshoot, percent of the commanded change.
    pub alt_overshoot_pct: f64,
    /// Largest Mach overshoot, percent of the commanded change.
    pub mach_overshoot_pct: f64,
    /// Time after the command ends by which the errors must have settled, s.
    pub settle_s: f64,
    /// Settled |Mach error|.
    pub mach_error: f64,
    /// Settled |altitude error|, ft.
    pub alt_error_ft: f64,
    /// Largest |beta| over the whole run, deg.
    pub beta_deg: f64,
    /// Largest |phi| over the whole run, deg.
    pub phi_deg: f64,
    /// Whether any actuator saturation fails the run.
    pub no_saturation: bool,
}

impl Default for Criteria {
    fn default() -> Self {
        Self {
            alt_overshoot_pct: 2.0,
            mach_overshoot_pct: 2.0,
            settle_s: 200.0,
            mach_error: 0.01,
            alt_error_ft: 100.0,
            beta_deg: 0.1,
            phi_deg: 1.0,
            no_saturation: true,
        }
    }
}

/// A scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, used in logs.
    pub name: String,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Run mode.
    pub mode: Mode,
    /// Controller name.
    pub controller: String,
    /// Rates.
    pub rates: Rates,
    /// Initial condition.
    pub initial: Initial,
    /// Supervision.
    pub failsafe: Failsafe,
    /// Guidance law and gains.
    #[serde(default)]
    pub guidance: GuidanceSection,
    /// Command profile (default: hold the initial condition).
    #[serde(default)]
    pub profile: Option<CommandProfile>,
    /// Sensor noise and output disturbances (default: none).
    #[serde(default)]
    pub sensors: SensorConfig,
    /// Pass criteria of the report.
    #[serde(default)]
    pub criteria: Criteria,
    /// Process placement.
    #[serde(default)]
    pub cpu: CpuSection,
    /// The outer-loop gains, loaded from `guidance.gains` or the embedded default.
    #[serde(skip)]
    pub outer_loops: Option<OuterLoopConfig>,
}

impl Scenario {
    /// Parses and validates scenario text; `file` names it in errors, and a relative
    /// `guidance.gains` is read from the current folder.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, String> {
        Self::from_toml_in(text, file, None)
    }

    /// As [`Self::from_toml`], with relative paths read from `base` (the scenario's folder).
    pub fn from_toml_in(text: &str, file: &str, base: Option<&Path>) -> Result<Self, String> {
        let mut s: Scenario = guidance::outer::parse_toml(text, file)?;
        s.validate(file)?;
        s.outer_loops = Some(match &s.guidance.gains {
            Some(g) => {
                let path = match base {
                    Some(b) if g.is_relative() => b.join(g),
                    _ => g.clone(),
                };
                OuterLoopConfig::load(&path).map_err(|e| format!("{file}: guidance.gains: {e}"))?
            }
            None => OuterLoopConfig::default_gains(),
        });
        Ok(s)
    }

    /// Reads a scenario file.
    pub fn load(path: &Path) -> Result<Self, String> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: {e}"))?;
        Self::from_toml_in(&text, &file, path.parent())
    }

    /// The command profile flown: the scenario's, or a hold of the initial condition.
    pub fn command_profile(&self) -> CommandProfile {
        self.profile.unwrap_or_else(|| {
            CommandProfile::hold(
                self.initial.mach,
                self.initial.alt_ft,
                self.initial.heading_deg,
            )
        })
    }

    /// The outer-loop gains in use.
    pub fn outer_loop_config(&self) -> OuterLoopConfig {
        self.outer_loops
            .unwrap_or_else(OuterLoopConfig::default_gains)
    }

    /// The scenario at `path` (default: the embedded one) with the command-line overrides
    /// applied and validated.
    pub fn resolve(
        path: Option<&Path>,
        mode: Option<Mode>,
        controller: Option<&str>,
    ) -> Result<Self, String> {
        let mut s = match path {
            Some(p) => Self::load(p)?,
            None => Self::from_toml(DEFAULT_SCENARIO, DEFAULT_SCENARIO_NAME)?,
        };
        if let Some(m) = mode {
            s.mode = m;
        }
        if let Some(c) = controller {
            if !controller::registry::CONTROLLERS.contains(&c) {
                return Err(format!(
                    "--controller: unknown controller `{c}` (available: {})",
                    controller::registry::CONTROLLERS.join(", ")
                ));
            }
            s.controller = c.to_string();
        }
        Ok(s)
    }

    /// Number of bus ticks in the run.
    pub fn ticks(&self) -> u64 {
        (self.duration_s * self.rates.bus_hz as f64).round() as u64
    }

    fn validate(&self, file: &str) -> Result<(), String> {
        let bad = |field: &str, msg: String| Err(format!("{file}: {field}: {msg}"));
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return bad(
                "duration_s",
                format!(
                    "must be a positive number of seconds, got {}",
                    self.duration_s
                ),
            );
        }
        let i = &self.initial;
        for (f, v) in [
            ("initial.mach", i.mach),
            ("initial.alt_ft", i.alt_ft),
            ("initial.weight_lb", i.weight_lb),
            ("initial.heading_deg", i.heading_deg),
        ] {
            if !v.is_finite() {
                return bad(f, format!("must be a finite number, got {v}"));
            }
        }
        if i.weight_lb <= 0.0 {
            return bad(
                "initial.weight_lb",
                format!("must be positive, got {}", i.weight_lb),
            );
        }
        let r = &self.rates;
        if r.bus_hz == 0
            || r.plant_integration_hz == 0
            || !r.plant_integration_hz.is_multiple_of(r.bus_hz)
        {
            return bad(
                "rates",
                format!(
                    "plant_integration_hz ({}) must be a positive whole multiple of bus_hz ({})",
                    r.plant_integration_hz, r.bus_hz
                ),
            );
        }
        if !controller::registry::CONTROLLERS.contains(&self.controller.as_str()) {
            return bad(
                "controller",
                format!(
                    "unknown controller `{}` (available: {})",
                    self.controller,
                    controller::registry::CONTROLLERS.join(", ")
                ),
            );
        }
        if self.failsafe.deadline_periods == 0 {
            return bad("failsafe.deadline_periods", "must be at least 1".into());
        }
        if self.cpu.realtime_priority > 99 {
            return bad(
                "cpu.realtime_priority",
                format!(
                    "must be 0 (normal scheduling) or a SCHED_FIFO priority 1..=99, got {}",
                    self.cpu.realtime_priority
                ),
            );
        }
        if self.failsafe.lockstep_timeout_ms == 0 {
            return bad("failsafe.lockstep_timeout_ms", "must be at least 1".into());
        }
        if !guidance::GUIDANCE_LAWS.contains(&self.guidance.law.as_str()) {
            return bad(
                "guidance.law",
                format!(
                    "unknown guidance law `{}` (available: {})",
                    self.guidance.law,
                    guidance::GUIDANCE_LAWS.join(", ")
                ),
            );
        }
        if let Some(p) = &self.profile {
            p.validate("profile").map_err(|e| format!("{file}: {e}"))?;
        }
        self.sensors
            .validate("sensors")
            .map_err(|e| format!("{file}: {e}"))?;
        let c = &self.criteria;
        for (f, v) in [
            ("criteria.alt_overshoot_pct", c.alt_overshoot_pct),
            ("criteria.mach_overshoot_pct", c.mach_overshoot_pct),
            ("criteria.settle_s", c.settle_s),
            ("criteria.mach_error", c.mach_error),
            ("criteria.alt_error_ft", c.alt_error_ft),
            ("criteria.beta_deg", c.beta_deg),
            ("criteria.phi_deg", c.phi_deg),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(f, format!("must be zero or positive, got {v}"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scenario_parses() {
        let s = Scenario::from_toml(HOLD_SCENARIO, "hold_m6.toml").unwrap();
        assert_eq!(s.ticks(), 6000);
        assert_eq!(s.mode, Mode::Lockstep);
        let d = Scenario::from_toml(DEFAULT_SCENARIO, DEFAULT_SCENARIO_NAME).unwrap();
        assert_eq!(d.controller, "hinf-schedule");
        assert_eq!(d.command_profile().mach, 7.0);
    }

    #[test]
    fn cpu_section_defaults_and_overrides() {
        let s = Scenario::from_toml(HOLD_SCENARIO, "s.toml").unwrap();
        assert_eq!(s.cpu.affinity, CpuAffinity::Auto);
        assert_eq!(s.cpu.realtime_priority, 50);
        let text = format!("{HOLD_SCENARIO}\n[cpu]\naffinity = \"none\"\nrealtime_priority = 0\n");
        let s = Scenario::from_toml(&text, "s.toml").unwrap();
        assert_eq!(s.cpu.affinity, CpuAffinity::None);
        assert_eq!(s.cpu.realtime_priority, 0);
    }

    #[test]
    fn bad_scenarios_give_one_line_errors_naming_the_field() {
        let cases = [
            (
                HOLD_SCENARIO.replace("duration_s = 60.0\n", ""),
                "missing field `duration_s`",
            ),
            (
                HOLD_SCENARIO.replace("mach = 6.0", "mach = nan"),
                "initial.mach",
            ),
            (
                HOLD_SCENARIO.replace("\"lqr-point\"", "\"pid-magic\""),
                "unknown controller `pid-magic`",
            ),
            (
                HOLD_SCENARIO.replace("plant_integration_hz = 1000", "plant_integration_hz = 1050"),
                "rates",
            ),
            (
                HOLD_SCENARIO.replace("heading_deg = 0.0", "heading_deg = 0.0\nwind = 3"),
                "unknown field `wind`",
            ),
            (
                HOLD_SCENARIO.replace("\"lockstep\"", "\"turbo\""),
                "unknown variant `turbo`",
            ),
            (
                format!("{HOLD_SCENARIO}\n[cpu]\nrealtime_priority = 120\n"),
                "cpu.realtime_priority",
            ),
            (
                format!("{HOLD_SCENARIO}\n[cpu]\naffinity = \"fastest\"\n"),
                "unknown variant `fastest`",
            ),
        ];
        for (text, needle) in cases {
            let e = Scenario::from_toml(&text, "s.toml").unwrap_err();
            assert!(e.starts_with("s.toml: ") && e.contains(needle), "{e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }
}
