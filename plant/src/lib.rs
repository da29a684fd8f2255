//! Nonlinear 6-DOF model of NASA Langley's winged-cone Generic Hypersonic Vehicle.
//!
//! Data flow: vehicle data ([`vehicle`]) -> atmosphere, mass, propulsion and
//! aerodynamics -> equations of motion ([`eom`]) -> trim ([`trim`]) and linearization
//! ([`linearize`]) -> mode analysis ([`modes`]).

pub mod spline;
