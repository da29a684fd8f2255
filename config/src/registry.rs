//! The kinds a slot can hold, by name: one shape for every slot of a scenario (the
//! controllers of `[controller]` and `[backup_controller]`, the guidance laws of
//! `[guidance]`). A kind turns the parameters of its table into a configured `S`
//! (`Arc<dyn controller::Spec>`, `Arc<dyn guidance::Spec>`), checking each with a one-line
//! file/field error.

use crate::ConfigError;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where a slot's table comes from: errors name `file` and `section`, relative paths are
/// read from `base`.
#[derive(Debug, Clone, Copy)]
pub struct ParamCtx<'a> {
    /// The scenario file (or flag), as errors name it.
    pub file: &'a str,
    /// The scenario's folder (relative paths), `None` for the current folder.
    pub base: Option<&'a Path>,
    /// The table's name, e.g. `controller`, `backup_controller` or `guidance`.
    pub section: &'a str,
}

impl ParamCtx<'_> {
    /// A refused `section.field` (the section itself when `field` is empty).
    pub fn err(&self, field: &str, msg: impl std::fmt::Display) -> ConfigError {
        let field = if field.is_empty() {
            self.section.to_string()
        } else {
            format!("{}.{field}", self.section)
        };
        ConfigError::new(self.file, field, msg)
    }

    /// `p` resolved against the scenario's folder.
    pub fn path(&self, p: &Path) -> PathBuf {
        match self.base {
            Some(b) if p.is_relative() => b.join(p),
            _ => p.to_path_buf(),
        }
    }

    /// Parses the table (without `kind`) into `T`, refusing unknown fields.
    pub fn parse<T: serde::de::DeserializeOwned>(
        &self,
        table: &toml::Table,
    ) -> Result<T, ConfigError> {
        let mut t = table.clone();
        t.remove("kind");
        toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| self.err("", crate::one_line(e.message())))
    }

    /// Checks that `v` is finite and inside `[lo, hi]`.
    pub fn range(&self, field: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(self.err(field, format!("must be within {lo}..={hi}, got {v}")))
        }
    }
}

/// A kind's parameter check: the slot's table (`kind` included) to a configured `S`.
pub type Configure<S> = fn(&toml::Table, &ParamCtx) -> Result<Arc<S>, ConfigError>;

/// A kind a slot can name with `kind = "NAME"`.
pub struct Kind<S: ?Sized> {
    /// The name.
    pub name: &'static str,
    /// One line on what it is.
    pub about: &'static str,
    /// Checks the kind's parameters (the table, `kind` included) and configures it.
    pub configure: Configure<S>,
}

impl<S: ?Sized> Clone for Kind<S> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<S: ?Sized> Copy for Kind<S> {}

impl<S: ?Sized> std::fmt::Debug for Kind<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Kind").field("name", &self.name).finish()
    }
}

/// The kinds of one slot that a build knows.
pub struct Registry<S: ?Sized> {
    /// What the slot holds, as messages name it (`controller`, `guidance`).
    what: &'static str,
    kinds: Vec<Kind<S>>,
}

impl<S: ?Sized> Clone for Registry<S> {
    fn clone(&self) -> Self {
        Self {
            what: self.what,
            kinds: self.kinds.clone(),
        }
    }
}

impl<S: ?Sized> std::fmt::Debug for Registry<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Registry")
            .field("what", &self.what)
            .field("kinds", &self.names())
            .finish()
    }
}

impl<S: ?Sized> Registry<S> {
    /// An empty registry of `what` (`controller`, `guidance`).
    pub fn new(what: &'static str) -> Self {
        Self {
            what,
            kinds: Vec::new(),
        }
    }

    /// This registry with `kind` added (replacing a kind of the same name).
    pub fn with(mut self, kind: Kind<S>) -> Self {
        self.kinds.retain(|k| k.name != kind.name);
        self.kinds.push(kind);
        self
    }

    /// Names of the kinds, in registration order.
    pub fn names(&self) -> Vec<&'static str> {
        self.kinds.iter().map(|k| k.name).collect()
    }

    /// The kind called `name`.
    pub fn kind(&self, name: &str) -> Option<&Kind<S>> {
        self.kinds.iter().find(|k| k.name == name)
    }

    fn unknown(&self, name: &str, extra: &[&str]) -> String {
        let mut names = self.names();
        names.extend_from_slice(extra);
        format!(
            "unknown {} `{name}` (available: {})",
            self.what,
            names.join(", ")
        )
    }

    /// Configures what a slot's table describes; `extra` are kinds the caller handles
    /// itself (`process`), listed in the error for an unknown one.
    pub fn configure(
        &self,
        table: &toml::Table,
        ctx: &ParamCtx,
        extra: &[&str],
    ) -> Result<Arc<S>, ConfigError> {
        let name = match table.get("kind") {
            Some(toml::Value::String(s)) => s.as_str(),
            Some(v) => return Err(ctx.err("kind", format!("must be a string, got {v}"))),
            None => {
                return Err(ctx.err(
                    "kind",
                    format!(
                        "missing (the {}'s kind, e.g. \"{}\")",
                        self.what,
                        self.names().first().copied().unwrap_or("process")
                    ),
                ))
            }
        };
        let kind = self
            .kind(name)
            .ok_or_else(|| ctx.err("kind", self.unknown(name, extra)))?;
        (kind.configure)(table, ctx)
    }

    /// The kind `name` with its default parameters, from the command-line `flag`
    /// (`--controller NAME`).
    pub fn configure_default(&self, name: &str, flag: &str) -> Result<Arc<S>, ConfigError> {
        let mut t = toml::Table::new();
        t.insert("kind".into(), toml::Value::String(name.into()));
        let ctx = ParamCtx {
            file: flag,
            base: None,
            section: self.what,
        };
        let kind = self
            .kind(name)
            .ok_or_else(|| ConfigError::file(flag, self.unknown(name, &[])))?;
        (kind.configure)(&t, &ctx)
    }
}
