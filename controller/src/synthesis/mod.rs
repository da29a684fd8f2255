//! H-infinity synthesis: Riccati equations, gamma iteration, central controller,
//! mixed-sensitivity augmentation, H-infinity norm and LQR, on nalgebra (and faer's real
//! Schur QR for eigenvalues).
//!
//! Typical use for one gain-schedule node:
//!
//! ```
//! use controller::synthesis::{case::aircraft_like_case, hinfsyn, HinfOptions};
//! let gp = aircraft_like_case(1).generalized_plant().unwrap();
//! let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &HinfOptions::default()).unwrap();
//! assert!(sol.gamma >= sol.gamma_opt_estimate);
//! ```

// `!(x > tol)` is deliberate throughout: a NaN must fail every acceptance test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops mirror the matrix formulas of the design notes.
#![allow(clippy::needless_range_loop)]

pub mod campaign;
pub mod case;
pub mod hinf;
pub mod linalg;
pub mod lqr;
pub mod mixsyn;
pub mod norm;
pub mod riccati;
pub mod statespace;

pub use hinf::{
    check_loop, gamma_feasible, hinfsyn, hinfsyn_gamma, GammaFailure, HinfOptions, HinfSolution,
    LoopCheck,
};
pub use lqr::{kalman, lqr};
pub use mixsyn::{diag_weight, mixsyn, GeneralizedPlant, Tf};
pub use norm::hinf_norm;
pub use riccati::{care, care_hamiltonian, CareSolution};
pub use statespace::{lft_lower, StateSpace};

/// Errors of the synthesis library.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthesisError {
    /// Matrix sizes do not fit together.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// An input contains NaN or infinity.
    #[error("non-finite entry in {0}")]
    NonFinite(String),
    /// A Riccati equation has no stabilizing solution.
    #[error("no stabilizing solution: {0}")]
    NoStabilizingSolution(String),
    /// D12 or D21 rank assumption violated.
    #[error("rank condition violated: {0}")]
    RankCondition(String),
    /// `(A, B2)` not stabilizable or `(C2, A)` not detectable.
    #[error("plant cannot be stabilized by output feedback: {0}")]
    NotStabilizable(String),
    /// No gamma up to the search limit passes the feasibility test.
    #[error(
        "infeasible: no gamma up to {gamma_max:e} passes the H-infinity test (check for plant \
         or weight poles and zeros on the imaginary axis)"
    )]
    Infeasible {
        /// The search limit.
        gamma_max: f64,
    },
    /// A requested fixed gamma fails the feasibility test.
    #[error("gamma = {gamma} is infeasible: {reason}")]
    GammaInfeasible {
        /// The gamma tested.
        gamma: f64,
        /// Which condition failed.
        reason: String,
    },
    /// A system that must be stable is not.
    #[error("unstable system: {0}")]
    Unstable(String),
    /// A weight transfer function is unusable.
    #[error("invalid weight: {0}")]
    InvalidWeight(String),
    /// An option is out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// A numerical step failed (singular matrix, non-convergence).
    #[error("numerical failure: {0}")]
    Numerical(String),
}

/// Result type of the synthesis library.
pub type Result<T> = std::result::Result<T, SynthesisError>;
