//! Randomized campaign of mixed-sensitivity plants against the slycot reference (issue 18).
//!
//! [`campaign`] draws plants "of the kind a user brings", one class per index in turn
//! ([`PlantClass::ALL`]), each from its own ChaCha8 stream of a fixed seed, so plant `i` does
//! not depend on how many plants are drawn. Every plant gets weights of the shared cases'
//! shape: per output a first-order W1 `(s/M + wb)/(s + eps wb)` (sometimes strictly proper,
//! like p5), per input a static W2, per output a first-order W3 `(s + wt)/(tau s + 2 wt)`.
//!
//! Matrix entries are rounded to 8 significant digits and weight coefficients to 3, so that
//! the exported JSON is short and reads back exactly in any language (the reference script
//! `scripts/slycot_baseline.py --campaign` computes SLICOT's gamma_opt from that file).
//! The two reject classes keep their defect exactly through the rounding: the integrator is
//! a zero column of A, the uncontrollable mode a zero row block of A and B.

use super::case::HinfCase;
use super::hinf::{check_loop, hinfsyn, HinfOptions};
use super::mixsyn::Tf;
use super::statespace::{lft_lower, StateSpace};
use super::SynthesisError;
use nalgebra::{Complex, DMatrix};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

/// Seed of the stored campaign (`controller/tests/data/campaign/`).
pub const CAMPAIGN_SEED: u64 = 0x1818_2026;

/// Number of plants in the stored campaign (100 per class).
pub const CAMPAIGN_SIZE: usize = 1100;

/// Name of this generator in the exported files; bump it when the generator changes.
pub const GENERATOR: &str = "controller::synthesis::campaign v1";

/// Kind of plant drawn by the campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PlantClass {
    /// Every pole in the open left half plane.
    Stable,
    /// One real right-half-plane pole (0.05..3).
    OneUnstable,
    /// Two real right-half-plane poles.
    TwoUnstable,
    /// One real unstable pole near the origin (1e-4..1e-2).
    UnstableNearOrigin,
    /// An altitude-like pole near -1e-3.
    AltitudeLike,
    /// A lightly damped pair (zeta 0.01..0.1).
    LightlyDamped,
    /// States scaled by 1e-4..1e4 (stable or with one unstable pole).
    BadlyScaled,
    /// More measurements than controls.
    NonSquare,
    /// Issue 18's plant: 9 states, 4x4, a pole near +1.2, one near -1e-3 and a pair with
    /// wn near 1.5 and zeta near 0.05.
    Issue18,
    /// An exact integrator in G: no H-infinity controller exists (expected rejection).
    ImaginaryAxis,
    /// An unstable mode that no control input reaches (expected rejection).
    Unstabilizable,
}

impl PlantClass {
    /// All classes, in the order the campaign cycles through them.
    pub const ALL: [PlantClass; 11] = [
        PlantClass::Stable,
        PlantClass::OneUnstable,
        PlantClass::TwoUnstable,
        PlantClass::UnstableNearOrigin,
        PlantClass::AltitudeLike,
        PlantClass::LightlyDamped,
        PlantClass::BadlyScaled,
        PlantClass::NonSquare,
        PlantClass::Issue18,
        PlantClass::ImaginaryAxis,
        PlantClass::Unstabilizable,
    ];

    /// Short name used in the exported files and the result tables.
    pub fn name(self) -> &'static str {
        match self {
            PlantClass::Stable => "stable",
            PlantClass::OneUnstable => "one_unstable",
            PlantClass::TwoUnstable => "two_unstable",
            PlantClass::UnstableNearOrigin => "unstable_near_origin",
            PlantClass::AltitudeLike => "altitude_like",
            PlantClass::LightlyDamped => "lightly_damped",
            PlantClass::BadlyScaled => "badly_scaled",
            PlantClass::NonSquare => "non_square",
            PlantClass::Issue18 => "issue18",
            PlantClass::ImaginaryAxis => "imaginary_axis",
            PlantClass::Unstabilizable => "unstabilizable",
        }
    }

    /// Inverse of [`PlantClass::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Whether the class is built so that no stabilizing H-infinity controller exists.
    pub fn expects_rejection(self) -> bool {
        matches!(self, PlantClass::ImaginaryAxis | PlantClass::Unstabilizable)
    }
}

/// One plant of the campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignPlant {
    /// Position in the campaign (also the ChaCha8 stream it was drawn from).
    pub index: usize,
    /// Its class.
    pub class: PlantClass,
    /// G and the weights, in the case-file form.
    pub case: HinfCase,
}

/// Rounds to `digits` significant decimal digits (the value then prints and parses exactly).
fn round_sig(x: f64, digits: usize) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{:.*e}", digits - 1, x)
        .parse()
        .expect("formatted float")
}

fn log_uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    (rng.gen_range(lo.ln()..hi.ln())).exp()
}

/// A pole, or a complex pair `re +- i im` (two states).
#[derive(Clone, Copy)]
enum Mode {
    Real(f64),
    Pair(f64, f64),
}

fn pair(wn: f64, zeta: f64) -> Mode {
    Mode::Pair(-zeta * wn, wn * (1.0 - zeta * zeta).sqrt())
}

fn states(modes: &[Mode]) -> usize {
    modes
        .iter()
        .map(|m| match m {
            Mode::Real(_) => 1,
            Mode::Pair(..) => 2,
        })
        .sum()
}

/// Fills up to `n` states with well-damped stable modes (poles 0.05..20, zeta 0.15..0.9).
fn fill_stable(rng: &mut ChaCha8Rng, modes: &mut Vec<Mode>, n: usize) {
    while states(modes) < n {
        if n - states(modes) >= 2 && rng.gen_bool(0.5) {
            let wn = log_uniform(rng, 0.1, 10.0);
            let zeta = rng.gen_range(0.15..0.9);
            modes.push(pair(wn, zeta));
        } else {
            modes.push(Mode::Real(-log_uniform(rng, 0.05, 20.0)));
        }
    }
}

/// Modal matrix of the modes, mixed by a random similarity `T = I + 0.3 U(-1, 1)`.
fn mixed_modal(rng: &mut ChaCha8Rng, modes: &[Mode]) -> DMatrix<f64> {
    let n = states(modes);
    let mut m = DMatrix::zeros(n, n);
    let mut k = 0;
    for mode in modes {
        match *mode {
            Mode::Real(p) => {
                m[(k, k)] = p;
                k += 1;
            }
            Mode::Pair(re, im) => {
                m[(k, k)] = re;
                m[(k, k + 1)] = im;
                m[(k + 1, k)] = -im;
                m[(k + 1, k + 1)] = re;
                k += 2;
            }
        }
    }
    loop {
        let t = DMatrix::from_fn(n, n, |i, j| {
            (if i == j { 1.0 } else { 0.0 }) + 0.3 * rng.gen_range(-1.0..1.0)
        });
        // Keep the mixing well conditioned so the poles stay where the class puts them.
        let sv = nalgebra::SVD::new(t.clone(), false, false).singular_values;
        if sv.min() > 0.2 * sv.max() {
            let tinv = t.clone().try_inverse().expect("well conditioned");
            return &t * m * tinv;
        }
    }
}

fn random_matrix(rng: &mut ChaCha8Rng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.gen_range(-1.0..1.0))
}

/// Draws plant `index` of the campaign with this `seed`.
pub fn campaign_plant(seed: u64, index: usize) -> CampaignPlant {
    let class = PlantClass::ALL[index % PlantClass::ALL.len()];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    // The draws happen in this order (sizes, B, C, A, scaling, weights): the stored plants
    // and their references depend on it.
    let (n, ny, nu) = dimensions(class, &mut rng);
    let mut description = format!("{}: {n} states, {ny} outputs, {nu} inputs", class.name());
    let mut b = random_matrix(&mut rng, n, nu);
    let mut c = random_matrix(&mut rng, ny, n);
    let mut a = state_matrix(class, &mut rng, n, &mut b, &mut description);
    if class == PlantClass::BadlyScaled {
        scale_states(&mut rng, &mut a, &mut b, &mut c);
        description += ", states scaled 1e-4..1e4";
    }
    let round = |m: &mut DMatrix<f64>| m.apply(|v| *v = round_sig(*v, 8));
    round(&mut a);
    round(&mut b);
    round(&mut c);
    let (w1, w2, w3) = weights(&mut rng, ny, nu);
    let g = StateSpace {
        a,
        b,
        c,
        d: DMatrix::zeros(ny, nu),
    };
    CampaignPlant {
        index,
        class,
        case: HinfCase {
            name: format!("campaign_{index:04}_{}", class.name()),
            description,
            g,
            w1,
            w2,
            w3,
            expected: None,
        },
    }
}

/// States and channel counts `(n, outputs ny, inputs nu)` of a plant of `class`.
fn dimensions(class: PlantClass, rng: &mut ChaCha8Rng) -> (usize, usize, usize) {
    match class {
        PlantClass::Issue18 => (9, 4, 4),
        PlantClass::NonSquare => {
            let n = rng.gen_range(2..=12usize);
            let ny = rng.gen_range(2..=n.min(4));
            (n, ny, rng.gen_range(1..ny))
        }
        PlantClass::TwoUnstable | PlantClass::LightlyDamped => {
            let n = rng.gen_range(2..=12usize);
            let k = rng.gen_range(1..=n.min(4));
            (n, k, k)
        }
        _ => {
            let n = rng.gen_range(1..=12usize);
            let k = rng.gen_range(1..=n.min(4));
            (n, k, k)
        }
    }
}

/// The state matrix of a plant of `class` with the class's modes (and, for the
/// unstabilizable class, the row of `b` that makes its unstable mode unreachable).
fn state_matrix(
    class: PlantClass,
    rng: &mut ChaCha8Rng,
    n: usize,
    b: &mut DMatrix<f64>,
    description: &mut String,
) -> DMatrix<f64> {
    let mut modes = Vec::new();
    match class {
        PlantClass::ImaginaryAxis => {
            // x_n' = (row of A) x + B u with a zero column n: eigenvalue 0 exactly.
            let mut a = DMatrix::zeros(n, n);
            if n > 1 {
                fill_stable(rng, &mut modes, n - 1);
                let a11 = mixed_modal(rng, &modes);
                a.view_mut((0, 0), (n - 1, n - 1)).copy_from(&a11);
                for j in 0..n - 1 {
                    a[(n - 1, j)] = rng.gen_range(-1.0..1.0);
                }
            }
            *description += ", exact integrator";
            a
        }
        PlantClass::Unstabilizable => {
            // [A11 a12; 0 p] with B = [B1; 0]: the unstable mode p is out of reach of u.
            let p = log_uniform(rng, 0.1, 2.0);
            let mut a = DMatrix::zeros(n, n);
            if n > 1 {
                fill_stable(rng, &mut modes, n - 1);
                let a11 = mixed_modal(rng, &modes);
                a.view_mut((0, 0), (n - 1, n - 1)).copy_from(&a11);
                for i in 0..n - 1 {
                    a[(i, n - 1)] = rng.gen_range(-1.0..1.0);
                }
            }
            a[(n - 1, n - 1)] = p;
            b.row_mut(n - 1).fill(0.0);
            *description += &format!(", uncontrollable pole {p:.3}");
            a
        }
        _ => {
            match class {
                PlantClass::OneUnstable => modes.push(Mode::Real(log_uniform(rng, 0.05, 3.0))),
                PlantClass::TwoUnstable => {
                    for _ in 0..2 {
                        modes.push(Mode::Real(log_uniform(rng, 0.05, 3.0)));
                    }
                }
                PlantClass::UnstableNearOrigin => {
                    modes.push(Mode::Real(log_uniform(rng, 1e-4, 1e-2)))
                }
                PlantClass::AltitudeLike => modes.push(Mode::Real(-1e-3 * rng.gen_range(0.5..2.0))),
                PlantClass::LightlyDamped => {
                    let wn = log_uniform(rng, 0.3, 5.0);
                    let zeta = rng.gen_range(0.01..0.1);
                    modes.push(pair(wn, zeta));
                }
                // Half of them with one unstable pole (the guard draws once either way).
                PlantClass::BadlyScaled | PlantClass::NonSquare if rng.gen_bool(0.5) => {
                    modes.push(Mode::Real(log_uniform(rng, 0.05, 3.0)));
                }
                PlantClass::Issue18 => {
                    modes.push(Mode::Real(1.2 * rng.gen_range(0.8..1.2)));
                    modes.push(Mode::Real(-1e-3 * rng.gen_range(0.8..1.2)));
                    modes.push(pair(
                        1.5 * rng.gen_range(0.9..1.1),
                        0.05 * rng.gen_range(0.8..1.2),
                    ));
                }
                _ => {}
            }
            fill_stable(rng, &mut modes, n);
            mixed_modal(rng, &modes)
        }
    }
}

/// Scales the states of `(a, b, c)` by `x = S x_new`, `S = diag(10^U(-4, 4))`.
fn scale_states(
    rng: &mut ChaCha8Rng,
    a: &mut DMatrix<f64>,
    b: &mut DMatrix<f64>,
    c: &mut DMatrix<f64>,
) {
    let (n, nu, ny) = (a.nrows(), b.ncols(), c.nrows());
    // x = S x_new with S = diag(10^U(-4, 4)).
    let s: Vec<f64> = (0..n)
        .map(|_| 10f64.powf(rng.gen_range(-4.0..4.0)))
        .collect();
    for j in 0..n {
        for i in 0..n {
            a[(i, j)] *= s[j] / s[i];
        }
        for k in 0..nu {
            b[(j, k)] /= s[j];
        }
        for k in 0..ny {
            c[(k, j)] *= s[j];
        }
    }
}

/// Mixed-sensitivity weights of the shared cases' shape: `W1` and `W3` per output, `W2`
/// per input.
fn weights(rng: &mut ChaCha8Rng, ny: usize, nu: usize) -> (Vec<Tf>, Vec<Tf>, Vec<Tf>) {
    let w1 = (0..ny)
        .map(|_| {
            let wb = round_sig(log_uniform(rng, 0.3, 3.0), 3);
            let eps = [1e-4, 1e-3, 1e-2][rng.gen_range(0..3usize)];
            if rng.gen_bool(0.15) {
                // Strictly proper, like p5.
                let k = round_sig(rng.gen_range(0.3..1.0), 3);
                Tf::new(vec![k], vec![1.0, round_sig(eps * wb, 3)])
            } else {
                let inv_m = round_sig(1.0 / rng.gen_range(1.5..2.5), 3);
                Tf::new(vec![inv_m, wb], vec![1.0, round_sig(eps * wb, 3)])
            }
        })
        .collect();
    let w2 = (0..nu)
        .map(|_| Tf::new(vec![round_sig(log_uniform(rng, 0.05, 1.0), 3)], vec![1.0]))
        .collect();
    let w3 = (0..ny)
        .map(|_| {
            let wt = round_sig(log_uniform(rng, 5.0, 50.0), 3);
            let tau = round_sig(rng.gen_range(0.005..0.05), 3);
            Tf::new(vec![1.0, wt], vec![tau, round_sig(2.0 * wt, 3)])
        })
        .collect();
    (w1, w2, w3)
}

/// The first `count` plants of the campaign with this `seed`.
pub fn campaign(seed: u64, count: usize) -> Vec<CampaignPlant> {
    (0..count).map(|i| campaign_plant(seed, i)).collect()
}

/// The campaign as one JSON document: `{generator, seed, count, plants: [{index, class,
/// case}]}`, each `case` in the case-file format of `configs/hinf-cases`.
pub fn campaign_json(seed: u64, plants: &[CampaignPlant]) -> Value {
    json!({
        "generator": GENERATOR,
        "seed": seed,
        "count": plants.len(),
        "plants": plants
            .iter()
            .map(|p| json!({"index": p.index, "class": p.class.name(), "case": p.case.to_json()}))
            .collect::<Vec<_>>(),
    })
}

/// SLICOT's result on one plant, as stored by `scripts/slycot_baseline.py --campaign`.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Plant index.
    pub index: usize,
    /// Class name (must match the generator's).
    pub class: String,
    /// States of the generalized plant.
    pub nstates: usize,
    /// Whether SLICOT found a controller whose closed loop is stable and achieves gamma.
    pub solved: bool,
    /// Smallest such gamma (bisection to rtol 1e-5).
    pub gamma_opt: Option<f64>,
    /// Smallest gamma SB10AD alone accepts (its closed loop not checked).
    pub gamma_sb10ad: Option<f64>,
    /// Median time of a slycot synthesis (rtol-1e-3 bisection + controller), ms.
    pub time_ms: f64,
    /// Why SLICOT found nothing, for a rejected plant.
    pub reason: Option<String>,
    /// For a rejected plant: SLICOT's gamma_opt after its own balancing (TB01ID) of the same
    /// plant, if it then finds one (the rejection was SB10AD's numerics).
    pub gamma_opt_balanced: Option<f64>,
}

/// The stored references: `(seed, generator, refs)`.
pub fn load_references(path: &std::path::Path) -> Result<(u64, String, Vec<Reference>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| format!("{}: invalid JSON: {e}", path.display()))?;
    let field = |r: &Value, k: &str| r.get(k).cloned().unwrap_or(Value::Null);
    let seed = v["seed"].as_u64().ok_or("references: `seed` missing")?;
    let generator = v["generator"]
        .as_str()
        .ok_or("references: `generator` missing")?;
    let refs = v["refs"]
        .as_array()
        .ok_or("references: `refs` missing")?
        .iter()
        .map(|r| {
            Ok(Reference {
                index: field(r, "index").as_u64().ok_or("ref without index")? as usize,
                class: field(r, "class")
                    .as_str()
                    .ok_or("ref without class")?
                    .to_string(),
                nstates: field(r, "nstates").as_u64().unwrap_or(0) as usize,
                solved: field(r, "solved").as_bool().ok_or("ref without solved")?,
                gamma_opt: field(r, "gamma_opt").as_f64(),
                gamma_sb10ad: field(r, "gamma_sb10ad").as_f64(),
                time_ms: field(r, "time_ms").as_f64().unwrap_or(f64::NAN),
                reason: field(r, "reason").as_str().map(str::to_string),
                gamma_opt_balanced: field(r, "gamma_opt_balanced").as_f64(),
            })
        })
        .collect::<Result<Vec<_>, &str>>()?;
    Ok((seed, generator.to_string(), refs))
}

/// Relative gamma agreement required by issue 18.
pub const GAMMA_RTOL: f64 = 5e-3;

/// How a plant of the campaign came out against its reference.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Both solved; our gamma is within [`GAMMA_RTOL`] of SLICOT's gamma_opt.
    Agrees,
    /// Both solved; our gamma is lower than SLICOT's by more than [`GAMMA_RTOL`], with the
    /// closed loop certified (our norm and two independent checks, see [`evaluate`]).
    BelowCertified,
    /// Both rejected; our reason.
    Rejected(String),
    /// SLICOT rejects the plant as given but solves its TB01ID-balanced realization; we solve
    /// the plant as given, certified, within [`GAMMA_RTOL`] of (or below) the balanced gamma_opt.
    SlicotNeedsBalancing,
    /// Anything else: a failure of the campaign, with what went wrong.
    Failed(String),
}

/// One plant's evaluation.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Plant index.
    pub index: usize,
    /// Its class.
    pub class: PlantClass,
    /// The verdict.
    pub verdict: Verdict,
    /// Our gamma_opt estimate (upper end of the rtol bracket), when solved.
    pub gamma: Option<f64>,
    /// `gamma / reference gamma_opt`, when both solved.
    pub ratio: Option<f64>,
    /// Wall time of our synthesis (`hinfsyn` with verification; the bench re-times it with the
    /// default options), seconds.
    pub seconds: f64,
}

/// Stability by the matrix sign function (independent of any eigenvalue solver): Newton's
/// `S <- (c S + (c S)^-1)/2` with determinant scaling, LU inverses; `trace sign(A)` counts
/// right- minus left-half-plane eigenvalues, so A is stable iff it converges near `-n`.
pub fn sign_function_stable(a: &DMatrix<f64>) -> bool {
    let n = a.nrows();
    if n == 0 {
        return true;
    }
    let mut s = a.clone();
    for _ in 0..100 {
        let lu = s.clone().lu();
        let det = lu.determinant();
        let Some(inv) = lu.try_inverse() else {
            return false;
        };
        let c = if det.is_finite() && det != 0.0 {
            (-det.abs().ln() / n as f64).exp()
        } else {
            1.0
        };
        let next = (&s * c + inv / c) * 0.5;
        let step = (&next - &s).norm();
        s = next;
        if !s.iter().all(|v| v.is_finite()) {
            return false;
        }
        if step <= 1e-10 * s.norm() {
            break;
        }
    }
    let trace: f64 = (0..n).map(|i| s[(i, i)]).sum();
    (trace + n as f64).abs() < 0.5
}

/// Largest `sigma_max(G(j w))` over a log grid (1e-5..1e5, 20 points a decade) and the
/// poles' frequencies: a lower bound on the H-infinity norm by dense frequency responses,
/// independent of the Hamiltonian iteration.
pub fn sweep_peak(sys: &StateSpace) -> f64 {
    let mut ws: Vec<f64> = (0..=200)
        .map(|i| 10f64.powf(-5.0 + i as f64 / 20.0))
        .collect();
    if let Ok(p) = sys.poles() {
        ws.extend(p.iter().map(|l| l.im.abs()).filter(|w| *w > 0.0));
    }
    let mut peak = 0.0f64;
    for w in ws {
        if let Ok(g) = sys.freqresp(Complex::new(0.0, w)) {
            let s = nalgebra::SVD::new(g, false, false).singular_values.max();
            if s.is_finite() {
                peak = peak.max(s);
            }
        }
    }
    peak
}

/// Synthesizes plant `p` and judges the result against SLICOT's reference `r`.
///
/// For a plant SLICOT solves: `hinfsyn` must succeed; the closed loop must be stable by our
/// eigenvalues and by nalgebra's (or, where its Schur does not converge, by the sign function), and
/// achieve at most `gamma (1 + 1e-4)` by our norm, which must also bound a dense frequency
/// sweep; our gamma_opt estimate must lie within [`GAMMA_RTOL`] of SLICOT's gamma_opt, or below
/// it ([`Verdict::BelowCertified`]). For a plant SLICOT rejects: `hinfsyn` must fail with a
/// reason (infeasible, not stabilizable, rank condition, no stabilizing Riccati solution),
/// not a numerical failure.
pub fn evaluate(p: &CampaignPlant, r: &Reference) -> Evaluation {
    let mut ev = Evaluation {
        index: p.index,
        class: p.class,
        verdict: Verdict::Failed(String::new()),
        gamma: None,
        ratio: None,
        seconds: 0.0,
    };
    if r.index != p.index || r.class != p.class.name() {
        ev.verdict = Verdict::Failed(format!(
            "reference {} ({}) does not belong to plant {} ({})",
            r.index,
            r.class,
            p.index,
            p.class.name()
        ));
        return ev;
    }
    let gp = match p.case.generalized_plant() {
        Ok(gp) => gp,
        Err(e) => {
            ev.verdict = Verdict::Failed(format!("mixsyn: {e}"));
            return ev;
        }
    };
    // The user-facing path (the CLI's): verification on, so a controller that misses its gamma
    // by rounding is rebuilt at a slightly larger gamma.
    let opts = HinfOptions {
        verify: true,
        ..HinfOptions::default()
    };
    let t0 = std::time::Instant::now();
    let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts);
    ev.seconds = t0.elapsed().as_secs_f64();
    let judge = |s: &super::hinf::HinfSolution, g_ref: f64, ev: &mut Evaluation, ok: Verdict| {
        ev.gamma = Some(s.gamma_opt_estimate);
        let ratio = s.gamma_opt_estimate / g_ref;
        ev.ratio = Some(ratio);
        match certify(&gp.p, &s.k, gp.nmeas, gp.ncon, s.gamma) {
            Err(why) => Verdict::Failed(format!("gamma {:.6}: {why}", s.gamma)),
            Ok(()) if (ratio - 1.0).abs() <= GAMMA_RTOL => ok,
            Ok(()) if ratio < 1.0 => {
                if ok == Verdict::Agrees {
                    Verdict::BelowCertified
                } else {
                    ok
                }
            }
            Ok(()) => Verdict::Failed(format!(
                "gamma {:.6} is {:.3e} above SLICOT's {g_ref:.6}",
                s.gamma_opt_estimate,
                ratio - 1.0
            )),
        }
    };
    ev.verdict = match (r.solved, sol) {
        (false, Err(e)) => match e {
            SynthesisError::Numerical(m) => Verdict::Failed(format!("numerical failure: {m}")),
            e => Verdict::Rejected(e.to_string()),
        },
        (false, Ok(s)) => match r.gamma_opt_balanced {
            Some(gb) => judge(&s, gb, &mut ev, Verdict::SlicotNeedsBalancing),
            None => Verdict::Failed(format!(
                "SLICOT rejects ({}) even after balancing, we return gamma {:.6}",
                r.reason.as_deref().unwrap_or("?"),
                s.gamma
            )),
        },
        (true, Err(e)) => Verdict::Failed(format!(
            "SLICOT solves at {:.6}, we fail: {e}",
            r.gamma_opt.unwrap_or(f64::NAN)
        )),
        (true, Ok(s)) => judge(
            &s,
            r.gamma_opt.unwrap_or(f64::NAN),
            &mut ev,
            Verdict::Agrees,
        ),
    };
    ev
}

/// The closed-loop checks of [`evaluate`].
fn certify(
    p: &StateSpace,
    k: &StateSpace,
    nmeas: usize,
    ncon: usize,
    gamma: f64,
) -> Result<(), String> {
    let chk = check_loop(p, k, nmeas, ncon).map_err(|e| format!("check_loop: {e}"))?;
    if !chk.stable {
        return Err("closed loop unstable by our eigenvalues".into());
    }
    let norm = chk.achieved_norm.ok_or("no achieved norm")?;
    if !(norm <= gamma * (1.0 + 1e-4)) {
        return Err(format!("achieved norm {norm:.6} above gamma"));
    }
    let cl = lft_lower(p, k, nmeas, ncon).map_err(|e| e.to_string())?;
    // Independent stability check: nalgebra's Schur (another QR implementation) where it
    // converges, else the matrix sign function (whose Newton iteration is itself unreliable on
    // the extremely ill-conditioned loops near a gamma of 1e7, hence second).
    match super::linalg::eigenvalues_nalgebra(&cl.a) {
        Some(ev) => {
            if let Some(l) = ev.iter().find(|l| !(l.re < 0.0)) {
                return Err(format!("nalgebra finds the closed-loop pole {l}"));
            }
        }
        None => {
            if !sign_function_stable(&cl.a) {
                return Err("closed loop unstable by the matrix sign function".into());
            }
        }
    }
    let peak = sweep_peak(&cl);
    if !(peak <= norm * (1.0 + 1e-6)) {
        return Err(format!(
            "frequency sweep peak {peak:.8} above our norm {norm:.8}"
        ));
    }
    Ok(())
}

/// Median of a list (NaN for an empty one).
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// The result table by class (Markdown): plants, SLICOT solved, we solved, agreement,
/// below, rejected by both, failures, worst |ratio - 1| among agreements, and the median
/// synthesis times (ours from `evals`, SLICOT's from the references).
pub fn summary_table(evals: &[Evaluation], refs: &[Reference]) -> String {
    let mut out = String::from(
        "| class | plants | slycot solved | we solved | within 5e-3 | below (certified) | \
         slycot only balanced | both reject | failed | worst \\|ratio-1\\| | ours median | \
         slycot median | speed-up |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let by_index: std::collections::HashMap<usize, &Reference> =
        refs.iter().map(|r| (r.index, r)).collect();
    let mut rows: Vec<(String, Vec<&Evaluation>)> = PlantClass::ALL
        .iter()
        .map(|c| {
            (
                c.name().to_string(),
                evals.iter().filter(|e| e.class == *c).collect(),
            )
        })
        .collect();
    rows.push(("**all**".into(), evals.iter().collect()));
    for (name, es) in rows {
        if es.is_empty() {
            continue;
        }
        let rs: Vec<&Reference> = es
            .iter()
            .filter_map(|e| by_index.get(&e.index).copied())
            .collect();
        let count = |f: &dyn Fn(&Verdict) -> bool| es.iter().filter(|e| f(&e.verdict)).count();
        let agree = count(&|v| matches!(v, Verdict::Agrees));
        let below = count(&|v| matches!(v, Verdict::BelowCertified));
        let rejected = count(&|v| matches!(v, Verdict::Rejected(_)));
        let balanced = count(&|v| matches!(v, Verdict::SlicotNeedsBalancing));
        let failed = count(&|v| matches!(v, Verdict::Failed(_)));
        let worst = es
            .iter()
            .filter(|e| e.verdict == Verdict::Agrees)
            .filter_map(|e| e.ratio)
            .map(|r| (r - 1.0).abs())
            .fold(0.0f64, f64::max);
        let ours = median(
            es.iter()
                .filter(|e| e.gamma.is_some())
                .map(|e| e.seconds * 1e3)
                .collect(),
        );
        let theirs = median(rs.iter().filter(|r| r.solved).map(|r| r.time_ms).collect());
        let ms = |v: f64| {
            if v.is_finite() {
                format!("{v:.2} ms")
            } else {
                "-".into()
            }
        };
        let speedup = if (theirs / ours).is_finite() {
            format!("{:.1}x", theirs / ours)
        } else {
            "-".into()
        };
        let worst = if agree > 0 {
            format!("{worst:.1e}")
        } else {
            "-".into()
        };
        out += &format!(
            "| {name} | {} | {} | {} | {agree} | {below} | {balanced} | {rejected} | {failed} | \
             {worst} | {} | {} | {speedup} |\n",
            es.len(),
            rs.iter().filter(|r| r.solved).count(),
            es.iter().filter(|e| e.gamma.is_some()).count(),
            ms(ours),
            ms(theirs),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plants_are_reproducible_and_independent_of_the_count() {
        let a = campaign(7, 30);
        let b = campaign(7, 12);
        assert_eq!(&a[..12], &b[..]);
        assert_eq!(campaign_plant(7, 25), a[25]);
        assert_ne!(campaign_plant(8, 25), a[25]);
    }

    #[test]
    fn classes_have_their_defining_poles() {
        for p in campaign(CAMPAIGN_SEED, 2 * PlantClass::ALL.len()) {
            let g = &p.case.g;
            let ev = super::super::linalg::eigenvalues(&g.a).unwrap();
            let unstable = ev.iter().filter(|l| l.re > 0.0).count();
            let what = &p.case.name;
            match p.class {
                PlantClass::Stable | PlantClass::AltitudeLike | PlantClass::LightlyDamped => {
                    assert_eq!(unstable, 0, "{what}")
                }
                PlantClass::OneUnstable | PlantClass::UnstableNearOrigin => {
                    assert_eq!(unstable, 1, "{what}")
                }
                PlantClass::TwoUnstable => assert_eq!(unstable, 2, "{what}"),
                PlantClass::Issue18 => {
                    assert_eq!((g.nstates(), g.noutputs(), g.ninputs()), (9, 4, 4));
                    assert_eq!(unstable, 1, "{what}");
                    assert!(ev.iter().any(|l| l.re < 0.0 && l.re > -2e-3 && l.im == 0.0));
                    assert!(ev
                        .iter()
                        .any(|l| l.im > 1.2 && -l.re / l.norm() < 0.07 && -l.re > 0.0));
                }
                PlantClass::NonSquare => assert!(g.noutputs() > g.ninputs()),
                PlantClass::ImaginaryAxis => {
                    assert!(g.a.column(g.nstates() - 1).iter().all(|&v| v == 0.0))
                }
                PlantClass::Unstabilizable => {
                    let n = g.nstates();
                    assert!(g.b.row(n - 1).iter().all(|&v| v == 0.0));
                    assert!(g.a[(n - 1, n - 1)] > 0.0);
                }
                PlantClass::BadlyScaled => {}
            }
            if p.class == PlantClass::UnstableNearOrigin {
                let re = ev.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
                assert!(re > 0.0 && re < 2e-2, "{what}: {re}");
            }
            if p.class == PlantClass::LightlyDamped {
                assert!(ev
                    .iter()
                    .any(|l| l.im > 0.0 && -l.re / l.norm() <= 0.1 + 1e-6));
            }
        }
    }

    #[test]
    fn exported_numbers_read_back_exactly() {
        let p = campaign_plant(CAMPAIGN_SEED, 6);
        let text = serde_json::to_string(&p.case.to_json()).unwrap();
        let back = HinfCase::from_json_str(&text, "roundtrip").unwrap();
        assert_eq!(back, p.case);
    }
}
