//! The guidance laws a scenario can name (its `[guidance]` slot), in the same registry
//! shape as the controllers: a kind checks its table's parameters into a [`Spec`], which
//! builds the law from the flight's command profile and initial trim.

use crate::outer::{InitialTrim, OuterLoopConfig, OuterLoops};
use crate::profile::CommandProfile;
use crate::{Guidance, HoldGuidance};
use ghv_config::{ConfigError, ParamCtx};
use serde::Deserialize;
use std::path::PathBuf;
use std::sync::Arc;

/// What a guidance law starts from: the scenario's command profile and the trim the
/// flight starts at.
#[derive(Debug, Clone, Copy)]
pub struct GuidanceSetup {
    /// The commands to follow (a hold of the initial condition when the scenario has none).
    pub profile: CommandProfile,
    /// The initial trim.
    pub trim: InitialTrim,
}

/// A configured guidance law: its kind with checked parameters.
pub trait Spec: std::fmt::Debug + Send + Sync {
    /// The kind's name.
    fn kind(&self) -> &'static str;
    /// One line for logs and the report.
    fn describe(&self) -> String;
    /// The `[guidance]` table that configures exactly this law again, `kind` included, with
    /// every path absolute.
    fn params(&self) -> toml::Table;
    /// The law, ready for its first step.
    fn build(&self, setup: &GuidanceSetup) -> Box<dyn Guidance>;
}

/// A guidance kind a scenario can name with `[guidance] kind = "NAME"`.
pub type Kind = ghv_config::Kind<dyn Spec>;

/// The guidance kinds a build knows.
pub type Registry = ghv_config::Registry<dyn Spec>;

/// The kinds this crate provides: one registration line each.
pub fn builtin() -> Registry {
    Registry::new("guidance").with(OUTER_LOOPS).with(HOLD)
}

/// `[guidance] kind = "outer-loops"`: the thesis's K1/K2/K3 (Figure 31); optional `gains`,
/// a file like `configs/guidance/outer_loops.toml` relative to the scenario (default: that
/// file, embedded).
pub const OUTER_LOOPS: Kind = Kind {
    name: "outer-loops",
    about: "K1/K2/K3 outer loops following the command profile (thesis Figure 31)",
    configure: configure_outer_loops,
};

/// `[guidance] kind = "hold"`: constant commands and the trim references, no feedback.
pub const HOLD: Kind = Kind {
    name: "hold",
    about: "holds the initial condition: trim references, no feedback (baselines)",
    configure: configure_hold,
};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OuterLoopParams {
    #[serde(default)]
    gains: Option<PathBuf>,
}

/// The outer loops, configured: their gains and the file they came from.
#[derive(Debug, Clone)]
pub struct OuterLoopsSpec {
    /// The gains file (`None`: the embedded default).
    pub gains_file: Option<PathBuf>,
    /// The gains.
    pub gains: OuterLoopConfig,
}

fn configure_outer_loops(t: &toml::Table, ctx: &ParamCtx) -> Result<Arc<dyn Spec>, ConfigError> {
    let p: OuterLoopParams = ctx.parse(t)?;
    let (gains_file, gains) = match p.gains {
        Some(g) => {
            let path = ctx.path(&g);
            let gains = OuterLoopConfig::load(&path).map_err(|e| ctx.err("gains", e))?;
            (Some(path), gains)
        }
        None => (None, OuterLoopConfig::default_gains()),
    };
    Ok(Arc::new(OuterLoopsSpec { gains_file, gains }))
}

impl Spec for OuterLoopsSpec {
    fn kind(&self) -> &'static str {
        OUTER_LOOPS.name
    }

    fn describe(&self) -> String {
        match &self.gains_file {
            Some(f) => format!("outer-loops (gains {})", f.display()),
            None => "outer-loops (embedded gains)".to_string(),
        }
    }

    fn params(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("kind".into(), self.kind().into());
        if let Some(f) = &self.gains_file {
            let abs = std::path::absolute(f).unwrap_or_else(|_| f.clone());
            t.insert("gains".into(), abs.display().to_string().into());
        }
        t
    }

    fn build(&self, s: &GuidanceSetup) -> Box<dyn Guidance> {
        Box::new(OuterLoops::new(self.gains, s.profile, s.trim))
    }
}

/// The hold, configured (it has no parameters).
#[derive(Debug, Clone, Copy)]
pub struct HoldSpec;

fn configure_hold(t: &toml::Table, ctx: &ParamCtx) -> Result<Arc<dyn Spec>, ConfigError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct NoParams {}
    let _: NoParams = ctx.parse(t)?;
    Ok(Arc::new(HoldSpec))
}

impl Spec for HoldSpec {
    fn kind(&self) -> &'static str {
        HOLD.name
    }

    fn describe(&self) -> String {
        "hold (trim references, no feedback)".to_string()
    }

    fn params(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("kind".into(), self.kind().into());
        t
    }

    fn build(&self, s: &GuidanceSetup) -> Box<dyn Guidance> {
        let t = &s.trim;
        Box::new(HoldGuidance::new(
            t.mach,
            t.alt_ft,
            t.heading_rad,
            t.theta_rad,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_check_their_parameters() {
        let ctx = ParamCtx {
            file: "s.toml",
            base: None,
            section: "guidance",
        };
        let r = builtin();
        let t = |s: &str| s.parse::<toml::Table>().unwrap();
        assert_eq!(r.names(), ["outer-loops", "hold"]);
        let e = r
            .configure(
                &t("kind = \"hold\"\ngains = \"g.toml\""),
                &ctx,
                &["process"],
            )
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("s.toml: guidance: unknown field `gains`"),
            "{e}"
        );
        let e = r
            .configure(&t("kind = \"pid\""), &ctx, &["process"])
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.toml: guidance.kind: unknown guidance `pid` (available: outer-loops, hold, process)"
        );
        let e = r
            .configure(
                &t("kind = \"outer-loops\"\ngains = \"/no/such.toml\""),
                &ctx,
                &[],
            )
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("s.toml: guidance.gains: /no/such.toml: "),
            "{e}"
        );
        let o = r
            .configure(&t("kind = \"outer-loops\""), &ctx, &[])
            .unwrap();
        assert_eq!(o.params(), t("kind = \"outer-loops\""));
    }
}
