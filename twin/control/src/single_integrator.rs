//! Single-integrator controllers: the robot (or its projection point) is a
//! point `x` with `x' = u`.

/// The proportional position controller of the testbed's simulator (rps
/// `create_si_position_controller`):
///
/// ```text
/// u = diag(k_x, k_y) (goal - x),  scaled down to |u| <= u_max
/// ```
///
/// Defaults ([`Default`]) are rps v1's (`x_velocity_gain = 1`,
/// `y_velocity_gain = 1`, `velocity_magnitude_limit = 0.15`);
/// [`SiPositionController::RPS_V2`] has V2's gains of 0.8.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiPositionController {
    /// `k_x` (1/s).
    pub x_velocity_gain: f64,
    /// `k_y` (1/s).
    pub y_velocity_gain: f64,
    /// `u_max` (m/s): the largest speed commanded.
    pub velocity_magnitude_limit_mps: f64,
}

impl Default for SiPositionController {
    fn default() -> Self {
        Self {
            x_velocity_gain: 1.0,
            y_velocity_gain: 1.0,
            velocity_magnitude_limit_mps: 0.15,
        }
    }
}

impl SiPositionController {
    /// rps V2's defaults: gains 0.8, limit 0.15 m/s.
    pub const RPS_V2: Self = Self {
        x_velocity_gain: 0.8,
        y_velocity_gain: 0.8,
        velocity_magnitude_limit_mps: 0.15,
    };

    /// The velocity `[u_x_mps, u_y_mps]` that drives `position` to `goal`.
    #[must_use]
    pub fn velocity(&self, position: [f64; 2], goal: [f64; 2]) -> [f64; 2] {
        let u = [
            self.x_velocity_gain * (goal[0] - position[0]),
            self.y_velocity_gain * (goal[1] - position[1]),
        ];
        limit_norm(u, self.velocity_magnitude_limit_mps)
    }
}

/// `u` scaled down (direction kept) so that `|u| <= max_norm`.
#[must_use]
pub fn limit_norm(u: [f64; 2], max_norm: f64) -> [f64; 2] {
    let n = u[0].hypot(u[1]);
    if n > max_norm && n > 0.0 {
        let k = max_norm / n;
        [u[0] * k, u[1] * k]
    } else {
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportional_then_limited_by_hand() {
        let c = SiPositionController::default();
        // 0.1 m away along x: u = 1 * 0.1 = 0.1 m/s, under the limit.
        let u = c.velocity([0.0, 0.0], [0.1, 0.0]);
        assert!((u[0] - 0.1).abs() < 1e-12 && u[1] == 0.0);
        // (0.3, 0.4) away: u = (0.3, 0.4), |u| = 0.5 -> scaled to 0.15:
        // (0.09, 0.12).
        let u = c.velocity([1.0, 1.0], [1.3, 1.4]);
        assert!(
            (u[0] - 0.09).abs() < 1e-12 && (u[1] - 0.12).abs() < 1e-12,
            "{u:?}"
        );
        // V2 gains: 0.8 * (0.1, -0.05) = (0.08, -0.04).
        let u = SiPositionController::RPS_V2.velocity([0.0, 0.0], [0.1, -0.05]);
        assert!((u[0] - 0.08).abs() < 1e-12 && (u[1] + 0.04).abs() < 1e-12);
    }

    #[test]
    fn limit_norm_keeps_small_and_zero() {
        assert_eq!(limit_norm([0.0, 0.0], 0.1), [0.0, 0.0]);
        assert_eq!(limit_norm([0.03, 0.04], 0.1), [0.03, 0.04]);
        let u = limit_norm([3.0, 4.0], 1.0);
        assert!((u[0] - 0.6).abs() < 1e-12 && (u[1] - 0.8).abs() < 1e-12);
    }
}
