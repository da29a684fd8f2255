//! What every GHV configuration file shares: the one error type of a bad setting
//! ([`ConfigError`]: file, field, message, displayed on one line), range checks that name
//! the field ([`check`]), bounded reads of input files ([`read_text`]), TOML parsing with
//! line numbers ([`parse_toml`]), and the registry of named kinds a slot can hold
//! ([`Registry`]: the controllers of `[controller]`, the guidance laws of `[guidance]`).
//!
//! A leaf: it knows no vehicle, controller or bus.

mod registry;

pub use registry::{Kind, ParamCtx, Registry};

use std::io::Read as _;
use std::path::Path;

/// A setting that is refused: which file, which field (dotted, e.g. `controller.mach`;
/// empty when the problem is the file as a whole) and why. Displays as one line,
/// `FILE: FIELD: MESSAGE` (or `FILE: FIELD = VALUE: ...` when the message starts with the
/// value), with control characters escaped so a quoted key cannot break the line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", escape_controls(&self.line()))]
pub struct ConfigError {
    /// The file (or command-line flag) the setting came from.
    pub file: String,
    /// The field, dotted; empty for the file as a whole.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl ConfigError {
    /// A refused `field` of `file`.
    pub fn new(file: impl Into<String>, field: impl Into<String>, message: impl ToString) -> Self {
        Self {
            file: file.into(),
            field: field.into(),
            message: message.to_string(),
        }
    }

    /// A problem of `file` as a whole (unreadable, not TOML).
    pub fn file(file: impl Into<String>, message: impl ToString) -> Self {
        Self::new(file, "", message)
    }

    fn line(&self) -> String {
        let mut s = self.file.clone();
        if !self.field.is_empty() {
            s.push_str(": ");
            s.push_str(&self.field);
        }
        if self.field.is_empty() || !self.message.starts_with("= ") {
            s.push(':');
        }
        s.push(' ');
        s.push_str(&self.message);
        s
    }
}

/// A refused field before it is known which file it is in (a section's own check): the
/// caller places it with [`FieldError::in_file`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", self.line())]
pub struct FieldError {
    /// The field, dotted.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl FieldError {
    /// A refused `field`.
    pub fn new(field: impl Into<String>, message: impl ToString) -> Self {
        Self {
            field: field.into(),
            message: message.to_string(),
        }
    }

    /// The same problem, in `file`.
    pub fn in_file(self, file: &str) -> ConfigError {
        ConfigError::new(file, self.field, self.message)
    }

    fn line(&self) -> String {
        if self.message.starts_with("= ") {
            format!("{} {}", self.field, self.message)
        } else {
            format!("{}: {}", self.field, self.message)
        }
    }
}

impl From<FieldError> for String {
    fn from(e: FieldError) -> String {
        e.to_string()
    }
}

impl From<ConfigError> for String {
    fn from(e: ConfigError) -> String {
        e.to_string()
    }
}

/// Largest text input (scenario, operating point, gains, weights) read, bytes.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// A number as errors show it: plain when moderate, scientific otherwise (`1e308`, not
/// 309 digits).
pub fn show(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Checks that `v` is finite and within `lo..=hi` (`lo` excluded when `lo_open`); the error
/// reads `FIELD = V: must be finite and in [LO, HI] UNIT`.
pub fn check(
    field: &str,
    v: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
    unit: &str,
) -> Result<(), FieldError> {
    let above = if lo_open { v > lo } else { v >= lo };
    if v.is_finite() && above && v <= hi {
        return Ok(());
    }
    let open = if lo_open { '(' } else { '[' };
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Err(FieldError::new(
        field,
        format!(
            "= {}: must be finite and in {open}{}, {}]{unit}",
            show(v),
            show(lo),
            show(hi)
        ),
    ))
}

/// `msg` with its control characters escaped (`\n`, `\u{1b}`, ...), so that an error quoting
/// a user's key or value stays on one line.
pub fn escape_controls(msg: &str) -> String {
    msg.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// A possibly multi-line message on one line (`; ` between its lines).
pub fn one_line(msg: &str) -> String {
    msg.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// Parses TOML text into `T`; the error names `file` and the line.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .and_then(|sp| text.get(..sp.start))
            .map(|t| t.lines().count().max(1))
            .unwrap_or(0);
        ConfigError::file(file, format!("line {line}: {}", one_line(e.message())))
    })
}

/// Reads a regular file of at most `limit` bytes; errors start with the path.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| format!("{file}: {e}"))?;
    let meta = f.metadata().map_err(|e| format!("{file}: {e}"))?;
    if !meta.is_file() {
        return Err(format!("{file}: not a regular file"));
    }
    if meta.len() > limit {
        return Err(format!(
            "{file}: {} bytes, larger than the {limit} bytes an input may have",
            meta.len()
        ));
    }
    let mut out = Vec::new();
    f.take(limit + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("{file}: {e}"))?;
    if out.len() as u64 > limit {
        return Err(format!(
            "{file}: larger than the {limit} bytes an input may have"
        ));
    }
    Ok(out)
}

/// Reads a UTF-8 text input of at most [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path) -> Result<String, String> {
    let bytes = read_bounded(path, MAX_TEXT_BYTES)?;
    String::from_utf8(bytes).map_err(|e| format!("{}: not UTF-8 text: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_file_and_field_on_one_line() {
        let e = check("duration_s", 1e308, 0.0, 1e5, true, "s").unwrap_err();
        assert_eq!(
            e.to_string(),
            "duration_s = 1e308: must be finite and in (0, 100000] s"
        );
        assert_eq!(
            e.in_file("s.toml").to_string(),
            "s.toml: duration_s = 1e308: must be finite and in (0, 100000] s"
        );
        let e = ConfigError::new("s.toml", "controller.mach", "must be within 0.25..=24");
        assert_eq!(
            e.to_string(),
            "s.toml: controller.mach: must be within 0.25..=24"
        );
        assert_eq!(
            ConfigError::file("s.toml", "line 3: bad\nkey").to_string(),
            "s.toml: line 3: bad\\nkey"
        );
        assert!(check("x", f64::NAN, 0.0, 1.0, false, "").is_err());
        assert!(check("x", 0.0, 0.0, 1.0, true, "").is_err());
        assert!(check("x", 0.0, 0.0, 1.0, false, "").is_ok());
        assert!(read_text(Path::new("/dev/zero"))
            .unwrap_err()
            .contains("not a regular file"));
    }
}
