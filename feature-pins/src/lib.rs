//! Nothing but dependency features (see `Cargo.toml`): depending on this crate makes a
//! build outside the workspace resolve its dependencies as the workspace does.
#![no_std]
