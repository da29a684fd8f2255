//! Straight-and-level trim: for a given Mach, altitude and weight, solve for alpha
//! (theta = alpha), elevator and equivalence ratio with beta, rates, roll and lateral
//! surfaces zero, by Newton's method with a backtracking line search.

use crate::eom::{iu, ix, Input, Plant, State, N_STATES};
use crate::units::{deg_to_rad, rad_to_deg};
use serde::Serialize;
use thiserror::Error;

/// Why a point could not be trimmed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TrimError {
    /// Arguments out of range or not finite.
    #[error("invalid trim request: {0}")]
    Invalid(String),
    /// Newton did not reach the tolerance.
    #[error("cannot trim at Mach {mach}, {alt_ft} ft, {weight_lb} lb: residual {residual:.3e} after {iterations} iterations ({reason})")]
    NotConverged {
        /// Mach.
        mach: f64,
        /// Altitude, ft.
        alt_ft: f64,
        /// Weight, lb.
        weight_lb: f64,
        /// Residual norm reached.
        residual: f64,
        /// Iterations used.
        iterations: usize,
        /// What stopped it.
        reason: String,
    },
    /// Converged, but with a surface, throttle or alpha outside what the data allows.
    #[error("cannot trim at Mach {mach}, {alt_ft} ft, {weight_lb} lb within limits: {reason}")]
    OutsideLimits {
        /// Mach.
        mach: f64,
        /// Altitude, ft.
        alt_ft: f64,
        /// Weight, lb.
        weight_lb: f64,
        /// Which limit.
        reason: String,
    },
}

/// A trimmed operating point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrimPoint {
    /// Trimmed state.
    pub state: State,
    /// Trimmed input.
    pub input: Input,
    /// Angle of attack, deg.
    pub alpha_deg: f64,
    /// Euclidean norm of the trimmed components of the state derivative
    /// (u, v, w, phi, theta, psi, p, q, r and altitude rates).
    pub residual_norm: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Trim tolerance on the residual norm.
pub const TRIM_TOLERANCE: f64 = 1e-10;
/// Components of the derivative that trim drives to zero.
pub const TRIMMED_COMPONENTS: [usize; 10] = [
    ix::ALT,
    ix::U,
    ix::V,
    ix::W,
    ix::PHI,
    ix::THETA,
    ix::PSI,
    ix::P,
    ix::Q,
    ix::R,
];

/// Options of the trim solver.
#[derive(Debug, Clone, Copy)]
pub struct TrimOptions {
    /// Initial alpha, deg.
    pub alpha_deg: f64,
    /// Initial elevator, deg.
    pub elevator_deg: f64,
    /// Initial equivalence ratio.
    pub equivalence_ratio: f64,
    /// Maximum Newton iterations.
    pub max_iterations: usize,
}

impl Default for TrimOptions {
    fn default() -> Self {
        Self {
            alpha_deg: 3.0,
            elevator_deg: -5.0,
            equivalence_ratio: 0.2,
            max_iterations: 50,
        }
    }
}

fn point(mach: f64, alt_ft: f64, weight_lb: f64, plant: &Plant, z: &[f64; 3]) -> (State, Input) {
    let speed = mach * plant.air_at(alt_ft).sound_speed_fps;
    let alpha = deg_to_rad(z[0]);
    let mut x = [0.0; N_STATES];
    x[ix::ALT] = alt_ft;
    x[ix::U] = speed * alpha.cos();
    x[ix::W] = speed * alpha.sin();
    x[ix::THETA] = alpha;
    x[ix::WEIGHT] = weight_lb;
    let mut u = [0.0; 4];
    u[iu::ELEVATOR] = z[1];
    u[iu::ER] = z[2];
    (x, u)
}

fn residual(plant: &Plant, x: &State, u: &Input) -> [f64; 3] {
    let (xd, _) = plant.derivative(x, u);
    [xd[ix::U], xd[ix::W], xd[ix::Q]]
}

/// Norm of the trimmed components of the derivative.
pub fn residual_norm(plant: &Plant, x: &State, u: &Input) -> f64 {
    let (xd, _) = plant.derivative(x, u);
    TRIMMED_COMPONENTS
        .iter()
        .map(|&i| xd[i] * xd[i])
        .sum::<f64>()
        .sqrt()
}

fn solve3(j: &[[f64; 3]; 3], r: &[f64; 3]) -> Option<[f64; 3]> {
    let m = nalgebra::Matrix3::from_fn(|i, k| j[i][k]);
    let v = nalgebra::Vector3::from_column_slice(r);
    m.lu().solve(&v).map(|s| [s[0], s[1], s[2]])
}

/// Trims `plant` for straight-and-level flight at `mach`, `alt_ft`, `weight_lb`.
pub fn trim(
    plant: &Plant,
    mach: f64,
    alt_ft: f64,
    weight_lb: f64,
    opts: &TrimOptions,
) -> Result<TrimPoint, TrimError> {
    for (name, v) in [("mach", mach), ("alt_ft", alt_ft), ("weight_lb", weight_lb)] {
        if !v.is_finite() {
            return Err(TrimError::Invalid(format!("{name} is not finite")));
        }
    }
    if mach <= 0.0 {
        return Err(TrimError::Invalid(format!(
            "mach must be positive, got {mach}"
        )));
    }
    if weight_lb < plant.vehicle.empty_weight_lb {
        return Err(TrimError::Invalid(format!(
            "weight_lb {weight_lb} is below the empty weight {} lb",
            plant.vehicle.empty_weight_lb
        )));
    }
    if alt_ft < 0.0 {
        return Err(TrimError::Invalid(format!(
            "alt_ft must not be negative, got {alt_ft}"
        )));
    }
    let mut z = [opts.alpha_deg, opts.elevator_deg, opts.equivalence_ratio];
    // Row scales make the Newton system and the merit function unit-consistent.
    let scale = [1.0, 1.0, 100.0];
    let merit = |z: &[f64; 3]| {
        let (x, u) = point(mach, alt_ft, weight_lb, plant, z);
        let r = residual(plant, &x, &u);
        (0..3)
            .map(|i| (r[i] * scale[i]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let steps = [0.01, 0.01, 1e-4];
    let mut iterations = 0;
    let mut f = merit(&z);
    let not_converged = |res: f64, it: usize, reason: &str| TrimError::NotConverged {
        mach,
        alt_ft,
        weight_lb,
        residual: res,
        iterations: it,
        reason: reason.into(),
    };
    while iterations < opts.max_iterations {
        let (x, u) = point(mach, alt_ft, weight_lb, plant, &z);
        if residual_norm(plant, &x, &u) < TRIM_TOLERANCE {
            break;
        }
        iterations += 1;
        let r0 = residual(plant, &x, &u);
        let mut jac = [[0.0; 3]; 3];
        for k in 0..3 {
            let mut zp = z;
            let mut zm = z;
            zp[k] += steps[k];
            zm[k] -= steps[k];
            let (xp, up) = point(mach, alt_ft, weight_lb, plant, &zp);
            let (xm, um) = point(mach, alt_ft, weight_lb, plant, &zm);
            let rp = residual(plant, &xp, &up);
            let rm = residual(plant, &xm, &um);
            for i in 0..3 {
                jac[i][k] = (rp[i] - rm[i]) / (2.0 * steps[k]) * scale[i];
            }
        }
        let rhs = [-r0[0] * scale[0], -r0[1] * scale[1], -r0[2] * scale[2]];
        let dz =
            solve3(&jac, &rhs).ok_or_else(|| not_converged(f, iterations, "singular Jacobian"))?;
        // Backtracking: a full Newton step from far away can leave the data (alpha > 14).
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            let mut zn = z;
            for k in 0..3 {
                zn[k] += t * dz[k];
            }
            zn[0] = zn[0].clamp(-10.0, 30.0);
            let fn_ = merit(&zn);
            if fn_.is_finite() && fn_ < f * (1.0 - 1e-4 * t) || fn_ < 1e-14 {
                z = zn;
                f = fn_;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    let (x, u) = point(mach, alt_ft, weight_lb, plant, &z);
    let res = residual_norm(plant, &x, &u);
    if res.is_nan() || res >= TRIM_TOLERANCE {
        return Err(not_converged(
            res,
            iterations,
            "Newton stalled or ran out of iterations",
        ));
    }
    let lim = &plant.vehicle.limits;
    let outside = |reason: String| TrimError::OutsideLimits {
        mach,
        alt_ft,
        weight_lb,
        reason,
    };
    if u[iu::ELEVATOR] < lim.elevator_deg[0] || u[iu::ELEVATOR] > lim.elevator_deg[1] {
        return Err(outside(format!(
            "elevator {:.2} deg beyond {:?}",
            u[iu::ELEVATOR],
            lim.elevator_deg
        )));
    }
    if u[iu::ER] < lim.equivalence_ratio[0] || u[iu::ER] > lim.equivalence_ratio[1] {
        return Err(outside(format!(
            "equivalence ratio {:.3} beyond {:?}",
            u[iu::ER],
            lim.equivalence_ratio
        )));
    }
    let (_, d) = plant.derivative(&x, &u);
    if d.aero_extrapolated {
        return Err(outside(format!(
            "alpha {:.2} deg / elevator {:.2} deg lie outside the aerodynamic data",
            rad_to_deg(d.alpha_rad),
            u[iu::ELEVATOR]
        )));
    }
    Ok(TrimPoint {
        state: x,
        input: u,
        alpha_deg: z[0],
        residual_norm: res,
        iterations,
    })
}
