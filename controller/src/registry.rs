//! The controllers a scenario can name, and how each is built: above the LQR baseline
//! and the gain schedule, so neither knows the other.

use crate::law::Controller;
use crate::lqr_point::{LqrPoint, LqrWeights, LQR_POINT};
use plant::Plant;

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
    /// Unknown controller name.
    #[error("unknown controller `{0}` (available: {1})")]
    Unknown(String, String),
}

/// Names of the controllers this build provides.
pub const CONTROLLERS: &[&str] = &["lqr-point", "hinf-schedule"];

/// Builds the controller `name` for `plant`. `hinf-schedule` loads its artifact from
/// [`crate::schedule::store::default_path`] (see [`build_controller_with`]).
pub fn build_controller(name: &str, plant: &Plant) -> Result<Box<dyn Controller>, ControlError> {
    build_controller_with(name, plant, None)
}

/// Builds the controller `name`; `schedule_path` overrides the artifact of `hinf-schedule`
/// (default: [`crate::schedule::store::default_path`]). A missing
/// or stale artifact (vehicle data or code changed since it was built) is rebuilt in place
/// with its own weights and grid (Table 6 and the default weights when missing); a corrupt,
/// truncated or foreign file is refused with a one-line error saying how to rebuild it.
pub fn build_controller_with(
    name: &str,
    plant: &Plant,
    schedule_path: Option<&std::path::Path>,
) -> Result<Box<dyn Controller>, ControlError> {
    match name {
        "lqr-point" => {
            let (m, h, w) = LQR_POINT;
            Ok(Box::new(LqrPoint::design(
                plant,
                m,
                h,
                w,
                &LqrWeights::default(),
            )?))
        }
        "hinf-schedule" => {
            let path = match schedule_path {
                Some(p) => p.to_path_buf(),
                None => crate::schedule::store::default_path()?,
            };
            let s = crate::schedule::store::load_or_build(plant, &path, true)?;
            Ok(Box::new(crate::schedule::HinfSchedule::new(&s, plant)?))
        }
        other => Err(ControlError::Unknown(
            other.to_string(),
            CONTROLLERS.join(", "),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_controllers_are_refused_by_name() {
        let p = plant::build_plant(plant::AeroKind::Ghv, None).unwrap();
        let e = build_controller("nope", &p).err().unwrap().to_string();
        assert!(
            e.contains("unknown controller `nope`") && e.contains("lqr-point"),
            "{e}"
        );
    }
}
