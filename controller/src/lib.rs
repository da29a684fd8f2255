//! GHV controllers.
//!
//! [`synthesis`] holds the native H-infinity / LQR synthesis used by the gain schedule.

pub mod synthesis;
