//! GHV controllers.
//!
//! [`synthesis`] holds the native H-infinity / LQR synthesis used by the gain schedule;
//! [`control`] the controller interface and the LQR baseline the runtime flies.

pub mod control;
pub mod synthesis;
