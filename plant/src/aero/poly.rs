//! The published polynomial fits (AIAA 2005-6257) evaluated directly: the reference path
//! (`--aero ghv-poly`), the source the spline tables are sampled from, and the benchmark
//! baseline.

use super::{assemble, deflection_of, AeroCoefficients, AeroInput, Coef, Surface};
use crate::vehicle::DataError;
use serde_json::Value;

/// Highest power any term may carry.
const MAX_POWER: usize = 8;

/// One monomial `c * alpha^pa * M^pm * delta^pd * CL_a^pl`.
#[derive(Debug, Clone, Copy)]
struct Term {
    c: f64,
    pa: u8,
    pm: u8,
    pd: u8,
    pl: u8,
}

/// The fits of one Mach regime.
#[derive(Debug, Clone)]
struct Regime {
    terms: Vec<Vec<Term>>,
}

/// Validity box of the fits (outside it the polynomials are extrapolated).
pub const ALPHA_VALID_DEG: [f64; 2] = [0.0, 12.0];
/// Deflection validity, deg.
pub const DELTA_VALID_DEG: f64 = 20.0;
/// Mach validity (subsonic start to hypersonic end).
pub const MACH_VALID: [f64; 2] = [0.3, 24.0];
/// Linear blend between the subsonic and supersonic fits (GHV_open's choice).
pub const BLEND_SUB_SUP: [f64; 2] = [1.15, 1.35];
/// Linear blend between the supersonic and hypersonic fits.
pub const BLEND_SUP_HYP: [f64; 2] = [3.9, 4.1];

/// Subsonic, supersonic and hypersonic fits of all 28 coefficients.
#[derive(Debug, Clone)]
pub struct AeroPolynomials {
    regimes: [Regime; 3],
}

fn power(v: &Value, key: &str, file: &str, field: &str) -> Result<u8, DataError> {
    match v.get(key) {
        None => Ok(0),
        Some(p) => p
            .as_u64()
            .filter(|&p| (p as usize) < MAX_POWER)
            .map(|p| p as u8)
            .ok_or_else(|| {
                DataError::new(
                    file,
                    format!("{field}.{key}"),
                    format!("power must be an integer below {MAX_POWER}"),
                )
            }),
    }
}

impl AeroPolynomials {
    /// Parses `aero_polynomials.json` text; `file` names it in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Self, DataError> {
        let root: Value = serde_json::from_str(text)
            .map_err(|e| DataError::new(file, format!("line {}", e.line()), e.to_string()))?;
        let mut regimes = Vec::new();
        for reg in ["subsonic", "supersonic", "hypersonic"] {
            let base = format!("regimes.{reg}.coefficients");
            let coefs = root
                .get("regimes")
                .and_then(|r| r.get(reg))
                .and_then(|r| r.get("coefficients"))
                .and_then(Value::as_object)
                .ok_or_else(|| DataError::new(file, &base, "missing"))?;
            let mut terms = Vec::with_capacity(28);
            for c in Coef::ALL {
                let field = format!("{base}.{}", c.name());
                let list = coefs
                    .get(c.name())
                    .and_then(|v| v.get("terms"))
                    .and_then(Value::as_array)
                    .ok_or_else(|| DataError::new(file, format!("{field}.terms"), "missing"))?;
                let mut out = Vec::with_capacity(list.len());
                for (i, t) in list.iter().enumerate() {
                    let tf = format!("{field}.terms[{i}]");
                    let cval = t
                        .get("c")
                        .and_then(Value::as_f64)
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| {
                            DataError::new(file, format!("{tf}.c"), "must be a finite number")
                        })?;
                    let pl = power(t, "CL_a", file, &tf)?;
                    if pl > 0 && !matches!(c, Coef::CD_a | Coef::Cm_a) {
                        return Err(DataError::new(
                            file,
                            &tf,
                            "only CD_a and Cm_a may depend on CL_a",
                        ));
                    }
                    out.push(Term {
                        c: cval,
                        pa: power(t, "alpha", file, &tf)?,
                        pm: power(t, "mach", file, &tf)?,
                        pd: power(t, "delta", file, &tf)?,
                        pl,
                    });
                }
                terms.push(out);
            }
            regimes.push(Regime { terms });
        }
        let regimes: [Regime; 3] = regimes
            .try_into()
            .unwrap_or_else(|_| unreachable!("three regimes pushed"));
        Ok(Self { regimes })
    }

    /// All 28 component values of one regime.
    fn regime_values(&self, r: usize, inp: &AeroInput, out: &mut [f64; 28]) {
        let reg = &self.regimes[r];
        let mut pa = [1.0; MAX_POWER];
        let mut pm = [1.0; MAX_POWER];
        for i in 1..MAX_POWER {
            pa[i] = pa[i - 1] * inp.alpha_deg;
            pm[i] = pm[i - 1] * inp.mach;
        }
        let mut deltas = [[1.0; MAX_POWER]; 4];
        for (s, surf) in [
            Surface::None,
            Surface::RightElevon,
            Surface::LeftElevon,
            Surface::Rudder,
        ]
        .into_iter()
        .enumerate()
        {
            let d = deflection_of(surf, inp);
            for i in 1..MAX_POWER {
                deltas[s][i] = deltas[s][i - 1] * d;
            }
        }
        let surf_index = |s: Surface| match s {
            Surface::None => 0,
            Surface::RightElevon => 1,
            Surface::LeftElevon => 2,
            Surface::Rudder => 3,
        };
        // CL_a first: CD_a and Cm_a of the lower regimes are polynomials in it.
        let mono = |t: &Term, pd: &[f64; MAX_POWER]| {
            t.c * pa[t.pa as usize] * pm[t.pm as usize] * pd[t.pd as usize]
        };
        let cl_a: f64 = reg.terms[Coef::CL_a.index()]
            .iter()
            .map(|t| mono(t, &deltas[0]))
            .sum();
        let mut pl = [1.0; MAX_POWER];
        for i in 1..MAX_POWER {
            pl[i] = pl[i - 1] * cl_a;
        }
        for c in Coef::ALL {
            let pd = &deltas[surf_index(c.surface())];
            out[c.index()] = reg.terms[c.index()]
                .iter()
                .map(|t| mono(t, pd) * pl[t.pl as usize])
                .sum();
        }
    }

    /// The 28 component values at `inp`, blending regimes linearly across their boundaries.
    pub fn components(&self, inp: &AeroInput) -> [f64; 28] {
        let m = inp.mach;
        let mut a = [0.0; 28];
        let blend = |lo: usize, band: [f64; 2], a: &mut [f64; 28]| {
            let mut b = [0.0; 28];
            self.regime_values(lo, inp, a);
            self.regime_values(lo + 1, inp, &mut b);
            let t = (m - band[0]) / (band[1] - band[0]);
            for i in 0..28 {
                a[i] = (1.0 - t) * a[i] + t * b[i];
            }
        };
        if m >= BLEND_SUP_HYP[1] {
            self.regime_values(2, inp, &mut a);
        } else if m > BLEND_SUP_HYP[0] {
            blend(1, BLEND_SUP_HYP, &mut a);
        } else if m >= BLEND_SUB_SUP[1] {
            self.regime_values(1, inp, &mut a);
        } else if m > BLEND_SUB_SUP[0] {
            blend(0, BLEND_SUB_SUP, &mut a);
        } else {
            self.regime_values(0, inp, &mut a);
        }
        a
    }

    /// One component value at `(mach, alpha_deg, delta_deg)` (delta ignored if unused).
    pub fn component(&self, c: Coef, mach: f64, alpha_deg: f64, delta_deg: f64) -> f64 {
        let inp = AeroInput {
            mach,
            alpha_deg,
            left_elevon_deg: delta_deg,
            right_elevon_deg: delta_deg,
            rudder_data_deg: delta_deg,
            ..Default::default()
        };
        self.components(&inp)[c.index()]
    }

    /// Totals at `inp`; the flag is true outside the fits' validity box.
    pub fn coefficients(&self, inp: &AeroInput) -> (AeroCoefficients, bool) {
        self.coefficients_with(inp, None)
    }

    /// As [`Self::coefficients`], with each component multiplied by its `scale`.
    pub fn coefficients_scaled(
        &self,
        inp: &AeroInput,
        scale: &[f64; 28],
    ) -> (AeroCoefficients, bool) {
        self.coefficients_with(inp, Some(scale))
    }

    #[inline]
    fn coefficients_with(
        &self,
        inp: &AeroInput,
        scale: Option<&[f64; 28]>,
    ) -> (AeroCoefficients, bool) {
        let mut c = self.components(inp);
        if let Some(s) = scale {
            for i in 0..28 {
                c[i] *= s[i];
            }
        }
        let outside = inp.mach < MACH_VALID[0]
            || inp.mach > MACH_VALID[1]
            || inp.alpha_deg < ALPHA_VALID_DEG[0]
            || inp.alpha_deg > ALPHA_VALID_DEG[1]
            || inp.left_elevon_deg.abs() > DELTA_VALID_DEG
            || inp.right_elevon_deg.abs() > DELTA_VALID_DEG
            || inp.rudder_data_deg.abs() > DELTA_VALID_DEG;
        (assemble(&c, inp), outside)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const POLY: &str = include_str!("../../../configs/vehicle/ghv/aero_polynomials.json");

    #[test]
    fn matches_the_sanity_values_of_the_data_readme() {
        let p = AeroPolynomials::from_json(POLY, "aero_polynomials.json").unwrap();
        // M 6, alpha 2 deg, zero deflection: CL 0.0333, CD 0.0089, Cm(MRC) -0.0013.
        let inp = AeroInput {
            mach: 6.0,
            alpha_deg: 2.0,
            ..Default::default()
        };
        let (c, outside) = p.coefficients(&inp);
        assert!(!outside);
        assert!((c.cl_lift - 0.0333).abs() < 5e-4, "CL {}", c.cl_lift);
        assert!((c.cd - 0.0089).abs() < 2e-4, "CD {}", c.cd);
        assert!((c.cm - -0.0013).abs() < 2e-4, "Cm {}", c.cm);
        // CY_b -0.53, Cl_b -0.039, Cn_b +0.039 per rad at M 6 (alpha 0).
        let v = p.components(&AeroInput {
            mach: 6.0,
            ..Default::default()
        });
        assert!((v[Coef::CY_b.index()] - -0.53).abs() < 0.01);
        assert!((v[Coef::Cl_b.index()] - -0.039).abs() < 0.002);
        assert!((v[Coef::Cn_b.index()] - 0.039).abs() < 0.002);
    }

    #[test]
    fn malformed_polynomials_name_the_field() {
        let bad = POLY.replacen("\"c\": -0.0819", "\"c\": \"x\"", 1);
        let e = AeroPolynomials::from_json(&bad, "p.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.json") && e.contains(".c"), "{e}");
    }
}
