//! Where the gain schedule artifact lives, and loading it with a build on first use: one
//! documented place, so `ghv run` from any folder flies the same schedule.
//!
//! The default artifact is `$GHV_SCHEDULE` when set, else `ghv/ghv_schedule.bin` in the
//! user's cache directory (`$XDG_CACHE_HOME`, else `$HOME/.cache`).

use super::artifact::{input_hash, is_current, load, save, Schedule};
use super::grid::Grid;
use super::weights::Weights;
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

/// The artifact of a schedule built from the weights named `weights_name` when no path is
/// given: beside the default one, `ghv_schedule_<name>.bin` (the default weights keep
/// [`default_path`]).
pub fn default_path_for(weights_name: &str) -> Result<PathBuf, ScheduleError> {
    let d = default_path()?;
    if weights_name == super::weights::default_weights().name {
        return Ok(d);
    }
    let safe: String = weights_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Ok(d.with_file_name(format!("ghv_schedule_{safe}.bin")))
}

/// Loads the artifact at `path`, building it when it is missing, stale, or built from
/// other weights than `weights` (when given): Table 6 (or its own grid) and `weights` (or
/// its own, or the default). Refuses corrupt files.
pub fn load_or_build_with(
    plant: &plant::Plant,
    path: &Path,
    weights: Option<&Weights>,
    progress: bool,
) -> Result<Schedule, ScheduleError> {
    let (grid, w) = if path.exists() {
        let s = load(path, None)?;
        let wanted = weights.is_none_or(|w| input_hash(&s.grid, w) == s.input_hash);
        if is_current(&s) && wanted {
            return Ok(s);
        }
        eprintln!(
            "{}: {}; rebuilding",
            path.display(),
            if wanted {
                "stale (vehicle data or code changed since it was built)"
            } else {
                "built from other weights"
            }
        );
        (s.grid, weights.cloned().unwrap_or(s.weights))
    } else {
        eprintln!("{}: missing; building the gain schedule", path.display());
        (
            Grid::table6(),
            weights
                .cloned()
                .unwrap_or_else(super::weights::default_weights),
        )
    };
    if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(|e| ScheduleError::Io {
            path: d.display().to_string(),
            reason: e.to_string(),
        })?;
    }
    let opts = super::design::BuildOptions {
        progress,
        ..Default::default()
    };
    let s = super::design::build_schedule(plant, &grid, &w, &opts)?;
    save(&s, path)?;
    Ok(s)
}

/// Loads the artifact at `path`, building it first when it is missing (Table 6, default
/// weights) or stale (rebuilt from its own grid and weights); refuses corrupt files.
pub fn load_or_build(
    plant: &plant::Plant,
    path: &Path,
    progress: bool,
) -> Result<Schedule, ScheduleError> {
    load_or_build_with(plant, path, None, progress)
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
