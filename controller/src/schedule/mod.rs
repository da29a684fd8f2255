//! The gain-scheduled H-infinity inner loop (thesis chapters 5 and 6).
//!
//! Pipeline: [`weights`] (section 5.2 weights from `configs/weights/*.toml`) ->
//! [`design`] (trim, linearize, reduce to the 9-state design model, augment per eq. 5-5 or
//! the input-channel four-block variant, synthesize with one gamma for the whole grid) ->
//! [`artifact`] (versioned bincode file with the hash of its inputs; [`store`] says where
//! it lives and builds it on first use) -> [`interp`]
//! (3-D not-a-knot tensor splines for the 425 controller entries and the trim values) ->
//! [`scheduled`] (the `hinf-schedule` [`Controller`](crate::law::Controller): Tustin
//! discretization every tick, no allocation) and [`verify`] (closed loop, input/output
//! margins and single-channel gain changes on and between the nodes). [`search`] is the
//! Monte Carlo weight search of section 5.3.

// `!(x < tol)` is deliberate: a NaN must fail every acceptance test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops mirror the matrix formulas.
#![allow(clippy::needless_range_loop)]

pub mod artifact;
pub mod design;
pub mod grid;
pub mod interp;
pub mod scheduled;
pub mod search;
pub mod store;
pub mod verify;
pub mod weights;

pub use artifact::{Schedule, ScheduleNode};
pub use design::{build_schedule, BuildOptions};
pub use grid::Grid;
pub use interp::{Interpolator, NodeMatrices, PackedEntries};
pub use scheduled::HinfSchedule;
pub use weights::{Formulation, Weights};

/// Controller states: 9 design-model states + 4 W1 + 4 W3.
pub const NK: usize = 17;
/// Design-model states `[alt, u, v, w, phi, theta, p, q, r]`.
pub const NG: usize = 9;
/// Controls and measurements.
pub const NIO: usize = 4;

pub use store::SCHEDULE_ENV;

/// Errors of the schedule pipeline; every message is one line naming the file or field.
#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    /// A weights file is unreadable or invalid.
    #[error("weights: {0}")]
    Weights(String),
    /// A grid specification is invalid.
    #[error("grid: {0}")]
    Grid(String),
    /// A node could not be trimmed.
    #[error("trim at Mach {mach}, {weight_lb} lb, {alt_ft} ft: {reason}")]
    Trim {
        /// Mach.
        mach: f64,
        /// Weight.
        weight_lb: f64,
        /// Altitude.
        alt_ft: f64,
        /// Why.
        reason: String,
    },
    /// Synthesis failed at a node.
    #[error("synthesis at Mach {mach}, {weight_lb} lb, {alt_ft} ft: {reason}")]
    Node {
        /// Mach.
        mach: f64,
        /// Weight.
        weight_lb: f64,
        /// Altitude.
        alt_ft: f64,
        /// Why.
        reason: String,
    },
    /// The synthesis library failed.
    #[error("synthesis: {0}")]
    Synthesis(#[from] crate::synthesis::SynthesisError),
    /// An artifact is unreadable, corrupt, truncated or built from other inputs.
    #[error("{0}")]
    Artifact(String),
    /// Spline construction failed.
    #[error("interpolation: {0}")]
    Spline(String),
    /// An I/O failure with its path.
    #[error("{path}: {reason}")]
    Io {
        /// File.
        path: String,
        /// Why.
        reason: String,
    },
}
