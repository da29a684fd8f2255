//! A cold-started H-infinity standby (a restarted controller process) resynchronizes on the
//! applied command: switched to after a few seconds of tracking, its first command does not
//! jump.

use ghv_flight::runner::{run_in_process, setup};
use ghv_flight::scenario::Scenario;

#[test]
fn a_cold_started_hinf_standby_takes_over_without_a_jump() {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/scenarios/climb_m5_m7_standby.toml"
    ))
    .unwrap();
    for wait_s in [0.5, 2.0, 5.0, 20.0] {
        let text = format!(
            "{base}\n[[events]]\nt_s = {:?}\nswitch_to = \"backup\"\n",
            120.0 + wait_s
        );
        let scn = Scenario::from_toml(&text, "standby.toml").unwrap();
        let mut s = setup(&scn).unwrap();
        let cold = s.standby.as_ref().unwrap().backup.boxed_clone().unwrap();
        run_in_process(&mut s, 12_000);
        s.standby.as_mut().unwrap().backup = cold;
        let out = run_in_process(&mut s, (wait_s * 100.0) as u64 + 1000);
        let sw = out
            .arbitration
            .windows(2)
            .find(|w| w[1].switches > w[0].switches)
            .map(|w| w[1])
            .unwrap();
        let e: Vec<f64> = out.commands.iter().map(|c| c.elevator_deg).collect();
        let k = out
            .arbitration
            .iter()
            .position(|a| a.seq == sw.seq)
            .unwrap();
        let after = e[k..k + 200]
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        let jump = sw.last_elevator_jump_deg;
        println!(
            "cold standby switched to {wait_s} s after its start: jump {:+.4} deg, largest tick-to-tick change over the next 2 s {after:.4} deg",
            jump
        );
        // Resynchronized: a few seconds of tracking and the takeover is bumpless.
        if wait_s >= 5.0 {
            assert!(jump.abs() <= 0.1, "jump {jump} deg after {wait_s} s");
            assert!(after <= 0.1, "{after} deg per tick after the switch");
        }
        if wait_s >= 20.0 {
            assert!(jump.abs() <= 0.01, "jump {jump} deg after {wait_s} s");
        }
    }
}
