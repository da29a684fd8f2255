//! The scheduling grid (Table 6 by default): Mach x weight x altitude, row-major with
//! altitude varying fastest (the layout of [`plant::spline::TensorSpline`]).

use super::ScheduleError;
use serde::{Deserialize, Serialize};

/// A rectangular scheduling grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Mach sites, increasing.
    pub mach: Vec<f64>,
    /// Weight sites, lb, increasing.
    pub weight_lb: Vec<f64>,
    /// Altitude sites, ft, increasing.
    pub alt_ft: Vec<f64>,
}

/// `start, start + step, ..., stop` (inclusive, rounded to the step).
pub fn range(start: f64, stop: f64, step: f64) -> Result<Vec<f64>, ScheduleError> {
    if !(start.is_finite() && stop.is_finite() && step.is_finite() && step > 0.0 && stop >= start) {
        return Err(ScheduleError::Grid(format!(
            "bad range {start}:{stop}:{step} (need start <= stop and step > 0)"
        )));
    }
    let n = ((stop - start) / step + 1e-9).floor() as usize + 1;
    if n > 10_000 {
        return Err(ScheduleError::Grid(format!(
            "range {start}:{stop}:{step} has {n} sites"
        )));
    }
    // Round to 9 decimals so 4.9 + 0.1 k is the f64 nearest 5.0, 5.1, ... (prints and
    // hashes as written).
    Ok((0..n)
        .map(|k| ((start + step * k as f64) * 1e9).round() / 1e9)
        .collect())
}

impl Grid {
    /// Table 6: Mach 4.9..7.1 step 0.1, weight 160,000..230,000 lb step 5,000, altitude
    /// 68,000..92,000 ft step 2,000: 23 x 15 x 13 = 4,485 nodes.
    pub fn table6() -> Self {
        Self {
            mach: range(4.9, 7.1, 0.1).unwrap_or_default(),
            weight_lb: range(160_000.0, 230_000.0, 5_000.0).unwrap_or_default(),
            alt_ft: range(68_000.0, 92_000.0, 2_000.0).unwrap_or_default(),
        }
    }

    /// Parses `START:STOP:STEP` for each axis.
    pub fn from_specs(mach: &str, weight: &str, alt: &str) -> Result<Self, ScheduleError> {
        let parse = |name: &str, s: &str| -> Result<Vec<f64>, ScheduleError> {
            let p: Vec<&str> = s.split(':').collect();
            let nums: Result<Vec<f64>, _> = p.iter().map(|v| v.trim().parse::<f64>()).collect();
            match (p.len(), nums) {
                (3, Ok(n)) => range(n[0], n[1], n[2])
                    .map_err(|e| ScheduleError::Grid(format!("--{name}: {e}"))),
                _ => Err(ScheduleError::Grid(format!(
                    "--{name}: expected START:STOP:STEP, got `{s}`"
                ))),
            }
        };
        let g = Self {
            mach: parse("mach", mach)?,
            weight_lb: parse("weight", weight)?,
            alt_ft: parse("alt", alt)?,
        };
        g.validate()?;
        Ok(g)
    }

    /// Checks that every axis is finite and strictly increasing.
    pub fn validate(&self) -> Result<(), ScheduleError> {
        for (name, v) in [
            ("mach", &self.mach),
            ("weight_lb", &self.weight_lb),
            ("alt_ft", &self.alt_ft),
        ] {
            if v.is_empty() {
                return Err(ScheduleError::Grid(format!("axis {name} is empty")));
            }
            if v.iter().any(|x| !x.is_finite()) || v.windows(2).any(|w| w[1] <= w[0]) {
                return Err(ScheduleError::Grid(format!(
                    "axis {name} must be finite and strictly increasing"
                )));
            }
        }
        Ok(())
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.mach.len() * self.weight_lb.len() * self.alt_ft.len()
    }

    /// True if the grid has no nodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat index of `(i_mach, j_weight, k_alt)`.
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (i * self.weight_lb.len() + j) * self.alt_ft.len() + k
    }

    /// `(i_mach, j_weight, k_alt)` of a flat index.
    pub fn ijk(&self, idx: usize) -> (usize, usize, usize) {
        let (nw, nh) = (self.weight_lb.len(), self.alt_ft.len());
        (idx / (nw * nh), (idx / nh) % nw, idx % nh)
    }

    /// `(mach, weight_lb, alt_ft)` of a flat index.
    pub fn point(&self, idx: usize) -> (f64, f64, f64) {
        let (i, j, k) = self.ijk(idx);
        (self.mach[i], self.weight_lb[j], self.alt_ft[k])
    }

    /// Clamps a point into the envelope; the flag says whether it moved.
    pub fn clamp(&self, mach: f64, weight_lb: f64, alt_ft: f64) -> ([f64; 3], bool) {
        let c = |v: f64, a: &[f64]| {
            if v.is_nan() {
                a[0]
            } else {
                v.clamp(a[0], a[a.len() - 1])
            }
        };
        let p = [
            c(mach, &self.mach),
            c(weight_lb, &self.weight_lb),
            c(alt_ft, &self.alt_ft),
        ];
        let moved = p[0] != mach || p[1] != weight_lb || p[2] != alt_ft;
        (p, moved)
    }

    /// Flat index of the node nearest to a (clamped) point, per axis.
    pub fn nearest(&self, p: [f64; 3]) -> usize {
        let near = |v: f64, a: &[f64]| {
            let mut best = 0;
            for (i, s) in a.iter().enumerate() {
                if (s - v).abs() < (a[best] - v).abs() {
                    best = i;
                }
            }
            best
        };
        self.index(
            near(p[0], &self.mach),
            near(p[1], &self.weight_lb),
            near(p[2], &self.alt_ft),
        )
    }
}
