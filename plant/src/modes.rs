//! Mode analysis of thesis section 4.4: trim and linearize over a Mach sweep at fixed
//! altitude and weight, split A into its longitudinal and lateral-directional blocks,
//! and report eigenvalues, normalized eigenvector magnitudes, a heuristic mode
//! classification and the Frobenius norms of eq. 4-12.
//!
//! State split. Longitudinal: `[alt_ft, u_fps, w_fps, theta_rad, q_radps]`;
//! lateral-directional: `[v_fps, phi_rad, p_radps, r_radps]`. North, east and psi are
//! left out because nothing in the dynamics depends on them (they are neutral
//! integrators with zero eigenvalues that carry no information), and weight is left
//! out because it only drifts with fuel burn.
//!
//! Eigenvector scaling. Velocity components are divided by the trim airspeed `U0`
//! (`u/U0`, `v/U0 ~ beta`, `w/U0 ~ alpha`), as in thesis Figures 14 and 19, so that
//! they are comparable with angles and rates. Altitude is made dimensionless as
//! `g h / U0^2` (potential over twice the kinetic specific energy): the phugoid trades
//! `u/U0` against exactly this quantity, while `h/U0` (seconds) would be ~25x theta in
//! the phugoid and swamp every slow mode. The eigenvectors are those of the
//! similarity-scaled block `S A S^-1`, normalized to unit Euclidean length; the reported
//! magnitude of a state is the modulus `A_n` of its complex entry.

use crate::eom::{iu, ix, Plant, STATE_NAMES};
use crate::linearize::{linearize, LinearModel};
use crate::trim::{trim, TrimError, TrimOptions, TrimPoint};
use crate::units::G0_FTPS2;
use nalgebra::{Complex, DMatrix};
use serde::Serialize;
use thiserror::Error;

/// Longitudinal states, in the order used for the longitudinal block.
pub const LONGITUDINAL_STATES: [usize; 5] = [ix::ALT, ix::U, ix::W, ix::THETA, ix::Q];
/// Lateral-directional states, in the order used for the lateral block.
pub const LATERAL_STATES: [usize; 4] = [ix::V, ix::PHI, ix::P, ix::R];
/// The dynamic states whose 9x9 block of A is split into longitudinal, lateral and cross parts.
pub const DYNAMIC_STATES: [usize; 9] = [
    ix::ALT,
    ix::U,
    ix::V,
    ix::W,
    ix::PHI,
    ix::THETA,
    ix::P,
    ix::Q,
    ix::R,
];

/// Imaginary parts below this (relative to `1 + |lambda|`) count as a real eigenvalue.
const REAL_TOL: f64 = 1e-8;

/// Why a sweep could not be run at all (individual untrimmable points are skipped instead).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModesError {
    /// Sweep arguments out of range or not finite.
    #[error("invalid mode sweep: {0}")]
    Invalid(String),
}

/// Which axis a mode belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// Longitudinal block.
    Longitudinal,
    /// Lateral-directional block.
    Lateral,
}

impl Axis {
    /// Lower-case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Longitudinal => "longitudinal",
            Self::Lateral => "lateral",
        }
    }

    /// State indices of this axis' block.
    pub fn states(self) -> &'static [usize] {
        match self {
            Self::Longitudinal => &LONGITUDINAL_STATES,
            Self::Lateral => &LATERAL_STATES,
        }
    }

    /// Labels of the scaled eigenvector components, aligned with [`Axis::states`].
    pub fn component_labels(self) -> &'static [&'static str] {
        match self {
            Self::Longitudinal => &["gh/U0^2", "u/U0", "w/U0", "theta", "q"],
            Self::Lateral => &["v/U0", "phi", "p", "r"],
        }
    }
}

/// Heuristic mode name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    /// Longitudinal, dominated by q and w/U0 (alpha).
    ShortPeriod,
    /// Longitudinal, complex, dominated by theta and u/U0.
    Phugoid,
    /// Longitudinal, slow real mode dominated by altitude.
    Altitude,
    /// Lateral, real, dominated by p.
    Roll,
    /// Lateral, slow real mode dominated by phi.
    Spiral,
    /// Lateral, dominated by v/U0 (beta) and r; complex or a real pair.
    DutchRoll,
    /// Lateral, complex, dominated by phi and p (coupled roll/spiral).
    LateralPhugoid,
}

impl ModeKind {
    /// Position in the mode numbering: short period, phugoid, altitude; roll, Dutch roll,
    /// lateral phugoid, spiral (so low Mach reads DR, DR, LP, LP and high Mach roll, DR, DR,
    /// spiral, as in thesis Table 5).
    pub fn rank(self) -> u8 {
        match self {
            Self::ShortPeriod => 0,
            Self::Phugoid => 1,
            Self::Altitude => 2,
            Self::Roll => 3,
            Self::DutchRoll => 4,
            Self::LateralPhugoid => 5,
            Self::Spiral => 6,
        }
    }

    /// Lower-case name used in files and legends.
    pub fn name(self) -> &'static str {
        match self {
            Self::ShortPeriod => "short_period",
            Self::Phugoid => "phugoid",
            Self::Altitude => "altitude",
            Self::Roll => "roll",
            Self::Spiral => "spiral",
            Self::DutchRoll => "dutch_roll",
            Self::LateralPhugoid => "lateral_phugoid",
        }
    }
}

/// One eigenvalue of an axis block with its eigenvector magnitudes and classification.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Mode number within the axis at this Mach, 1-based: by class ([`ModeKind::rank`]),
    /// then ascending real and imaginary part.
    pub index: usize,
    /// Real part, 1/s.
    pub re: f64,
    /// Imaginary part, rad/s.
    pub im: f64,
    /// Natural frequency `|lambda|`, rad/s.
    pub wn_radps: f64,
    /// Damping ratio `-re / |lambda|` (negative when unstable; 0 when `lambda = 0`).
    pub zeta: f64,
    /// Heuristic classification (see [`classify`]).
    pub kind: ModeKind,
    /// Moduli of the unit scaled eigenvector, aligned with [`Axis::component_labels`].
    pub magnitudes: Vec<f64>,
}

/// Frobenius norms (eq. 4-12) of the blocks of the 9x9 dynamic part of A, in raw state units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BlockNorms {
    /// Norm of the 5x5 longitudinal block.
    pub longitudinal: f64,
    /// Norm of the 4x4 lateral-directional block.
    pub lateral: f64,
    /// Norm of what remains of the 9x9 dynamic block when both axis blocks are removed.
    pub cross: f64,
}

/// The trim figures reported for each Mach.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrimSummary {
    /// Angle of attack (= pitch attitude), deg.
    pub alpha_deg: f64,
    /// Elevator, deg.
    pub elevator_deg: f64,
    /// Equivalence ratio.
    pub equivalence_ratio: f64,
    /// Trim airspeed U0, ft/s (the eigenvector velocity scale).
    pub airspeed_fps: f64,
    /// Trim residual norm.
    pub residual_norm: f64,
    /// Newton iterations.
    pub iterations: usize,
}

/// The mode analysis at one Mach number.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MachPoint {
    /// Mach number.
    pub mach: f64,
    /// Trim summary.
    pub trim: TrimSummary,
    /// Longitudinal modes.
    pub longitudinal: Vec<Mode>,
    /// Lateral-directional modes.
    pub lateral: Vec<Mode>,
    /// Block norms.
    pub norms: BlockNorms,
}

/// A Mach number of the sweep that was skipped, with the reason.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkippedPoint {
    /// Mach number.
    pub mach: f64,
    /// Why it was skipped (the trim error).
    pub reason: String,
}

/// Sweep settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SweepOptions {
    /// First Mach number.
    pub mach_start: f64,
    /// Last Mach number (included).
    pub mach_end: f64,
    /// Mach step.
    pub mach_step: f64,
    /// Altitude, ft.
    pub alt_ft: f64,
    /// Weight, lb.
    pub weight_lb: f64,
}

impl Default for SweepOptions {
    /// The thesis sweep: Mach 2 to 23 at 70,000 ft and 225,000 lb.
    fn default() -> Self {
        Self {
            mach_start: 2.0,
            mach_end: 23.0,
            mach_step: 0.25,
            alt_ft: 70_000.0,
            weight_lb: 225_000.0,
        }
    }
}

/// Upper bound on the number of sweep points, so a tiny step cannot run for hours.
pub const MAX_SWEEP_POINTS: usize = 10_000;

impl SweepOptions {
    /// The Mach numbers of the sweep; fails on non-finite or out-of-order values.
    pub fn machs(&self) -> Result<Vec<f64>, ModesError> {
        let bad = |m: String| Err(ModesError::Invalid(m));
        for (name, v) in [
            ("mach_start", self.mach_start),
            ("mach_end", self.mach_end),
            ("mach_step", self.mach_step),
            ("alt_ft", self.alt_ft),
            ("weight_lb", self.weight_lb),
        ] {
            if !v.is_finite() {
                return bad(format!("{name} is not finite ({v})"));
            }
        }
        for (name, v) in [("mach_start", self.mach_start), ("mach_end", self.mach_end)] {
            crate::ranges::check(
                name,
                v,
                crate::ranges::MACH.0,
                crate::ranges::MACH.1,
                true,
                "",
            )
            .map_err(|e| ModesError::Invalid(e.into()))?;
        }
        crate::ranges::check_condition(
            ["mach_start", "alt_ft", "weight_lb"],
            self.mach_start,
            self.alt_ft,
            self.weight_lb,
        )
        .map_err(|e| ModesError::Invalid(e.into()))?;
        if self.mach_end < self.mach_start {
            return bad(format!(
                "mach_end {} is below mach_start {}",
                self.mach_end, self.mach_start
            ));
        }
        if self.mach_step <= 0.0 {
            return bad(format!(
                "mach_step must be positive, got {}",
                self.mach_step
            ));
        }
        let span = (self.mach_end - self.mach_start) / self.mach_step;
        // Tolerance so that 2..23 by 0.25 includes 23 despite rounding.
        let n = (span + 1e-9).floor() as usize + 1;
        if span + 1.0 > MAX_SWEEP_POINTS as f64 {
            return bad(format!(
                "{:.0} sweep points exceed the limit of {MAX_SWEEP_POINTS}; use a larger mach_step",
                span + 1.0
            ));
        }
        Ok((0..n)
            .map(|i| self.mach_start + i as f64 * self.mach_step)
            .collect())
    }
}

/// The whole sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeSweep {
    /// Settings used.
    pub options: SweepOptions,
    /// Longitudinal state names, in block order.
    pub longitudinal_states: Vec<&'static str>,
    /// Longitudinal eigenvector component labels (scaled), in block order.
    pub longitudinal_components: Vec<&'static str>,
    /// Lateral state names, in block order.
    pub lateral_states: Vec<&'static str>,
    /// Lateral eigenvector component labels (scaled), in block order.
    pub lateral_components: Vec<&'static str>,
    /// Analysed points, ascending Mach.
    pub points: Vec<MachPoint>,
    /// Points that could not be trimmed.
    pub skipped: Vec<SkippedPoint>,
}

/// Trims at every Mach of `opts` and analyses each trimmed point. Each Mach is
/// warm-started from the previous trim (the trim moves smoothly with Mach, and a cold
/// start far from the solution can leave the aero data); on failure it retries from the
/// default guess, and if that fails too the point is recorded in `skipped`.
pub fn sweep(plant: &Plant, opts: &SweepOptions) -> Result<ModeSweep, ModesError> {
    let machs = opts.machs()?;
    let mut points = Vec::new();
    let mut skipped = Vec::new();
    let mut warm: Option<TrimOptions> = None;
    for mach in machs {
        let first = warm
            .map(|w| trim(plant, mach, opts.alt_ft, opts.weight_lb, &w))
            .unwrap_or_else(|| {
                trim(
                    plant,
                    mach,
                    opts.alt_ft,
                    opts.weight_lb,
                    &TrimOptions::default(),
                )
            });
        let result = match first {
            Ok(tp) => Ok(tp),
            Err(e) if warm.is_some() => trim(
                plant,
                mach,
                opts.alt_ft,
                opts.weight_lb,
                &TrimOptions::default(),
            )
            .map_err(|_| e),
            Err(e) => Err(e),
        };
        match result {
            Ok(tp) => {
                warm = Some(TrimOptions {
                    alpha_deg: tp.alpha_deg,
                    elevator_deg: tp.input[iu::ELEVATOR],
                    equivalence_ratio: tp.input[iu::ER],
                    ..TrimOptions::default()
                });
                points.push(analyze_trim(plant, mach, &tp));
            }
            Err(e @ TrimError::Invalid(_)) => {
                return Err(ModesError::Invalid(e.to_string()));
            }
            Err(e) => skipped.push(SkippedPoint {
                mach,
                reason: e.to_string(),
            }),
        }
    }
    Ok(ModeSweep {
        options: *opts,
        longitudinal_states: LONGITUDINAL_STATES
            .iter()
            .map(|&i| STATE_NAMES[i])
            .collect(),
        longitudinal_components: Axis::Longitudinal.component_labels().to_vec(),
        lateral_states: LATERAL_STATES.iter().map(|&i| STATE_NAMES[i]).collect(),
        lateral_components: Axis::Lateral.component_labels().to_vec(),
        points,
        skipped,
    })
}

/// Linearizes about a trim point and analyses both axes.
pub fn analyze_trim(plant: &Plant, mach: f64, tp: &TrimPoint) -> MachPoint {
    let lm = linearize(plant, &tp.state, &tp.input);
    let x = &tp.state;
    let u0 = (x[ix::U].powi(2) + x[ix::V].powi(2) + x[ix::W].powi(2)).sqrt();
    MachPoint {
        mach,
        trim: TrimSummary {
            alpha_deg: tp.alpha_deg,
            elevator_deg: tp.input[iu::ELEVATOR],
            equivalence_ratio: tp.input[iu::ER],
            airspeed_fps: u0,
            residual_norm: tp.residual_norm,
            iterations: tp.iterations,
        },
        longitudinal: axis_modes(&lm, Axis::Longitudinal, u0),
        lateral: axis_modes(&lm, Axis::Lateral, u0),
        norms: block_norms(&lm),
    }
}

/// Frobenius norms of the longitudinal, lateral and cross-axis parts of A (eq. 4-12).
pub fn block_norms(lm: &LinearModel) -> BlockNorms {
    let mut long = 0.0;
    let mut lat = 0.0;
    let mut cross = 0.0;
    for &i in &DYNAMIC_STATES {
        for &j in &DYNAMIC_STATES {
            let a2 = lm.a[(i, j)].powi(2);
            if LONGITUDINAL_STATES.contains(&i) && LONGITUDINAL_STATES.contains(&j) {
                long += a2;
            } else if LATERAL_STATES.contains(&i) && LATERAL_STATES.contains(&j) {
                lat += a2;
            } else {
                cross += a2;
            }
        }
    }
    BlockNorms {
        longitudinal: long.sqrt(),
        lateral: lat.sqrt(),
        cross: cross.sqrt(),
    }
}

/// Scale of state `i` in the eigenvector (see the module doc): velocities by `1/U0`,
/// altitude by `g/U0^2`.
fn state_scale(i: usize, u0: f64) -> f64 {
    match i {
        ix::ALT => G0_FTPS2 / (u0 * u0),
        ix::U | ix::V | ix::W => 1.0 / u0,
        _ => 1.0,
    }
}

/// Eigenvalues, unit scaled eigenvector magnitudes and classification of one axis block.
pub fn axis_modes(lm: &LinearModel, axis: Axis, u0: f64) -> Vec<Mode> {
    let idx = axis.states();
    let s: Vec<f64> = idx.iter().map(|&i| state_scale(i, u0)).collect();
    let n = idx.len();
    // S A S^-1 has the eigenvalues of A and eigenvectors S x.
    let a = DMatrix::from_fn(n, n, |i, j| lm.a[(idx[i], idx[j])] * s[i] / s[j]);
    // A non-finite or non-converging block gives NaN modes rather than an endless loop.
    let mut eig: Vec<Complex<f64>> = crate::linearize::complex_eigenvalues(&a)
        .unwrap_or_else(|_| vec![Complex::new(f64::NAN, f64::NAN); n]);
    eig.sort_by(|p, q| p.re.total_cmp(&q.re).then(p.im.total_cmp(&q.im)));
    let mut modes: Vec<Mode> = eig
        .iter()
        .enumerate()
        .map(|(k, &lambda)| {
            let wn = lambda.norm();
            let is_real = lambda.im.abs() <= REAL_TOL * (1.0 + wn);
            let lambda = if is_real {
                Complex::new(lambda.re, 0.0)
            } else {
                lambda
            };
            let mags = eigenvector_magnitudes(&a, lambda);
            Mode {
                index: k,
                re: lambda.re,
                im: lambda.im,
                wn_radps: wn,
                zeta: if wn > 0.0 { -lambda.re / wn } else { 0.0 },
                // Placeholder overwritten by `classify` below, which needs all modes.
                kind: ModeKind::ShortPeriod,
                magnitudes: mags,
            }
        })
        .collect();
    let kinds = classify(axis, &modes);
    for (m, k) in modes.iter_mut().zip(kinds) {
        m.kind = k;
    }
    // Number by class first so that a mode index follows one physical mode across Mach
    // wherever the classification is stable (ordering by eigenvalue alone reshuffles the
    // indices whenever e.g. the altitude pole changes sign).
    modes.sort_by(|a, b| {
        a.kind
            .rank()
            .cmp(&b.kind.rank())
            .then(a.re.total_cmp(&b.re))
            .then(a.im.total_cmp(&b.im))
    });
    for (k, m) in modes.iter_mut().enumerate() {
        m.index = k + 1;
    }
    modes
}

/// Moduli of the unit eigenvector of `a` for `lambda`: the right singular vector of
/// `A - lambda I` with the smallest singular value (robust for the near-defective
/// pairs that occur where a complex pair splits into two real poles).
fn eigenvector_magnitudes(a: &DMatrix<f64>, lambda: Complex<f64>) -> Vec<f64> {
    let n = a.nrows();
    let m = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(a[(i, j)], 0.0)
            - if i == j {
                lambda
            } else {
                Complex::new(0.0, 0.0)
            }
    });
    let svd = m.svd(false, true);
    let (kmin, _) =
        svd.singular_values
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |acc, (k, &s)| {
                    if s < acc.1 {
                        (k, s)
                    } else {
                        acc
                    }
                },
            );
    let vt = svd.v_t.expect("v_t was requested");
    let row: Vec<f64> = (0..n).map(|j| vt[(kmin, j)].norm()).collect();
    let norm = row.iter().map(|x| x * x).sum::<f64>().sqrt();
    row.iter().map(|x| x / norm).collect()
}

/// Whether a mode is an oscillatory (complex) mode.
fn is_complex(m: &Mode) -> bool {
    m.im.abs() > REAL_TOL * (1.0 + m.wn_radps)
}

/// Candidate pairs for a second-order mode: each complex-conjugate pair, and every two
/// real modes (a real pair such as the split short period or the real Dutch roll),
/// as index pairs into `modes`, restricted to the still unassigned `free` modes.
fn candidate_pairs(modes: &[Mode], free: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..modes.len() {
        for j in i + 1..modes.len() {
            if !free[i] || !free[j] {
                continue;
            }
            let (a, b) = (&modes[i], &modes[j]);
            let conjugate = is_complex(a)
                && is_complex(b)
                && (a.re - b.re).abs() <= 1e-9 * (1.0 + a.wn_radps)
                && (a.im + b.im).abs() <= 1e-9 * (1.0 + a.wn_radps);
            if conjugate || (!is_complex(a) && !is_complex(b)) {
                out.push((i, j));
            }
        }
    }
    out
}

/// The free pair maximizing the smaller of its two members' `score`.
fn best_pair(
    modes: &[Mode],
    free: &[bool],
    score: impl Fn(&Mode) -> f64,
) -> Option<(usize, usize)> {
    candidate_pairs(modes, free)
        .into_iter()
        .map(|(i, j)| ((i, j), score(&modes[i]).min(score(&modes[j]))))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(p, _)| p)
}

/// Heuristic classification of the modes of one axis from their eigenvalues and scaled
/// eigenvectors. These are heuristics in the spirit of thesis section 4.4, not
/// definitions: they always name every mode, and near the Mach numbers where modes
/// change character (about 4.5 to 6) the names can flip between neighbouring points.
/// Shares are compared between modes, not against fixed thresholds, because e.g. the
/// `v/U0` entry of a real Dutch roll is small in absolute terms (~0.08) but two orders
/// above that of the other lateral modes.
///
/// Longitudinal (components gh/U0^2, u/U0, w/U0, theta, q), in this order:
/// 1. altitude: the real mode of smallest |lambda| (the near-neutral altitude integrator);
/// 2. phugoid: of the remaining complex pairs and pairs of real modes, the pair whose
///    weaker member has the largest share `(theta + u/U0) / (theta + u/U0 + w/U0 + q)`;
/// 3. short period: the rest (q and w/U0 dominated; a real pair of opposite sign when
///    the CG is aft of the moment reference centre).
///
/// Lateral (components v/U0, phi, p, r), in this order:
/// 1. Dutch roll: the complex pair or pair of real modes whose weaker member has the
///    largest `v/U0 + r` share;
/// 2. lateral phugoid: a remaining complex pair (coupled roll/spiral, phi and p);
/// 3. roll: of the remaining real modes, the one with the largest `p / phi` (the fastest,
///    since `p = lambda phi` in a real roll-angle mode);
/// 4. spiral: any other remaining real mode (slow, phi dominated).
pub fn classify(axis: Axis, modes: &[Mode]) -> Vec<ModeKind> {
    let n = modes.len();
    let mut kinds: Vec<Option<ModeKind>> = vec![None; n];
    let free = |kinds: &[Option<ModeKind>]| kinds.iter().map(Option::is_none).collect::<Vec<_>>();
    match axis {
        Axis::Longitudinal => {
            if let Some(i) = (0..n)
                .filter(|&i| !is_complex(&modes[i]))
                .min_by(|&a, &b| modes[a].wn_radps.total_cmp(&modes[b].wn_radps))
            {
                kinds[i] = Some(ModeKind::Altitude);
            }
            let share = |m: &Mode| {
                let g = &m.magnitudes;
                let slow = g[3] + g[1];
                slow / (slow + g[2] + g[4]).max(f64::MIN_POSITIVE)
            };
            if let Some((i, j)) = best_pair(modes, &free(&kinds), share) {
                kinds[i] = Some(ModeKind::Phugoid);
                kinds[j] = Some(ModeKind::Phugoid);
            }
            kinds
                .into_iter()
                .map(|k| k.unwrap_or(ModeKind::ShortPeriod))
                .collect()
        }
        Axis::Lateral => {
            let beta_yaw = |m: &Mode| m.magnitudes[0] + m.magnitudes[3];
            if let Some((i, j)) = best_pair(modes, &free(&kinds), beta_yaw) {
                kinds[i] = Some(ModeKind::DutchRoll);
                kinds[j] = Some(ModeKind::DutchRoll);
            }
            for i in 0..n {
                if kinds[i].is_none() && is_complex(&modes[i]) {
                    kinds[i] = Some(ModeKind::LateralPhugoid);
                }
            }
            let roll_ratio = |m: &Mode| m.magnitudes[2] / m.magnitudes[1].max(f64::MIN_POSITIVE);
            if let Some(i) = (0..n)
                .filter(|&i| kinds[i].is_none())
                .max_by(|&a, &b| roll_ratio(&modes[a]).total_cmp(&roll_ratio(&modes[b])))
            {
                kinds[i] = Some(ModeKind::Roll);
            }
            kinds
                .into_iter()
                .map(|k| k.unwrap_or(ModeKind::Spiral))
                .collect()
        }
    }
}
