//! Mixed-sensitivity augmentation, thesis eq. 5-5.
//!
//! Error `e = w - yG`, performance outputs `z = [W1 e; W2 u; W3 yG]`, controller input `y = e`,
//! `u = K y`. Generalized-plant state order `[x_G; x_W1; x_W2; x_W3]`; then `D11 = [D_W1; 0; 0]`,
//! `D21 = I` and `D22 = -D_G`.

use super::statespace::{block_diag, StateSpace};
use super::{Result, SynthesisError};
use nalgebra::DMatrix;

/// A SISO transfer function, polynomial coefficients in descending powers of s.
#[derive(Debug, Clone, PartialEq)]
pub struct Tf {
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients.
    pub den: Vec<f64>,
}

fn trim(p: &[f64]) -> &[f64] {
    let first = p.iter().position(|&v| v != 0.0).unwrap_or(p.len());
    &p[first..]
}

impl Tf {
    /// Builds a transfer function from coefficient lists.
    pub fn new(num: Vec<f64>, den: Vec<f64>) -> Self {
        Self { num, den }
    }

    /// Controllable-canonical realization; for a first-order `(b1 s + b0)/(a1 s + a0)` it is
    /// `A = -a0/a1, B = 1, C = (b0 - b1 a0/a1)/a1, D = b1/a1`, the convention of the case files.
    pub fn to_ss(&self) -> Result<StateSpace> {
        if self.num.iter().chain(&self.den).any(|v| !v.is_finite()) {
            return Err(SynthesisError::InvalidWeight(
                "non-finite coefficient".into(),
            ));
        }
        let num = trim(&self.num);
        let den = trim(&self.den);
        if den.is_empty() {
            return Err(SynthesisError::InvalidWeight("denominator is zero".into()));
        }
        if num.len() > den.len() {
            return Err(SynthesisError::InvalidWeight(format!(
                "improper weight: numerator degree {} above denominator degree {}",
                num.len() - 1,
                den.len() - 1
            )));
        }
        let k = den.len() - 1;
        let lead = den[0];
        // alpha_i, beta_i in ascending powers after dividing by the leading coefficient.
        let alpha: Vec<f64> = (0..k).map(|i| den[k - i] / lead).collect();
        let mut beta = vec![0.0; k + 1];
        for (i, &v) in num.iter().rev().enumerate() {
            beta[i] = v / lead;
        }
        let d = DMatrix::from_element(1, 1, beta[k]);
        if k == 0 {
            return Ok(StateSpace::static_gain(d));
        }
        let mut a = DMatrix::zeros(k, k);
        for i in 0..k - 1 {
            a[(i, i + 1)] = 1.0;
        }
        for j in 0..k {
            a[(k - 1, j)] = -alpha[j];
        }
        let mut b = DMatrix::zeros(k, 1);
        b[(k - 1, 0)] = 1.0;
        let c = DMatrix::from_fn(1, k, |_, j| beta[j] - beta[k] * alpha[j]);
        StateSpace::new(a, b, c, d)
    }
}

/// Diagonal weight `diag(tfs[0], tfs[1], ...)` as one state-space system.
pub fn diag_weight(tfs: &[Tf]) -> Result<StateSpace> {
    let mut acc = StateSpace::static_gain(DMatrix::zeros(0, 0));
    for (i, tf) in tfs.iter().enumerate() {
        let s = tf
            .to_ss()
            .map_err(|e| SynthesisError::InvalidWeight(format!("channel {i}: {e}")))?;
        acc = acc.append(&s);
    }
    Ok(acc)
}

/// A generalized plant with its measurement and control counts (last outputs/inputs).
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralizedPlant {
    /// The plant `[z; y] = P [w; u]`.
    pub p: StateSpace,
    /// Number of measurements (the last outputs of `p`).
    pub nmeas: usize,
    /// Number of controls (the last inputs of `p`).
    pub ncon: usize,
}

/// Augments `g` with weights per eq. 5-5. `w1`, `w3` take `ny` inputs and `w2` takes `nu`;
/// a weight with zero outputs drops its channel.
pub fn mixsyn(
    g: &StateSpace,
    w1: &StateSpace,
    w2: &StateSpace,
    w3: &StateSpace,
) -> Result<GeneralizedPlant> {
    let (ny, nu) = (g.noutputs(), g.ninputs());
    for (name, w, want) in [("W1", w1, ny), ("W2", w2, nu), ("W3", w3, ny)] {
        if w.ninputs() != want {
            return Err(SynthesisError::Dimension(format!(
                "{name} has {} inputs, expected {want}",
                w.ninputs()
            )));
        }
    }
    let (q1, q2, q3) = (w1.noutputs(), w2.noutputs(), w3.noutputs());
    let (ng, n1, n2, n3) = (g.nstates(), w1.nstates(), w2.nstates(), w3.nstates());
    let n = ng + n1 + n2 + n3;
    let (o1, o2, o3) = (ng, ng + n1, ng + n1 + n2);
    let mut a = block_diag(&block_diag(&block_diag(&g.a, &w1.a), &w2.a), &w3.a);
    a.view_mut((o1, 0), (n1, ng)).copy_from(&(-&w1.b * &g.c));
    a.view_mut((o3, 0), (n3, ng)).copy_from(&(&w3.b * &g.c));
    let mut b = DMatrix::zeros(n, ny + nu);
    b.view_mut((0, ny), (ng, nu)).copy_from(&g.b);
    b.view_mut((o1, 0), (n1, ny)).copy_from(&w1.b);
    b.view_mut((o1, ny), (n1, nu)).copy_from(&(-&w1.b * &g.d));
    b.view_mut((o2, ny), (n2, nu)).copy_from(&w2.b);
    b.view_mut((o3, ny), (n3, nu)).copy_from(&(&w3.b * &g.d));
    let p = q1 + q2 + q3 + ny;
    let mut c = DMatrix::zeros(p, n);
    let mut d = DMatrix::zeros(p, ny + nu);
    // z1 = W1 e
    c.view_mut((0, 0), (q1, ng)).copy_from(&(-&w1.d * &g.c));
    c.view_mut((0, o1), (q1, n1)).copy_from(&w1.c);
    d.view_mut((0, 0), (q1, ny)).copy_from(&w1.d);
    d.view_mut((0, ny), (q1, nu)).copy_from(&(-&w1.d * &g.d));
    // z2 = W2 u
    c.view_mut((q1, o2), (q2, n2)).copy_from(&w2.c);
    d.view_mut((q1, ny), (q2, nu)).copy_from(&w2.d);
    // z3 = W3 yG
    let r3 = q1 + q2;
    c.view_mut((r3, 0), (q3, ng)).copy_from(&(&w3.d * &g.c));
    c.view_mut((r3, o3), (q3, n3)).copy_from(&w3.c);
    d.view_mut((r3, ny), (q3, nu)).copy_from(&(&w3.d * &g.d));
    // y = e
    let ry = q1 + q2 + q3;
    c.view_mut((ry, 0), (ny, ng)).copy_from(&(-&g.c));
    d.view_mut((ry, 0), (ny, ny)).fill_with_identity();
    d.view_mut((ry, ny), (ny, nu)).copy_from(&(-&g.d));
    Ok(GeneralizedPlant {
        p: StateSpace::new(a, b, c, d)?,
        nmeas: ny,
        ncon: nu,
    })
}
