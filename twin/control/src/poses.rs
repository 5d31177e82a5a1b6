//! Initial poses and arrival tests (rps `utilities.misc`).

use rand::{Rng, RngExt};

use crate::wrap_angle;

/// Why random poses could not be placed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlacementError {
    /// The rectangle is too small for `n` points `spacing_m` apart, by the
    /// simulator's estimate `floor(w h / spacing^2)`.
    #[error(
        "cannot fit {n} poses {spacing_m} m apart into {width_m} x {height_m} m (at most about {max})"
    )]
    TooDense {
        /// Poses asked for.
        n: usize,
        /// Least distance between two positions (m).
        spacing_m: f64,
        /// Width of the rectangle (m).
        width_m: f64,
        /// Height of the rectangle (m).
        height_m: f64,
        /// The estimate of how many fit.
        max: usize,
    },
    /// Rejection sampling gave up after [`RandomPlacement::MAX_ATTEMPTS`] draws.
    #[error("could not place {n} poses {spacing_m} m apart after {attempts} draws")]
    GaveUp {
        /// Poses asked for.
        n: usize,
        /// Least distance between two positions (m).
        spacing_m: f64,
        /// Draws made.
        attempts: usize,
    },
    /// A size or spacing is not a positive number.
    #[error("spacing, width and height must be positive numbers")]
    NotPositive,
}

/// Uniformly random, well-spaced poses in a rectangle centred on `centre_m`
/// (rps `generate_random_poses`): positions by rejection sampling, every
/// pair at least `spacing_m` apart; headings uniform in `[-pi, pi)`.
/// Defaults are the simulator's: spacing 0.5 m, 3.0 x 1.8 m, centred on the
/// origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomPlacement {
    /// Least distance between two positions (m).
    pub spacing_m: f64,
    /// Width of the rectangle (m).
    pub width_m: f64,
    /// Height of the rectangle (m).
    pub height_m: f64,
    /// Centre of the rectangle `[x_m, y_m]`.
    pub centre_m: [f64; 2],
}

impl Default for RandomPlacement {
    fn default() -> Self {
        Self {
            spacing_m: 0.5,
            width_m: 3.0,
            height_m: 1.8,
            centre_m: [0.0, 0.0],
        }
    }
}

impl RandomPlacement {
    /// Draws before rejection sampling gives up (as the simulator).
    pub const MAX_ATTEMPTS: usize = 10_000;

    /// `n` positions `[x_m, y_m]` (rps `generate_random_positions`).
    ///
    /// # Errors
    /// A [`PlacementError`] if the rectangle is too small or sampling gives up.
    pub fn positions<R: Rng + ?Sized>(
        &self,
        n: usize,
        rng: &mut R,
    ) -> Result<Vec<[f64; 2]>, PlacementError> {
        let (s, w, h) = (self.spacing_m, self.width_m, self.height_m);
        if !(s > 0.0 && w > 0.0 && h > 0.0 && s.is_finite() && w.is_finite() && h.is_finite()) {
            return Err(PlacementError::NotPositive);
        }
        let max = ((w * h) / (s * s)).floor() as usize;
        if n > max {
            return Err(PlacementError::TooDense {
                n,
                spacing_m: s,
                width_m: w,
                height_m: h,
                max,
            });
        }
        let mut out: Vec<[f64; 2]> = Vec::with_capacity(n);
        for _ in 0..Self::MAX_ATTEMPTS {
            if out.len() == n {
                break;
            }
            let p = [
                self.centre_m[0] + (rng.random::<f64>() - 0.5) * w,
                self.centre_m[1] + (rng.random::<f64>() - 0.5) * h,
            ];
            if out.iter().all(|q| (q[0] - p[0]).hypot(q[1] - p[1]) >= s) {
                out.push(p);
            }
        }
        if out.len() < n {
            return Err(PlacementError::GaveUp {
                n,
                spacing_m: s,
                attempts: Self::MAX_ATTEMPTS,
            });
        }
        Ok(out)
    }

    /// `n` poses `[x_m, y_m, theta_rad]`: [`Self::positions`], then the
    /// headings.
    ///
    /// # Errors
    /// As [`Self::positions`].
    pub fn poses<R: Rng + ?Sized>(
        &self,
        n: usize,
        rng: &mut R,
    ) -> Result<Vec<[f64; 3]>, PlacementError> {
        let positions = self.positions(n, rng)?;
        Ok(positions
            .into_iter()
            .map(|p| {
                let theta = (rng.random::<f64>() * 2.0 - 1.0) * std::f64::consts::PI;
                [p[0], p[1], theta]
            })
            .collect())
    }
}

/// Whether `position` is within `position_error_m` of `goal` (rps
/// `create_at_position`, default error 0.05 m).
#[must_use]
pub fn at_position(position: [f64; 2], goal: [f64; 2], position_error_m: f64) -> bool {
    (position[0] - goal[0]).hypot(position[1] - goal[1]) <= position_error_m
}

/// Whether `pose` is within `position_error_m` of `goal`'s position and
/// `rotation_error_rad` of its heading, the heading error wrapped to
/// `(-pi, pi]` (rps `create_at_pose`, defaults 0.05 m and 0.2 rad).
#[must_use]
pub fn at_pose(
    pose: [f64; 3],
    goal: [f64; 3],
    position_error_m: f64,
    rotation_error_rad: f64,
) -> bool {
    at_position([pose[0], pose[1]], [goal[0], goal[1]], position_error_m)
        && wrap_angle(pose[2] - goal[2]).abs() <= rotation_error_rad
}

/// rps's default tolerances of [`at_position`] and [`at_pose`].
pub const AT_POSITION_ERROR_M: f64 = 0.05;
/// rps's default heading tolerance of [`at_pose`].
pub const AT_POSE_ROTATION_ERROR_RAD: f64 = 0.2;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn random_poses_are_spaced_inside_and_seeded() {
        let place = RandomPlacement {
            spacing_m: 0.3,
            width_m: 1.5,
            height_m: 1.0,
            centre_m: [0.2, -0.1],
        };
        let a = place.poses(8, &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
        let b = place.poses(8, &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
        assert_eq!(a, b);
        for (i, p) in a.iter().enumerate() {
            assert!((p[0] - 0.2).abs() <= 0.75 && (p[1] + 0.1).abs() <= 0.5);
            assert!(p[2] >= -std::f64::consts::PI && p[2] < std::f64::consts::PI);
            for q in &a[i + 1..] {
                assert!((p[0] - q[0]).hypot(p[1] - q[1]) >= 0.3);
            }
        }
    }

    #[test]
    fn too_dense_is_an_error() {
        let place = RandomPlacement::default();
        // 3.0 * 1.8 / 0.25 = 21.6: 22 poses do not fit.
        let e = place.poses(22, &mut ChaCha8Rng::seed_from_u64(0));
        assert!(
            matches!(e, Err(PlacementError::TooDense { max: 21, .. })),
            "{e:?}"
        );
        let bad = RandomPlacement {
            spacing_m: -1.0,
            ..place
        };
        assert_eq!(
            bad.positions(1, &mut ChaCha8Rng::seed_from_u64(0)),
            Err(PlacementError::NotPositive)
        );
    }

    #[test]
    fn arrival_tests_by_hand() {
        assert!(at_position([0.0, 0.0], [0.03, 0.04], 0.05));
        assert!(!at_position([0.0, 0.0], [0.03, 0.0401], 0.05));
        // Heading 3.1 vs -3.1 is 0.083 rad apart, not 6.2.
        assert!(at_pose([0.0, 0.0, 3.1], [0.0, 0.0, -3.1], 0.05, 0.2));
        assert!(!at_pose([0.0, 0.0, 0.0], [0.0, 0.0, 0.3], 0.05, 0.2));
    }
}
