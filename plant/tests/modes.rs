//! Structural facts of thesis section 4.4 that the GHV plant reproduces at 70,000 ft and
//! 225,000 lb: the split real short period, the near-neutral altitude mode, the lightly
//! damped ~0.04 rad/s phugoid, the high-Mach lateral set (roll, real Dutch-roll pair,
//! spiral; Table 5) and negligible cross-axis coupling (Figure 20).

use plant::modes::{analyze_trim, sweep, MachPoint, ModeKind, SweepOptions};
use plant::trim::{trim, TrimOptions};
use plant::{build_plant, AeroKind, Plant};

const ALT_FT: f64 = 70_000.0;
const WEIGHT_LB: f64 = 225_000.0;

fn point(plant: &Plant, mach: f64) -> MachPoint {
    let tp = trim(plant, mach, ALT_FT, WEIGHT_LB, &TrimOptions::default())
        .unwrap_or_else(|e| panic!("Mach {mach}: {e}"));
    analyze_trim(plant, mach, &tp)
}

fn of_kind(p: &MachPoint, lateral: bool, kind: ModeKind) -> Vec<(f64, f64)> {
    let modes = if lateral { &p.lateral } else { &p.longitudinal };
    modes
        .iter()
        .filter(|m| m.kind == kind)
        .map(|m| (m.re, m.im))
        .collect()
}

#[test]
fn longitudinal_and_lateral_structure_and_cross_coupling() {
    let plant = build_plant(AeroKind::Ghv, None).unwrap();
    for mach in [5.0, 6.0, 8.0, 15.0] {
        let p = point(&plant, mach);
        assert_eq!(p.longitudinal.len(), 5);
        assert_eq!(p.lateral.len(), 4);

        // Short period: two real poles of opposite sign (CG aft of the MRC).
        let sp = of_kind(&p, false, ModeKind::ShortPeriod);
        assert_eq!(sp.len(), 2, "Mach {mach}: short period {sp:?}");
        assert!(sp.iter().all(|&(_, im)| im == 0.0), "Mach {mach}: {sp:?}");
        assert!(sp[0].0 * sp[1].0 < 0.0, "Mach {mach}: {sp:?}");
        assert!(
            sp.iter().all(|&(re, _)| re.abs() > 0.5),
            "Mach {mach}: {sp:?}"
        );

        // Altitude mode: one real pole near the origin.
        let alt = of_kind(&p, false, ModeKind::Altitude);
        assert_eq!(alt.len(), 1, "Mach {mach}: altitude {alt:?}");
        assert!(
            alt[0].1 == 0.0 && alt[0].0.abs() < 0.01,
            "Mach {mach}: {alt:?}"
        );

        // Phugoid: lightly damped complex pair, 0.01..0.1 rad/s (measured ~0.040).
        let ph: Vec<_> = p
            .longitudinal
            .iter()
            .filter(|m| m.kind == ModeKind::Phugoid)
            .collect();
        assert_eq!(ph.len(), 2, "Mach {mach}: phugoid");
        for m in &ph {
            assert!(m.im != 0.0, "Mach {mach}: phugoid is real");
            assert!(
                (0.01..0.1).contains(&m.wn_radps),
                "Mach {mach}: wn {}",
                m.wn_radps
            );
            assert!(m.zeta.abs() < 0.05, "Mach {mach}: zeta {}", m.zeta);
            // Dominated by theta, then the energy exchange u/U0 ~ g h / U0^2.
            let g = &m.magnitudes;
            assert!(
                g[3] > 0.9 && g[3] > 5.0 * g[2].max(g[4]),
                "Mach {mach}: {g:?}"
            );
            assert!((g[0] - g[1]).abs() < 0.05 * g[1], "Mach {mach}: {g:?}");
        }

        // Lateral from Mach 6 up (Table 5, last row): roll, real Dutch-roll pair, spiral.
        if mach >= 6.0 {
            let dr = of_kind(&p, true, ModeKind::DutchRoll);
            assert_eq!(dr.len(), 2, "Mach {mach}: dutch roll {dr:?}");
            assert!(dr.iter().all(|&(_, im)| im == 0.0) && dr[0].0 * dr[1].0 < 0.0);
            assert_eq!(of_kind(&p, true, ModeKind::Roll).len(), 1, "Mach {mach}");
            let sp = of_kind(&p, true, ModeKind::Spiral);
            assert_eq!(sp.len(), 1, "Mach {mach}");
            assert!(sp[0].0.abs() < 0.05, "Mach {mach}: spiral {sp:?}");
        }

        // Cross-axis block: zero up to finite-difference rounding at a symmetric trim
        // (measured <= 4e-20 of the smaller axis norm over Mach 2..19.75); bound 1e-9.
        let n = p.norms;
        let ratio = n.cross / n.longitudinal.min(n.lateral);
        assert!(ratio < 1e-9, "Mach {mach}: cross-axis ratio {ratio:e}");
    }
}

#[test]
fn low_mach_lateral_has_dutch_roll_and_lateral_phugoid_pairs() {
    // Table 5, first row: below Mach ~3 both lateral pairs are complex.
    let plant = build_plant(AeroKind::Ghv, None).unwrap();
    let p = point(&plant, 2.5);
    assert_eq!(of_kind(&p, true, ModeKind::DutchRoll).len(), 2);
    assert_eq!(of_kind(&p, true, ModeKind::LateralPhugoid).len(), 2);
    assert!(p.lateral.iter().all(|m| m.im != 0.0));
}

#[test]
fn sweep_reports_untrimmable_points_and_rejects_bad_arguments() {
    let plant = build_plant(AeroKind::Ghv, None).unwrap();
    // Mach 21 at 70,000 ft cannot be trimmed with this plant (elevator runs out above ~19.75).
    let sw = sweep(
        &plant,
        &SweepOptions {
            mach_start: 19.0,
            mach_end: 21.0,
            mach_step: 1.0,
            ..SweepOptions::default()
        },
    )
    .unwrap();
    assert_eq!(sw.points.len() + sw.skipped.len(), 3);
    assert!(sw
        .skipped
        .iter()
        .any(|s| s.mach == 21.0 && !s.reason.is_empty()));
    for bad in [
        SweepOptions {
            mach_step: -0.25,
            ..SweepOptions::default()
        },
        SweepOptions {
            mach_step: 0.0,
            ..SweepOptions::default()
        },
        SweepOptions {
            mach_step: f64::NAN,
            ..SweepOptions::default()
        },
        SweepOptions {
            mach_end: 1.0,
            ..SweepOptions::default()
        },
        SweepOptions {
            alt_ft: f64::INFINITY,
            ..SweepOptions::default()
        },
        SweepOptions {
            mach_step: 1e-9,
            ..SweepOptions::default()
        },
    ] {
        assert!(sweep(&plant, &bad).is_err(), "{bad:?}");
    }
    // The default grid includes both ends.
    let m = SweepOptions::default().machs().unwrap();
    assert_eq!((m.len(), m[0], *m.last().unwrap()), (85, 2.0, 23.0));
}
