//! The controllers a scenario can name (its `[controller]` slot), and how each is built:
//! above the LQR baseline and the gain schedule, so neither knows the other.
//!
//! A kind turns the parameters of a `[controller]` table into a [`Spec`], checking each
//! with a one-line file/field error; a spec prepares (once, before a flight: the schedule
//! is built with a progress bar) and builds the [`Controller`]. Adding a Rust controller
//! is implementing [`Controller`] and a [`Kind`], and one line in [`Registry::builtin`]
//! (or [`Registry::with`] from outside this crate).

use crate::law::Controller;
use crate::schedule::Grid;
use plant::Plant;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Why a controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// The design point could not be trimmed.
    #[error("design point: {0}")]
    Trim(#[from] plant::trim::TrimError),
    /// The synthesis failed.
    #[error("synthesis: {0}")]
    Synthesis(#[from] crate::synthesis::SynthesisError),
    /// The designed loop is not stable.
    #[error("the designed loop is unstable: largest closed-loop real part {0:.3e}")]
    Unstable(f64),
    /// The gain schedule could not be loaded or built.
    #[error("{0}")]
    Schedule(#[from] crate::schedule::ScheduleError),
    /// Unknown controller kind.
    #[error("unknown controller `{0}` (available: {1})")]
    Unknown(String, String),
}

/// Where a `[controller]` table comes from: errors name `file` and `section`, relative
/// paths are read from `base`.
#[derive(Debug, Clone, Copy)]
pub struct ParamCtx<'a> {
    /// The scenario file, as errors name it.
    pub file: &'a str,
    /// The scenario's folder (relative paths), `None` for the current folder.
    pub base: Option<&'a Path>,
    /// The table's name, e.g. `controller` or `backup_controller`.
    pub section: &'a str,
}

impl ParamCtx<'_> {
    /// A one-line error naming the file and `section.field`.
    pub fn err(&self, field: &str, msg: impl std::fmt::Display) -> String {
        if field.is_empty() {
            format!("{}: {}: {msg}", self.file, self.section)
        } else {
            format!("{}: {}.{field}: {msg}", self.file, self.section)
        }
    }

    /// `p` resolved against the scenario's folder.
    pub fn path(&self, p: &Path) -> PathBuf {
        match self.base {
            Some(b) if p.is_relative() => b.join(p),
            _ => p.to_path_buf(),
        }
    }

    /// Parses the table (without `kind`) into `T`, refusing unknown fields.
    pub fn parse<T: serde::de::DeserializeOwned>(&self, table: &toml::Table) -> Result<T, String> {
        let mut t = table.clone();
        t.remove("kind");
        toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| {
                let msg: Vec<&str> = e
                    .message()
                    .lines()
                    .map(str::trim)
                    .filter(|l| !l.is_empty())
                    .collect();
                self.err("", msg.join("; "))
            })
    }

    /// Checks that `v` is finite and inside `[lo, hi]`.
    pub fn range(&self, field: &str, v: f64, lo: f64, hi: f64) -> Result<(), String> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(self.err(field, format!("must be within {lo}..={hi}, got {v}")))
        }
    }
}

/// Metadata key of the flown schedule's grid (JSON of [`Grid`]), which the report reads
/// back for its envelope.
pub const SCHEDULE_GRID_KEY: &str = "schedule_grid";

/// A configured controller: its kind with checked parameters.
pub trait Spec: std::fmt::Debug + Send + Sync {
    /// The kind's name.
    fn kind(&self) -> &'static str;
    /// One line for logs and the report, e.g. `lqr-point at Mach 6, 80000 ft, 200000 lb`.
    fn describe(&self) -> String;
    /// Work done once before a flight, where a progress bar is welcome (the launcher, the
    /// in-process runner): building a missing gain schedule.
    fn prepare(&self, _plant: &Plant) -> Result<(), ControlError> {
        Ok(())
    }
    /// The controller, ready for its first step.
    fn build(&self, plant: &Plant) -> Result<Box<dyn Controller>, ControlError>;
    /// The grid of the gain schedule it flies, if any (the report's envelope).
    fn schedule_grid(&self) -> Result<Option<Grid>, ControlError> {
        Ok(None)
    }
    /// Facts a log records about it (e.g. the schedule's input hash and, under
    /// [`SCHEDULE_GRID_KEY`], its grid).
    fn metadata(&self) -> BTreeMap<String, String> {
        BTreeMap::new()
    }
}

/// A kind's parameter check: the `[controller]` table (`kind` included) to a configured
/// controller, or the one-line reason it is refused.
pub type Configure = fn(&toml::Table, &ParamCtx) -> Result<Arc<dyn Spec>, String>;

/// A controller kind a scenario can name with `[controller] kind = "NAME"`.
#[derive(Clone, Copy)]
pub struct Kind {
    /// The name.
    pub name: &'static str,
    /// One line on what it is.
    pub about: &'static str,
    /// Checks the kind's parameters (the table, `kind` included) and configures it.
    pub configure: Configure,
}

impl std::fmt::Debug for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Kind").field("name", &self.name).finish()
    }
}

/// The controller kinds a build knows.
#[derive(Debug, Clone)]
pub struct Registry {
    kinds: Vec<Kind>,
}

impl Registry {
    /// The kinds this crate provides: one registration line each.
    pub fn builtin() -> Self {
        Self { kinds: Vec::new() }
            .with(crate::lqr_point::KIND)
            .with(crate::schedule::scheduled::KIND)
    }

    /// This registry with `kind` added (replacing a kind of the same name).
    pub fn with(mut self, kind: Kind) -> Self {
        self.kinds.retain(|k| k.name != kind.name);
        self.kinds.push(kind);
        self
    }

    /// Names of the kinds, in registration order.
    pub fn names(&self) -> Vec<&'static str> {
        self.kinds.iter().map(|k| k.name).collect()
    }

    /// The kind called `name`.
    pub fn kind(&self, name: &str) -> Option<&Kind> {
        self.kinds.iter().find(|k| k.name == name)
    }

    /// Configures the controller a `[controller]` table describes.
    pub fn configure(&self, table: &toml::Table, ctx: &ParamCtx) -> Result<Arc<dyn Spec>, String> {
        let name = match table.get("kind") {
            Some(toml::Value::String(s)) => s.as_str(),
            Some(v) => return Err(ctx.err("kind", format!("must be a string, got {v}"))),
            None => {
                return Err(ctx.err(
                    "kind",
                    "missing (the controller's kind, e.g. \"hinf-schedule\")",
                ))
            }
        };
        let kind = self.kind(name).ok_or_else(|| {
            ctx.err(
                "kind",
                format!(
                    "unknown controller `{name}` (available: {})",
                    self.names().join(", ")
                ),
            )
        })?;
        (kind.configure)(table, ctx)
    }

    /// The kind `name` with its default parameters (`--controller NAME`).
    pub fn configure_default(&self, name: &str) -> Result<Arc<dyn Spec>, String> {
        let mut t = toml::Table::new();
        t.insert("kind".into(), toml::Value::String(name.into()));
        let ctx = ParamCtx {
            file: "--controller",
            base: None,
            section: "controller",
        };
        let kind = self.kind(name).ok_or_else(|| {
            format!(
                "--controller: unknown controller `{name}` (available: {})",
                self.names().join(", ")
            )
        })?;
        (kind.configure)(&t, &ctx)
    }
}

/// Builds the built-in controller `name` with its default parameters.
pub fn build_controller(name: &str, plant: &Plant) -> Result<Box<dyn Controller>, ControlError> {
    let spec = Registry::builtin().configure_default(name).map_err(|_| {
        ControlError::Unknown(name.to_string(), Registry::builtin().names().join(", "))
    })?;
    spec.build(plant)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx() -> ParamCtx<'static> {
        ParamCtx {
            file: "s.toml",
            base: None,
            section: "controller",
        }
    }

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn unknown_controllers_are_refused_by_name() {
        let p = plant::build_plant(plant::AeroKind::Ghv, None).unwrap();
        let e = build_controller("nope", &p).err().unwrap().to_string();
        assert!(
            e.contains("unknown controller `nope`") && e.contains("lqr-point"),
            "{e}"
        );
        let e = Registry::builtin()
            .configure(&table("kind = \"pid-magic\""), &ctx())
            .unwrap_err();
        assert!(
            e.starts_with("s.toml: controller.kind: unknown controller `pid-magic` (available: lqr-point, hinf-schedule)"),
            "{e}"
        );
    }

    #[test]
    fn bad_tables_name_the_file_and_field() {
        let r = Registry::builtin();
        for (text, needle) in [
            ("", "s.toml: controller.kind: missing"),
            ("kind = 3", "s.toml: controller.kind: must be a string"),
            (
                "kind = \"lqr-point\"\nmach = 60.0",
                "s.toml: controller.mach: must be within",
            ),
            (
                "kind = \"lqr-point\"\nmach = nan",
                "s.toml: controller.mach: must be within",
            ),
            (
                "kind = \"lqr-point\"\ngain = 2.0",
                "s.toml: controller: unknown field `gain`",
            ),
            (
                "kind = \"lqr-point\"\nalt_ft = \"high\"",
                "s.toml: controller: invalid type",
            ),
            (
                "kind = \"hinf-schedule\"\nweights = 3",
                "s.toml: controller: invalid type",
            ),
            (
                "kind = \"hinf-schedule\"\nweights = \"no/such/weights.toml\"",
                "s.toml: controller.weights: ",
            ),
            (
                "kind = \"hinf-schedule\"\nschedule_every_ticks = 0",
                "s.toml: controller.schedule_every_ticks: must be within [1, 100] ticks (got 0)",
            ),
            (
                "kind = \"hinf-schedule\"\nschedule_every_ticks = 101",
                "s.toml: controller.schedule_every_ticks: must be within [1, 100] ticks (got 101)",
            ),
            (
                "kind = \"hinf-schedule\"\nschedule_every_ticks = 2.5",
                "s.toml: controller: invalid type",
            ),
        ] {
            let e = r.configure(&table(text), &ctx()).unwrap_err();
            assert!(e.starts_with(needle), "{text:?}: {e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }

    #[test]
    fn a_kind_registered_from_outside_replaces_or_adds() {
        fn configure(_: &toml::Table, _: &ParamCtx) -> Result<Arc<dyn Spec>, String> {
            Err("configured".into())
        }
        let k = Kind {
            name: "mine",
            about: "a test kind",
            configure,
        };
        let r = Registry::builtin().with(k);
        assert_eq!(r.names(), ["lqr-point", "hinf-schedule", "mine"]);
        assert_eq!(
            r.configure(&table("kind = \"mine\""), &ctx()).unwrap_err(),
            "configured"
        );
    }
}
