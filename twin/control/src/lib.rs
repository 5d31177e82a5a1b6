//! Controllers, dynamics mappings and graph utilities for swarm robots.
//!
//! Pure maths, no physics and no I/O: everything here works on plain arrays
//! of poses (`[x_m, y_m, theta_rad]`) and commands, in SI units.
//!
//! # Layout
//! - [`mapping`]: single-integrator <-> unicycle mappings through the
//!   projection point ahead of the axle.
//! - [`unicycle`]: unicycle controllers (CLF position controller).

pub mod mapping;
pub mod unicycle;
