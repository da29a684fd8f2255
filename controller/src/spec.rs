//! What a configured controller kind is ([`Spec`]) and why one could not be built
//! ([`ControlError`]): the types the laws and the registry share. The laws
//! ([`crate::lqr_point`], [`crate::schedule`]) know nothing of the registry, which sits
//! above them and this module.

use crate::law::Controller;
use plant::Plant;
use std::collections::BTreeMap;

pub use ghv_config::{ConfigError, ParamCtx};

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

/// Metadata key of the flown schedule's grid (JSON of [`crate::schedule::Grid`]), which the
/// report reads back for its envelope.
pub const SCHEDULE_GRID_KEY: &str = "schedule_grid";

/// A configured controller: its kind with checked parameters.
pub trait Spec: std::fmt::Debug + Send + Sync {
    /// The kind's name.
    fn kind(&self) -> &'static str;
    /// One line for logs and the report, e.g. `lqr-point at Mach 6, 80000 ft, 200000 lb`.
    fn describe(&self) -> String;
    /// The slot's table that configures exactly this controller again, `kind` included,
    /// with every path absolute: what the resolved scenario of a run records.
    fn params(&self) -> toml::Table;
    /// Work done once before a flight, where a progress bar is welcome (the launcher, the
    /// in-process runner): building a missing gain schedule.
    fn prepare(&self, _plant: &Plant) -> Result<(), ControlError> {
        Ok(())
    }
    /// The controller, ready for its first step.
    fn build(&self, plant: &Plant) -> Result<Box<dyn Controller>, ControlError>;
    /// Facts a log records about it (e.g. the schedule's input hash and, under
    /// [`SCHEDULE_GRID_KEY`], the grid of the schedule it flies: the report's envelope).
    fn metadata(&self) -> BTreeMap<String, String> {
        BTreeMap::new()
    }
}

/// A controller kind a scenario can name with `[controller] kind = "NAME"`.
pub type Kind = ghv_config::Kind<dyn Spec>;

/// The controller kinds a build knows ([`crate::registry::builtin`] and a user's own).
pub type Registry = ghv_config::Registry<dyn Spec>;

/// `path` made absolute against the current folder (a resolved scenario is read from
/// another folder than the one it was written in).
pub fn absolute(path: &std::path::Path) -> std::path::PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}
