//! The controllers a scenario can name (its `[controller]` slot), and how each is built:
//! above the LQR baseline and the gain schedule, so neither knows the other or this
//! module.
//!
//! A kind turns the parameters of a `[controller]` table into a [`Spec`], checking each
//! with a one-line file/field error; a spec prepares (once, before a flight: the schedule
//! is built with a progress bar) and builds the [`Controller`]. Adding a Rust controller
//! is implementing [`Controller`] and a [`Kind`], and one line in [`builtin`] (or
//! [`Registry::with`] from outside this crate).

use crate::law::Controller;
use crate::lqr_point::{LqrPoint, LqrWeights, LQR_POINT};
use crate::schedule::scheduled::{HinfSchedule, MAX_SCHEDULE_EVERY_TICKS};
use crate::schedule::{artifact, store, Weights};
use crate::spec::absolute;
pub use crate::spec::{
    ConfigError, ControlError, Kind, ParamCtx, Registry, Spec, SCHEDULE_GRID_KEY,
};
use plant::Plant;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

/// The kinds this crate provides: one registration line each.
pub fn builtin() -> Registry {
    Registry::new("controller")
        .with(LQR_POINT_KIND)
        .with(HINF_SCHEDULE_KIND)
}

/// Builds the built-in controller `name` with its default parameters.
pub fn build_controller(name: &str, plant: &Plant) -> Result<Box<dyn Controller>, ControlError> {
    let spec = builtin()
        .configure_default(name, "--controller")
        .map_err(|_| ControlError::Unknown(name.to_string(), builtin().names().join(", ")))?;
    spec.build(plant)
}

/// `[controller] kind = "lqr-point"`: `mach`, `alt_ft`, `weight_lb` of the design point
/// (default [`LQR_POINT`]) and `track_references` (default true: track the inner-loop
/// references like the H-infinity loop; false: regulate to the design trim).
pub const LQR_POINT_KIND: Kind = Kind {
    name: "lqr-point",
    about: "full-state LQR about one trim point (the baseline)",
    configure: configure_lqr,
};

/// The parameters of `kind = "lqr-point"`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct LqrParams {
    #[serde(default = "default_mach")]
    mach: f64,
    #[serde(default = "default_alt")]
    alt_ft: f64,
    #[serde(default = "default_weight")]
    weight_lb: f64,
    #[serde(default = "default_track")]
    track_references: bool,
}

fn default_track() -> bool {
    true
}

fn default_mach() -> f64 {
    LQR_POINT.0
}
fn default_alt() -> f64 {
    LQR_POINT.1
}
fn default_weight() -> f64 {
    LQR_POINT.2
}

/// The LQR point controller, configured.
#[derive(Debug, Clone, Copy)]
pub struct LqrSpec {
    /// Design Mach.
    pub mach: f64,
    /// Design altitude, ft.
    pub alt_ft: f64,
    /// Design weight, lb.
    pub weight_lb: f64,
    /// Track the inner-loop references (else regulate to the design trim).
    pub track_references: bool,
}

fn configure_lqr(t: &toml::Table, ctx: &ParamCtx) -> Result<Arc<dyn Spec>, ConfigError> {
    let p: LqrParams = ctx.parse(t)?;
    // The aerodynamic data covers Mach 0.25-24 up to 200,000 ft; trim refuses the rest.
    ctx.range("mach", p.mach, 0.25, 24.0)?;
    ctx.range("alt_ft", p.alt_ft, 0.0, 200_000.0)?;
    ctx.range("weight_lb", p.weight_lb, 1.0, 1.0e6)?;
    Ok(Arc::new(LqrSpec {
        mach: p.mach,
        alt_ft: p.alt_ft,
        weight_lb: p.weight_lb,
        track_references: p.track_references,
    }))
}

impl Spec for LqrSpec {
    fn kind(&self) -> &'static str {
        LQR_POINT_KIND.name
    }

    fn describe(&self) -> String {
        format!(
            "lqr-point at Mach {}, {} ft, {} lb{}",
            self.mach,
            self.alt_ft,
            self.weight_lb,
            if self.track_references {
                ", tracking the inner-loop references"
            } else {
                ", regulating to its trim (references ignored)"
            }
        )
    }

    fn params(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("kind".into(), self.kind().into());
        t.insert("mach".into(), self.mach.into());
        t.insert("alt_ft".into(), self.alt_ft.into());
        t.insert("weight_lb".into(), self.weight_lb.into());
        t.insert("track_references".into(), self.track_references.into());
        t
    }

    fn build(&self, plant: &Plant) -> Result<Box<dyn Controller>, ControlError> {
        Ok(Box::new(
            LqrPoint::design(
                plant,
                self.mach,
                self.alt_ft,
                self.weight_lb,
                &LqrWeights::default(),
            )?
            .with_reference_tracking(self.track_references),
        ))
    }
}

/// `[controller] kind = "hinf-schedule"`: optional `schedule` (the artifact, relative to the
/// scenario), `weights` (a weights file like `configs/weights/thesis.toml`: the artifact
/// is built from them; without `schedule` it lives beside the default one as
/// `ghv_schedule_<name>.bin`) and `schedule_every_ticks` (1 to 100, default 1: the gains
/// are interpolated every that many ticks and predicted in between).
pub const HINF_SCHEDULE_KIND: Kind = Kind {
    name: "hinf-schedule",
    about: "the gain-scheduled H-infinity inner loop (thesis chapters 5 and 6)",
    configure: configure_schedule,
};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScheduleParams {
    #[serde(default)]
    schedule: Option<PathBuf>,
    #[serde(default)]
    weights: Option<PathBuf>,
    #[serde(default)]
    schedule_every_ticks: Option<i64>,
}

/// The gain schedule a flight flies: its artifact and, when given, the weights it must be
/// built from.
#[derive(Debug, Clone)]
pub struct ScheduleSpec {
    /// The artifact.
    pub path: PathBuf,
    /// Weights the artifact must have been built from (`None`: its own, or the default),
    /// and the file they were read from.
    pub weights: Option<(Weights, PathBuf)>,
    /// Ticks between schedule evaluations (1: every tick).
    pub every_ticks: u64,
}

fn configure_schedule(t: &toml::Table, ctx: &ParamCtx) -> Result<Arc<dyn Spec>, ConfigError> {
    let p: ScheduleParams = ctx.parse(t)?;
    let every_ticks = match p.schedule_every_ticks {
        None => 1,
        Some(n) if (1..=MAX_SCHEDULE_EVERY_TICKS as i64).contains(&n) => n as u64,
        Some(n) => {
            return Err(ctx.err(
                "schedule_every_ticks",
                format!("must be within [1, {MAX_SCHEDULE_EVERY_TICKS}] ticks (got {n})"),
            ))
        }
    };
    let weights = match &p.weights {
        Some(w) => {
            let path = ctx.path(w);
            let loaded = Weights::load(&path).map_err(|e| ctx.err("weights", e))?;
            Some((loaded, path))
        }
        None => None,
    };
    let path = match (&p.schedule, &weights) {
        (Some(s), _) => ctx.path(s),
        (None, Some((w, _))) => {
            store::default_path_for(&w.name).map_err(|e| ctx.err("schedule", e))?
        }
        (None, None) => store::default_path().map_err(|e| ctx.err("schedule", e))?,
    };
    Ok(Arc::new(ScheduleSpec {
        path,
        weights,
        every_ticks,
    }))
}

impl ScheduleSpec {
    fn load(
        &self,
        plant: &Plant,
        progress: bool,
    ) -> Result<crate::schedule::Schedule, ControlError> {
        Ok(store::load_or_build_with(
            plant,
            &self.path,
            self.weights.as_ref().map(|w| &w.0),
            progress,
        )?)
    }
}

impl Spec for ScheduleSpec {
    fn kind(&self) -> &'static str {
        HINF_SCHEDULE_KIND.name
    }

    fn describe(&self) -> String {
        format!(
            "hinf-schedule ({}, artifact {}{})",
            self.weights
                .as_ref()
                .map_or("weights of the artifact".to_string(), |w| format!(
                    "weights `{}`",
                    w.0.name
                )),
            self.path.display(),
            if self.every_ticks > 1 {
                format!(", evaluated every {} ticks", self.every_ticks)
            } else {
                String::new()
            }
        )
    }

    fn params(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("kind".into(), self.kind().into());
        t.insert(
            "schedule".into(),
            absolute(&self.path).display().to_string().into(),
        );
        if let Some((_, w)) = &self.weights {
            t.insert("weights".into(), absolute(w).display().to_string().into());
        }
        t.insert(
            "schedule_every_ticks".into(),
            toml::Value::Integer(self.every_ticks as i64),
        );
        t
    }

    fn prepare(&self, plant: &Plant) -> Result<(), ControlError> {
        self.load(plant, true).map(|_| ())
    }

    fn build(&self, plant: &Plant) -> Result<Box<dyn Controller>, ControlError> {
        let s = self.load(plant, true)?;
        let mut c = HinfSchedule::new(&s, plant)?;
        c.set_schedule_every_ticks(self.every_ticks);
        Ok(Box::new(c))
    }

    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("schedule".into(), self.path.display().to_string());
        m.insert("schedule_every_ticks".into(), self.every_ticks.to_string());
        if let Ok(s) = artifact::load(&self.path, None) {
            m.insert("schedule_input_hash".into(), artifact::hex(&s.input_hash));
            m.insert("schedule_weights".into(), s.weights.name.clone());
            if let Ok(g) = serde_json::to_string(&s.grid) {
                m.insert(SCHEDULE_GRID_KEY.into(), g);
            }
        }
        m
    }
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
        let e = builtin()
            .configure(&table("kind = \"pid-magic\""), &ctx(), &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.toml: controller.kind: unknown controller `pid-magic` (available: lqr-point, hinf-schedule)"),
            "{e}"
        );
    }

    #[test]
    fn bad_tables_name_the_file_and_field() {
        let r = builtin();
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
            let e = r.configure(&table(text), &ctx(), &[]).unwrap_err();
            let line = e.to_string();
            assert!(line.starts_with(needle), "{text:?}: {line}");
            assert_eq!(line.lines().count(), 1, "{line}");
            assert_eq!(e.file, "s.toml");
            assert!(e.field.starts_with("controller"), "{e:?}");
        }
    }

    #[test]
    fn params_configure_the_same_controller_again() {
        let r = builtin();
        for text in [
            "kind = \"lqr-point\"\nmach = 5.5",
            "kind = \"hinf-schedule\"\nschedule = \"x.bin\"\nschedule_every_ticks = 2",
        ] {
            let a = r.configure(&table(text), &ctx(), &[]).unwrap();
            let b = r.configure(&a.params(), &ctx(), &[]).unwrap();
            assert_eq!(
                a.describe().replace("x.bin", ""),
                b.describe().replace(
                    &absolute(std::path::Path::new("x.bin"))
                        .display()
                        .to_string(),
                    ""
                )
            );
            assert_eq!(a.params(), b.params());
        }
    }

    #[test]
    fn a_kind_registered_from_outside_replaces_or_adds() {
        fn configure(_: &toml::Table, ctx: &ParamCtx) -> Result<Arc<dyn Spec>, ConfigError> {
            Err(ctx.err("", "configured"))
        }
        let k = Kind {
            name: "mine",
            about: "a test kind",
            configure,
        };
        let r = builtin().with(k);
        assert_eq!(r.names(), ["lqr-point", "hinf-schedule", "mine"]);
        assert_eq!(
            r.configure(&table("kind = \"mine\""), &ctx(), &[])
                .unwrap_err()
                .to_string(),
            "s.toml: controller: configured"
        );
    }
}
