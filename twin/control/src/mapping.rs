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

/// The axle position of a unicycle at heading `theta_rad` whose projection
/// point is `point`: `point - d (cos theta, sin theta)` (the inverse of
/// [`projection_point`]; rps `create_uni_to_si_mapping`'s state map).
#[must_use]
pub fn axle_position(point: [f64; 2], theta_rad: f64, projection_distance_m: f64) -> [f64; 2] {
    let (s, c) = theta_rad.sin_cos();
    [
        point[0] - projection_distance_m * c,
        point[1] - projection_distance_m * s,
    ]
}

/// Gains of the direct single-integrator -> unicycle dynamics mapping
/// ([`si_to_uni_dynamics`]); the defaults are the testbed simulator's
/// (`create_si_to_uni_dynamics(linear_velocity_gain=1,
/// angular_velocity_limit=pi)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiToUniGains {
    /// `k_v`: scales the forward component of the velocity (default 1).
    pub linear_velocity_gain: f64,
    /// `omega_max` (rad/s): the turn rate for a velocity 90 degrees off the
    /// heading (default pi).
    pub angular_velocity_limit_radps: f64,
}

impl Default for SiToUniGains {
    fn default() -> Self {
        Self {
            linear_velocity_gain: 1.0,
            angular_velocity_limit_radps: std::f64::consts::PI,
        }
    }
}

/// Drives the robot's *centre* along a single-integrator velocity `u_si`
/// (m/s), without a projection point (rps `create_si_to_uni_dynamics`).
/// With `u_b = R(theta)^T u_si` the velocity in the robot's frame,
///
/// ```text
/// v     = k_v u_b,x
/// omega = omega_max atan2(u_b,y, u_b,x) / (pi / 2)
/// ```
///
/// so the robot turns towards `u_si` at `omega_max` when it is 90 degrees
/// off and moves forward by the part of `u_si` along its heading. Returns
/// `[v_mps, omega_radps]`; zero for `u_si = 0`.
#[must_use]
pub fn si_to_uni_dynamics(u_si: [f64; 2], theta_rad: f64, gains: SiToUniGains) -> [f64; 2] {
    let (s, c) = theta_rad.sin_cos();
    body_si_to_uni_dynamics(
        [c * u_si[0] + s * u_si[1], -s * u_si[0] + c * u_si[1]],
        gains,
    )
}

/// As [`si_to_uni_dynamics`] for a velocity already in the robot's own
/// frame (`x` forward, `y` to the left): controllers that only see
/// relative positions in their own frame need no heading.
#[must_use]
pub fn body_si_to_uni_dynamics(u_body: [f64; 2], gains: SiToUniGains) -> [f64; 2] {
    if u_body[0] == 0.0 && u_body[1] == 0.0 {
        return [0.0, 0.0];
    }
    let v = gains.linear_velocity_gain * u_body[0];
    let angle = u_body[1].atan2(u_body[0]);
    [
        v,
        gains.angular_velocity_limit_radps * angle / std::f64::consts::FRAC_PI_2,
    ]
}

/// As [`si_to_uni_dynamics`], but the robot drives backwards when `u_si`
/// points behind it (rps `create_si_to_uni_dynamics_with_backwards_motion`):
/// the turn is towards the nearer of the heading and its opposite, so a
/// robot never turns more than 90 degrees.
///
/// ```text
/// v     = k_v u_b,x
/// omega = omega_max atan(u_b,y / u_b,x) / (pi / 2)
/// ```
#[must_use]
pub fn si_to_uni_dynamics_with_backwards_motion(
    u_si: [f64; 2],
    theta_rad: f64,
    gains: SiToUniGains,
) -> [f64; 2] {
    let (s, c) = theta_rad.sin_cos();
    body_si_to_uni_dynamics_with_backwards_motion(
        [c * u_si[0] + s * u_si[1], -s * u_si[0] + c * u_si[1]],
        gains,
    )
}

/// As [`si_to_uni_dynamics_with_backwards_motion`] for a velocity in the
/// robot's own frame.
#[must_use]
pub fn body_si_to_uni_dynamics_with_backwards_motion(
    u_body: [f64; 2],
    gains: SiToUniGains,
) -> [f64; 2] {
    if u_body[0] == 0.0 && u_body[1] == 0.0 {
        return [0.0, 0.0];
    }
    let v = gains.linear_velocity_gain * u_body[0];
    // atan of y / x, in (-pi/2, pi/2]: the angle to the nearer of the
    // forward and backward directions (+pi/2 for a purely lateral u).
    let mut angle = u_body[1].atan2(u_body[0]);
    if angle > std::f64::consts::FRAC_PI_2 {
        angle -= std::f64::consts::PI;
    } else if angle <= -std::f64::consts::FRAC_PI_2 {
        angle += std::f64::consts::PI;
    }
    [
        v,
        gains.angular_velocity_limit_radps * angle / std::f64::consts::FRAC_PI_2,
    ]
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

    #[test]
    fn axle_position_inverts_projection_point() {
        let pose = [0.3, -0.2, 2.0];
        let p = projection_point(pose, 0.05);
        let a = axle_position(p, pose[2], 0.05);
        assert!((a[0] - 0.3).abs() < 1e-12 && (a[1] + 0.2).abs() < 1e-12);
    }

    #[test]
    fn si_to_uni_dynamics_by_hand() {
        let g = SiToUniGains::default();
        let pi = std::f64::consts::PI;
        // Heading +x, u straight ahead: v = 0.1, no turn.
        assert_eq!(si_to_uni_dynamics([0.1, 0.0], 0.0, g), [0.1, 0.0]);
        // u to the left: v = 0, omega = pi * (pi/2) / (pi/2) = pi.
        let u = si_to_uni_dynamics([0.0, 0.1], 0.0, g);
        assert!(u[0].abs() < 1e-12 && (u[1] - pi).abs() < 1e-12, "{u:?}");
        // u 45 degrees left at gain 0.8: v = 0.8 * 0.1 cos 45, omega = pi / 2.
        let g8 = SiToUniGains {
            linear_velocity_gain: 0.8,
            ..g
        };
        let u = si_to_uni_dynamics([0.1, 0.1], 0.0, g8);
        assert!((u[0] - 0.08).abs() < 1e-12 && (u[1] - pi / 2.0).abs() < 1e-12);
        // Facing +y, u along -x is to the robot's left: omega = +pi.
        let u = si_to_uni_dynamics([-0.1, 0.0], std::f64::consts::FRAC_PI_2, g);
        assert!(u[0].abs() < 1e-12 && (u[1] - pi).abs() < 1e-12, "{u:?}");
        // u straight behind: turns a full 180 degrees' worth, v = -0.1.
        let u = si_to_uni_dynamics([-0.1, 0.0], 0.0, g);
        assert!((u[0] + 0.1).abs() < 1e-12 && (u[1] - 2.0 * pi).abs() < 1e-12);
        assert_eq!(si_to_uni_dynamics([0.0, 0.0], 1.0, g), [0.0, 0.0]);
    }

    #[test]
    fn backwards_motion_by_hand() {
        let g = SiToUniGains::default();
        let pi = std::f64::consts::PI;
        // u straight behind: drive backwards, no turn.
        let u = si_to_uni_dynamics_with_backwards_motion([-0.1, 0.0], 0.0, g);
        assert!((u[0] + 0.1).abs() < 1e-12 && u[1].abs() < 1e-12, "{u:?}");
        // u behind and to the left (135 deg): reverse while turning right
        // by 45 degrees' worth: v = -0.1 cos 45 * sqrt 2 = -0.1, omega = -pi/2.
        let u = si_to_uni_dynamics_with_backwards_motion([-0.1, 0.1], 0.0, g);
        assert!(
            (u[0] + 0.1).abs() < 1e-12 && (u[1] + pi / 2.0).abs() < 1e-12,
            "{u:?}"
        );
        // Ahead it equals the forward-only mapping.
        let a = si_to_uni_dynamics_with_backwards_motion([0.1, 0.05], 0.3, g);
        let b = si_to_uni_dynamics([0.1, 0.05], 0.3, g);
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
    }
}
