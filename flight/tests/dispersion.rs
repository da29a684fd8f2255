//! Plant dispersions (the scenario's `[dispersion]` section): the identity leaves a flight
//! bit-identical to the nominal plant's (pinned to the history before dispersions
//! existed), and each dispersion group changes it.

use ghv_flight::history::csv as history_csv;
use ghv_flight::runner::{run_in_process, setup};
use ghv_flight::scenario::{Scenario, DEFAULT_SCENARIO};

/// FNV-1a of the history file's bytes (stable across platforms and toolchains).
fn fnv1a(s: &str) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The spec's climb cut to 60 s (the transition starts at 10 s), with `extra` appended.
fn climb_60s(extra: &str) -> String {
    let text = DEFAULT_SCENARIO.replace("duration_s = 700.0", "duration_s = 60.0");
    assert!(text.contains("duration_s = 60.0"));
    format!("{text}\n{extra}")
}

fn fly(text: &str) -> String {
    let scn = Scenario::from_toml(text, "climb_60s.toml").unwrap();
    let mut s = setup(&scn).unwrap();
    history_csv(&run_in_process(&mut s, scn.ticks()).history)
}

/// Every field of the section at its identity value, written out.
const IDENTITY: &str = "[dispersion.aero]
lift = 1.0
drag = 1.0
pitch = 1.0
lateral = 1.0
right_elevon = 1.0
left_elevon = 1.0
rudder = 1.0
[dispersion.mass]
ixx_scale = 1.0
iyy_scale = 1.0
izz_scale = 1.0
x_cg_offset_ft = 0.0
[dispersion.propulsion]
thrust_scale = 1.0
isp_scale = 1.0
[dispersion.atmosphere]
density_scale = 1.0
temperature_offset_k = 0.0
[dispersion.actuator]
aileron_gain = 1.0
elevator_gain = 1.0
rudder_gain = 1.0
aileron_bias_deg = 0.0
elevator_bias_deg = 0.0
rudder_bias_deg = 0.0
delay_s = 0.0
rate_limit_dps = 0.0
[sensors.channels.theta_deg]
bias = 0.0
";

/// FNV-1a of `history.csv` of the 60 s climb flown in-process by the code before plant
/// dispersions existed (d506a4d; its 700 s history equals the one of the structure
/// refactor's reference runs byte for byte).
const NOMINAL_60S_DIGEST: u64 = 0xb758_15ef_1e32_6b6a;

#[test]
fn an_identity_dispersion_leaves_a_60s_flight_bit_identical() {
    let nominal = fly(&climb_60s(""));
    assert_eq!(nominal.lines().count(), 6002);
    let identity = fly(&climb_60s(IDENTITY));
    assert!(
        nominal == identity,
        "an identity [dispersion] changed the history"
    );
    assert_eq!(
        fnv1a(&nominal),
        NOMINAL_60S_DIGEST,
        "the nominal 60 s climb is no longer bit-identical to the history before dispersions"
    );
}

#[test]
fn each_dispersion_group_changes_the_flight() {
    let nominal = fly(&climb_60s(""));
    for extra in [
        "[dispersion.aero]\npitch = 1.05\n",
        "[dispersion.aero]\nright_elevon = 0.95\n",
        "[dispersion.mass]\nx_cg_offset_ft = 0.3\n",
        "[dispersion.propulsion]\nisp_scale = 0.97\n",
        "[dispersion.atmosphere]\ntemperature_offset_k = 3.0\n",
        "[dispersion.actuator]\nelevator_gain = 0.97\n",
        "[dispersion.actuator]\ndelay_s = 0.02\n",
        "[dispersion.actuator]\nrate_limit_dps = 1.0\n",
        "[sensors.channels.theta_deg]\nbias = 0.01\n",
    ] {
        let h = fly(&climb_60s(extra));
        assert!(h != nominal, "{extra} left the flight unchanged");
        let last = h.lines().last().unwrap();
        assert!(
            last.split(',')
                .skip(2)
                .all(|v| v.parse::<f64>().unwrap().is_finite()),
            "{extra}: {last}"
        );
    }
}
