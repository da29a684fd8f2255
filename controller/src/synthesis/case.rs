//! Case files of `configs/hinf-cases/` (plant G, diagonal weights W1..W3, expected results).

use super::mixsyn::{diag_weight, mixsyn, GeneralizedPlant, Tf};
use super::statespace::StateSpace;
use nalgebra::DMatrix;
use serde_json::{json, Value};
use std::path::Path;

/// A malformed or unreadable case file; every message names the file and, where it applies,
/// the offending field.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("{file}: cannot read the case file")]
    Io {
        /// File name.
        file: String,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not JSON.
    #[error("{file}: invalid JSON: {msg}")]
    Json {
        /// File name.
        file: String,
        /// Parser message with line and column.
        msg: String,
    },
    /// A field is missing or has the wrong shape or value.
    #[error("{file}: field `{field}`: {msg}")]
    Field {
        /// File name.
        file: String,
        /// Dotted path of the field, e.g. `G.A` or `W1[0].den`.
        field: String,
        /// What is wrong.
        msg: String,
    },
}

/// Expected results recorded in a case file.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseExpected {
    /// Optimal gamma from the independent implementation.
    pub gamma_opt_full: f64,
}

/// One mixed-sensitivity case.
#[derive(Debug, Clone, PartialEq)]
pub struct HinfCase {
    /// Case name.
    pub name: String,
    /// Free-text description.
    pub description: String,
    /// Plant G.
    pub g: StateSpace,
    /// Diagonal W1 (one entry per output of G).
    pub w1: Vec<Tf>,
    /// Diagonal W2 (one entry per input of G).
    pub w2: Vec<Tf>,
    /// Diagonal W3 (one entry per output of G, or empty for no W3 channel).
    pub w3: Vec<Tf>,
    /// Expected results, if the file records them.
    pub expected: Option<CaseExpected>,
}

struct Ctx<'a> {
    file: &'a str,
}

impl Ctx<'_> {
    fn err(&self, field: &str, msg: impl Into<String>) -> CaseError {
        CaseError::Field {
            file: self.file.to_string(),
            field: field.to_string(),
            msg: msg.into(),
        }
    }

    fn get<'v>(&self, v: &'v Value, key: &str, field: &str) -> Result<&'v Value, CaseError> {
        v.get(key).ok_or_else(|| self.err(field, "missing"))
    }

    fn number(&self, v: &Value, field: &str) -> Result<f64, CaseError> {
        let x = v
            .as_f64()
            .ok_or_else(|| self.err(field, format!("expected a number, got {}", kind(v))))?;
        if !x.is_finite() {
            return Err(self.err(field, "not finite"));
        }
        Ok(x)
    }

    fn vector(&self, v: &Value, field: &str) -> Result<Vec<f64>, CaseError> {
        let arr = v.as_array().ok_or_else(|| {
            self.err(
                field,
                format!("expected a list of numbers, got {}", kind(v)),
            )
        })?;
        arr.iter()
            .enumerate()
            .map(|(i, x)| self.number(x, &format!("{field}[{i}]")))
            .collect()
    }

    fn matrix(&self, v: &Value, field: &str) -> Result<DMatrix<f64>, CaseError> {
        let rows = v
            .as_array()
            .ok_or_else(|| self.err(field, format!("expected a list of rows, got {}", kind(v))))?;
        let mut data = Vec::new();
        let mut ncols = None;
        for (i, r) in rows.iter().enumerate() {
            let row = self.vector(r, &format!("{field}[{i}]"))?;
            match ncols {
                None => ncols = Some(row.len()),
                Some(c) if c != row.len() => {
                    return Err(self.err(
                        field,
                        format!("row {i} has {} entries, row 0 has {c}", row.len()),
                    ))
                }
                _ => {}
            }
            data.extend(row);
        }
        let nrows = rows.len();
        Ok(DMatrix::from_row_slice(nrows, ncols.unwrap_or(0), &data))
    }

    fn weights(&self, v: &Value, field: &str, want: usize) -> Result<Vec<Tf>, CaseError> {
        let arr = v.as_array().ok_or_else(|| {
            self.err(
                field,
                format!("expected a list of {{num, den}}, got {}", kind(v)),
            )
        })?;
        if arr.len() != want {
            return Err(self.err(
                field,
                format!(
                    "has {} entries, expected {want} (one per channel)",
                    arr.len()
                ),
            ));
        }
        arr.iter()
            .enumerate()
            .map(|(i, w)| {
                let f = format!("{field}[{i}]");
                let num = self.vector(
                    self.get(w, "num", &format!("{f}.num"))?,
                    &format!("{f}.num"),
                )?;
                let den = self.vector(
                    self.get(w, "den", &format!("{f}.den"))?,
                    &format!("{f}.den"),
                )?;
                let tf = Tf::new(num, den);
                tf.to_ss().map_err(|e| self.err(&f, e.to_string()))?;
                Ok(tf)
            })
            .collect()
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

impl HinfCase {
    /// Reads and validates a case file.
    pub fn from_path(path: &Path) -> Result<Self, CaseError> {
        let file = path.display().to_string();
        // Bounded: a regular file of at most 16 MiB (never `/dev/zero`).
        let text = plant::ranges::read_text(path).map_err(|e| CaseError::Io {
            file: file.clone(),
            source: std::io::Error::other(e),
        })?;
        Self::from_json_str(&text, &file)
    }

    /// Parses and validates case JSON; `origin` names the source in error messages.
    pub fn from_json_str(text: &str, origin: &str) -> Result<Self, CaseError> {
        let v: Value = serde_json::from_str(text).map_err(|e| CaseError::Json {
            file: origin.to_string(),
            msg: e.to_string(),
        })?;
        let cx = Ctx { file: origin };
        if !v.is_object() {
            return Err(cx.err(
                "(top level)",
                format!("expected an object, got {}", kind(&v)),
            ));
        }
        let name = v
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        let description = v
            .get("description")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        let gv = cx.get(&v, "G", "G")?;
        let a = cx.matrix(cx.get(gv, "A", "G.A")?, "G.A")?;
        let b = cx.matrix(cx.get(gv, "B", "G.B")?, "G.B")?;
        let c = cx.matrix(cx.get(gv, "C", "G.C")?, "G.C")?;
        let n = a.nrows();
        if a.ncols() != n {
            return Err(cx.err("G.A", format!("must be square, is {}x{}", n, a.ncols())));
        }
        if b.nrows() != n {
            return Err(cx.err("G.B", format!("has {} rows, G.A has {n}", b.nrows())));
        }
        if c.ncols() != n {
            return Err(cx.err("G.C", format!("has {} columns, G.A has {n}", c.ncols())));
        }
        if b.ncols() == 0 || c.nrows() == 0 {
            return Err(cx.err("G", "needs at least one input and one output"));
        }
        let d = match gv.get("D") {
            None => DMatrix::zeros(c.nrows(), b.ncols()),
            Some(dv) => cx.matrix(dv, "G.D")?,
        };
        if d.shape() != (c.nrows(), b.ncols()) {
            return Err(cx.err(
                "G.D",
                format!(
                    "is {}x{}, expected {}x{}",
                    d.nrows(),
                    d.ncols(),
                    c.nrows(),
                    b.ncols()
                ),
            ));
        }
        let (ny, nu) = (c.nrows(), b.ncols());
        let g = StateSpace { a, b, c, d };
        let w1 = cx.weights(cx.get(&v, "W1", "W1")?, "W1", ny)?;
        let w2 = cx.weights(cx.get(&v, "W2", "W2")?, "W2", nu)?;
        let w3 = match v.get("W3") {
            None | Some(Value::Null) => Vec::new(),
            Some(Value::Array(a)) if a.is_empty() => Vec::new(),
            Some(w) => cx.weights(w, "W3", ny)?,
        };
        let expected = match v.get("expected").and_then(|e| e.get("gamma_opt_full")) {
            None | Some(Value::Null) => None,
            Some(x) => Some(CaseExpected {
                gamma_opt_full: cx.number(x, "expected.gamma_opt_full")?,
            }),
        };
        Ok(Self {
            name,
            description,
            g,
            w1,
            w2,
            w3,
            expected,
        })
    }

    /// The eq. 5-5 generalized plant of this case.
    pub fn generalized_plant(&self) -> super::Result<GeneralizedPlant> {
        let w1 = diag_weight(&self.w1)?;
        let w2 = diag_weight(&self.w2)?;
        let w3 = if self.w3.is_empty() {
            StateSpace::static_gain(DMatrix::zeros(0, self.g.noutputs()))
        } else {
            diag_weight(&self.w3)?
        };
        mixsyn(&self.g, &w1, &w2, &w3)
    }

    /// The case in the file format (without `expected` unless it is known).
    pub fn to_json(&self) -> Value {
        let m = |x: &DMatrix<f64>| {
            Value::Array(
                (0..x.nrows())
                    .map(|i| Value::Array((0..x.ncols()).map(|j| json!(x[(i, j)])).collect()))
                    .collect(),
            )
        };
        let w = |ws: &[Tf]| {
            Value::Array(
                ws.iter()
                    .map(|t| json!({"num": t.num, "den": t.den}))
                    .collect(),
            )
        };
        let mut v = json!({
            "name": self.name,
            "description": self.description,
            "G": {"A": m(&self.g.a), "B": m(&self.g.b), "C": m(&self.g.c), "D": m(&self.g.d)},
            "W1": w(&self.w1),
            "W2": w(&self.w2),
            "W3": w(&self.w3),
        });
        if let Some(e) = &self.expected {
            v["expected"] = json!({"gamma_opt_full": e.gamma_opt_full});
        }
        v
    }
}

/// Deterministic SplitMix64 stream, so fixtures need no RNG dependency and can be regenerated
/// bit-for-bit anywhere.
struct SplitMix(u64);

impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// A realistic gain-schedule-sized case: 9-state, 4-input, 4-output aircraft-like G (short
/// period, phugoid, roll, a slightly unstable spiral, dutch roll, altitude near-integrator,
/// mixed by a seeded random similarity) with first-order W1 and W3 and static W2, giving a
/// 17-state generalized plant. Used by the benchmark and the slycot baseline.
pub fn aircraft_like_case(seed: u64) -> HinfCase {
    let mut rng = SplitMix(seed);
    let n = 9;
    let mut modal = DMatrix::zeros(n, n);
    let pairs = [(-1.2, 2.5), (-0.02, 0.12), (-0.35, 2.1)];
    let mut k = 0;
    for (re, im) in pairs {
        let re = re * rng.uniform(0.8, 1.2);
        let im = im * rng.uniform(0.8, 1.2);
        modal[(k, k)] = re;
        modal[(k, k + 1)] = im;
        modal[(k + 1, k)] = -im;
        modal[(k + 1, k + 1)] = re;
        k += 2;
    }
    for re in [
        -3.0 * rng.uniform(0.8, 1.2),
        0.02 * rng.uniform(0.8, 1.2),
        -1e-3,
    ] {
        modal[(k, k)] = re;
        k += 1;
    }
    let t = DMatrix::from_fn(n, n, |i, j| {
        (if i == j { 1.0 } else { 0.0 }) + 0.3 * (2.0 * rng.next_f64() - 1.0)
    });
    let tinv = t.clone().try_inverse().expect("diagonally dominant");
    let a = &t * modal * tinv;
    let b = DMatrix::from_fn(n, 4, |_, _| rng.uniform(-1.0, 1.0));
    let c = DMatrix::from_fn(4, n, |_, _| rng.uniform(-1.0, 1.0));
    let g = StateSpace {
        a,
        b,
        c,
        d: DMatrix::zeros(4, 4),
    };
    let wb = [1.0, 0.8, 1.5, 2.0];
    let w1 = wb
        .iter()
        .map(|&w| Tf::new(vec![0.5, w], vec![1.0, w * 1e-3]))
        .collect();
    let w2 = [0.1, 0.2, 0.1, 0.3]
        .iter()
        .map(|&k| Tf::new(vec![k], vec![1.0]))
        .collect();
    let w3 = [10.0, 10.0, 20.0, 15.0]
        .iter()
        .map(|&wt| Tf::new(vec![1.0, wt], vec![0.01, 2.0 * wt]))
        .collect();
    HinfCase {
        name: format!("aircraft_like_seed{seed}"),
        description:
            "9-state 4x4 aircraft-like G (one slightly unstable spiral mode), first-order \
                      W1 and W3, static W2: a 17-state mixed-sensitivity plant"
                .into(),
        g,
        w1,
        w2,
        w3,
        expected: None,
    }
}
