//! The in-process runner with the LQR baseline: it holds straight-and-level flight at its
//! design point for 60 s, and it is deterministic.

use ghv_flight::history::csv as history_csv;
use ghv_flight::runner::{run_in_process, setup};
use ghv_flight::scenario::{Scenario, HOLD_SCENARIO};

#[test]
fn lqr_point_holds_straight_and_level_for_60_s() {
    let scn = Scenario::from_toml(HOLD_SCENARIO, "hold_m6.toml").unwrap();
    let mut s = setup(&scn).unwrap();
    let out = run_in_process(&mut s, scn.ticks());
    assert_eq!(out.history.len(), 6001);
    for h in &out.history {
        assert!(h.state_vector().iter().all(|v| v.is_finite()));
        assert!(
            (h.alt_ft - 80_000.0).abs() < 100.0,
            "altitude {} at tick {}",
            h.alt_ft,
            h.seq
        );
        assert!(
            (h.mach - 6.0).abs() < 0.01,
            "Mach {} at tick {}",
            h.mach,
            h.seq
        );
        assert!(h.phi_rad.abs().to_degrees() < 1.0 && h.beta_rad.abs().to_degrees() < 0.1);
    }
    let last = out.history.last().unwrap();
    assert_eq!(last.sim_time_ns, 60_000_000_000);
    assert!(last.weight_lb < 200_000.0, "fuel is burnt");
    // Every command stayed within the actuator limits.
    assert!(out
        .commands
        .iter()
        .all(|c| c.elevator_deg > -25.0 && c.equivalence_ratio < 2.0));
}

#[test]
fn two_in_process_runs_are_bit_identical() {
    let scn = Scenario::from_toml(
        &HOLD_SCENARIO.replace("duration_s = 60.0", "duration_s = 5.0"),
        "s.toml",
    )
    .unwrap();
    let a = run_in_process(&mut setup(&scn).unwrap(), scn.ticks());
    let b = run_in_process(&mut setup(&scn).unwrap(), scn.ticks());
    assert_eq!(history_csv(&a.history), history_csv(&b.history));
}
