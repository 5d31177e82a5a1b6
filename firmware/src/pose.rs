//! Poses, dead reckoning from the wheels, and the onboard go-to-pose controller
//! (msgTypes 1 and 2).
//!
//! Frames: `x`, `y` in metres and `theta` in radians in the arena frame the server
//! uses; `theta = 0` faces +x, positive turns counter-clockwise.

use crate::motor::{self, WheelRps};
use crate::time::Duration;

/// A planar pose.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// Metres.
    pub x_m: f32,
    /// Metres.
    pub y_m: f32,
    /// Radians.
    pub theta_rad: f32,
}

/// Wraps an angle to [-pi, pi].
///
/// The firmware's own wrap, not `twin_control::wrap_angle`: this crate is `no_std`
/// (it runs on the robot's microcontroller) and computes in `f32` with `libm`, and it
/// maps a non-finite angle to 0 as the robot must; the twin's `f64` wrap needs `std`.
pub fn wrap_angle(a: f32) -> f32 {
    if !a.is_finite() {
        return 0.0;
    }
    let tau = core::f32::consts::TAU;
    let r = libm::remainderf(a, tau);
    r.clamp(-core::f32::consts::PI, core::f32::consts::PI)
}

/// Integrates wheel speeds into a pose estimate (what the robot believes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Odometry {
    pose: Pose,
}

impl Odometry {
    /// The current estimate.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Replaces the estimate (msgType 1, SET_CURRENT_POSE).
    pub fn set(&mut self, pose: Pose) {
        self.pose = Pose {
            theta_rad: wrap_angle(pose.theta_rad),
            ..pose
        };
    }

    /// Advances the estimate by `dt` at wheel speeds `rps` (midpoint heading).
    pub fn advance(&mut self, rps: WheelRps, dt: Duration) {
        let (v_mps, w_radps) = motor::body_velocity(rps);
        let dt_s = dt.as_secs_f32();
        let dtheta = w_radps * dt_s;
        let mid = self.pose.theta_rad + 0.5 * dtheta;
        self.pose.x_m += v_mps * libm::cosf(mid) * dt_s;
        self.pose.y_m += v_mps * libm::sinf(mid) * dt_s;
        self.pose.theta_rad = wrap_angle(self.pose.theta_rad + dtheta);
    }
}

/// Within this distance of the target the controller only turns, in metres.
pub const POSITION_TOLERANCE_M: f32 = 0.01;
/// Within this heading error at the target it has arrived, in radians.
pub const HEADING_TOLERANCE_RAD: f32 = 0.05;
/// Speed per metre of distance to the target, in 1/s.
pub const GAIN_DISTANCE: f32 = 1.0;
/// Turn rate per radian of bearing error, in 1/s.
pub const GAIN_BEARING: f32 = 2.0;
/// Turn rate per radian of final heading error, in 1/s (large enough that the smallest
/// error still above the tolerance turns the wheels faster than the steppers' slowest
/// step rate).
pub const GAIN_HEADING: f32 = 3.0;

/// What the go-to-pose controller asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Steer {
    /// Drive at (m/s, rad/s); the caller applies the speed limits.
    Drive {
        /// Linear velocity in m/s.
        v_mps: f32,
        /// Angular velocity in rad/s.
        w_radps: f32,
    },
    /// Within both tolerances: stop.
    Arrived,
}

/// One step of the go-to-pose controller: head for the target point (backwards if it
/// lies behind), then turn to the target heading.
pub fn steer_to(pose: Pose, target: Pose) -> Steer {
    let dx = target.x_m - pose.x_m;
    let dy = target.y_m - pose.y_m;
    let distance_m = libm::hypotf(dx, dy);
    if distance_m > POSITION_TOLERANCE_M {
        let bearing = wrap_angle(libm::atan2f(dy, dx) - pose.theta_rad);
        let forward = libm::cosf(bearing);
        // Turn so that the nearer end of the robot (front or back) faces the target.
        let heading_error = if forward >= 0.0 {
            bearing
        } else {
            wrap_angle(bearing - core::f32::consts::PI)
        };
        return Steer::Drive {
            v_mps: GAIN_DISTANCE * distance_m * forward,
            w_radps: GAIN_BEARING * heading_error,
        };
    }
    let heading_error = wrap_angle(target.theta_rad - pose.theta_rad);
    if heading_error.abs() > HEADING_TOLERANCE_RAD {
        return Steer::Drive {
            v_mps: 0.0,
            w_radps: GAIN_HEADING * heading_error,
        };
    }
    Steer::Arrived
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::Limits;

    #[test]
    fn wrap_angle_stays_in_range() {
        for a in [-10.0f32, -3.2, 0.0, 3.2, 7.0, 1e6, f32::NAN] {
            let w = wrap_angle(a);
            assert!(
                (-core::f32::consts::PI..=core::f32::consts::PI).contains(&w),
                "{a} -> {w}"
            );
        }
        assert!((wrap_angle(3.0 * core::f32::consts::PI) - core::f32::consts::PI).abs() < 1e-5);
    }

    #[test]
    fn odometry_drives_a_quarter_circle() {
        // Both wheels forward with the right faster: a left turn. Integrate until
        // the heading has turned by pi / 2 and compare with the arc's end point.
        let rps = WheelRps {
            left: 1.0,
            right: 2.0,
        };
        let (v, w) = motor::body_velocity(rps);
        let radius = v / w;
        let t_s = core::f32::consts::FRAC_PI_2 / w;
        let mut odo = Odometry::default();
        let steps = 10_000u64;
        let dt = Duration::from_micros((t_s * 1e6) as u64 / steps);
        for _ in 0..steps {
            odo.advance(rps, dt);
        }
        let p = odo.pose();
        assert!((p.x_m - radius).abs() < 1e-3, "{p:?} r {radius}");
        assert!((p.y_m - radius).abs() < 1e-3, "{p:?} r {radius}");
        assert!((p.theta_rad - core::f32::consts::FRAC_PI_2).abs() < 1e-3);
    }

    #[test]
    fn controller_reaches_targets_in_front_and_behind() {
        for target in [
            Pose {
                x_m: 0.3,
                y_m: 0.2,
                theta_rad: 1.0,
            },
            Pose {
                x_m: -0.2,
                y_m: 0.05,
                theta_rad: -2.5,
            },
        ] {
            let mut odo = Odometry::default();
            let dt = Duration::from_millis(10);
            let mut arrived = false;
            for _ in 0..6_000 {
                match steer_to(odo.pose(), target) {
                    Steer::Arrived => {
                        arrived = true;
                        break;
                    }
                    Steer::Drive { v_mps, w_radps } => {
                        odo.advance(motor::drive(v_mps, w_radps, &Limits::default()), dt)
                    }
                }
            }
            assert!(arrived, "never reached {target:?}: at {:?}", odo.pose());
            let p = odo.pose();
            assert!(libm::hypotf(p.x_m - target.x_m, p.y_m - target.y_m) <= POSITION_TOLERANCE_M);
        }
    }
}
