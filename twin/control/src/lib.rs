//! Controllers, dynamics mappings and graph utilities for swarm robots: the
//! Robotarium simulator's utilities (`rps.utilities`), in Rust, with the
//! same defaults, and the control laws of the Robotarium paper's
//! experiments.
//!
//! Pure maths, no physics and no I/O: everything here works on plain arrays
//! of poses (`[x_m, y_m, theta_rad]`), positions (`[x_m, y_m]`) and
//! commands (`[v_mps, omega_radps]` for unicycles, `[u_x_mps, u_y_mps]` for
//! single integrators), in SI units and the arena frame. Random draws take
//! the generator as an argument: pass a seeded one for repeatable results.
//!
//! # Layout
//! - [`mapping`]: single-integrator <-> unicycle mappings, through the
//!   projection point ahead of the axle or directly (with and without
//!   backwards motion).
//! - [`single_integrator`]: the single-integrator position controller.
//! - [`unicycle`]: unicycle position controllers (CLF, projection) and
//!   wheel-limit scaling.
//! - [`pose`]: CLF and hybrid pose controllers.
//! - [`graph`]: graph Laplacians (complete, cycle, line, random) and
//!   topological and delta-disk neighbours.
//! - [`poses`]: random initial poses with spacing, at-pose and
//!   at-position tests.
//! - [`consensus`]: position, scalar and heading (attitude) consensus.
//! - [`formation`]: distance-based formation control in each robot's frame.
//! - [`resilient`]: fault-tolerant rendezvous (the resilient safe point).
//! - [`coverage`]: Lloyd's coverage control on a density.

pub mod consensus;
pub mod coverage;
pub mod formation;
pub mod graph;
pub mod mapping;
pub mod pose;
pub mod poses;
pub mod resilient;
pub mod single_integrator;
pub mod unicycle;

/// `angle_rad` wrapped to `(-pi, pi]`.
#[must_use]
pub fn wrap_angle(angle_rad: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let a = angle_rad.rem_euclid(two_pi);
    if a > std::f64::consts::PI {
        a - two_pi
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::wrap_angle;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_by_hand() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.1) + 0.1).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
        assert!((wrap_angle(6.0) - (6.0 - 2.0 * PI)).abs() < 1e-12);
        assert_eq!(wrap_angle(0.5), 0.5);
    }
}
