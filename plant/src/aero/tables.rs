//! Aerodynamic coefficient tables: plain CSV files on Mach x alpha (x deflection) grids,
//! each evaluated by a not-a-knot cubic spline. Users may replace the files with their
//! own digitized tables; the loader validates shape, monotone axes and finite values.
//!
//! File format (`aero/<Coef>.csv`): a header naming the axes, then one row per grid
//! point in any order: `mach,alpha_deg,value` or `mach,alpha_deg,delta_deg,value`.
//! Deflections are in the data's convention (elevons trailing edge up, rudder trailing
//! edge left, positive).

use super::poly::AeroPolynomials;
use super::{assemble, deflection_of, AeroCoefficients, AeroInput, Coef, Surface};
use crate::spline::{Spline2, Spline3, SplineBundle, TensorSpline};
use crate::vehicle::DataError;
use std::fmt::Write as _;
use std::path::Path;

/// One coefficient's table.
#[derive(Debug, Clone, PartialEq)]
pub enum Table {
    /// C(Mach, alpha_deg).
    MachAlpha(Spline2),
    /// C(Mach, alpha_deg, delta_deg).
    MachAlphaDelta(Spline3),
}

impl Table {
    fn two_d(&self) -> Option<&Spline2> {
        match self {
            Table::MachAlpha(s) => Some(s),
            Table::MachAlphaDelta(_) => None,
        }
    }

    fn three_d(&self) -> Option<&Spline3> {
        match self {
            Table::MachAlphaDelta(s) => Some(s),
            Table::MachAlpha(_) => None,
        }
    }
}

/// The bundle of `members` (indices into `tables`), if their splines can form one.
fn interleave<const D: usize>(
    tables: &[Table],
    members: &[usize],
    spline: fn(&Table) -> Option<&TensorSpline<D>>,
) -> Option<SplineBundle<D>> {
    let s: Vec<&TensorSpline<D>> = members.iter().filter_map(|&i| spline(&tables[i])).collect();
    SplineBundle::new(&s)
}

/// Which argument an axis is evaluated at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Arg {
    Mach,
    Alpha,
    Deflection(Surface),
}

/// All 28 coefficient tables.
#[derive(Debug, Clone, PartialEq)]
pub struct AeroTables {
    tables: Vec<Table>,
    /// Distinct (axis, argument) pairs; tables sharing one reuse its basis weights.
    keys: Vec<(crate::spline::Axis, Arg)>,
    /// Per table, indices into `keys` of its axes.
    table_keys: Vec<[usize; 3]>,
    /// Tables on identical axes evaluated together (the shipped data: one bundle per
    /// surface and one of the Mach-alpha tables).
    bundles: Vec<Bundle>,
    /// Tables in no bundle (a user's table on its own grid), evaluated one by one.
    singles: Vec<usize>,
}

/// Tables sharing every axis, evaluated in one pass over interleaved coefficients.
#[derive(Debug, Clone, PartialEq)]
enum BundleSplines {
    MachAlpha(SplineBundle<2>),
    MachAlphaDelta(SplineBundle<3>),
}

/// One bundle: its splines, their shared `keys` and the table index of each member.
#[derive(Debug, Clone, PartialEq)]
struct Bundle {
    splines: BundleSplines,
    keys: [usize; 3],
    members: Vec<usize>,
}

/// Most distinct (axis, argument) pairs an evaluation caches on the stack.
const MAX_KEYS: usize = 3 * 28;
/// Distinct pairs of typical tables (one Mach, one alpha, a few deflection axes).
const FEW_KEYS: usize = 8;

/// Sample grid used to build tables from the polynomial fits.
#[derive(Debug, Clone, PartialEq)]
pub struct TableGrid {
    /// Mach samples.
    pub mach: Vec<f64>,
    /// Angle-of-attack samples, deg.
    pub alpha_deg: Vec<f64>,
    /// Elevon deflection samples, deg (the fits are at most quadratic in them).
    pub delta_deg: Vec<f64>,
    /// Rudder deflection samples, deg (Cm_dr is a sixth-order polynomial in it).
    pub rudder_delta_deg: Vec<f64>,
}

impl TableGrid {
    /// Deflection samples for a coefficient of `surface`.
    pub fn deltas(&self, surface: Surface) -> &[f64] {
        match surface {
            Surface::Rudder => &self.rudder_delta_deg,
            _ => &self.delta_deg,
        }
    }
}

fn range(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = ((to - from) / step).round() as usize;
    (0..=n)
        .map(|i| ((from + i as f64 * step) * 1e6).round() / 1e6)
        .collect()
}

impl TableGrid {
    /// The shipped grid: dense where the fits are blended (M 3.9-4.1, so the spline's
    /// ringing from the blend's kinks dies out by M 4.3) and across the schedule box, coarser at high Mach; alpha 2 deg beyond the fits' 0..12 deg and
    /// deflections to 30 deg so that limits and perturbations stay on the tables.
    pub fn default_grid() -> Self {
        let mut mach = range(2.0, 3.8, 0.2);
        mach.extend(range(3.85, 4.5, 0.05));
        mach.extend(range(4.6, 5.0, 0.1));
        mach.extend(range(5.2, 8.0, 0.2));
        mach.extend(range(8.5, 12.0, 0.5));
        mach.extend(range(13.0, 24.0, 1.0));
        Self {
            mach,
            alpha_deg: range(-2.0, 14.0, 1.0),
            delta_deg: range(-30.0, 30.0, 5.0),
            rudder_delta_deg: range(-25.0, 25.0, 1.25),
        }
    }
}

fn fmt_num(v: f64) -> String {
    // Shortest representation that round-trips, so the files reproduce the fits exactly.
    let s = format!("{v:?}");
    if s.contains('e') || s.contains('.') {
        s
    } else {
        format!("{s}.0")
    }
}

impl AeroTables {
    /// Samples the polynomial fits on `grid` (the published data turned into tables).
    pub fn from_polynomials(p: &AeroPolynomials, grid: &TableGrid) -> Result<Self, DataError> {
        // One evaluation of the fits yields all 28 components, so each grid is swept once
        // per surface and serves every table on it (sampling coefficient by coefficient
        // evaluated the fits 28 times per value kept). The inputs are exactly those of
        // `AeroPolynomials::component`, so the samples are the same bits.
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); 28];
        for surface in [
            Surface::None,
            Surface::RightElevon,
            Surface::LeftElevon,
            Surface::Rudder,
        ] {
            let members: Vec<Coef> = Coef::ALL
                .into_iter()
                .filter(|c| c.surface() == surface)
                .collect();
            let deltas: &[f64] = match surface {
                Surface::None => &[0.0],
                s => grid.deltas(s),
            };
            for &m in &grid.mach {
                for &a in &grid.alpha_deg {
                    for &d in deltas {
                        let v = p.components(&AeroInput {
                            mach: m,
                            alpha_deg: a,
                            left_elevon_deg: d,
                            right_elevon_deg: d,
                            rudder_data_deg: d,
                            ..Default::default()
                        });
                        for c in &members {
                            data[c.index()].push(v[c.index()]);
                        }
                    }
                }
            }
        }
        let mut tables = Vec::with_capacity(28);
        for c in Coef::ALL {
            let d = &data[c.index()];
            let built = match c.surface() {
                Surface::None => {
                    TensorSpline::new([&grid.mach, &grid.alpha_deg], d).map(Table::MachAlpha)
                }
                surface => {
                    TensorSpline::new([&grid.mach, &grid.alpha_deg, grid.deltas(surface)], d)
                        .map(Table::MachAlphaDelta)
                }
            };
            tables.push(built.map_err(|e| DataError::new("<grid>", c.name(), e.to_string()))?);
        }
        Ok(Self::with_keys(tables))
    }

    fn with_keys(tables: Vec<Table>) -> Self {
        let mut keys: Vec<(crate::spline::Axis, Arg)> = Vec::new();
        let mut table_keys = Vec::with_capacity(tables.len());
        for (c, t) in Coef::ALL.iter().zip(&tables) {
            let axes: Vec<(&crate::spline::Axis, Arg)> = match t {
                Table::MachAlpha(s) => vec![(&s.axes()[0], Arg::Mach), (&s.axes()[1], Arg::Alpha)],
                Table::MachAlphaDelta(s) => vec![
                    (&s.axes()[0], Arg::Mach),
                    (&s.axes()[1], Arg::Alpha),
                    (&s.axes()[2], Arg::Deflection(c.surface())),
                ],
            };
            let mut ids = [0usize; 3];
            for (i, (axis, arg)) in axes.into_iter().enumerate() {
                ids[i] = match keys.iter().position(|(a, g)| a == axis && *g == arg) {
                    Some(k) => k,
                    None => {
                        keys.push((axis.clone(), arg));
                        keys.len() - 1
                    }
                };
            }
            table_keys.push(ids);
        }
        let (bundles, singles) = Self::bundle(&tables, &table_keys);
        Self {
            tables,
            keys,
            table_keys,
            bundles,
            singles,
        }
    }

    /// Groups tables whose axes (and the arguments they are evaluated at) all agree.
    fn bundle(tables: &[Table], table_keys: &[[usize; 3]]) -> (Vec<Bundle>, Vec<usize>) {
        let mut groups: Vec<([usize; 3], bool, Vec<usize>)> = Vec::new();
        for (i, t) in tables.iter().enumerate() {
            let three = matches!(t, Table::MachAlphaDelta(_));
            match groups
                .iter_mut()
                .find(|(k, d, _)| *k == table_keys[i] && *d == three)
            {
                Some(g) => g.2.push(i),
                None => groups.push((table_keys[i], three, vec![i])),
            }
        }
        let mut bundles = Vec::new();
        let mut singles = Vec::new();
        for (keys, three, members) in groups {
            let splines = if three {
                interleave(tables, &members, Table::three_d).map(BundleSplines::MachAlphaDelta)
            } else {
                interleave(tables, &members, Table::two_d).map(BundleSplines::MachAlpha)
            };
            match splines {
                Some(splines) if members.len() > 1 => bundles.push(Bundle {
                    splines,
                    keys,
                    members,
                }),
                _ => singles.extend(members),
            }
        }
        singles.sort_unstable();
        (bundles, singles)
    }

    /// CSV text of every table, as `(file name, contents)`, sampled from the fits on `grid`.
    pub fn csv_from_polynomials(p: &AeroPolynomials, grid: &TableGrid) -> Vec<(String, String)> {
        let mut files = Vec::with_capacity(28);
        for c in Coef::ALL {
            let mut s = String::new();
            match c.surface() {
                Surface::None => {
                    s.push_str("mach,alpha_deg,value\n");
                    for &m in &grid.mach {
                        for &a in &grid.alpha_deg {
                            let _ = writeln!(
                                s,
                                "{},{},{}",
                                fmt_num(m),
                                fmt_num(a),
                                fmt_num(p.component(c, m, a, 0.0))
                            );
                        }
                    }
                }
                surface => {
                    s.push_str("mach,alpha_deg,delta_deg,value\n");
                    for &m in &grid.mach {
                        for &a in &grid.alpha_deg {
                            for &d in grid.deltas(surface) {
                                let _ = writeln!(
                                    s,
                                    "{},{},{},{}",
                                    fmt_num(m),
                                    fmt_num(a),
                                    fmt_num(d),
                                    fmt_num(p.component(c, m, a, d))
                                );
                            }
                        }
                    }
                }
            }
            files.push((format!("{}.csv", c.name()), s));
        }
        files
    }

    /// Loads `DIR/<Coef>.csv` for all 28 coefficients.
    pub fn load_dir(dir: &Path) -> Result<Self, DataError> {
        let mut tables = Vec::with_capacity(28);
        for c in Coef::ALL {
            let path = dir.join(format!("{}.csv", c.name()));
            let file = path.display().to_string();
            let text = std::fs::read_to_string(&path)
                .map_err(|e| DataError::new(&file, "", e.to_string()))?;
            tables.push(parse_table(&text, &file, c.surface() != Surface::None)?);
        }
        Ok(Self::with_keys(tables))
    }

    /// Totals at `inp`; the flag is true if any table was evaluated outside its grid.
    #[inline]
    pub fn coefficients(&self, inp: &AeroInput) -> (AeroCoefficients, bool) {
        // The shipped tables share 6 axes; zeroing the worst-case cache (3.4 KB) per call
        // cost as much as a dozen table lookups.
        if self.keys.len() <= FEW_KEYS {
            self.coefficients_with::<FEW_KEYS>(inp, None)
        } else {
            self.coefficients_with::<MAX_KEYS>(inp, None)
        }
    }

    /// As [`Self::coefficients`], with each component multiplied by its `scale`.
    #[inline]
    pub fn coefficients_scaled(
        &self,
        inp: &AeroInput,
        scale: &[f64; 28],
    ) -> (AeroCoefficients, bool) {
        if self.keys.len() <= FEW_KEYS {
            self.coefficients_with::<FEW_KEYS>(inp, Some(scale))
        } else {
            self.coefficients_with::<MAX_KEYS>(inp, Some(scale))
        }
    }

    #[inline]
    fn coefficients_with<const N: usize>(
        &self,
        inp: &AeroInput,
        scale: Option<&[f64; 28]>,
    ) -> (AeroCoefficients, bool) {
        let mut w = [crate::spline::AxisWeights::default(); N];
        let mut outside = false;
        for (k, (axis, arg)) in self.keys.iter().enumerate() {
            let x = match arg {
                Arg::Mach => inp.mach,
                Arg::Alpha => inp.alpha_deg,
                Arg::Deflection(s) => deflection_of(*s, inp),
            };
            outside |= !axis.contains(x);
            w[k] = axis.weights(x);
        }
        let mut c = [0.0; 28];
        let mut v = [0.0; 28];
        for b in &self.bundles {
            let ids = &b.keys;
            match &b.splines {
                BundleSplines::MachAlpha(s) => s.eval_weights(&[w[ids[0]], w[ids[1]]], &mut v),
                BundleSplines::MachAlphaDelta(s) => {
                    s.eval_weights(&[w[ids[0]], w[ids[1]], w[ids[2]]], &mut v)
                }
            }
            for (m, &i) in b.members.iter().enumerate() {
                c[i] = v[m];
            }
        }
        for &i in &self.singles {
            let ids = &self.table_keys[i];
            c[i] = match &self.tables[i] {
                Table::MachAlpha(s) => s.eval_weights(&[w[ids[0]], w[ids[1]]]),
                Table::MachAlphaDelta(s) => s.eval_weights(&[w[ids[0]], w[ids[1]], w[ids[2]]]),
            };
        }
        if let Some(s) = scale {
            for i in 0..28 {
                c[i] *= s[i];
            }
        }
        (assemble(&c, inp), outside)
    }

    /// One component value at `inp` (its deflection taken from the matching surface).
    pub fn component(&self, c: Coef, inp: &AeroInput) -> f64 {
        match &self.tables[c.index()] {
            Table::MachAlpha(s) => s.eval([inp.mach, inp.alpha_deg]),
            Table::MachAlphaDelta(s) => {
                s.eval([inp.mach, inp.alpha_deg, deflection_of(c.surface(), inp)])
            }
        }
    }

    /// Mach range covered by every table.
    pub fn mach_range(&self) -> [f64; 2] {
        let mut r = [f64::NEG_INFINITY, f64::INFINITY];
        for t in &self.tables {
            let ax = match t {
                Table::MachAlpha(s) => s.axes()[0].sites(),
                Table::MachAlphaDelta(s) => s.axes()[0].sites(),
            };
            r[0] = r[0].max(ax[0]);
            r[1] = r[1].min(ax[ax.len() - 1]);
        }
        r
    }
}

/// Parses one long-format CSV table, checking header, grid completeness and values.
fn parse_table(text: &str, file: &str, with_delta: bool) -> Result<Table, DataError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let expected_header: &[&str] = if with_delta {
        &["mach", "alpha_deg", "delta_deg", "value"]
    } else {
        &["mach", "alpha_deg", "value"]
    };
    let (_, header) = lines
        .next()
        .ok_or_else(|| DataError::new(file, "header", "file is empty"))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    if cols != expected_header {
        return Err(DataError::new(
            file,
            "header",
            format!(
                "expected `{}`, found `{}`",
                expected_header.join(","),
                header.trim()
            ),
        ));
    }
    let ncol = cols.len();
    let mut rows: Vec<[f64; 4]> = Vec::new();
    for (ln, line) in lines {
        let mut row = [0.0; 4];
        let parts: Vec<&str> = line.split(',').map(str::trim).collect();
        if parts.len() != ncol {
            return Err(DataError::new(
                file,
                format!("line {}", ln + 1),
                format!("expected {ncol} columns, found {}", parts.len()),
            ));
        }
        for (j, p) in parts.iter().enumerate() {
            let v: f64 = p.parse().map_err(|_| {
                DataError::new(
                    file,
                    format!("line {} column {}", ln + 1, cols[j]),
                    format!("`{p}` is not a number"),
                )
            })?;
            if !v.is_finite() {
                return Err(DataError::new(
                    file,
                    format!("line {} column {}", ln + 1, cols[j]),
                    "not a finite number",
                ));
            }
            row[j] = v;
        }
        rows.push(row);
    }
    let naxes = ncol - 1;
    let mut axes: Vec<Vec<f64>> = Vec::with_capacity(naxes);
    for j in 0..naxes {
        let mut v: Vec<f64> = rows.iter().map(|r| r[j]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        if v.len() < 2 {
            return Err(DataError::new(
                file,
                cols[j],
                "axis needs at least two distinct values",
            ));
        }
        axes.push(v);
    }
    let total: usize = axes.iter().map(Vec::len).product();
    if rows.len() != total {
        return Err(DataError::new(
            file,
            "rows",
            format!(
                "{} rows do not form the full {} grid ({} points)",
                rows.len(),
                axes.iter()
                    .map(|a| a.len().to_string())
                    .collect::<Vec<_>>()
                    .join(" x "),
                total
            ),
        ));
    }
    let mut data = vec![f64::NAN; total];
    for r in &rows {
        let mut flat = 0;
        for j in 0..naxes {
            let i = axes[j]
                .binary_search_by(|v| v.total_cmp(&r[j]))
                .unwrap_or_else(|_| unreachable!("axis built from rows"));
            flat = flat * axes[j].len() + i;
        }
        if !data[flat].is_nan() {
            let point: Vec<String> = (0..naxes)
                .map(|j| format!("{}={}", cols[j], r[j]))
                .collect();
            return Err(DataError::new(
                file,
                "rows",
                format!("duplicate grid point {}", point.join(" ")),
            ));
        }
        data[flat] = r[naxes];
    }
    let err = |e: crate::spline::SplineError| DataError::new(file, "table", e.to_string());
    Ok(if with_delta {
        Table::MachAlphaDelta(
            TensorSpline::new([&axes[0], &axes[1], &axes[2]], &data).map_err(err)?,
        )
    } else {
        Table::MachAlpha(TensorSpline::new([&axes[0], &axes[1]], &data).map_err(err)?)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_tables_evaluate_in_bundles_exactly_as_one_by_one() {
        let p =
            AeroPolynomials::from_json(crate::model::DEFAULT_POLYNOMIALS_JSON, "embedded").unwrap();
        let t = AeroTables::from_polynomials(&p, &TableGrid::default_grid()).unwrap();
        // One bundle per surface and one of the Mach-alpha tables: nothing left over.
        assert_eq!(t.bundles.len(), 4);
        assert!(t.singles.is_empty());
        let one_by_one = AeroTables {
            bundles: Vec::new(),
            singles: (0..28).collect(),
            ..t.clone()
        };
        for i in 0..500 {
            let f = i as f64 / 499.0;
            let inp = AeroInput {
                mach: 1.5 + 25.0 * f,
                alpha_deg: -4.0 + 20.0 * (f * 13.0).fract(),
                beta_rad: 0.01 * (f * 7.0).sin(),
                left_elevon_deg: -35.0 + 70.0 * (f * 17.0).fract(),
                right_elevon_deg: 35.0 - 70.0 * (f * 11.0).fract(),
                rudder_data_deg: -30.0 + 60.0 * (f * 5.0).fract(),
                elevator_deg: 0.0,
                p_hat: 1e-3,
                q_hat: -2e-3,
                r_hat: 5e-4,
            };
            assert_eq!(
                t.coefficients(&inp),
                one_by_one.coefficients(&inp),
                "{inp:?}"
            );
        }
    }

    #[test]
    fn malformed_tables_name_file_and_field() {
        let ok = "mach,alpha_deg,value\n4,0,1\n4,1,2\n5,0,3\n5,1,4\n";
        assert!(parse_table(ok, "t.csv", false).is_ok());
        let e = parse_table("mach,alpha,value\n", "t.csv", false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.csv: header"), "{e}");
        let e = parse_table(
            "mach,alpha_deg,value\n4,0,1\n4,1,2\n5,0,3\n",
            "t.csv",
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("full 2 x 2 grid"), "{e}");
        let e = parse_table(
            "mach,alpha_deg,value\n4,0,1\n4,1,x\n5,0,3\n5,1,4\n",
            "t.csv",
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 3 column value"), "{e}");
        let e = parse_table(
            "mach,alpha_deg,value\n4,0,1\n4,0,2\n5,0,3\n5,1,4\n",
            "t.csv",
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("duplicate"), "{e}");
        let e = parse_table(
            "mach,alpha_deg,value\n4,0,1\n4,1,NaN\n5,0,3\n5,1,4\n",
            "t.csv",
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("finite"), "{e}");
    }
}
