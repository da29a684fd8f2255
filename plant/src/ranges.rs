//! Physical ranges of the numbers users give (scenario fields, operating points, flight
//! conditions on the command line) and the one-line errors that refuse the rest, plus
//! bounded reads of input files (a config is never allowed to be `/dev/zero`).

use std::io::Read as _;
use std::path::Path;

/// Largest text input (scenario, operating point, gains, weights) read, bytes.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// Mach of any flight condition (the aero data of the chosen model narrows it further).
pub const MACH: (f64, f64) = (0.0, 25.0);
/// Altitude of any flight condition, ft (the standard atmosphere's useful range).
pub const ALT_FT: (f64, f64) = (0.0, 200_000.0);
/// Weight of any flight condition, lb (the vehicle's empty weight narrows it further).
pub const WEIGHT_LB: (f64, f64) = (0.0, 1.0e6);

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
) -> Result<(), String> {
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
    Err(format!(
        "{field} = {}: must be finite and in {open}{}, {}]{unit}",
        show(v),
        show(lo),
        show(hi)
    ))
}

/// Checks a flight condition (Mach, altitude ft, weight lb) against [`MACH`], [`ALT_FT`] and
/// [`WEIGHT_LB`]; `names` are the fields (or flags) as errors name them.
pub fn check_condition(
    names: [&str; 3],
    mach: f64,
    alt_ft: f64,
    weight_lb: f64,
) -> Result<(), String> {
    check(names[0], mach, MACH.0, MACH.1, true, "")?;
    check(names[1], alt_ft, ALT_FT.0, ALT_FT.1, false, "ft")?;
    check(names[2], weight_lb, WEIGHT_LB.0, WEIGHT_LB.1, true, "lb")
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
    fn errors_name_the_field_and_show_huge_numbers_short() {
        let e = check("duration_s", 1e308, 0.0, 1e5, true, "s").unwrap_err();
        assert_eq!(e, "duration_s = 1e308: must be finite and in (0, 100000] s");
        assert!(check("x", f64::NAN, 0.0, 1.0, false, "").is_err());
        assert!(check("x", 0.0, 0.0, 1.0, true, "").is_err());
        assert!(check("x", 0.0, 0.0, 1.0, false, "").is_ok());
        assert!(read_text(Path::new("/dev/zero"))
            .unwrap_err()
            .contains("not a regular file"));
    }
}
