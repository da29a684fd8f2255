//! The process contract: the roles of the process set and the environment the launcher
//! hands every process it starts (`ghv-node ROLE` and a scenario's `kind = "process"`
//! alike). [`ProcessEnv::vars`] is what the launcher sets, [`ProcessEnv::from_lookup`]
//! what `ghv-node`, the native Python helper and (through the generated bindings) the
//! pure-Python helper read; the README's "External processes" table is rendered from
//! [`ENV`], and a test fails when the three disagree.

use crate::services::{
    ServiceSpec, ARBITRATION, CONTROLLER_STATUS, CONTROLLER_STATUS_BACKUP, FAULT, GUIDANCE_CMD,
    HEARTBEAT, INNER_REF, LOG, MEASUREMENT, PLANT_STATE, SURFACE_CMD, SURFACE_CMD_BACKUP,
};
use crate::{role, SCHEMA_VERSION};
use std::path::PathBuf;

/// How a flight is clocked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The plant waits for the command of each tick: deterministic, as fast as possible.
    Lockstep,
    /// Every loop on absolute wall-clock deadlines.
    Realtime,
}

impl Mode {
    /// `lockstep` or `realtime`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }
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

/// A role of the process set: one process each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Role {
    /// The plant: integrates the vehicle, owns the clock, applies the failsafe.
    Plant,
    /// The primary controller (`[controller]`).
    Controller,
    /// The hot standby controller (`[backup_controller]`).
    Backup,
    /// The guidance (`[guidance]`).
    Guidance,
    /// The recorder: every topic to MCAP.
    Recorder,
}

impl Role {
    /// Every role, in the launcher's start order's reverse (the plant starts last).
    pub const ALL: [Role; 5] = [
        Role::Plant,
        Role::Controller,
        Role::Backup,
        Role::Guidance,
        Role::Recorder,
    ];

    /// Its name as the launcher, `ghv-node` and the logs spell it.
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Controller => "controller",
            Role::Backup => "backup",
            Role::Guidance => "guidance",
            Role::Recorder => "recorder",
        }
    }

    /// How messages name it (`backup controller` for the standby).
    pub fn label(self) -> &'static str {
        match self {
            Role::Backup => "backup controller",
            r => r.name(),
        }
    }

    /// The role of a name ([`Role::name`]).
    pub fn from_name(s: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.name() == s)
    }

    /// The role code its heartbeats and faults carry ([`crate::role`]).
    pub fn code(self) -> u64 {
        match self {
            Role::Plant => role::PLANT,
            Role::Controller => role::CONTROLLER,
            Role::Backup => role::CONTROLLER_BACKUP,
            Role::Guidance => role::GUIDANCE,
            Role::Recorder => role::RECORDER,
        }
    }

    /// The role of a heartbeat's role code.
    pub fn from_code(c: u64) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.code() == c)
    }

    /// `GHV_ROLE`: `controller` for both controller slots, else the role's name.
    pub fn env_role(self) -> &'static str {
        match self {
            Role::Backup => "controller",
            r => r.name(),
        }
    }

    /// `GHV_SLOT` of a controller: `primary` or `backup`.
    pub fn slot(self) -> Option<&'static str> {
        match self {
            Role::Controller => Some("primary"),
            Role::Backup => Some("backup"),
            _ => None,
        }
    }

    /// Whether it is one of the two controller slots.
    pub fn is_controller(self) -> bool {
        self.slot().is_some()
    }

    /// The service its `SurfaceCommand`s go on (controllers only).
    pub fn command_service(self) -> Option<ServiceSpec> {
        match self {
            Role::Controller => Some(SURFACE_CMD),
            Role::Backup => Some(SURFACE_CMD_BACKUP),
            _ => None,
        }
    }

    /// The service its `ControllerStatus` goes on (controllers only).
    pub fn status_service(self) -> Option<ServiceSpec> {
        match self {
            Role::Controller => Some(CONTROLLER_STATUS),
            Role::Backup => Some(CONTROLLER_STATUS_BACKUP),
            _ => None,
        }
    }

    /// The services a process of this role may read: what a bridge carries to it when it
    /// flies on another host (an external process may read any of them).
    pub fn reads(self) -> &'static [ServiceSpec] {
        match self {
            Role::Controller | Role::Backup => &[
                MEASUREMENT,
                INNER_REF,
                GUIDANCE_CMD,
                PLANT_STATE,
                ARBITRATION,
            ],
            Role::Guidance => &[MEASUREMENT, PLANT_STATE],
            // The plant and the recorder stay with the simulation host.
            Role::Plant | Role::Recorder => &[],
        }
    }

    /// The services a process of this role writes: its own topics, then its heartbeats,
    /// faults and log lines (a bridge carries those of this role only).
    pub fn writes(self) -> Vec<ServiceSpec> {
        let own: Vec<ServiceSpec> = match self {
            Role::Controller | Role::Backup => self
                .command_service()
                .into_iter()
                .chain(self.status_service())
                .collect(),
            Role::Guidance => vec![GUIDANCE_CMD, INNER_REF],
            Role::Plant | Role::Recorder => Vec::new(),
        };
        own.into_iter().chain([HEARTBEAT, FAULT, LOG]).collect()
    }

    /// Whether this role may fly on another host (`ghv run --remote ROLE`): the
    /// controllers and the guidance. The plant owns the clock and the recorder the log the
    /// report reads, so both stay on the simulation host.
    pub fn may_be_remote(self) -> bool {
        !self.reads().is_empty()
    }
}

/// Which roles a variable is set for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Applies {
    /// Every process the launcher starts.
    Every,
    /// The two controller slots only.
    Controllers,
}

impl Applies {
    /// Whether `r` gets the variable.
    pub fn to(self, r: Role) -> bool {
        match self {
            Applies::Every => true,
            Applies::Controllers => r.is_controller(),
        }
    }

    /// As the README's table says it.
    pub fn describe(self) -> &'static str {
        match self {
            Applies::Every => "every process",
            Applies::Controllers => "controllers",
        }
    }
}

/// One variable of the contract.
#[derive(Debug, Clone, Copy)]
pub struct EnvVar {
    /// Its name.
    pub name: &'static str,
    /// Who gets it.
    pub applies: Applies,
    /// What it holds.
    pub meaning: &'static str,
}

/// Every variable of the contract, in the README's order.
pub const ENV: &[EnvVar] = &[
    EnvVar {
        name: "GHV_ROLE",
        applies: Applies::Every,
        meaning: "`controller` (either controller slot), `guidance`, `plant` or `recorder`",
    },
    EnvVar {
        name: "GHV_ROLE_CODE",
        applies: Applies::Every,
        meaning: "the role code its heartbeats and faults carry (`role::CONTROLLER`, `role::CONTROLLER_BACKUP`, `role::GUIDANCE`, ...)",
    },
    EnvVar {
        name: "GHV_SLOT",
        applies: Applies::Controllers,
        meaning: "`primary` (`[controller]`) or `backup` (`[backup_controller]`, the hot standby)",
    },
    EnvVar {
        name: "GHV_COMMAND_TOPIC",
        applies: Applies::Controllers,
        meaning: "the topic of its `SurfaceCommand`s (`surface_cmd`, or `surface_cmd_backup` for the standby)",
    },
    EnvVar {
        name: "GHV_STATUS_TOPIC",
        applies: Applies::Controllers,
        meaning: "the topic of its `ControllerStatus` (`controller_status`, or `controller_status_backup`)",
    },
    EnvVar {
        name: "GHV_PREFIX",
        applies: Applies::Every,
        meaning: "service-name prefix of the run",
    },
    EnvVar {
        name: "GHV_MODE",
        applies: Applies::Every,
        meaning: "`lockstep` or `realtime`",
    },
    EnvVar {
        name: "GHV_BUS_HZ",
        applies: Applies::Every,
        meaning: "bus rate, Hz (period `10^9 / GHV_BUS_HZ` ns)",
    },
    EnvVar {
        name: "GHV_PLANT_INTEGRATION_HZ",
        applies: Applies::Every,
        meaning: "the plant's integration rate, Hz",
    },
    EnvVar {
        name: "GHV_TICKS",
        applies: Applies::Every,
        meaning: "ticks to answer: `0 .. GHV_TICKS - 1`",
    },
    EnvVar {
        name: "GHV_DURATION_S",
        applies: Applies::Every,
        meaning: "simulated duration, s",
    },
    EnvVar {
        name: "GHV_SCENARIO",
        applies: Applies::Every,
        meaning: "absolute path of the resolved scenario flown (TOML; command-line overrides applied, paths absolute)",
    },
    EnvVar {
        name: "GHV_OUT",
        applies: Applies::Every,
        meaning: "absolute path of the run's output folder",
    },
    EnvVar {
        name: "GHV_SCHEMA_VERSION",
        applies: Applies::Every,
        meaning: "the bus schema version the runtime speaks",
    },
    EnvVar {
        name: "GHV_LOCKSTEP_TIMEOUT_MS",
        applies: Applies::Every,
        meaning: "the plant's wait for a command in lockstep, ms",
    },
    EnvVar {
        name: "GHV_DEADLINE_PERIODS",
        applies: Applies::Every,
        meaning: "real time: periods without a command before the failsafe",
    },
    EnvVar {
        name: "GHV_RECOVER_PERIODS",
        applies: Applies::Every,
        meaning: "on-time periods (real time) or answered ticks (lockstep) after which a lost controller or guidance is taken back (0: never)",
    },
];

/// What the contract hands one process.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessEnv {
    /// Its role (`GHV_ROLE`, `GHV_SLOT`, `GHV_ROLE_CODE`).
    pub role: Role,
    /// Service-name prefix of the run.
    pub prefix: String,
    /// The flight's mode.
    pub mode: Mode,
    /// Bus rate, Hz.
    pub bus_hz: u32,
    /// Plant integration rate, Hz.
    pub plant_integration_hz: u32,
    /// Ticks of the flight.
    pub ticks: u64,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// The resolved scenario file.
    pub scenario: PathBuf,
    /// The run's output folder.
    pub out: PathBuf,
    /// The schema version of the runtime that started it.
    pub schema_version: u32,
    /// The plant's wait for a command in lockstep, ms.
    pub lockstep_timeout_ms: u64,
    /// Real time: periods without a command before the failsafe.
    pub deadline_periods: u32,
    /// Real time: on-time periods after which a lost peer is taken back.
    pub recover_periods: u32,
}

/// A variable of the contract that is missing or wrong: one line naming it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{name}: {message}")]
pub struct EnvError {
    /// The variable.
    pub name: &'static str,
    /// What is wrong.
    pub message: String,
}

impl ProcessEnv {
    /// The variables of the contract for this process, in [`ENV`] order: exactly those
    /// that apply to its role.
    pub fn vars(&self) -> Vec<(&'static str, String)> {
        let r = self.role;
        let topic = |s: Option<ServiceSpec>| s.map(|s| s.topic.to_string());
        ENV.iter()
            .filter(|v| v.applies.to(r))
            .map(|v| {
                let value = match v.name {
                    "GHV_ROLE" => r.env_role().to_string(),
                    "GHV_ROLE_CODE" => r.code().to_string(),
                    "GHV_SLOT" => r.slot().unwrap_or_default().to_string(),
                    "GHV_COMMAND_TOPIC" => topic(r.command_service()).unwrap_or_default(),
                    "GHV_STATUS_TOPIC" => topic(r.status_service()).unwrap_or_default(),
                    "GHV_PREFIX" => self.prefix.clone(),
                    "GHV_MODE" => self.mode.name().to_string(),
                    "GHV_BUS_HZ" => self.bus_hz.to_string(),
                    "GHV_PLANT_INTEGRATION_HZ" => self.plant_integration_hz.to_string(),
                    "GHV_TICKS" => self.ticks.to_string(),
                    "GHV_DURATION_S" => format!("{:?}", self.duration_s),
                    "GHV_SCENARIO" => self.scenario.display().to_string(),
                    "GHV_OUT" => self.out.display().to_string(),
                    "GHV_SCHEMA_VERSION" => self.schema_version.to_string(),
                    "GHV_LOCKSTEP_TIMEOUT_MS" => self.lockstep_timeout_ms.to_string(),
                    "GHV_DEADLINE_PERIODS" => self.deadline_periods.to_string(),
                    "GHV_RECOVER_PERIODS" => self.recover_periods.to_string(),
                    other => unreachable!("ENV lists {other} without a value"),
                };
                (v.name, value)
            })
            .collect()
    }

    /// Reads the contract through `get` (the environment, or a test's table); refuses a
    /// missing or inconsistent variable, and a runtime of another schema version.
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<Self, EnvError> {
        let var = |name: &'static str| -> Result<String, EnvError> {
            match get(name) {
                Some(v) if !v.is_empty() => Ok(v),
                _ => Err(EnvError {
                    name,
                    message: "not set (this program is started by `ghv run`, bus-schema/README.md \"External processes\")".into(),
                }),
            }
        };
        fn num<T>(name: &'static str, v: String, min: T) -> Result<T, EnvError>
        where
            T: std::str::FromStr + PartialOrd + std::fmt::Display,
        {
            match v.parse::<T>() {
                Ok(x) if x >= min => Ok(x),
                Ok(x) => Err(EnvError {
                    name,
                    message: format!("{x} must be at least {min}"),
                }),
                Err(_) => Err(EnvError {
                    name,
                    message: format!("`{v}` is not a number"),
                }),
            }
        }
        let bad = |name: &'static str, message: String| EnvError { name, message };
        let env_role = var("GHV_ROLE")?;
        let role = match env_role.as_str() {
            "controller" => match var("GHV_SLOT")?.as_str() {
                "primary" => Role::Controller,
                "backup" => Role::Backup,
                s => {
                    return Err(bad(
                        "GHV_SLOT",
                        format!("`{s}` is neither `primary` nor `backup`"),
                    ))
                }
            },
            r => match Role::from_name(r) {
                Some(x) if !x.is_controller() => x,
                _ => {
                    return Err(bad(
                        "GHV_ROLE",
                        format!("`{r}` is none of controller, guidance, plant, recorder"),
                    ))
                }
            },
        };
        let code: u64 = num("GHV_ROLE_CODE", var("GHV_ROLE_CODE")?, 0)?;
        if code != role.code() {
            return Err(bad(
                "GHV_ROLE_CODE",
                format!("{code} is not the {}'s code {}", role.label(), role.code()),
            ));
        }
        for (name, spec) in [
            ("GHV_COMMAND_TOPIC", role.command_service()),
            ("GHV_STATUS_TOPIC", role.status_service()),
        ] {
            if let Some(s) = spec {
                let t = var(name)?;
                if t != s.topic {
                    return Err(bad(
                        name,
                        format!("`{t}` is not the {}'s topic `{}`", role.label(), s.topic),
                    ));
                }
            }
        }
        let schema_version: u32 = num("GHV_SCHEMA_VERSION", var("GHV_SCHEMA_VERSION")?, 0)?;
        if schema_version != SCHEMA_VERSION {
            return Err(bad(
                "GHV_SCHEMA_VERSION",
                format!("the runtime speaks bus schema version {schema_version}, this program {SCHEMA_VERSION}: build both from the same source"),
            ));
        }
        let mode: Mode = var("GHV_MODE")?.parse().map_err(|e| bad("GHV_MODE", e))?;
        let duration_s: f64 = num("GHV_DURATION_S", var("GHV_DURATION_S")?, 0.0)?;
        if !duration_s.is_finite() {
            return Err(bad("GHV_DURATION_S", "must be finite".into()));
        }
        Ok(Self {
            role,
            prefix: var("GHV_PREFIX")?,
            mode,
            bus_hz: num("GHV_BUS_HZ", var("GHV_BUS_HZ")?, 1)?,
            plant_integration_hz: num(
                "GHV_PLANT_INTEGRATION_HZ",
                var("GHV_PLANT_INTEGRATION_HZ")?,
                1,
            )?,
            ticks: num("GHV_TICKS", var("GHV_TICKS")?, 1)?,
            duration_s,
            scenario: PathBuf::from(var("GHV_SCENARIO")?),
            out: PathBuf::from(var("GHV_OUT")?),
            schema_version,
            lockstep_timeout_ms: num(
                "GHV_LOCKSTEP_TIMEOUT_MS",
                var("GHV_LOCKSTEP_TIMEOUT_MS")?,
                1,
            )?,
            deadline_periods: num("GHV_DEADLINE_PERIODS", var("GHV_DEADLINE_PERIODS")?, 1)?,
            recover_periods: num("GHV_RECOVER_PERIODS", var("GHV_RECOVER_PERIODS")?, 0)?,
        })
    }

    /// Reads the contract from this process's environment.
    pub fn from_env() -> Result<Self, EnvError> {
        Self::from_lookup(|k| std::env::var(k).ok())
    }
}

/// The README's "External processes" variable table.
pub fn env_table() -> String {
    let mut s = String::from("| variable | set for | meaning |\n|---|---|---|\n");
    for v in ENV {
        s.push_str(&format!(
            "| `{}` | {} | {} |\n",
            v.name,
            v.applies.describe(),
            v.meaning
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn sample(role: Role) -> ProcessEnv {
        ProcessEnv {
            role,
            prefix: "ghv7".into(),
            mode: Mode::Realtime,
            bus_hz: 100,
            plant_integration_hz: 1000,
            ticks: 6000,
            duration_s: 60.0,
            scenario: "/r/scenario.toml".into(),
            out: "/r".into(),
            schema_version: SCHEMA_VERSION,
            lockstep_timeout_ms: 1000,
            deadline_periods: 3,
            recover_periods: 10,
        }
    }

    #[test]
    fn what_is_written_reads_back_for_every_role() {
        for r in Role::ALL {
            let e = sample(r);
            let vars: BTreeMap<_, _> = e.vars().into_iter().collect();
            let documented: Vec<_> = ENV
                .iter()
                .filter(|v| v.applies.to(r))
                .map(|v| v.name)
                .collect();
            assert_eq!(
                vars.keys().copied().collect::<Vec<_>>().len(),
                documented.len()
            );
            for n in &documented {
                assert!(vars.contains_key(n), "{r:?} lacks {n}");
            }
            let back = ProcessEnv::from_lookup(|k| vars.get(k).cloned()).unwrap();
            assert_eq!(back, e);
            for n in documented {
                let e =
                    ProcessEnv::from_lookup(|k| (k != n).then(|| vars.get(k).cloned()).flatten())
                        .unwrap_err();
                assert_eq!(e.name, n, "{r:?} without {n}: {e}");
            }
        }
        let b = sample(Role::Backup).vars();
        assert!(b.contains(&("GHV_ROLE", "controller".into())));
        assert!(b.contains(&("GHV_SLOT", "backup".into())));
        assert!(b.contains(&("GHV_COMMAND_TOPIC", "surface_cmd_backup".into())));
        assert!(b.contains(&("GHV_ROLE_CODE", role::CONTROLLER_BACKUP.to_string())));
    }

    #[test]
    fn inconsistent_variables_are_refused_by_name() {
        let base: BTreeMap<_, _> = sample(Role::Backup).vars().into_iter().collect();
        for (k, v, needle) in [
            ("GHV_ROLE", "backup", "none of controller"),
            ("GHV_SLOT", "third", "neither"),
            (
                "GHV_ROLE_CODE",
                "2",
                "is not the backup controller's code 6",
            ),
            (
                "GHV_COMMAND_TOPIC",
                "surface_cmd",
                "is not the backup controller's topic",
            ),
            ("GHV_SCHEMA_VERSION", "1", "schema version 1"),
            ("GHV_BUS_HZ", "0", "must be at least 1"),
            ("GHV_TICKS", "many", "not a number"),
            ("GHV_MODE", "turbo", "unknown mode"),
        ] {
            let mut m = base.clone();
            m.insert(k, v.to_string());
            let e = ProcessEnv::from_lookup(|x| m.get(x).cloned()).unwrap_err();
            assert_eq!(e.name, k);
            assert!(e.to_string().contains(needle), "{e}");
        }
    }
}
