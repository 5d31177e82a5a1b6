//! Bench scenes, one generator for every bench and test that needs them:
//! `cargo bench -p twin-barrier`, twin-core's pipeline benches and the
//! crowd property tests all build their robots here, so they measure the
//! same crowd.
//!
//! - [`CrossingCrowd`]: robots on a grid, each driving to its mirror
//!   position through the arena centre (`x -> -x, y -> -y`): every pair
//!   meets in the middle, the experiment people run on the testbed.
//! - [`TwinRobot`]: the robot twin-core models by default (`gritsbot-x`)
//!   and [`TwinRobot::filter_config`], the filter settings twin-core's
//!   safety stage derives from it (a twin-core test checks they agree).

use crate::config::{BarrierConfig, BarrierConfigBuilder, Boundary, DriveLimits, Mode, Profile};

/// Robots on a grid of `spacing_m`, centred on the origin, each with the
/// goal `-p` (its mirror through the centre), all heading along `+x` (as
/// robots lined up on the testbed). Facing the goal instead would put the
/// projection points of the middle robots closer than the twin's
/// paper profile's `D_s + 2 d = 0.25 m` at a 0.3 m spacing: a scene violated from the start.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossingCrowd {
    /// Start poses `[x_m, y_m, theta_rad]`, row by row from the bottom left.
    pub poses: Vec<[f64; 3]>,
    /// Goal positions, `goals[i] = -poses[i]`.
    pub goals: Vec<[f64; 2]>,
    /// Walls one spacing outside the grid.
    pub boundary: Boundary,
}

impl CrossingCrowd {
    /// `n` robots on a grid of `spacing_m` with `ceil(sqrt(aspect n))`
    /// columns (`aspect = 1`: square, so N = 25, 100, 400 fill 5 x 5,
    /// 10 x 10, 20 x 20 and robot `i`'s goal is robot `n - 1 - i`'s start).
    #[must_use]
    pub fn new(n: usize, spacing_m: f64, aspect: f64) -> Self {
        let cols = ((n as f64 * aspect).sqrt().ceil() as usize).max(1);
        let rows = n.div_ceil(cols).max(1);
        let (w, h) = (spacing_m * cols as f64, spacing_m * rows as f64);
        let poses: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let (c, r) = (i % cols, i / cols);
                let x = -0.5 * w + spacing_m * (c as f64 + 0.5);
                let y = -0.5 * h + spacing_m * (r as f64 + 0.5);
                [x, y, 0.0]
            })
            .collect();
        let goals = poses.iter().map(|p| [-p[0], -p[1]]).collect();
        let (hx, hy) = (0.5 * w + 0.5 * spacing_m, 0.5 * h + 0.5 * spacing_m);
        Self {
            poses,
            goals,
            boundary: Boundary::from_array([-hx, hx, -hy, hy]),
        }
    }
}

/// The constants of the robot twin-core models by default (its
/// `gritsbot-x` profile) that its safety stage configures the filter from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwinRobot {
    /// Footprint diameter (m).
    pub diameter_m: f64,
    /// Wheel radius (m).
    pub wheel_radius_m: f64,
    /// Distance between the wheels (m).
    pub base_length_m: f64,
    /// Largest wheel speed (rad/s).
    pub max_wheel_speed_radps: f64,
    /// Top linear speed (m/s).
    pub max_speed_mps: f64,
    /// The sim-to-hardware gap `[a1, a2, a3]`.
    pub gap: [f64; 3],
    /// The scene's default projection distance (m), paper profile.
    pub paper_projection_distance_m: f64,
    /// The scene's default projection distance (m), rps profile (the
    /// simulator's).
    pub rps_projection_distance_m: f64,
    /// The scene's default step (s).
    pub dt_s: f64,
}

impl TwinRobot {
    /// twin-core's `gritsbot-x` with the scene defaults.
    pub const GRITSBOT_X: Self = Self {
        diameter_m: 0.11,
        wheel_radius_m: 0.016,
        base_length_m: 0.105,
        max_wheel_speed_radps: 0.2 / 0.016,
        max_speed_mps: 0.2,
        gap: [0.8645, 0.8119, 0.4640],
        paper_projection_distance_m: 0.05,
        rps_projection_distance_m: 0.03,
        dt_s: 1.0 / 30.0,
    };

    /// The scene's default projection distance for `profile` (m).
    #[must_use]
    pub fn projection_distance_m(&self, profile: Profile) -> f64 {
        match profile {
            Profile::Paper => self.paper_projection_distance_m,
            Profile::Rps => self.rps_projection_distance_m,
        }
    }

    /// The filter `twin run` uses for this robot with `[safety]` defaults:
    /// unicycles through the projection point (the profile's default
    /// distance), `D_s` the profile's (paper: raised to at least the
    /// diameter + 0.04 m; rps: the simulator's 0.12 m), the paper's speed
    /// limit the robot's top speed, wheel limits as rows, the gap
    /// compensated, the step map, relaxation of infeasible QPs and a state
    /// resolution of 1e-5 m.
    ///
    /// # Panics
    /// Never for [`Self::GRITSBOT_X`] (the settings are valid).
    pub fn filter_config(
        &self,
        profile: Profile,
        mode: Mode,
        boundary: Boundary,
    ) -> BarrierConfigBuilder {
        let b = BarrierConfig::builder(profile)
            .unicycle()
            .projection_distance_m(self.projection_distance_m(profile))
            .mode(mode)
            .boundary(boundary);
        let defaults = b.clone().build().expect("valid bench settings");
        let (safety_distance_m, speed_limit_mps) = match profile {
            Profile::Paper => (
                defaults.safety_distance_m().max(self.diameter_m + 0.04),
                self.max_speed_mps,
            ),
            Profile::Rps => (defaults.safety_distance_m(), defaults.speed_limit_mps()),
        };
        b.safety_distance_m(safety_distance_m)
            .speed_limit_mps(speed_limit_mps)
            .drive_limits(DriveLimits {
                base_length_m: self.base_length_m,
                wheel_speed_limit_mps: self.wheel_radius_m * self.max_wheel_speed_radps,
            })
            .unicycle_gap(self.gap)
            .step_s(self.dt_s)
            .relax_infeasible(true)
            .state_resolution_m(1e-5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crowd_is_a_full_square_grid_of_mirrored_goals() {
        let c = CrossingCrowd::new(100, 0.3, 1.0);
        assert_eq!(c.poses.len(), 100);
        for (i, p) in c.poses.iter().enumerate() {
            let q = c.poses[99 - i];
            assert!((p[0] + q[0]).abs() < 1e-12 && (p[1] + q[1]).abs() < 1e-12);
            assert_eq!(c.goals[i], [-p[0], -p[1]]);
        }
        assert!((c.poses[1][0] - c.poses[0][0] - 0.3).abs() < 1e-12);
        assert!((c.boundary.x_max_m - 1.65).abs() < 1e-12);
    }
}
