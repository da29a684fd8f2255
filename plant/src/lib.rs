//! Nonlinear 6-DOF model of NASA Langley's winged-cone Generic Hypersonic Vehicle.
//!
//! Data flow: vehicle data ([`vehicle`], [`aero`]) -> atmosphere, mass, propulsion and
//! aerodynamics -> equations of motion ([`eom`]) -> trim ([`trim`]) and linearization
//! ([`linearize`]) -> mode analysis ([`modes`]). [`model::build_plant`] assembles a plant.

// Numerical kernels index several arrays with one loop counter; iterator chains would obscure them.
#![allow(clippy::needless_range_loop)]

pub mod aero;
pub mod atmosphere;
pub mod dispersion;
pub mod eom;
pub mod linearize;
pub mod model;
pub mod modes;
pub mod oppoint;
pub mod ranges;
pub mod sensors;
pub mod sim;
pub mod spline;
pub mod trim;
pub mod units;
pub mod vehicle;

pub use eom::{Input, Plant, State};
pub use model::{build_plant, AeroKind};
