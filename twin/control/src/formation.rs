//! Distance-based formation control from relative positions.
//!
//! Robot `i` measures the positions `p_ij = p_j - p_i` of its neighbours
//! *in its own frame* and follows the negative gradient of the potential
//! `sum_j (|p_ij|^2 - d_ij^2)^2 / 4`:
//!
//! ```text
//! u_i = k sum_{j in N_i} (|p_ij|^2 - d_ij^2) p_ij
//! ```
//!
//! (the "edge tension" law of Krick, Broucke and Francis, IJC 2009, and of
//! the testbed's formation and leader-follower examples), or the gradient
//! of `sum_j (|p_ij| - d_ij)^2 / 2`, `u_i = k sum_j (|p_ij| - d_ij) p_ij /
//! |p_ij|` ([`distance_error_velocity`]). Both laws commute with
//! rotations, so evaluated on relative positions in the robot's frame they
//! return the velocity in the robot's frame: no common heading, no
//! global positions and no communication are needed. With a rigid graph
//! (e.g. complete) the formation is reached up to a rotation, translation
//! and reflection, which keep every distance.

/// The edge-tension velocity of one robot: `k sum (|p|^2 - d^2) p` over
/// `(relative_position, desired_distance_m)` pairs. The output is in the
/// frame of the relative positions (m/s for `k` in 1/(m^2 s)).
#[must_use]
pub fn edge_tension_velocity(
    neighbours: impl IntoIterator<Item = ([f64; 2], f64)>,
    gain: f64,
) -> [f64; 2] {
    neighbours.into_iter().fold([0.0, 0.0], |u, (p, d)| {
        let e = p[0] * p[0] + p[1] * p[1] - d * d;
        [u[0] + gain * e * p[0], u[1] + gain * e * p[1]]
    })
}

/// The distance-error velocity of one robot: `k sum (|p| - d) p / |p|`,
/// the negative gradient of `sum (|p_ij| - d_ij)^2 / 2`. Unlike the edge
/// tension, every edge pulls with the same stiffness `k` whatever its
/// length, so camera noise on a long diagonal weighs no more than on a
/// side. Same frame rules as [`edge_tension_velocity`]; a neighbour at
/// the robot's own position pulls nowhere.
#[must_use]
pub fn distance_error_velocity(
    neighbours: impl IntoIterator<Item = ([f64; 2], f64)>,
    gain: f64,
) -> [f64; 2] {
    neighbours.into_iter().fold([0.0, 0.0], |u, (p, d)| {
        let r = p[0].hypot(p[1]);
        if r == 0.0 {
            return u;
        }
        let k = gain * (r - d) / r;
        [u[0] + k * p[0], u[1] + k * p[1]]
    })
}

/// The position of `world_point` in the frame of a robot at `pose`:
/// `R(theta)^T (p - x)`, `x` forward, `y` to the left.
#[must_use]
pub fn in_robot_frame(pose: [f64; 3], world_point: [f64; 2]) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    let (dx, dy) = (world_point[0] - pose[0], world_point[1] - pose[1]);
    [c * dx + s * dy, -s * dx + c * dy]
}

/// Distances between the vertices of a regular `n`-gon of side `side_m`
/// (vertex order around the polygon): `d_ij = s sin(pi k / n) / sin(pi / n)`
/// with `k = |i - j|`. For a hexagon: sides `s`, short diagonals `s sqrt 3`,
/// long diagonals `2 s`.
#[must_use]
pub fn regular_polygon_distances(n: usize, side_m: f64) -> Vec<Vec<f64>> {
    let step = std::f64::consts::PI / n as f64;
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| side_m * ((i.abs_diff(j)) as f64 * step).sin() / step.sin())
                .collect()
        })
        .collect()
}

/// The indices of `positions` in counter-clockwise order of their angle
/// around their centroid, starting from the angle `-pi`. Giving the
/// corners of a polygon to robots in this order means no robot has to
/// cross another's path to reach its corner, and (for the gradient laws
/// here) avoids the wrong equilibria a scrambled order can lead to.
#[must_use]
pub fn angular_order(positions: &[[f64; 2]]) -> Vec<usize> {
    let k = 1.0 / positions.len().max(1) as f64;
    let c = positions
        .iter()
        .fold([0.0, 0.0], |s, p| [s[0] + k * p[0], s[1] + k * p[1]]);
    let angle = |p: [f64; 2]| (p[1] - c[1]).atan2(p[0] - c[0]);
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by(|&a, &b| angle(positions[a]).total_cmp(&angle(positions[b])));
    order
}

/// The largest error `| |p_i - p_j| - d_ij |` over all pairs (m): how far
/// `positions` are from the formation `distances`.
#[must_use]
pub fn formation_error_m(positions: &[[f64; 2]], distances: &[Vec<f64>]) -> f64 {
    let mut worst: f64 = 0.0;
    for (i, p) in positions.iter().enumerate() {
        for (j, q) in positions.iter().enumerate().skip(i + 1) {
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            worst = worst.max((d - distances[i][j]).abs());
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poses::RandomPlacement;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn edge_tension_by_hand() {
        // One neighbour 1 m ahead, desired 0.5: (1 - 0.25) * (1, 0) * 2.
        let u = edge_tension_velocity([([1.0, 0.0], 0.5)], 2.0);
        assert!((u[0] - 1.5).abs() < 1e-12 && u[1] == 0.0);
        // At the desired distance: no motion.
        let u = edge_tension_velocity([([0.3, 0.4], 0.5)], 2.0);
        assert!(u[0].abs() < 1e-12 && u[1].abs() < 1e-12);
    }

    #[test]
    fn distance_error_by_hand() {
        // A neighbour 1 m ahead, desired 0.5: 2 * (1 - 0.5) along x.
        let u = distance_error_velocity([([1.0, 0.0], 0.5)], 2.0);
        assert!((u[0] - 1.0).abs() < 1e-12 && u[1] == 0.0);
        // (0.3, 0.4) is 0.5 away, desired 1: pushed back by 0.5 along -p/|p|.
        let u = distance_error_velocity([([0.3, 0.4], 1.0)], 1.0);
        assert!(
            (u[0] + 0.3).abs() < 1e-12 && (u[1] + 0.4).abs() < 1e-12,
            "{u:?}"
        );
        assert_eq!(
            distance_error_velocity([([0.0, 0.0], 1.0)], 1.0),
            [0.0, 0.0]
        );
    }

    #[test]
    fn robot_frame_by_hand() {
        // Facing +y: a point 1 m to +x is 1 m to the robot's right.
        let p = in_robot_frame([0.0, 0.0, std::f64::consts::FRAC_PI_2], [1.0, 0.0]);
        assert!(p[0].abs() < 1e-12 && (p[1] + 1.0).abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn hexagon_distances() {
        let d = regular_polygon_distances(6, 0.4);
        assert!((d[0][1] - 0.4).abs() < 1e-12);
        assert!((d[0][2] - 0.4 * 3f64.sqrt()).abs() < 1e-12);
        assert!((d[0][3] - 0.8).abs() < 1e-12);
        assert!((d[1][5] - 0.4 * 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(d[2][2], 0.0);
    }

    #[test]
    fn angular_order_by_hand() {
        let p = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];
        // Angles 0, pi, pi/2, -pi/2: from -pi up.
        assert_eq!(angular_order(&p), vec![3, 0, 2, 1]);
    }

    /// Single integrators with random, unknown headings, corners given in
    /// the angular order of the starts: each computes its velocity in its
    /// own frame, the world sees it rotated; both laws reach the hexagon.
    #[test]
    fn hexagon_from_random_starts_in_own_frames() {
        let d = regular_polygon_distances(6, 0.4);
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let starts = RandomPlacement::default().poses(6, &mut rng).unwrap();
            let xy: Vec<[f64; 2]> = starts.iter().map(|p| [p[0], p[1]]).collect();
            let mut poses: Vec<[f64; 3]> = angular_order(&xy).iter().map(|&i| starts[i]).collect();
            for _ in 0..20_000 {
                let positions: Vec<[f64; 2]> = poses.iter().map(|p| [p[0], p[1]]).collect();
                let us: Vec<[f64; 2]> = (0..6)
                    .map(|i| {
                        let rel = (0..6)
                            .filter(|&j| j != i)
                            .map(|j| (in_robot_frame(poses[i], positions[j]), d[i][j]));
                        if seed % 2 == 0 {
                            edge_tension_velocity(rel, 1.0)
                        } else {
                            distance_error_velocity(rel, 0.5)
                        }
                    })
                    .collect();
                for (p, u) in poses.iter_mut().zip(&us) {
                    let (s, c) = p[2].sin_cos();
                    p[0] += 0.01 * (c * u[0] - s * u[1]);
                    p[1] += 0.01 * (s * u[0] + c * u[1]);
                }
            }
            let positions: Vec<[f64; 2]> = poses.iter().map(|p| [p[0], p[1]]).collect();
            let e = formation_error_m(&positions, &d);
            assert!(e < 1e-3, "seed {seed}: {e}");
        }
    }
}
