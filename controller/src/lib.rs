//! GHV controllers.
//!
//! [`synthesis`] holds the native H-infinity / LQR synthesis used by the gain schedule;
//! [`control`] the controller interface and the LQR baseline the runtime flies;
//! [`schedule`] the gain-scheduled H-infinity inner loop (`hinf-schedule`).

pub mod control;
pub mod schedule;
pub mod synthesis;
