//! Node design: trim, linearize, reduce to the 9-state design model, scale, augment and
//! synthesize; and the parallel schedule build.
//!
//! **Design model.** From the 13-state linearization keep `[alt, u, v, w, phi, theta, p, q,
//! r]` (north, east, heading and weight are not fed back and do not feed the kept states),
//! all four inputs and the outputs `[phi, theta, beta, mach]`. Inputs and outputs are scaled
//! by the weights file (`u_phys = input_scale * u`, `y = y_phys / output_scale`); the scaling is
//! stored in the artifact with the weights.
//!
//! **Imaginary-axis poles.** Altitude is an almost pure integrator in this model (its
//! eigenvalue is ~1e-6 in magnitude, of either sign), which violates the synthesis
//! assumption A4. The design model shifts it: `A[alt, alt] -= INTEGRATOR_SHIFT`
//! (1e-4 rad/s, inside the 1e-6..1e-3 band of the design notes); the shift is recorded in
//! the artifact. Verification uses the unshifted model.
//!
//! **Gamma policy.** One gamma for the whole grid: a first pass bisects gamma_opt at every
//! node, then every controller is the central controller at
//! `gamma = gamma_backoff * max_nodes gamma_opt`. A fixed gamma makes each controller an
//! analytic function of the plant data (the Riccati solutions depend smoothly on A, B, C
//! at fixed gamma), whereas a per-node `backoff * gamma_opt(node)` inherits the kinks of
//! gamma_opt and puts nodes at different distances from their optimum (where the entries
//! grow like `1 / (gamma - gamma_opt)`). The controller state is in the ZDG textbook
//! coordinates of the synthesis library at every node.

use super::artifact::{input_hash, Schedule, ScheduleNode, FORMAT_VERSION};
use super::grid::Grid;
use super::weights::{Formulation, Weights};
use super::{ScheduleError, NG, NIO, NK};
use crate::law::DESIGN_STATES;
use crate::synthesis::statespace::block_diag;
use crate::synthesis::{hinfsyn, hinfsyn_gamma, mixsyn, GeneralizedPlant, HinfOptions, StateSpace};
use nalgebra::DMatrix;
use plant::eom::ix;
use plant::linearize::LinearModel;
use plant::trim::{TrimOptions, TrimPoint};
use plant::Plant;
use rayon::prelude::*;

/// Shift applied to the altitude diagonal entry of the design model (rad/s).
pub const INTEGRATOR_SHIFT: f64 = 1e-4;

/// The design model at one point.
#[derive(Debug, Clone)]
pub struct DesignModel {
    /// Trim state and input.
    pub trim: TrimPoint,
    /// Plant outputs `[phi, theta, beta, mach]` at trim.
    pub trim_y: [f64; 4],
    /// Scaled 9-state model with the altitude shift (synthesis model).
    pub g: StateSpace,
    /// Scaled 9-state model without the shift (verification model).
    pub g_true: StateSpace,
}

/// Trims at a point; retries from other initial guesses before giving up.
pub fn trim_point(
    plant: &Plant,
    mach: f64,
    weight_lb: f64,
    alt_ft: f64,
    guess: Option<&TrimPoint>,
) -> Result<TrimPoint, ScheduleError> {
    let mut guesses = Vec::with_capacity(4);
    if let Some(g) = guess {
        guesses.push(TrimOptions {
            alpha_deg: g.alpha_deg,
            elevator_deg: g.input[plant::eom::iu::ELEVATOR],
            equivalence_ratio: g.input[plant::eom::iu::ER],
            max_iterations: 50,
        });
    }
    guesses.push(TrimOptions::default());
    guesses.push(TrimOptions {
        alpha_deg: 2.0,
        elevator_deg: -12.0,
        equivalence_ratio: 0.3,
        max_iterations: 100,
    });
    let mut last = String::new();
    for o in &guesses {
        match plant::trim::trim(plant, mach, alt_ft, weight_lb, o) {
            Ok(t) => return Ok(t),
            Err(e) => last = e.to_string(),
        }
    }
    Err(ScheduleError::Trim {
        mach,
        weight_lb,
        alt_ft,
        reason: last,
    })
}

/// Reduces and scales a linearization: `(A, B Su, Sy^-1 C, Sy^-1 D Su)` on the design states.
pub fn reduce(lin: &LinearModel, w: &Weights) -> StateSpace {
    let s = &DESIGN_STATES;
    let a = DMatrix::from_fn(NG, NG, |i, j| lin.a[(s[i], s[j])]);
    let b = DMatrix::from_fn(NG, NIO, |i, j| lin.b[(s[i], j)] * w.input_scale[j]);
    let c = DMatrix::from_fn(NIO, NG, |i, j| lin.c[(i, s[j])] / w.output_scale[i]);
    let d = DMatrix::from_fn(NIO, NIO, |i, j| {
        lin.d[(i, j)] * w.input_scale[j] / w.output_scale[i]
    });
    StateSpace { a, b, c, d }
}

/// Index of altitude among the design states.
pub fn alt_design_index() -> usize {
    DESIGN_STATES
        .iter()
        .position(|&s| s == ix::ALT)
        .unwrap_or(0)
}

/// Trims, linearizes and reduces at one point.
pub fn design_model(
    plant: &Plant,
    mach: f64,
    weight_lb: f64,
    alt_ft: f64,
    w: &Weights,
    guess: Option<&TrimPoint>,
) -> Result<DesignModel, ScheduleError> {
    let trim = trim_point(plant, mach, weight_lb, alt_ft, guess)?;
    let lin = plant::linearize::linearize(plant, &trim.state, &trim.input);
    let y = plant.outputs(&trim.state);
    let g_true = reduce(&lin, w);
    let mut g = g_true.clone();
    let ia = alt_design_index();
    g.a[(ia, ia)] -= INTEGRATOR_SHIFT;
    Ok(DesignModel {
        trim,
        trim_y: [y[0], y[1], y[2], y[3]],
        g,
        g_true,
    })
}

/// The generalized plant of the weights' formulation; the controller has `NK` states.
pub fn generalized_plant(g: &StateSpace, w: &Weights) -> Result<GeneralizedPlant, ScheduleError> {
    let (w1, w2, w3) = w.realize()?;
    match w.formulation {
        Formulation::ThreeBlock => Ok(mixsyn(g, &w1, &w2, &w3)?),
        Formulation::InputChannel => {
            let wd = w.input_weight.unwrap_or([1.0; 4]);
            Ok(input_channel_plant(g, &w1, &w2, &w3, &wd))
        }
    }
}

/// Eq. 5-5 with an input disturbance: inputs `[w; d; u]`, the plant is driven by
/// `u_G = u + Wd d`, `z = [W1 e; W2 u_G; W3 yG]`, `y = e = w - yG`; state
/// `[x_G; x_W1; x_W3]` (`W2` static).
pub fn input_channel_plant(
    g: &StateSpace,
    w1: &StateSpace,
    w2: &StateSpace,
    w3: &StateSpace,
    wd: &[f64; 4],
) -> GeneralizedPlant {
    let (ng, n1, n3) = (g.nstates(), w1.nstates(), w3.nstates());
    let (ny, nu) = (g.noutputs(), g.ninputs());
    let n = ng + n1 + n3;
    let wdm = DMatrix::from_fn(nu, nu, |i, j| if i == j { wd[i] } else { 0.0 });
    // u_G = Mug [w; d; u], yG = C xG + D u_G, e = w - yG.
    let nin = ny + nu + nu;
    let mut mug = DMatrix::zeros(nu, nin);
    mug.view_mut((0, ny), (nu, nu)).copy_from(&wdm);
    mug.view_mut((0, ny + nu), (nu, nu)).fill_with_identity();
    let mut mw = DMatrix::zeros(ny, nin);
    mw.view_mut((0, 0), (ny, ny)).fill_with_identity();
    // yG = C xG + Dyg in ; e = -C xG + De in.
    let dyg = &g.d * &mug;
    let de = &mw - &dyg;
    let a = {
        let mut a = block_diag(&block_diag(&g.a, &w1.a), &w3.a);
        a.view_mut((ng, 0), (n1, ng)).copy_from(&(-&w1.b * &g.c));
        a.view_mut((ng + n1, 0), (n3, ng))
            .copy_from(&(&w3.b * &g.c));
        a
    };
    let mut b = DMatrix::zeros(n, nin);
    b.view_mut((0, 0), (ng, nin)).copy_from(&(&g.b * &mug));
    b.view_mut((ng, 0), (n1, nin)).copy_from(&(&w1.b * &de));
    b.view_mut((ng + n1, 0), (n3, nin))
        .copy_from(&(&w3.b * &dyg));
    let (q1, q2, q3) = (w1.noutputs(), w2.noutputs(), w3.noutputs());
    let p = q1 + q2 + q3 + ny;
    let mut c = DMatrix::zeros(p, n);
    let mut d = DMatrix::zeros(p, nin);
    c.view_mut((0, 0), (q1, ng)).copy_from(&(-&w1.d * &g.c));
    c.view_mut((0, ng), (q1, n1)).copy_from(&w1.c);
    d.view_mut((0, 0), (q1, nin)).copy_from(&(&w1.d * &de));
    d.view_mut((q1, 0), (q2, nin)).copy_from(&(&w2.d * &mug));
    let r3 = q1 + q2;
    c.view_mut((r3, 0), (q3, ng)).copy_from(&(&w3.d * &g.c));
    c.view_mut((r3, ng + n1), (q3, n3)).copy_from(&w3.c);
    d.view_mut((r3, 0), (q3, nin)).copy_from(&(&w3.d * &dyg));
    let ry = q1 + q2 + q3;
    c.view_mut((ry, 0), (ny, ng)).copy_from(&(-&g.c));
    d.view_mut((ry, 0), (ny, nin)).copy_from(&de);
    GeneralizedPlant {
        p: StateSpace { a, b, c, d },
        nmeas: ny,
        ncon: nu,
    }
}

/// Options of the schedule build.
#[derive(Debug, Clone)]
pub struct BuildOptions {
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Relative bisection tolerance of the gamma_opt pass.
    pub rtol: f64,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            progress: false,
            rtol: 1e-3,
        }
    }
}

fn node_err(p: (f64, f64, f64), reason: String) -> ScheduleError {
    ScheduleError::Node {
        mach: p.0,
        weight_lb: p.1,
        alt_ft: p.2,
        reason,
    }
}

/// Synthesizes the central controller at a fixed gamma and checks its shape (17 states,
/// `D = 0`).
pub fn synthesize_at(
    gp: &GeneralizedPlant,
    gamma: f64,
) -> Result<StateSpace, crate::synthesis::SynthesisError> {
    let sol = hinfsyn_gamma(&gp.p, gp.nmeas, gp.ncon, gamma, &HinfOptions::default())?;
    Ok(sol.k)
}

/// gamma_opt of one generalized plant (bisection to `rtol`).
pub fn gamma_opt(
    gp: &GeneralizedPlant,
    rtol: f64,
) -> Result<f64, crate::synthesis::SynthesisError> {
    let o = HinfOptions {
        rtol,
        backoff: 1.0,
        ..Default::default()
    };
    Ok(hinfsyn(&gp.p, gp.nmeas, gp.ncon, &o)?.gamma_opt_estimate)
}

fn progress_bar(show: bool, n: usize, msg: &'static str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(n as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>12} [{elapsed_precise}] {wide_bar} {pos}/{len} ({eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb.set_message(msg);
    pb
}

/// Progress bar for long parallel loops (hidden when `show` is false).
pub fn progress(show: bool, n: usize, msg: &'static str) -> indicatif::ProgressBar {
    progress_bar(show, n, msg)
}

/// Builds the schedule on `grid` with `weights` on all cores.
pub fn build_schedule(
    plant: &Plant,
    grid: &Grid,
    weights: &Weights,
    opts: &BuildOptions,
) -> Result<Schedule, ScheduleError> {
    grid.validate()?;
    weights.validate(&weights.name)?;
    let n = grid.len();
    // Pass 1: trim, design model, generalized plant and gamma_opt at every node.
    let pb = progress_bar(opts.progress, n, "gamma_opt");
    let models: Vec<(DesignModel, GeneralizedPlant, f64)> = (0..n)
        .into_par_iter()
        .map(|idx| {
            let p = grid.point(idx);
            let dm = design_model(plant, p.0, p.1, p.2, weights, None)?;
            let gp = generalized_plant(&dm.g, weights)?;
            let g = gamma_opt(&gp, opts.rtol).map_err(|e| node_err(p, e.to_string()))?;
            pb.inc(1);
            Ok((dm, gp, g))
        })
        .collect::<Result<_, ScheduleError>>()?;
    pb.finish_and_clear();
    let (worst_idx, gmax) = models
        .iter()
        .enumerate()
        .map(|(i, m)| (i, m.2))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let gamma = weights.gamma_backoff * gmax;
    // Pass 2: central controllers at the common gamma.
    let pb = progress_bar(opts.progress, n, "controllers");
    let nodes: Vec<ScheduleNode> = models
        .par_iter()
        .enumerate()
        .map(|(idx, (dm, gp, gopt))| {
            let p = grid.point(idx);
            let k = synthesize_at(gp, gamma).map_err(|e| node_err(p, e.to_string()))?;
            let dk = k.d.amax();
            if k.nstates() != NK || !(dk <= 1e-9 * (1.0 + k.c.amax() * k.b.amax())) {
                return Err(node_err(
                    p,
                    format!(
                        "controller has {} states and max |D| {:.1e} (expected {NK} and 0)",
                        k.nstates(),
                        dk
                    ),
                ));
            }
            pb.inc(1);
            Ok(pack_node(p, dm, &k, gamma, *gopt))
        })
        .collect::<Result<_, ScheduleError>>()?;
    pb.finish_and_clear();
    Ok(Schedule {
        format_version: FORMAT_VERSION,
        input_hash: input_hash(grid, weights),
        code_version: super::artifact::code_version(),
        grid: grid.clone(),
        weights: weights.clone(),
        integrator_shift: INTEGRATOR_SHIFT,
        gamma,
        gamma_opt_max: gmax,
        gamma_opt_argmax: worst_idx as u64,
        nodes,
    })
}

/// Packs a node of the artifact from its design model and controller.
pub fn pack_node(
    p: (f64, f64, f64),
    dm: &DesignModel,
    k: &StateSpace,
    gamma: f64,
    gamma_opt: f64,
) -> ScheduleNode {
    let rm = |m: &nalgebra::DMatrix<f64>| {
        let mut v = Vec::with_capacity(m.len());
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                v.push(m[(i, j)]);
            }
        }
        v
    };
    ScheduleNode {
        point: p,
        trim_u: dm.trim.input,
        trim_y: dm.trim_y,
        trim_alpha_deg: dm.trim.alpha_deg,
        ak: rm(&k.a),
        bk: rm(&k.b),
        ck: rm(&k.c),
        gamma,
        gamma_opt,
    }
}
