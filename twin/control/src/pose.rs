//! Unicycle pose controllers: drive a robot to a position *and* a heading.

use crate::mapping::{SiToUniGains, si_to_uni_dynamics};
use crate::single_integrator::limit_norm;
use crate::wrap_angle;

/// The CLF pose controller of the testbed's simulator (rps
/// `create_clf_unicycle_pose_controller`, after Aicardi et al.). In the
/// goal's frame, with `e` the distance to the goal, `theta` the bearing of
/// the goal and `alpha = theta - (heading - goal heading)` (wrapped):
///
/// ```text
/// v     = gamma e cos(alpha)
/// omega = k alpha + gamma cos(alpha) sinc(alpha) (alpha + h theta)
/// ```
///
/// with `sinc(a) = sin(a) / a`. Defaults: `gamma = 1` (approach angle
/// gain), `k = 2.7` (desired angle gain), `h = 1` (rotation error gain).
/// The commands are not limited: scale them with
/// [`crate::unicycle::scale_to_wheel_limit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClfPoseController {
    /// `gamma` (1/s).
    pub approach_angle_gain: f64,
    /// `k` (1/s).
    pub desired_angle_gain: f64,
    /// `h`.
    pub rotation_error_gain: f64,
}

impl Default for ClfPoseController {
    fn default() -> Self {
        Self {
            approach_angle_gain: 1.0,
            desired_angle_gain: 2.7,
            rotation_error_gain: 1.0,
        }
    }
}

impl ClfPoseController {
    /// `[v_mps, omega_radps]` driving `pose` to `goal` (`[x_m, y_m, theta_rad]`).
    #[must_use]
    pub fn command(&self, pose: [f64; 3], goal: [f64; 3]) -> [f64; 2] {
        let (s, c) = (-goal[2]).sin_cos();
        let (dx, dy) = (goal[0] - pose[0], goal[1] - pose[1]);
        let (ex, ey) = (c * dx - s * dy, s * dx + c * dy);
        let e = ex.hypot(ey);
        let theta = ey.atan2(ex);
        let alpha = wrap_angle(theta - (pose[2] - goal[2]));
        let (sa, ca) = alpha.sin_cos();
        let sinc = if alpha.abs() < 1e-6 { 1.0 } else { sa / alpha };
        let gamma = self.approach_angle_gain;
        [
            gamma * e * ca,
            self.desired_angle_gain * alpha
                + gamma * ca * sinc * (alpha + self.rotation_error_gain * theta),
        ]
    }
}

/// The hybrid pose controller of the testbed's simulator (rps
/// `create_hybrid_unicycle_pose_controller`): first *approach* the position
/// in a straight line (the single-integrator velocity `goal - x`, limited
/// to `u_max`, through [`si_to_uni_dynamics`]), then *rotate* in place to
/// the heading (`omega = k_w * heading error`), then stop. A robot pushed
/// more than `position_error` away while rotating approaches again; it
/// leaves the approach phase within `position_error - position_epsilon`.
///
/// Defaults are rps v1's: linear gain 1, angular gain 2, `u_max = 0.15`
/// m/s, angular limit pi rad/s, position error 0.05 m, epsilon 0.03 m,
/// rotation error 0.05 rad. (V2 uses linear gain 0.8, position error
/// 0.03, epsilon 0.01.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridPoseController {
    /// Gain of the forward speed in the approach phase.
    pub linear_velocity_gain: f64,
    /// `k_w` (1/s) of the rotate phase.
    pub angular_velocity_gain: f64,
    /// `u_max` (m/s) of the approach phase.
    pub velocity_magnitude_limit_mps: f64,
    /// Turn rate for a velocity 90 degrees off the heading (rad/s).
    pub angular_velocity_limit_radps: f64,
    /// Tolerance on the final position (m).
    pub position_error_m: f64,
    /// How much closer than `position_error_m` the approach ends (m).
    pub position_epsilon_m: f64,
    /// Tolerance on the final heading (rad).
    pub rotation_error_rad: f64,
}

impl Default for HybridPoseController {
    fn default() -> Self {
        Self {
            linear_velocity_gain: 1.0,
            angular_velocity_gain: 2.0,
            velocity_magnitude_limit_mps: 0.15,
            angular_velocity_limit_radps: std::f64::consts::PI,
            position_error_m: 0.05,
            position_epsilon_m: 0.03,
            rotation_error_rad: 0.05,
        }
    }
}

/// Which phase a robot under the [`HybridPoseController`] is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HybridPhase {
    /// Driving to the position.
    #[default]
    Approach,
    /// At the position: turning to the heading, or done.
    Rotate,
}

impl HybridPoseController {
    /// `[v_mps, omega_radps]` driving `pose` to `goal`; `phase` is the
    /// robot's phase (start with [`HybridPhase::Approach`]), updated here.
    #[must_use]
    pub fn command(&self, phase: &mut HybridPhase, pose: [f64; 3], goal: [f64; 3]) -> [f64; 2] {
        let d = [goal[0] - pose[0], goal[1] - pose[1]];
        let dist = d[0].hypot(d[1]);
        let heading_error = wrap_angle(goal[2] - pose[2]);
        if *phase == HybridPhase::Approach && dist > self.position_error_m - self.position_epsilon_m
        {
            let u = limit_norm(d, self.velocity_magnitude_limit_mps);
            let gains = SiToUniGains {
                linear_velocity_gain: self.linear_velocity_gain,
                angular_velocity_limit_radps: self.angular_velocity_limit_radps,
            };
            return si_to_uni_dynamics(u, pose[2], gains);
        }
        *phase = if dist > self.position_error_m {
            HybridPhase::Approach
        } else {
            HybridPhase::Rotate
        };
        if heading_error.abs() > self.rotation_error_rad {
            [0.0, self.angular_velocity_gain * heading_error]
        } else {
            [0.0, 0.0]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn clf_pose_by_hand() {
        let c = ClfPoseController::default();
        // Goal 1 m ahead with the same heading: alpha = theta = 0:
        // v = 1 * 1 * 1 = 1, omega = 0.
        let u = c.command([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]);
        assert!((u[0] - 1.0).abs() < 1e-12 && u[1].abs() < 1e-12, "{u:?}");
        // At the position, heading off by +0.5: e = 0, theta = atan2(0, 0)
        // = 0, alpha = -0.5: v = 0, omega = 2.7 (-0.5) + cos(.5) sin(.5)
        // / .5 (-0.5) = -1.35 - cos(.5) sin(.5).
        let u = c.command([0.0, 0.0, 0.5], [0.0, 0.0, 0.0]);
        let want = -1.35 - 0.5f64.cos() * 0.5f64.sin();
        assert!(u[0].abs() < 1e-12 && (u[1] - want).abs() < 1e-12, "{u:?}");
        // Goal 1 m to the left, goal heading +90: in the goal's frame the
        // error is (0, -1)... rotated: (1, 0) ahead, theta = 0, alpha =
        // 0 - (0 - pi/2) = pi/2: v = 0, omega = 2.7 pi/2 + 0.
        let u = c.command([0.0, 0.0, 0.0], [0.0, 1.0, FRAC_PI_2]);
        assert!(
            u[0].abs() < 1e-12 && (u[1] - 2.7 * FRAC_PI_2).abs() < 1e-9,
            "{u:?}"
        );
    }

    #[test]
    fn hybrid_approaches_then_rotates_then_stops() {
        let c = HybridPoseController::default();
        let mut phase = HybridPhase::Approach;
        // 1 m ahead: u = 0.15 along x -> v = 0.15, omega = 0.
        let u = c.command(&mut phase, [0.0, 0.0, 0.0], [1.0, 0.0, 1.0]);
        assert!((u[0] - 0.15).abs() < 1e-12 && u[1].abs() < 1e-12, "{u:?}");
        assert_eq!(phase, HybridPhase::Approach);
        // 1 cm away (< 0.05 - 0.03): rotate at 2 * (1.0 - 0.0) = 2.
        let u = c.command(&mut phase, [0.99, 0.0, 0.0], [1.0, 0.0, 1.0]);
        assert_eq!(u, [0.0, 2.0]);
        assert_eq!(phase, HybridPhase::Rotate);
        // 4 cm away while rotating: stays in the rotate phase (< 0.05).
        let u = c.command(&mut phase, [0.96, 0.0, 0.5], [1.0, 0.0, 1.0]);
        assert_eq!(u, [0.0, 1.0]);
        assert_eq!(phase, HybridPhase::Rotate);
        // Within the rotation error: stop.
        let u = c.command(&mut phase, [0.99, 0.0, 0.98], [1.0, 0.0, 1.0]);
        assert_eq!(u, [0.0, 0.0]);
        // Pushed 10 cm away: approach again.
        let _ = c.command(&mut phase, [0.9, 0.0, 1.0], [1.0, 0.0, 1.0]);
        assert_eq!(phase, HybridPhase::Approach);
        // The heading error is wrapped: from 3.0 to -3.0 is +0.28, not -6.
        let mut p = HybridPhase::Rotate;
        let u = c.command(&mut p, [1.0, 0.0, 3.0], [1.0, 0.0, -3.0]);
        assert!((u[1] - 2.0 * (2.0 * PI - 6.0)).abs() < 1e-12, "{u:?}");
    }
}
