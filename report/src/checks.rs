//! The pass criteria: each a value held to a limit, evaluated only when the run can be
//! judged on it, so the CLI, the tests and a user reading `summary.json` see one verdict.

use crate::metrics::{command_window, Metrics};
use controller::schedule::Grid;
use ghv_flight::scenario::Scenario;
use serde::Serialize;

/// One pass criterion.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Short name.
    pub name: String,
    /// What was measured.
    pub value: f64,
    /// The limit it is held to.
    pub limit: f64,
    /// Whether the run could be judged on it (a run too short for the settling window
    /// is not).
    pub evaluated: bool,
    /// Whether it passed.
    pub pass: bool,
    /// One line for a human.
    pub detail: String,
}

/// The checks of a run, in report order.
struct Checks(Vec<Check>);

impl Checks {
    fn add(
        &mut self,
        name: &str,
        value: f64,
        limit: f64,
        evaluated: bool,
        pass: bool,
        detail: String,
    ) {
        self.0.push(Check {
            name: name.into(),
            value,
            limit,
            evaluated,
            pass: evaluated && pass,
            detail,
        });
    }
}

/// Evaluates every criterion of `scn` on the run; `grid` is the gain schedule's grid
/// when the controller flew one (its envelope is then a criterion).
pub(crate) fn evaluate(
    scn: &Scenario,
    finite: bool,
    t_last: f64,
    outside_grid: u64,
    m: &Metrics,
    grid: Option<&Grid>,
) -> Vec<Check> {
    let mut c = Checks(Vec::new());
    c.add(
        "finite",
        if finite { 0.0 } else { 1.0 },
        0.0,
        true,
        finite,
        if finite {
            "every state finite".into()
        } else {
            "non-finite states".into()
        },
    );
    envelope(&mut c, outside_grid, m, grid);
    tracking(&mut c, scn, t_last, m);
    let fuel_ok = m.weight_increase_ticks == 0
        && m.fuel_mismatch_pct.is_finite()
        && m.fuel_mismatch_pct < 1.0;
    let cr = &scn.criteria;
    c.add(
        "faults",
        m.error_faults as f64,
        f64::from(cr.max_faults),
        true,
        m.error_faults <= u64::from(cr.max_faults),
        format!(
            "{} faults of severity error or worse (allowed {}); see the fault list",
            m.error_faults, cr.max_faults
        ),
    );
    c.add(
        "failsafe_s",
        m.failsafe_s,
        cr.max_failsafe_s,
        true,
        m.failsafe_s <= cr.max_failsafe_s + 1e-9,
        format!(
            "{:.2} s flown on the failsafe (allowed {} s)",
            m.failsafe_s, cr.max_failsafe_s
        ),
    );
    c.add(
        "weight_vs_fuel_flow",
        m.fuel_mismatch_pct,
        1.0,
        true,
        fuel_ok,
        format!(
            "weight fell {:.1} lb; integrated fuel flow {:.1} lb ({:.4} % apart); weight rose on {} ticks",
            m.fuel_burnt_lb, m.integrated_fuel_flow_lb, m.fuel_mismatch_pct, m.weight_increase_ticks
        ),
    );
    c.0
}

/// The flight stays inside the schedule's grid (not evaluated without a schedule).
fn envelope(c: &mut Checks, outside: u64, m: &Metrics, grid: Option<&Grid>) {
    let Some(grid) = grid else {
        c.add(
            "envelope",
            0.0,
            0.0,
            false,
            true,
            "not evaluated: the controller flies no gain schedule".into(),
        );
        return;
    };
    let bounds = |v: &[f64]| [v[0], v[v.len() - 1]];
    let (gm, gw, gh) = (
        bounds(&grid.mach),
        bounds(&grid.weight_lb),
        bounds(&grid.alt_ft),
    );
    c.add(
        "envelope",
        outside as f64,
        0.0,
        true,
        outside == 0,
        format!(
            "{outside} samples outside Mach {}-{}, {}-{} lb, {}-{} ft (flown: Mach {:.3}-{:.3}, {:.0}-{:.0} lb, {:.0}-{:.0} ft)",
            gm[0], gm[1], gw[0], gw[1], gh[0], gh[1], m.mach_range[0], m.mach_range[1], m.weight_range_lb[0], m.weight_range_lb[1], m.alt_range_ft[0], m.alt_range_ft[1]
        ),
    );
}

/// Overshoot, settling, attitude excursions and saturation against the scenario's limits.
fn tracking(c: &mut Checks, scn: &Scenario, t_last: f64, m: &Metrics) {
    let cr = &scn.criteria;
    for (name, v, lim) in [
        (
            "alt_overshoot_pct",
            m.alt_overshoot_pct,
            cr.alt_overshoot_pct,
        ),
        (
            "mach_overshoot_pct",
            m.mach_overshoot_pct,
            cr.mach_overshoot_pct,
        ),
    ] {
        let ev = v.is_finite();
        c.add(
            name,
            v,
            lim,
            ev,
            v <= lim,
            if ev {
                format!("{v:.3} % of the commanded change (limit {lim} %)")
            } else {
                "no commanded change".into()
            },
        );
    }
    let (_, t_end) = command_window(scn);
    let settle_from = t_end + cr.settle_s;
    let window = t_last >= settle_from;
    let win = if window {
        format!(
            "from t = {settle_from:.0} s ({} s after the command ends) to the end",
            cr.settle_s
        )
    } else {
        format!("not evaluated: the run ends at {t_last:.0} s, before t = {settle_from:.0} s")
    };
    c.add(
        "settled_mach_error",
        m.settled_max_mach_error,
        cr.mach_error,
        window,
        m.settled_max_mach_error < cr.mach_error,
        format!("max |Mach error| {:.5} {win}", m.settled_max_mach_error),
    );
    c.add(
        "settled_alt_error_ft",
        m.settled_max_alt_error_ft,
        cr.alt_error_ft,
        window,
        m.settled_max_alt_error_ft < cr.alt_error_ft,
        format!(
            "max |altitude error| {:.1} ft {win}",
            m.settled_max_alt_error_ft
        ),
    );
    c.add(
        "max_abs_beta_deg",
        m.max_abs_beta_deg,
        cr.beta_deg,
        true,
        m.max_abs_beta_deg < cr.beta_deg,
        format!("max |beta| {:.4} deg over the run", m.max_abs_beta_deg),
    );
    c.add(
        "max_abs_phi_deg",
        m.max_abs_phi_deg,
        cr.phi_deg,
        true,
        m.max_abs_phi_deg < cr.phi_deg,
        format!("max |phi| {:.4} deg over the run", m.max_abs_phi_deg),
    );
    c.add(
        "saturation",
        m.saturated_ticks as f64,
        0.0,
        cr.no_saturation,
        m.saturated_ticks == 0,
        format!(
            "{} saturated ticks; elevator {:.2}..{:.2} deg, aileron {:.3}..{:.3} deg, rudder {:.3}..{:.3} deg, equivalence ratio {:.3}..{:.3}",
            m.saturated_ticks, m.elevator_range_deg[0], m.elevator_range_deg[1], m.aileron_range_deg[0], m.aileron_range_deg[1], m.rudder_range_deg[0], m.rudder_range_deg[1], m.equivalence_ratio_range[0], m.equivalence_ratio_range[1]
        ),
    );
}
