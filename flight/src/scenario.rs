//! Scenario files (`configs/scenarios/*.toml`): what to fly, with which controller, at
//! which rates, in which mode. Every problem is a [`ConfigError`] naming the file and the
//! field. A parsed scenario writes itself back resolved ([`Scenario::resolved_toml`]:
//! command-line overrides applied, every path absolute), which is what a run folder keeps
//! and every process of the set reads.

use ghv_config::{ConfigError, FieldError, ParamCtx};
use guidance::CommandProfile;
use plant::sensors::SensorConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use bus_schema::process::Mode;

/// Embedded default scenario (`configs/scenarios/climb_m5_m7.toml`).
pub const DEFAULT_SCENARIO: &str = include_str!("../../configs/scenarios/climb_m5_m7.toml");
/// The LQR hold at Mach 6, 80,000 ft (`configs/scenarios/hold_m6.toml`): the runtime's tests.
pub const HOLD_SCENARIO: &str = include_str!("../../configs/scenarios/hold_m6.toml");
/// Metadata key of a log's resolved scenario text ([`Scenario::resolved_toml`]): the
/// scenario a recorded flight flew, which `ghv report` judges it against.
pub const SCENARIO_TOML_KEY: &str = "scenario_toml";
/// How errors name the embedded default scenario.
pub const DEFAULT_SCENARIO_NAME: &str = "<embedded climb_m5_m7.toml>";

/// Longest flight, simulated s.
pub const MAX_DURATION_S: f64 = 100_000.0;
/// Highest bus rate, Hz.
pub const MAX_BUS_HZ: u32 = 1000;
/// Highest plant integration rate, Hz.
pub const MAX_PLANT_HZ: u32 = 100_000;
/// Most bus ticks of one flight (`duration_s` x `bus_hz`): what the histories are sized for.
pub const MAX_TICKS: u64 = 10_000_000;
/// Longest lockstep wait for one tick's command, ms (10 minutes).
pub const MAX_LOCKSTEP_TIMEOUT_MS: u64 = 600_000;

pub use crate::failsafe::FailsafePolicy;

/// Where the processes run (`[cpu] affinity`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CpuAffinity {
    /// Plant, controller and guidance share one CPU, the recorder another.
    #[default]
    Auto,
    /// Leave placement to the OS scheduler.
    None,
}

/// The `[cpu]` section.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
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
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// Bus (controller, guidance, publication) rate, Hz.
    pub bus_hz: u32,
    /// Plant integration rate, Hz (a whole multiple of the bus rate).
    pub plant_integration_hz: u32,
}

/// Initial straight-and-level trim condition.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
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
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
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

/// An external process in a slot (`kind = "process"`): started by the launcher in place of
/// `ghv-node ROLE`, supervised like it; it speaks the bus contract (bus-schema/README.md).
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessSpec {
    /// Program and arguments.
    pub command: Vec<String>,
    /// Working folder (absolute, or relative to where `ghv run` was started).
    pub cwd: Option<PathBuf>,
    /// Extra environment variables, on top of the `GHV_*` ones the launcher sets.
    pub env: BTreeMap<String, String>,
}

impl ProcessSpec {
    /// One line for logs, e.g. `process python3 controller.py`.
    pub fn describe(&self) -> String {
        format!("process `{}`", self.command.join(" "))
    }

    /// Its slot table, `kind = "process"` included, the working folder absolute.
    pub fn params(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("kind".into(), "process".into());
        t.insert(
            "command".into(),
            toml::Value::Array(self.command.iter().map(|a| a.as_str().into()).collect()),
        );
        if let Some(d) = &self.cwd {
            let abs = std::path::absolute(d).unwrap_or_else(|_| d.clone());
            t.insert("cwd".into(), abs.display().to_string().into());
        }
        if !self.env.is_empty() {
            t.insert(
                "env".into(),
                toml::Value::Table(
                    self.env
                        .iter()
                        .map(|(k, v)| (k.clone(), v.as_str().into()))
                        .collect(),
                ),
            );
        }
        t
    }
}

/// What a configured kind of any slot tells about itself (controller and guidance specs).
pub trait Configured {
    /// The kind's name.
    fn kind(&self) -> &'static str;
    /// One line for logs and the report.
    fn describe(&self) -> String;
    /// The slot's table that configures it again, paths absolute.
    fn params(&self) -> toml::Table;
}

impl Configured for dyn controller::spec::Spec {
    fn kind(&self) -> &'static str {
        controller::spec::Spec::kind(self)
    }
    fn describe(&self) -> String {
        controller::spec::Spec::describe(self)
    }
    fn params(&self) -> toml::Table {
        controller::spec::Spec::params(self)
    }
}

impl Configured for dyn guidance::registry::Spec {
    fn kind(&self) -> &'static str {
        guidance::registry::Spec::kind(self)
    }
    fn describe(&self) -> String {
        guidance::registry::Spec::describe(self)
    }
    fn params(&self) -> toml::Table {
        guidance::registry::Spec::params(self)
    }
}

/// What flies in a slot (`[controller]`, `[backup_controller]`, `[guidance]`): a kind of
/// the slot's registry, hosted by `ghv-node` (or the in-process runner), or an external
/// process.
#[derive(Debug)]
pub enum SlotSpec<S: ?Sized> {
    /// A kind of the registry.
    Builtin(Arc<S>),
    /// An external process.
    Process(ProcessSpec),
}

impl<S: ?Sized> Clone for SlotSpec<S> {
    fn clone(&self) -> Self {
        match self {
            SlotSpec::Builtin(s) => SlotSpec::Builtin(s.clone()),
            SlotSpec::Process(p) => SlotSpec::Process(p.clone()),
        }
    }
}

/// The controller slots' contents.
pub type ControllerSlot = SlotSpec<dyn controller::spec::Spec>;
/// The guidance slot's content.
pub type GuidanceSlot = SlotSpec<dyn guidance::registry::Spec>;

/// A slot holding an external process cannot be flown in one process.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the {section} is an external {what}; only the launcher (`ghv run` without --in-process) starts it")]
pub struct ExternalSlot {
    /// The slot (`controller`, `backup controller`, `guidance`).
    pub section: &'static str,
    /// The process, described.
    pub what: String,
}

impl<S: ?Sized + Configured> SlotSpec<S> {
    /// The kind's name (`process` for an external one).
    pub fn kind(&self) -> &str {
        match self {
            SlotSpec::Builtin(s) => s.kind(),
            SlotSpec::Process(_) => "process",
        }
    }

    /// One line for logs and the report.
    pub fn describe(&self) -> String {
        match self {
            SlotSpec::Builtin(s) => s.describe(),
            SlotSpec::Process(p) => p.describe(),
        }
    }

    /// The slot's resolved table (`kind` included, paths absolute).
    pub fn params(&self) -> toml::Table {
        match self {
            SlotSpec::Builtin(s) => s.params(),
            SlotSpec::Process(p) => p.params(),
        }
    }

    /// The external process, if the slot holds one.
    pub fn process(&self) -> Option<&ProcessSpec> {
        match self {
            SlotSpec::Process(p) => Some(p),
            SlotSpec::Builtin(_) => None,
        }
    }

    /// The registry kind, or why the slot (`section`, as messages name it) cannot be hosted
    /// here.
    pub fn builtin(&self, section: &'static str) -> Result<&Arc<S>, ExternalSlot> {
        match self {
            SlotSpec::Builtin(s) => Ok(s),
            SlotSpec::Process(p) => Err(ExternalSlot {
                section,
                what: p.describe(),
            }),
        }
    }
}

/// Parses `kind = "process"` parameters of a slot (`command`, `cwd`, `env`).
fn process_spec(t: &toml::Table, ctx: &ParamCtx) -> Result<ProcessSpec, ConfigError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct P {
        command: Vec<String>,
        #[serde(default)]
        cwd: Option<PathBuf>,
        #[serde(default)]
        env: BTreeMap<String, String>,
    }
    let p: P = ctx.parse(t)?;
    if p.command.is_empty() || p.command[0].is_empty() {
        return Err(ctx.err(
            "command",
            "must name a program: command = [\"prog\", \"arg\", ...]",
        ));
    }
    if let Some(k) = p.env.keys().find(|k| k.starts_with("GHV_")) {
        return Err(ctx.err(
            "env",
            format!("`{k}`: GHV_* variables are set by the launcher"),
        ));
    }
    Ok(ProcessSpec {
        command: p.command,
        cwd: p.cwd.map(|c| ctx.path(&c)),
        env: p.env,
    })
}

/// Configures a slot from its table (or the short form `slot = "KIND"`): a process, or a
/// kind of `reg`. `alias` is an old name of the `kind` key (`law` in `[guidance]`).
fn slot<S: ?Sized>(
    v: &toml::Value,
    ctx: &ParamCtx,
    reg: &ghv_config::Registry<S>,
    guidance: bool,
) -> Result<SlotSpec<S>, ConfigError> {
    // The guidance's kind had the name `law`, and a table without one holds the outer loops.
    let alias = guidance.then_some("law");
    let mut t = match v {
        toml::Value::String(name) => {
            let mut t = toml::Table::new();
            t.insert("kind".into(), toml::Value::String(name.clone()));
            t
        }
        toml::Value::Table(t) => t.clone(),
        other => {
            return Err(ctx.err(
                "",
                format!(
                    "must be a table with a `kind` (e.g. [{}] kind = \"{}\"), got {other}",
                    ctx.section,
                    reg.names().first().copied().unwrap_or("process")
                ),
            ))
        }
    };
    if let Some(a) = alias {
        if let Some(k) = t.remove(a) {
            if t.contains_key("kind") {
                return Err(ctx.err(a, "give `kind` or its old name, not both"));
            }
            t.insert("kind".into(), k);
        }
    }
    if guidance && !t.contains_key("kind") {
        t.insert("kind".into(), guidance::registry::OUTER_LOOPS.name.into());
    }
    if t.get("kind").and_then(|k| k.as_str()) == Some("process") {
        return Ok(SlotSpec::Process(process_spec(&t, ctx)?));
    }
    let extra: &[&str] = if guidance { &["process"] } else { &[] };
    reg.configure(&t, ctx, extra).map(SlotSpec::Builtin)
}

/// Whether the launcher restarts a controller process that crashed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// A crashed controller stays down.
    #[default]
    Never,
    /// A controller that exits with a failure or a signal during the flight is started
    /// again (up to `restart_limit` times); it rejoins as the standby.
    OnFailure,
}

/// The `[switching]` section: what makes a controller unhealthy, and restarts.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Switching {
    /// A clamped gain schedule (the flight left its envelope) is unhealthy.
    pub schedule_clamped: bool,
    /// Saturation for longer than this is unhealthy, s (0: never).
    pub saturation_s: f64,
    /// Restart policy of crashed controller processes.
    pub restart: RestartPolicy,
    /// Restarts allowed per controller slot.
    pub restart_limit: u32,
}

impl Default for Switching {
    fn default() -> Self {
        Self {
            schedule_clamped: false,
            saturation_s: 0.0,
            restart: RestartPolicy::Never,
            restart_limit: 1,
        }
    }
}

impl Switching {
    /// The arbiter's health policy.
    pub fn health(&self) -> crate::arbiter::HealthPolicy {
        crate::arbiter::HealthPolicy {
            schedule_clamped: self.schedule_clamped,
            saturation_s: self.saturation_s,
        }
    }
}

/// Pass criteria of the report (issue 7 defaults), overridable per scenario.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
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
    /// Faults (severity error or worse: a peer lost, a process died) the run may raise.
    pub max_faults: u32,
    /// Seconds the run may fly on the failsafe (no controller's command applied).
    pub max_failsafe_s: f64,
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
            max_faults: 0,
            max_failsafe_s: 0.0,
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
    /// The `[controller]` table as written (or the legacy `controller = "NAME"`).
    #[serde(rename = "controller")]
    controller_table: toml::Value,
    /// The configured controller slot (from `controller_table`, or `--controller`).
    #[serde(skip)]
    slot: Option<ControllerSlot>,
    /// The `[backup_controller]` table: the hot standby (any kind of the slot).
    #[serde(default, rename = "backup_controller")]
    backup_table: Option<toml::Value>,
    /// The configured standby slot.
    #[serde(skip)]
    backup: Option<ControllerSlot>,
    /// When the arbiter switches, and whether crashed controllers are restarted.
    #[serde(default)]
    pub switching: Switching,
    /// Scheduled switches (`[[events]] t_s, switch_to`).
    #[serde(default)]
    pub events: Vec<crate::arbiter::Event>,
    /// Rates.
    pub rates: Rates,
    /// Initial condition.
    pub initial: Initial,
    /// Supervision.
    pub failsafe: Failsafe,
    /// The `[guidance]` table as written (absent: the outer loops with their default gains).
    #[serde(default, rename = "guidance")]
    guidance_table: Option<toml::Value>,
    /// The configured guidance slot.
    #[serde(skip)]
    guidance: Option<GuidanceSlot>,
    /// Command profile (default: hold the initial condition).
    #[serde(default)]
    pub profile: Option<CommandProfile>,
    /// Sensor noise and output disturbances (default: none).
    #[serde(default)]
    pub sensors: SensorConfig,
    /// Pass criteria of the report.
    #[serde(default)]
    pub criteria: Criteria,
    /// Plant dispersions (aerodynamics, mass, propulsion, atmosphere, actuators) the plant
    /// flies with; default: none (a Monte Carlo campaign writes one per run).
    #[serde(default)]
    pub dispersion: plant::dispersion::Dispersion,
    /// Process placement.
    #[serde(default)]
    pub cpu: CpuSection,
}

impl Scenario {
    /// Parses and validates scenario text; `file` names it in errors, and relative paths
    /// are read from the current folder.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, ConfigError> {
        Self::from_toml_in(text, file, None)
    }

    /// As [`Self::from_toml`], with relative paths read from `base` (the scenario's folder).
    pub fn from_toml_in(text: &str, file: &str, base: Option<&Path>) -> Result<Self, ConfigError> {
        Self::from_toml_with(text, file, base, &controller::registry::builtin())
    }

    /// As [`Self::from_toml_in`], with the controller kinds of `reg` (a registry extended
    /// with a user's own kinds).
    pub fn from_toml_with(
        text: &str,
        file: &str,
        base: Option<&Path>,
        reg: &controller::spec::Registry,
    ) -> Result<Self, ConfigError> {
        let mut s: Scenario = ghv_config::parse_toml(text, file)?;
        s.validate(file)?;
        let ctx = |section| ParamCtx {
            file,
            base,
            section,
        };
        s.slot = Some(slot(&s.controller_table, &ctx("controller"), reg, false)?);
        if let Some(t) = &s.backup_table {
            s.backup = Some(slot(t, &ctx("backup_controller"), reg, false)?);
        }
        s.validate_switching(file)?;
        let g = s
            .guidance_table
            .clone()
            .unwrap_or_else(|| toml::Value::Table(toml::Table::new()));
        s.guidance = Some(slot(
            &g,
            &ctx("guidance"),
            &guidance::registry::builtin(),
            true,
        )?);
        Ok(s)
    }

    /// Reads a scenario file; relative paths in it are read from its folder.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = ghv_config::read_text(path).map_err(|e| {
            ConfigError::file(&file, e.strip_prefix(&format!("{file}: ")).unwrap_or(&e))
        })?;
        // Absolute, so that what the scenario names stays found from another folder.
        let base = path
            .parent()
            .map(|d| {
                if d.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    d
                }
            })
            .map(|d| std::path::absolute(d).unwrap_or_else(|_| d.to_path_buf()));
        Self::from_toml_in(&text, &file, base.as_deref())
    }

    /// The scenario written back resolved: every section as it is now (a nominal twin
    /// without its `[sensors]` writes none), the slots as configured (command-line
    /// overrides applied, every path absolute). Parsed again, from any folder, it is the
    /// same scenario.
    pub fn resolved_toml(&self) -> String {
        #[derive(Serialize)]
        struct Resolved<'a> {
            name: &'a str,
            duration_s: f64,
            mode: Mode,
            controller: toml::Table,
            #[serde(skip_serializing_if = "Option::is_none")]
            backup_controller: Option<toml::Table>,
            guidance: toml::Table,
            rates: &'a Rates,
            initial: &'a Initial,
            failsafe: &'a Failsafe,
            switching: &'a Switching,
            #[serde(skip_serializing_if = "<[_]>::is_empty")]
            events: &'a [crate::arbiter::Event],
            #[serde(skip_serializing_if = "Option::is_none")]
            profile: Option<&'a CommandProfile>,
            sensors: &'a SensorConfig,
            criteria: &'a Criteria,
            dispersion: &'a plant::dispersion::Dispersion,
            cpu: &'a CpuSection,
        }
        toml::to_string(&Resolved {
            name: &self.name,
            duration_s: self.duration_s,
            mode: self.mode,
            controller: self.controller().params(),
            backup_controller: self.backup().map(SlotSpec::params),
            guidance: self.guidance().params(),
            rates: &self.rates,
            initial: &self.initial,
            failsafe: &self.failsafe,
            switching: &self.switching,
            events: &self.events,
            profile: self.profile.as_ref(),
            sensors: &self.sensors,
            criteria: &self.criteria,
            dispersion: &self.dispersion,
            cpu: &self.cpu,
        })
        .expect("a scenario's sections serialize to TOML")
    }

    /// What flies in the controller slot.
    pub fn controller(&self) -> &ControllerSlot {
        self.slot
            .as_ref()
            .expect("a parsed scenario has a configured controller slot")
    }

    /// The controller kind's name.
    pub fn controller_name(&self) -> &str {
        self.controller().kind()
    }

    /// The hot standby, if the scenario names one.
    pub fn backup(&self) -> Option<&ControllerSlot> {
        self.backup.as_ref()
    }

    /// What flies in the guidance slot.
    pub fn guidance(&self) -> &GuidanceSlot {
        self.guidance
            .as_ref()
            .expect("a parsed scenario has a configured guidance slot")
    }

    /// The guidance as an external process, if `[guidance] kind = "process"`.
    pub fn guidance_process(&self) -> Option<&ProcessSpec> {
        self.guidance().process()
    }

    /// Whether any slot holds an external process (only the launcher can fly it).
    pub fn has_process_slot(&self) -> bool {
        self.controller().process().is_some()
            || self.backup().is_some_and(|b| b.process().is_some())
            || self.guidance_process().is_some()
    }

    fn validate_switching(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, msg: String| Err(ConfigError::new(file, field, msg));
        let sw = &self.switching;
        if !(sw.saturation_s.is_finite() && (0.0..=MAX_DURATION_S).contains(&sw.saturation_s)) {
            return bad(
                "switching.saturation_s",
                format!(
                    "must be zero (off) or a positive number of seconds, got {}",
                    sw.saturation_s
                ),
            );
        }
        if sw.restart_limit > 100 {
            return bad(
                "switching.restart_limit",
                format!("must be at most 100, got {}", sw.restart_limit),
            );
        }
        for (i, e) in self.events.iter().enumerate() {
            if self.backup.is_none() {
                return bad(
                    &format!("events[{i}]"),
                    "a switch needs a [backup_controller]".into(),
                );
            }
            if !(e.t_s.is_finite() && e.t_s >= 0.0 && e.t_s <= self.duration_s) {
                return bad(
                    &format!("events[{i}].t_s"),
                    format!(
                        "must be within the flight, 0..={} s, got {}",
                        self.duration_s, e.t_s
                    ),
                );
            }
        }
        Ok(())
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

    /// The scenario at `path` (default: the embedded one) with the command-line overrides
    /// applied and validated.
    pub fn resolve(
        path: Option<&Path>,
        mode: Option<Mode>,
        controller: Option<&str>,
    ) -> Result<Self, ConfigError> {
        let mut s = match path {
            Some(p) => Self::load(p)?,
            None => Self::from_toml(DEFAULT_SCENARIO, DEFAULT_SCENARIO_NAME)?,
        };
        if let Some(m) = mode {
            s.mode = m;
        }
        if let Some(c) = controller {
            s.slot = Some(ControllerSlot::Builtin(
                controller::registry::builtin().configure_default(c, "--controller")?,
            ));
        }
        Ok(s)
    }

    /// Number of bus ticks in the run.
    pub fn ticks(&self) -> u64 {
        (self.duration_s * self.rates.bus_hz as f64).round() as u64
    }

    fn validate(&self, file: &str) -> Result<(), ConfigError> {
        use plant::ranges::{check, check_condition};
        let at = |e: FieldError| e.in_file(file);
        let bad = |field: &str, msg: String| Err(ConfigError::new(file, field, msg));
        if self.name.trim().is_empty()
            || self.name.len() > 200
            || self.name.chars().any(char::is_control)
        {
            return bad("name", "must be 1 to 200 printable characters".into());
        }
        check(
            "duration_s",
            self.duration_s,
            0.0,
            MAX_DURATION_S,
            true,
            "s",
        )
        .map_err(at)?;
        let i = &self.initial;
        check_condition(
            ["initial.mach", "initial.alt_ft", "initial.weight_lb"],
            i.mach,
            i.alt_ft,
            i.weight_lb,
        )
        .map_err(at)?;
        check(
            "initial.heading_deg",
            i.heading_deg,
            -360.0,
            360.0,
            false,
            "deg",
        )
        .map_err(at)?;
        self.validate_rates(file)?;
        self.validate_failsafe(file)?;
        if let Some(p) = &self.profile {
            p.validate("profile").map_err(at)?;
        }
        self.sensors.validate("sensors").map_err(at)?;
        self.dispersion.validate("dispersion").map_err(at)?;
        self.validate_criteria(file)
    }

    fn validate_rates(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, msg: String| Err(ConfigError::new(file, field, msg));
        let r = &self.rates;
        if !(1..=MAX_BUS_HZ).contains(&r.bus_hz) {
            return bad(
                "rates.bus_hz",
                format!("= {}: must be in [1, {MAX_BUS_HZ}] Hz", r.bus_hz),
            );
        }
        if !(1..=MAX_PLANT_HZ).contains(&r.plant_integration_hz)
            || !r.plant_integration_hz.is_multiple_of(r.bus_hz)
        {
            return bad(
                "rates",
                format!(
                    "plant_integration_hz ({}) must be a whole multiple of bus_hz ({}) in [1, {MAX_PLANT_HZ}] Hz",
                    r.plant_integration_hz, r.bus_hz
                ),
            );
        }
        let ticks = self.duration_s * r.bus_hz as f64;
        if self.ticks() == 0 {
            return bad(
                "duration_s",
                format!(
                    "{} s is shorter than one bus period ({} s at {} Hz): the flight would have no tick",
                    plant::ranges::show(self.duration_s),
                    plant::ranges::show(1.0 / f64::from(r.bus_hz)),
                    r.bus_hz
                ),
            );
        }
        if ticks > MAX_TICKS as f64 {
            return bad(
                "duration_s",
                format!(
                    "{} s at {} Hz is {} bus ticks, more than the {MAX_TICKS} a flight may have",
                    plant::ranges::show(self.duration_s),
                    r.bus_hz,
                    plant::ranges::show(ticks.round())
                ),
            );
        }
        Ok(())
    }

    fn validate_failsafe(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, msg: String| Err(ConfigError::new(file, field, msg));
        let f = &self.failsafe;
        if !(1..=10_000).contains(&f.deadline_periods) {
            return bad(
                "failsafe.deadline_periods",
                format!(
                    "= {}: must be in [1, 10000] bus periods",
                    f.deadline_periods
                ),
            );
        }
        if !(1..=MAX_LOCKSTEP_TIMEOUT_MS).contains(&f.lockstep_timeout_ms) {
            return bad(
                "failsafe.lockstep_timeout_ms",
                format!(
                    "= {}: must be in [1, {MAX_LOCKSTEP_TIMEOUT_MS}] ms",
                    f.lockstep_timeout_ms
                ),
            );
        }
        if f.recover_periods > 1_000_000 {
            return bad(
                "failsafe.recover_periods",
                format!(
                    "= {}: must be in [0, 1000000] bus periods (0: latch)",
                    f.recover_periods
                ),
            );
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
        Ok(())
    }

    fn validate_criteria(&self, file: &str) -> Result<(), ConfigError> {
        use plant::ranges::check;
        let at = |e: FieldError| e.in_file(file);
        let c = &self.criteria;
        for (f, v, hi, unit) in [
            (
                "criteria.alt_overshoot_pct",
                c.alt_overshoot_pct,
                1000.0,
                "%",
            ),
            (
                "criteria.mach_overshoot_pct",
                c.mach_overshoot_pct,
                1000.0,
                "%",
            ),
            ("criteria.settle_s", c.settle_s, MAX_DURATION_S, "s"),
            ("criteria.mach_error", c.mach_error, 10.0, ""),
            ("criteria.alt_error_ft", c.alt_error_ft, 100_000.0, "ft"),
            ("criteria.beta_deg", c.beta_deg, 90.0, "deg"),
            ("criteria.phi_deg", c.phi_deg, 180.0, "deg"),
            (
                "criteria.max_failsafe_s",
                c.max_failsafe_s,
                MAX_DURATION_S,
                "s",
            ),
        ] {
            check(f, v, 0.0, hi, false, unit).map_err(at)?;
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
        assert_eq!(d.controller_name(), "hinf-schedule");
        assert_eq!(d.command_profile().mach, 7.0);
    }

    #[test]
    fn the_resolved_scenario_is_the_same_scenario_from_any_folder() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/scenarios");
        let mut n = 0;
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let s = Scenario::load(&p).unwrap();
            let text = s.resolved_toml();
            // Read back in another folder: every path in it is absolute.
            let back =
                Scenario::from_toml_in(&text, "resolved.toml", Some(Path::new("/"))).unwrap();
            assert_eq!(back.resolved_toml(), text, "{}", p.display());
            assert_eq!(back.ticks(), s.ticks());
            assert_eq!(back.controller().describe(), s.controller().describe());
            n += 1;
        }
        assert!(n >= 6, "{n} scenarios");
        // A changed section is written as it is now, an override too.
        let mut s = Scenario::resolve(
            Some(Path::new(&format!("{dir}/climb_m5_m7_disturbed.toml"))),
            Some(Mode::Realtime),
            Some("lqr-point"),
        )
        .unwrap();
        assert!(s.sensors.is_active());
        s.sensors = Default::default();
        let back = Scenario::from_toml(&s.resolved_toml(), "r.toml").unwrap();
        assert!(!back.sensors.is_active());
        assert_eq!(back.mode, Mode::Realtime);
        assert_eq!(back.controller_name(), "lqr-point");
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
                "controller.kind: unknown controller `pid-magic`",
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
            (
                format!("{HOLD_SCENARIO}\n[dispersion.aero]\nlfit = 1.1\n"),
                "unknown field `lfit`",
            ),
            (
                format!("{HOLD_SCENARIO}\n[dispersion.actuator]\ndelay_s = 2.0\n"),
                "dispersion.actuator.delay_s: must be within",
            ),
            // Issue 16, item 7: absurd values are refused with the field and its range.
            (
                HOLD_SCENARIO.replace("duration_s = 60.0", "duration_s = 1e308"),
                "duration_s = 1e308: must be finite and in (0, 100000] s",
            ),
            (
                HOLD_SCENARIO.replace("duration_s = 60.0", "duration_s = 1e12"),
                "duration_s = 1e12",
            ),
            (
                HOLD_SCENARIO
                    .replace("duration_s = 60.0", "duration_s = 100000.0")
                    .replace("bus_hz = 100", "bus_hz = 1000")
                    .replace("plant_integration_hz = 1000", "plant_integration_hz = 2000"),
                "more than the 10000000 a flight may have",
            ),
            (
                HOLD_SCENARIO.replace("alt_ft = 80000.0", "alt_ft = -50000.0"),
                "initial.alt_ft = -50000: must be finite and in [0, 200000] ft",
            ),
            (
                format!(
                    "{HOLD_SCENARIO}lockstep_timeout_ms = 9200000000000000000\n"
                ),
                "failsafe.lockstep_timeout_ms",
            ),
            (
                format!("{HOLD_SCENARIO}\n[sensors.channels.q_dps]\nnoise = 1e308\n"),
                "sensors.channels.q_dps.noise = 1e308: must be finite and in [0, 360] deg/s",
            ),
            (
                format!(
                    "{HOLD_SCENARIO}\n[profile]\nstart_s = 0.0\nmach = 6.0\nmach_duration_s = 1.0\nalt_ft = -50000.0\nalt_duration_s = 1.0\n"
                ),
                "profile.alt_ft = -50000",
            ),
            (
                format!("{HOLD_SCENARIO}\n[criteria]\nsettle_s = inf\n"),
                "criteria.settle_s = inf",
            ),
            (
                HOLD_SCENARIO.replace("bus_hz = 100", "bus_hz = 100000"),
                "rates.bus_hz",
            ),
            (
                format!("{HOLD_SCENARIO}\n[sensors]\nphi_deg = {{ noise = 0.1 }}\n"),
                "unknown field `phi_deg`",
            ),
        ];
        for (text, needle) in cases {
            let e = Scenario::from_toml(&text, "s.toml").unwrap_err();
            assert_eq!(e.file, "s.toml");
            let e = e.to_string();
            assert!(e.starts_with("s.toml: ") && e.contains(needle), "{e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }
}
