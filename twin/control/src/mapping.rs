//! Single-integrator <-> unicycle mappings through a projection point.
//!
//! A unicycle at pose `(x, y, theta)` is represented by the point
//! `p = (x, y) + d (cos theta, sin theta)` a distance `d` ahead of its axle.
//! The point moves like a single integrator, `p' = u`, when the unicycle is
//! driven with
//!
//! ```text
//! v     =  cos(theta) u_x + sin(theta) u_y
//! omega = (-sin(theta) u_x + cos(theta) u_y) / d
//! ```
//!
//! and conversely `u = R(theta) [v, d omega]^T`.

/// The projection point `d` ahead of the axle of a unicycle at `pose`.
#[must_use]
pub fn projection_point(pose: [f64; 3], projection_distance_m: f64) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    [
        pose[0] + projection_distance_m * c,
        pose[1] + projection_distance_m * s,
    ]
}

/// Unicycle command `[v_mps, omega_radps]` that moves the projection point
/// with the single-integrator velocity `u_si` (m/s).
#[must_use]
pub fn si_to_uni(u_si: [f64; 2], pose: [f64; 3], projection_distance_m: f64) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    [
        c * u_si[0] + s * u_si[1],
        (-s * u_si[0] + c * u_si[1]) / projection_distance_m,
    ]
}

/// Velocity (m/s) of the projection point of a unicycle driven with
/// `[v_mps, omega_radps]`.
#[must_use]
pub fn uni_to_si(u_uni: [f64; 2], pose: [f64; 3], projection_distance_m: f64) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    let (v, w) = (u_uni[0], u_uni[1] * projection_distance_m);
    [c * v - s * w, s * v + c * w]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_point_is_ahead_of_the_axle() {
        let p = projection_point([1.0, 2.0, std::f64::consts::FRAC_PI_2], 0.05);
        assert!((p[0] - 1.0).abs() < 1e-12 && (p[1] - 2.05).abs() < 1e-12);
    }

    #[test]
    fn hand_computed_mapping() {
        // Facing +y, d = 0.1: u = (0.1, 0.2) -> v = 0.2, omega = -0.1 / 0.1 = -1.
        let pose = [0.0, 0.0, std::f64::consts::FRAC_PI_2];
        let uni = si_to_uni([0.1, 0.2], pose, 0.1);
        assert!((uni[0] - 0.2).abs() < 1e-12, "{uni:?}");
        assert!((uni[1] + 1.0).abs() < 1e-12, "{uni:?}");
    }

    #[test]
    fn mappings_are_inverse() {
        for k in 0..50 {
            let theta = -3.0 + 0.13 * k as f64;
            let pose = [0.3, -0.2, theta];
            let u = [0.07 * (k as f64).cos(), -0.05 + 0.002 * k as f64];
            let back = uni_to_si(si_to_uni(u, pose, 0.05), pose, 0.05);
            assert!((back[0] - u[0]).abs() < 1e-12 && (back[1] - u[1]).abs() < 1e-12);
        }
    }
}
