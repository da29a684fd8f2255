//! Physical ranges of the numbers users give (scenario fields, operating points, flight
//! conditions on the command line) and the one-line errors that refuse the rest, plus
//! bounded reads of input files (a config is never allowed to be `/dev/zero`).

pub use ghv_config::{
    check, escape_controls, read_bounded, read_text, show, FieldError, MAX_TEXT_BYTES,
};

/// Mach of any flight condition (the aero data of the chosen model narrows it further).
pub const MACH: (f64, f64) = (0.0, 25.0);
/// Altitude of any flight condition, ft (the standard atmosphere's useful range).
pub const ALT_FT: (f64, f64) = (0.0, 200_000.0);
/// Weight of any flight condition, lb (the vehicle's empty weight narrows it further).
pub const WEIGHT_LB: (f64, f64) = (0.0, 1.0e6);

/// Checks a flight condition (Mach, altitude ft, weight lb) against [`MACH`], [`ALT_FT`] and
/// [`WEIGHT_LB`]; `names` are the fields (or flags) as errors name them.
pub fn check_condition(
    names: [&str; 3],
    mach: f64,
    alt_ft: f64,
    weight_lb: f64,
) -> Result<(), FieldError> {
    check(names[0], mach, MACH.0, MACH.1, true, "")?;
    check(names[1], alt_ft, ALT_FT.0, ALT_FT.1, false, "ft")?;
    check(names[2], weight_lb, WEIGHT_LB.0, WEIGHT_LB.1, true, "lb")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_name_the_field() {
        let e = check_condition(["m", "h", "w"], 6.0, -1.0, 1e5).unwrap_err();
        assert_eq!(
            e.to_string(),
            "h = -1: must be finite and in [0, 200000] ft"
        );
        assert!(check_condition(["m", "h", "w"], 6.0, 8e4, 2e5).is_ok());
    }
}
