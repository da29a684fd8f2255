//! GHV controllers.
//!
//! [`synthesis`] holds the native H-infinity / LQR synthesis used by the gain schedule;
//! [`law`] the controller interface and what every law shares (a leaf); [`lqr_point`] the
//! LQR baseline; [`schedule`] the gain-scheduled H-infinity inner loop (`hinf-schedule`);
//! [`spec`] what a configured kind is and why one fails to build; [`registry`] the
//! controllers a scenario can name, above all of them.

pub mod law;
pub mod lqr_point;
pub mod registry;
pub mod schedule;
pub mod spec;
pub mod synthesis;
