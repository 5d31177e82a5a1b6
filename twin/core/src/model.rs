//! The robot model: differential-drive kinematics, wheel limits and the
//! measured simulation-to-hardware gap.
//!
//! A robot at pose `(x, y, theta)` commanded with `(v, omega)` moves, in the
//! twin, with the rates
//!
//! ```text
//! x' = alpha_1 v cos(theta),  y' = alpha_2 v sin(theta),  theta' = alpha_3 omega
//! ```
//!
//! where `alpha` is the gap the Robotarium paper measured between its
//! simulator and its hardware (0.8645, 0.8119, 0.4640). Before that, the
//! command is limited the way the testbed's simulator does it: each wheel's
//! speed `(2 v -+ l omega) / (2 r_w)` is clipped to the maximum on its own and
//! the clipped wheel speeds are mapped back to `(v, omega)`.

use serde::Serialize;

use crate::scene::ProfileName;

/// Physical and kinematic constants of one kind of robot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotModel {
    /// The named profile the constants start from.
    pub profile: &'static str,
    /// Mass of the robot (kg).
    pub mass_kg: f64,
    /// Diameter of the robot's circular footprint (m).
    pub diameter_m: f64,
    /// Wheel radius `r_w` (m).
    pub wheel_radius_m: f64,
    /// Distance between the wheels `l` (m).
    pub base_length_m: f64,
    /// Largest wheel angular speed (rad/s); faster wheel commands are clipped.
    pub max_wheel_speed_radps: f64,
    /// Nominal top linear speed (m/s), `r_w` times the wheel limit.
    pub max_speed_mps: f64,
    /// Nominal top angular speed (rad/s).
    pub max_angular_speed_radps: f64,
    /// Gap coefficients `alpha_1..3` between commanded and achieved rates.
    pub gap: [f64; 3],
    /// Bound on the motors' linear acceleration (m/s^2): the drive force is
    /// at most `mass_kg * max_accel_mps2`.
    pub max_accel_mps2: f64,
    /// Bound on the motors' angular acceleration (rad/s^2).
    pub max_angular_accel_radps2: f64,
    /// Coefficient of restitution of robot contacts.
    pub restitution: f64,
    /// Coefficient of friction of robot contacts.
    pub friction: f64,
    /// The speed clamp applied before the wheel limits, `[|v| max (m/s),
    /// |omega| max (rad/s)]`: rps v1 (`gritsbot-x`) clamps commands to its top
    /// linear and angular speeds in `set_velocities`, and does not count what
    /// it clamped as an actuator exceedance. `None`: no clamp (V2, GRITSBot).
    pub speed_clamp: Option<[f64; 2]>,
}

/// The paper's measured gap coefficients.
pub const PAPER_GAP: [f64; 3] = [0.8645, 0.8119, 0.4640];

impl RobotModel {
    /// The constants of a named profile.
    ///
    /// - `gritsbot`: the paper's robot and the 2016 MATLAB simulator
    ///   (0.08 m footprint, 0.1 m/s, wheel radius 0.005 m and track
    ///   0.11 m / pi from the motor board's firmware).
    /// - `gritsbot-x`: the rps v1 / MATLAB simulator constants (0.11 m,
    ///   0.2 m/s, wheel radius 0.016 m, base length 0.105 m).
    /// - `gritsbot-x-v2`: as `gritsbot-x` with rps V2's base length 0.11 m.
    #[must_use]
    pub fn profile(name: ProfileName) -> Self {
        match name {
            ProfileName::Gritsbot => {
                let wheel_radius_m = 0.005;
                let base_length_m = 0.11 / std::f64::consts::PI;
                let max_speed_mps = 0.1;
                Self {
                    profile: "gritsbot",
                    mass_kg: 0.06,
                    diameter_m: 0.08,
                    wheel_radius_m,
                    base_length_m,
                    max_wheel_speed_radps: max_speed_mps / wheel_radius_m,
                    max_speed_mps,
                    max_angular_speed_radps: 2.0 * std::f64::consts::PI,
                    gap: PAPER_GAP,
                    max_accel_mps2: 10.0,
                    max_angular_accel_radps2: 300.0,
                    restitution: 0.3,
                    friction: 0.5,
                    speed_clamp: None,
                }
            }
            ProfileName::GritsbotX | ProfileName::GritsbotXV2 => {
                let wheel_radius_m = 0.016;
                let base_length_m = if name == ProfileName::GritsbotX {
                    0.105
                } else {
                    0.11
                };
                let max_speed_mps = 0.2;
                // rps: 2 (r_w / d) (v_max / r_w) with d = 0.11.
                let max_angular_speed_radps =
                    2.0 * (wheel_radius_m / 0.11) * (max_speed_mps / wheel_radius_m);
                Self {
                    profile: if name == ProfileName::GritsbotX {
                        "gritsbot-x"
                    } else {
                        "gritsbot-x-v2"
                    },
                    mass_kg: 0.06,
                    diameter_m: 0.11,
                    wheel_radius_m,
                    base_length_m,
                    max_wheel_speed_radps: max_speed_mps / wheel_radius_m,
                    max_speed_mps,
                    max_angular_speed_radps,
                    gap: PAPER_GAP,
                    max_accel_mps2: 10.0,
                    max_angular_accel_radps2: 300.0,
                    restitution: 0.3,
                    friction: 0.5,
                    speed_clamp: (name == ProfileName::GritsbotX)
                        .then_some([max_speed_mps, max_angular_speed_radps]),
                }
            }
        }
    }

    /// Radius of the circular footprint (m).
    #[must_use]
    pub fn radius_m(&self) -> f64 {
        0.5 * self.diameter_m
    }

    /// Wheel angular speeds `[left, right]` (rad/s) for a command `[v, omega]`.
    #[must_use]
    pub fn wheel_speeds(&self, command: [f64; 2]) -> [f64; 2] {
        let (v, w) = (command[0], command[1]);
        let l = self.base_length_m;
        let r = self.wheel_radius_m;
        [(2.0 * v - l * w) / (2.0 * r), (2.0 * v + l * w) / (2.0 * r)]
    }

    /// The command `[v, omega]` produced by wheel speeds `[left, right]` (rad/s).
    #[must_use]
    pub fn command_from_wheels(&self, wheels: [f64; 2]) -> [f64; 2] {
        let r = self.wheel_radius_m;
        [
            0.5 * r * (wheels[0] + wheels[1]),
            r * (wheels[1] - wheels[0]) / self.base_length_m,
        ]
    }

    /// `command` after the profile's speed clamp (unchanged without one).
    #[must_use]
    pub fn clamp_speed(&self, command: [f64; 2]) -> [f64; 2] {
        match self.speed_clamp {
            Some([v, w]) => [command[0].clamp(-v, v), command[1].clamp(-w, w)],
            None => command,
        }
    }

    /// Whether a command asks a wheel for more than its maximum speed
    /// (beyond rounding: one part in 10^9).
    #[must_use]
    pub fn exceeds_wheel_limits(&self, command: [f64; 2]) -> bool {
        let max = self.max_wheel_speed_radps * (1.0 + 1e-9);
        self.wheel_speeds(command).iter().any(|w| w.abs() > max)
    }

    /// The command the robot can execute: each wheel clipped to its maximum
    /// on its own, mapped back to `[v, omega]` (as the testbed's simulator).
    #[must_use]
    pub fn clip_to_wheel_limits(&self, command: [f64; 2]) -> [f64; 2] {
        let max = self.max_wheel_speed_radps;
        let w = self.wheel_speeds(command);
        self.command_from_wheels([w[0].clamp(-max, max), w[1].clamp(-max, max)])
    }

    /// The command scaled down, `v` and `omega` together, until no wheel
    /// exceeds its maximum speed (the path's curvature is kept).
    #[must_use]
    pub fn scale_to_wheel_limits(&self, command: [f64; 2]) -> [f64; 2] {
        let w = self.wheel_speeds(command);
        let worst = w[0].abs().max(w[1].abs());
        if worst > self.max_wheel_speed_radps {
            let k = self.max_wheel_speed_radps / worst;
            [command[0] * k, command[1] * k]
        } else {
            command
        }
    }

    /// World-frame rates `[x', y', theta']` with the gap `alpha` applied.
    #[must_use]
    pub fn rates(&self, theta_rad: f64, command: [f64; 2], gap: [f64; 3]) -> [f64; 3] {
        let (s, c) = theta_rad.sin_cos();
        [
            gap[0] * command[0] * c,
            gap[1] * command[0] * s,
            gap[2] * command[1],
        ]
    }

    /// Kinetic energy (J) of the robot's translation at `speed_mps`.
    #[must_use]
    pub fn kinetic_energy_j(&self, speed_mps: f64) -> f64 {
        0.5 * self.mass_kg * speed_mps * speed_mps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn x() -> RobotModel {
        RobotModel::profile(ProfileName::GritsbotX)
    }

    #[test]
    fn wheel_speeds_by_hand() {
        // v = 0.1, omega = 1: left = (0.2 - 0.105) / 0.032, right = (0.2 + 0.105) / 0.032.
        let w = x().wheel_speeds([0.1, 1.0]);
        assert!((w[0] - 2.96875).abs() < 1e-12, "{w:?}");
        assert!((w[1] - 9.53125).abs() < 1e-12, "{w:?}");
        let back = x().command_from_wheels(w);
        assert!((back[0] - 0.1).abs() < 1e-12 && (back[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn clipping_is_per_wheel() {
        // v = 0.2, omega = 1: right (0.4 + 0.105) / 0.032 = 15.78 > 12.5 is
        // clipped, left (0.4 - 0.105) / 0.032 = 9.21875 stays.
        let m = x();
        assert!(m.exceeds_wheel_limits([0.2, 1.0]));
        let c = m.clip_to_wheel_limits([0.2, 1.0]);
        let w = m.wheel_speeds(c);
        assert!(
            (w[0] - 9.21875).abs() < 1e-9 && (w[1] - 12.5).abs() < 1e-9,
            "{w:?}"
        );
        assert!(!m.exceeds_wheel_limits(c));
        // Within limits nothing changes, bit for bit up to rounding.
        let ok = [0.05, 0.3];
        let c = m.clip_to_wheel_limits(ok);
        assert!((c[0] - ok[0]).abs() < 1e-15 && (c[1] - ok[1]).abs() < 1e-15);
    }

    #[test]
    fn scaling_keeps_curvature() {
        let m = x();
        let c = m.scale_to_wheel_limits([0.2, 1.0]);
        assert!((c[1] / c[0] - 5.0).abs() < 1e-12);
        assert!((m.wheel_speeds(c)[1] - 12.5).abs() < 1e-9);
        assert!(!m.exceeds_wheel_limits(c));
    }

    /// v1 clamps |v| <= 0.2 and |omega| <= 3.64 first: (0.3, 0) becomes
    /// (0.2, 0), whose wheels are exactly at the limit (not over it), where
    /// V2 would count (0.3, 0) over the limit and clip it to the same.
    #[test]
    fn v1_clamps_speeds_before_the_wheels() {
        let v1 = RobotModel::profile(ProfileName::GritsbotX);
        let v2 = RobotModel::profile(ProfileName::GritsbotXV2);
        let w = v1.max_angular_speed_radps;
        assert!((w - 3.636_363_636_363_636).abs() < 1e-12);
        assert_eq!(v1.clamp_speed([0.3, -5.0]), [0.2, -w]);
        assert!(!v1.exceeds_wheel_limits(v1.clamp_speed([0.3, 0.0])));
        assert!(v2.exceeds_wheel_limits(v2.clamp_speed([0.3, 0.0])));
        assert_eq!(v2.clamp_speed([0.3, -5.0]), [0.3, -5.0]);
        // A command within both clamps but over a wheel limit still counts.
        let u = [0.19, 3.0];
        assert_eq!(v1.clamp_speed(u), u);
        assert!(v1.exceeds_wheel_limits(u));
    }

    #[test]
    fn max_angular_speed_matches_rps() {
        assert!((x().max_angular_speed_radps - 3.6363636).abs() < 1e-6);
    }
}
