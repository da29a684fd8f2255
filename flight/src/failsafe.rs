//! What the plant applies each tick: the command the arbiter chose, or, with no healthy
//! controller, the failsafe's input. One mapping for the in-process runner and the plant
//! node, so both fly the same failsafe.

use bus_schema::SurfaceCommand;
use plant::eom::Input;
use serde::{Deserialize, Serialize};

/// What the plant does when no controller's command may fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailsafePolicy {
    /// Hold the plant's trim input (the initial trim of the flight).
    HoldTrim,
    /// Hold the last input applied.
    HoldLast,
}

impl FailsafePolicy {
    /// `hold-trim` or `hold-last`, as scenarios and faults spell it.
    pub fn name(self) -> &'static str {
        match self {
            FailsafePolicy::HoldTrim => "hold-trim",
            FailsafePolicy::HoldLast => "hold-last",
        }
    }
}

/// The failsafe's input: the plant's trim input (`plant_trim`, the flight's initial trim,
/// whatever the controllers were designed at) or the last input applied.
pub fn failsafe_input(policy: FailsafePolicy, plant_trim: &Input, last_applied: &Input) -> Input {
    match policy {
        FailsafePolicy::HoldTrim => *plant_trim,
        FailsafePolicy::HoldLast => *last_applied,
    }
}

/// The input of a tick: the chosen command's surfaces and throttle, or the failsafe's
/// input when there is none.
pub fn applied_input(
    chosen: Option<&SurfaceCommand>,
    policy: FailsafePolicy,
    plant_trim: &Input,
    last_applied: &Input,
) -> Input {
    match chosen {
        Some(c) => [
            c.aileron_deg,
            c.elevator_deg,
            c.rudder_deg,
            c.equivalence_ratio,
        ],
        None => failsafe_input(policy, plant_trim, last_applied),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chosen_command_flies_and_the_failsafe_holds_trim_or_last() {
        let trim = [0.0, 1.5, 0.0, 0.2];
        let last = [0.1, 2.0, -0.1, 0.3];
        let c = SurfaceCommand::mixed(4, 0.5, -1.0, 0.25, 0.4);
        for p in [FailsafePolicy::HoldTrim, FailsafePolicy::HoldLast] {
            assert_eq!(
                applied_input(Some(&c), p, &trim, &last),
                [0.5, -1.0, 0.25, 0.4]
            );
        }
        assert_eq!(
            applied_input(None, FailsafePolicy::HoldTrim, &trim, &last),
            trim
        );
        assert_eq!(
            applied_input(None, FailsafePolicy::HoldLast, &trim, &last),
            last
        );
    }
}
