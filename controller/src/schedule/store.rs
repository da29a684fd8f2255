//! Where the gain schedule artifact lives, and loading it with a build on first use: one
//! documented place, so `ghv run` from any folder flies the same schedule.
//!
//! The default artifact is `$GHV_SCHEDULE` when set, else `ghv/ghv_schedule.bin` in the
//! user's cache directory (`$XDG_CACHE_HOME`, else `$HOME/.cache`).

use super::artifact::{is_current, load, save, Schedule};
use super::grid::Grid;
use super::ScheduleError;
use std::path::{Path, PathBuf};

/// Environment variable overriding the default artifact path.
pub const SCHEDULE_ENV: &str = "GHV_SCHEDULE";

/// The default artifact path: `$GHV_SCHEDULE`, else `$XDG_CACHE_HOME/ghv/ghv_schedule.bin`,
/// else `$HOME/.cache/ghv/ghv_schedule.bin`.
pub fn default_path() -> Result<PathBuf, ScheduleError> {
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(p) = var(SCHEDULE_ENV) {
        return Ok(p);
    }
    let cache = var("XDG_CACHE_HOME")
        .or_else(|| var("HOME").map(|h| h.join(".cache")))
        .ok_or_else(|| {
            ScheduleError::Artifact(format!(
                "no place for the gain schedule: set {SCHEDULE_ENV}, XDG_CACHE_HOME or HOME"
            ))
        })?;
    Ok(cache.join("ghv").join("ghv_schedule.bin"))
}

/// Loads the artifact at `path`, building it first when it is missing (Table 6, default
/// weights) or stale (rebuilt from its own grid and weights); refuses corrupt files.
pub fn load_or_build(
    plant: &plant::Plant,
    path: &Path,
    progress: bool,
) -> Result<Schedule, ScheduleError> {
    let (grid, weights) = if path.exists() {
        let s = load(path, None)?;
        if is_current(&s) {
            return Ok(s);
        }
        eprintln!(
            "{}: stale (vehicle data or code changed since it was built); rebuilding",
            path.display()
        );
        (s.grid, s.weights)
    } else {
        eprintln!("{}: missing; building the gain schedule", path.display());
        (Grid::table6(), super::weights::default_weights())
    };
    let opts = super::design::BuildOptions {
        progress,
        ..Default::default()
    };
    let s = super::design::build_schedule(plant, &grid, &weights, &opts)?;
    save(&s, path)?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_path_is_the_override_or_the_cache_directory() {
        // One test touches these variables, so no other test races it.
        std::env::set_var(SCHEDULE_ENV, "/tmp/x.bin");
        assert_eq!(default_path().unwrap(), PathBuf::from("/tmp/x.bin"));
        std::env::remove_var(SCHEDULE_ENV);
        std::env::set_var("XDG_CACHE_HOME", "/var/cache/u");
        assert_eq!(
            default_path().unwrap(),
            PathBuf::from("/var/cache/u/ghv/ghv_schedule.bin")
        );
        std::env::remove_var("XDG_CACHE_HOME");
        std::env::set_var("HOME", "/home/u");
        assert_eq!(
            default_path().unwrap(),
            PathBuf::from("/home/u/.cache/ghv/ghv_schedule.bin")
        );
    }
}
