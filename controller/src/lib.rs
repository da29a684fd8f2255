//! GHV controllers.
