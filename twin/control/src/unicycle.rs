//! Unicycle position controllers, as in the testbed's simulator, and wheel
//! limits.

use crate::mapping::{projection_point, si_to_uni};
use crate::single_integrator::SiPositionController;

/// The CLF unicycle position controller (rps
/// `create_clf_unicycle_position_controller`, defaults `linear_gain = 0.8`,
/// `angular_gain = 3`): with `e` the position error and `phi` its bearing
/// relative to the heading, `v = k_v |e| cos(phi)` and
/// `omega = k_w |e| sin(phi)`. Returns `[v_mps, omega_radps]`.
#[must_use]
pub fn clf_position(
    pose: [f64; 3],
    goal: [f64; 2],
    linear_gain: f64,
    angular_gain: f64,
) -> [f64; 2] {
    let ex = goal[0] - pose[0];
    let ey = goal[1] - pose[1];
    let dist = ex.hypot(ey);
    let phi = ey.atan2(ex) - pose[2];
    [
        linear_gain * dist * phi.cos(),
        angular_gain * dist * phi.sin(),
    ]
}

/// The unicycle position controller of rps V2
/// (`create_uni_position_controller`): the [`SiPositionController`] drives
/// the projection point `d` ahead of the axle to the goal, and the
/// projection mapping [`si_to_uni`] turns that into `[v, omega]`. Defaults:
/// gains 0.8, limit 0.15 m/s, `d = 0.03` m. The robot's *projection point*
/// ends at the goal, its centre `d` behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniPositionController {
    /// The controller of the projection point.
    pub position: SiPositionController,
    /// `d` (m).
    pub projection_distance_m: f64,
}

impl Default for UniPositionController {
    fn default() -> Self {
        Self {
            position: SiPositionController::RPS_V2,
            projection_distance_m: 0.03,
        }
    }
}

impl UniPositionController {
    /// `[v_mps, omega_radps]` driving the projection point of `pose` to `goal`.
    #[must_use]
    pub fn command(&self, pose: [f64; 3], goal: [f64; 2]) -> [f64; 2] {
        let d = self.projection_distance_m;
        let u = self.position.velocity(projection_point(pose, d), goal);
        si_to_uni(u, pose, d)
    }
}

/// `[v, omega]` scaled down, both together (the path's curvature kept),
/// until neither wheel turns faster than `max_wheel_speed_radps`; wheel
/// speeds are `(2 v -+ l omega) / (2 r)` for wheel radius `r` and base
/// length `l` (rps V2's CLF pose controller does this with 10 rad/s,
/// `r = 0.016`, `l = 0.105`).
#[must_use]
pub fn scale_to_wheel_limit(
    command: [f64; 2],
    wheel_radius_m: f64,
    base_length_m: f64,
    max_wheel_speed_radps: f64,
) -> [f64; 2] {
    let (v, w) = (command[0], command[1]);
    let left = (2.0 * v - base_length_m * w) / (2.0 * wheel_radius_m);
    let right = (2.0 * v + base_length_m * w) / (2.0 * wheel_radius_m);
    let worst = left.abs().max(right.abs());
    if worst > max_wheel_speed_radps {
        let k = max_wheel_speed_radps / worst;
        [v * k, w * k]
    } else {
        command
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clf_position_by_hand() {
        // Goal 1 m straight ahead: full speed, no turn.
        let u = clf_position([0.0, 0.0, 0.0], [1.0, 0.0], 0.8, 3.0);
        assert!((u[0] - 0.8).abs() < 1e-12 && u[1].abs() < 1e-12);
        // Goal 0.5 m to the left: no forward speed, turn left at 3 * 0.5.
        let u = clf_position([0.0, 0.0, 0.0], [0.0, 0.5], 0.8, 3.0);
        assert!(u[0].abs() < 1e-12 && (u[1] - 1.5).abs() < 1e-12, "{u:?}");
    }

    #[test]
    fn uni_position_controller_by_hand() {
        let c = UniPositionController::default();
        // Facing +x at the origin, projection point (0.03, 0); goal (0.13, 0):
        // u = 0.8 * 0.1 = 0.08 along x -> v = 0.08, omega = 0.
        let u = c.command([0.0, 0.0, 0.0], [0.13, 0.0]);
        assert!((u[0] - 0.08).abs() < 1e-12 && u[1].abs() < 1e-12, "{u:?}");
        // Goal 0.05 m to the left of the projection point: u = (0, 0.04):
        // v = 0, omega = 0.04 / 0.03.
        let u = c.command([0.0, 0.0, 0.0], [0.03, 0.05]);
        assert!(
            u[0].abs() < 1e-12 && (u[1] - 0.04 / 0.03).abs() < 1e-12,
            "{u:?}"
        );
    }

    #[test]
    fn wheel_limit_scaling_by_hand() {
        // v = 0.2, omega = 1, r = 0.016, l = 0.105: right wheel
        // (0.4 + 0.105) / 0.032 = 15.78 rad/s > 12.5: scaled by 12.5 / 15.78.
        let u = scale_to_wheel_limit([0.2, 1.0], 0.016, 0.105, 12.5);
        let k = 12.5 / (0.505 / 0.032);
        assert!(
            (u[0] - 0.2 * k).abs() < 1e-12 && (u[1] - k).abs() < 1e-12,
            "{u:?}"
        );
        assert_eq!(
            scale_to_wheel_limit([0.05, 0.2], 0.016, 0.105, 12.5),
            [0.05, 0.2]
        );
    }
}
