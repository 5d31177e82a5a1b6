//! Plane geometry of the tracker, in plain `f64` (no OpenCV): the floor homography, the
//! camera centre it implies, the marker-height (parallax) correction and a marker's pose
//! from its four corners.
//!
//! Frames: `floor` is the arena frame (metres, z = 0 is the floor); `image` here is the
//! *undistorted, normalized* image plane of the camera (`x = X/Z, y = Y/Z` in OpenCV's
//! camera frame), never raw pixels: the lens model is removed before anything here runs.

/// A 3 x 3 projective map, `dst ~ m * [src; 1]`, row-major.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography {
    pub m: [[f64; 3]; 3],
}

impl Homography {
    /// Least-squares (direct linear transform, Hartley-normalised) fit of `dst ~ H src` to
    /// at least four correspondences; `None` when they are degenerate (three collinear,
    /// repeated points, fewer than four, not finite).
    #[must_use]
    pub fn fit(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Homography> {
        if src.len() != dst.len() || src.len() < 4 {
            return None;
        }
        let all_finite = src.iter().chain(dst).flatten().all(|v| v.is_finite());
        if !all_finite {
            return None;
        }
        let ns = Normalizer::of(src)?;
        let nd = Normalizer::of(dst)?;
        // h33 = 1 after normalisation (the normalised origin maps to a finite point for any
        // camera that sees the arena), so eight unknowns, two rows per point.
        let mut ata = [[0.0; 8]; 8];
        let mut atb = [0.0; 8];
        for (s, d) in src.iter().zip(dst) {
            let [x, y] = ns.apply(*s);
            let [u, v] = nd.apply(*d);
            let rows = [
                ([x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y], u),
                ([0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y], v),
            ];
            for (a, b) in rows {
                for i in 0..8 {
                    atb[i] += a[i] * b;
                    for j in 0..8 {
                        ata[i][j] += a[i] * a[j];
                    }
                }
            }
        }
        let h = solve8(ata, atb)?;
        let hn = [[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], 1.0]];
        // H = Nd^-1 * Hn * Ns
        let m = mul3(&mul3(&nd.inverse(), &hn), &ns.matrix());
        let out = Homography { m };
        out.m.iter().flatten().all(|v| v.is_finite()).then_some(out)
    }

    /// `H [p; 1]` dehomogenised; `None` at infinity.
    #[must_use]
    pub fn apply(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        let m = &self.m;
        let w = m[2][0] * p[0] + m[2][1] * p[1] + m[2][2];
        if w.abs() < 1e-15 || !w.is_finite() {
            return None;
        }
        Some([
            (m[0][0] * p[0] + m[0][1] * p[1] + m[0][2]) / w,
            (m[1][0] * p[0] + m[1][1] * p[1] + m[1][2]) / w,
        ])
    }

    /// The inverse map; `None` if singular.
    #[must_use]
    pub fn inverse(&self) -> Option<Homography> {
        inv3(&self.m).map(|m| Homography { m })
    }
}

/// The camera centre in the floor frame (metres, z > 0 above the floor) implied by
/// `image_from_floor`, a homography from the floor plane to the normalized image plane:
/// `image_from_floor = s [r1 r2 t]` with `r1, r2` the first two columns of the camera's
/// rotation, so `C = -R^T t`. `None` if it is not a camera looking at the floor from above.
#[must_use]
pub fn camera_centre_m(image_from_floor: &Homography) -> Option<[f64; 3]> {
    let m = &image_from_floor.m;
    let col = |j: usize| [m[0][j], m[1][j], m[2][j]];
    let (h1, h2, h3) = (col(0), col(1), col(2));
    let n1 = norm3(h1);
    let n2 = norm3(h2);
    if n1 < 1e-12 || n2 < 1e-12 {
        return None;
    }
    let mut s = 2.0 / (n1 + n2);
    // The arena origin is in front of the camera: t_z > 0.
    if h3[2] < 0.0 {
        s = -s;
    }
    let r1 = h1.map(|v| v * s);
    let r2 = h2.map(|v| v * s);
    let r3 = cross3(r1, r2);
    let t = h3.map(|v| v * s);
    // C = -R^T t with the rows of R^T being r1, r2, r3.
    let c = [-dot3(r1, t), -dot3(r2, t), -dot3(r3, t)];
    (c.iter().all(|v| v.is_finite()) && c[2] > 0.0).then_some(c)
}

/// The point at height `height_m` seen along the same camera ray as the floor point
/// `floor_m`: the ray from the camera centre through the floor point, cut at that height,
/// `p = c + (floor - c) (1 - h / c_z)`.
#[must_use]
pub fn lift_to_height(floor_m: [f64; 2], camera_centre_m: [f64; 3], height_m: f64) -> [f64; 2] {
    let k = 1.0 - height_m / camera_centre_m[2];
    [
        camera_centre_m[0] + (floor_m[0] - camera_centre_m[0]) * k,
        camera_centre_m[1] + (floor_m[1] - camera_centre_m[1]) * k,
    ]
}

/// A marker's pose from its corners in the floor frame, in OpenCV's order (top-left,
/// top-right, bottom-right, bottom-left of the marker as printed). The testbed's
/// convention (its Python tracker): the robot faces the marker's right-hand edge as
/// printed, so the corners are back-left, front-left, front-right and back-right on the
/// robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquarePose {
    pub centre_m: [f64; 2],
    /// Direction from the marker's left edge to its right edge as printed
    /// (`(c1 + c2 - c0 - c3) / 2`), counter-clockwise from +x.
    pub theta_rad: f64,
    /// RMS distance of the corners from a square of `side_m` at this pose.
    pub residual_m: f64,
}

/// Fits a square of side `side_m` to four corners: the centre is their mean; the heading
/// sums the four edges' forward directions (the top and bottom edges left -> right as
/// printed, and the left and right edges bottom -> top turned by -90 degrees), so each
/// edge's noise averages out. With a perfect square this is the testbed's
/// `atan2(c1 + c2 - c0 - c3)`.
#[must_use]
pub fn square_pose(corners_m: &[[f64; 2]; 4], side_m: f64) -> SquarePose {
    let [c0, c1, c2, c3] = *corners_m;
    let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
    // Turn by -90 degrees: (x, y) -> (y, -x). The printed up (bottom -> top) is the robot's
    // left; turned clockwise, it points forward.
    let right = |v: [f64; 2]| [v[1], -v[0]];
    let edges = [
        sub(c1, c0),
        sub(c2, c3),
        right(sub(c0, c3)),
        right(sub(c1, c2)),
    ];
    let fwd = edges
        .iter()
        .fold([0.0, 0.0], |a, e| [a[0] + e[0], a[1] + e[1]]);
    let theta_rad = fwd[1].atan2(fwd[0]);
    let centre_m = [
        0.25 * (c0[0] + c1[0] + c2[0] + c3[0]),
        0.25 * (c0[1] + c1[1] + c2[1] + c3[1]),
    ];
    let (s, c) = theta_rad.sin_cos();
    let h = 0.5 * side_m;
    // Ideal corners in the robot frame (x forward, y left): back-left, front-left,
    // front-right, back-right.
    let ideal = [[-h, h], [h, h], [h, -h], [-h, -h]];
    let sq: f64 = ideal
        .iter()
        .zip(corners_m)
        .map(|(p, q)| {
            let w = [
                centre_m[0] + c * p[0] - s * p[1],
                centre_m[1] + s * p[0] + c * p[1],
            ];
            (w[0] - q[0]).powi(2) + (w[1] - q[1]).powi(2)
        })
        .sum();
    SquarePose {
        centre_m,
        theta_rad,
        residual_m: (sq / 4.0).sqrt(),
    }
}

/// Hartley normalisation: centroid to the origin, mean distance sqrt(2).
struct Normalizer {
    centre: [f64; 2],
    scale: f64,
}

impl Normalizer {
    fn of(pts: &[[f64; 2]]) -> Option<Normalizer> {
        let n = pts.len() as f64;
        let centre = [
            pts.iter().map(|p| p[0]).sum::<f64>() / n,
            pts.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        let mean_dist = pts
            .iter()
            .map(|p| ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2)).sqrt())
            .sum::<f64>()
            / n;
        (mean_dist > 1e-12).then(|| Normalizer {
            centre,
            scale: std::f64::consts::SQRT_2 / mean_dist,
        })
    }

    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            (p[0] - self.centre[0]) * self.scale,
            (p[1] - self.centre[1]) * self.scale,
        ]
    }

    fn matrix(&self) -> [[f64; 3]; 3] {
        let s = self.scale;
        [
            [s, 0.0, -s * self.centre[0]],
            [0.0, s, -s * self.centre[1]],
            [0.0, 0.0, 1.0],
        ]
    }

    fn inverse(&self) -> [[f64; 3]; 3] {
        let s = 1.0 / self.scale;
        [
            [s, 0.0, self.centre[0]],
            [0.0, s, self.centre[1]],
            [0.0, 0.0, 1.0],
        ]
    }
}

/// Gaussian elimination with partial pivoting; `None` if (numerically) singular.
fn solve8(mut a: [[f64; 8]; 8], mut b: [f64; 8]) -> Option<[f64; 8]> {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return None;
    }
    for col in 0..8 {
        let pivot = (col..8).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 * scale {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..8 {
            let f = a[row][col] / a[col][col];
            let pivot_row = a[col];
            for (x, p) in a[row].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 8];
    for row in (0..8).rev() {
        let tail: f64 = (row + 1..8).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - tail) / a[row][row];
    }
    Some(x)
}

fn mul3(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn inv3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let scale = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    if !det.is_finite() || det.abs() <= 1e-14 * scale.powi(3) {
        return None;
    }
    // inverse = adjugate / det; adjugate[i][j] = cofactor[j][i]
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| c(j, i) / det)
    }))
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm3(a: [f64; 3]) -> f64 {
    dot3(a, a).sqrt()
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use twin_control::wrap_angle;

    /// A pinhole camera at `c` looking straight down (image right = +x, image down = -y).
    fn project(c: [f64; 3], p: [f64; 3]) -> [f64; 2] {
        let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        // camera axes: x = +x, y = -y, z = -z
        let (x, y, z) = (d[0], -d[1], -d[2]);
        [x / z, y / z]
    }

    #[test]
    fn fit_recovers_an_exact_homography_and_its_camera() {
        let c = [0.1, -0.05, 3.0];
        let floor = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        let img: Vec<[f64; 2]> = floor
            .iter()
            .map(|p| project(c, [p[0], p[1], 0.0]))
            .collect();
        let h = Homography::fit(&floor, &img).unwrap();
        let q = h.apply([0.3, 0.7]).unwrap();
        let want = project(c, [0.3, 0.7, 0.0]);
        assert!((q[0] - want[0]).abs() < 1e-12 && (q[1] - want[1]).abs() < 1e-12);
        let back = h.inverse().unwrap().apply(want).unwrap();
        assert!((back[0] - 0.3).abs() < 1e-12 && (back[1] - 0.7).abs() < 1e-12);
        let got = camera_centre_m(&h).unwrap();
        for k in 0..3 {
            assert!((got[k] - c[k]).abs() < 1e-9, "{got:?}");
        }
    }

    #[test]
    fn lifting_undoes_parallax() {
        let c = [0.1, -0.05, 3.0];
        let p = [1.5, 0.9, 0.06];
        let img = project(c, p);
        let floor = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        let imgs: Vec<[f64; 2]> = floor
            .iter()
            .map(|q| project(c, [q[0], q[1], 0.0]))
            .collect();
        let h = Homography::fit(&floor, &imgs).unwrap();
        let on_floor = h.inverse().unwrap().apply(img).unwrap();
        assert!(
            (on_floor[0] - p[0]).abs() > 0.02,
            "parallax is large uncorrected"
        );
        let lifted = lift_to_height(on_floor, camera_centre_m(&h).unwrap(), p[2]);
        assert!((lifted[0] - p[0]).abs() < 1e-9 && (lifted[1] - p[1]).abs() < 1e-9);
    }

    #[test]
    fn degenerate_fits_are_refused() {
        let line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        assert!(Homography::fit(&line, &line).is_none());
        assert!(Homography::fit(&line[..3], &line[..3]).is_none());
        let nan = [[f64::NAN, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(Homography::fit(&nan, &nan).is_none());
    }

    #[test]
    fn square_pose_of_a_turned_square() {
        let (theta, side) = (2.5f64, 0.036);
        let (s, c) = theta.sin_cos();
        let h = side / 2.0;
        // Back-left, front-left, front-right, back-right (robot frame, x forward).
        let corners = [[-h, h], [h, h], [h, -h], [-h, -h]]
            .map(|p| [0.4 + c * p[0] - s * p[1], -0.2 + s * p[0] + c * p[1]]);
        let pose = square_pose(&corners, side);
        assert!((pose.centre_m[0] - 0.4).abs() < 1e-12 && (pose.centre_m[1] + 0.2).abs() < 1e-12);
        assert!((wrap_angle(pose.theta_rad - theta)).abs() < 1e-12);
        assert!(pose.residual_m < 1e-12);
        // The same square 10 % too big has a residual of 5 % of the half-diagonal.
        let big = square_pose(&corners, side / 1.1);
        assert!(big.residual_m > 1e-3);
    }

    /// The testbed's convention (ROBOTARIUM.md section 4): forward is
    /// `(c1 + c2 - c0 - c3) / 2`, the printed right-hand edge; a marker printed upright
    /// (its top towards +y) faces +x, not +y.
    #[test]
    fn the_heading_is_the_printed_right_hand_edge() {
        let h = 0.018;
        // Upright as printed: top-left, top-right, bottom-right, bottom-left.
        let upright = [[-h, h], [h, h], [h, -h], [-h, -h]];
        assert!(square_pose(&upright, 2.0 * h).theta_rad.abs() < 1e-12);
        for k in 0..16 {
            let th = -3.0 + 0.4 * f64::from(k);
            let (s, c) = th.sin_cos();
            let q = upright.map(|p| [1.0 + c * p[0] - s * p[1], 0.5 + s * p[0] + c * p[1]]);
            let fwd = [
                0.5 * (q[1][0] + q[2][0] - q[0][0] - q[3][0]),
                0.5 * (q[1][1] + q[2][1] - q[0][1] - q[3][1]),
            ];
            let testbed = fwd[1].atan2(fwd[0]);
            let pose = square_pose(&q, 2.0 * h);
            assert!(wrap_angle(pose.theta_rad - testbed).abs() < 1e-12);
            assert!(wrap_angle(pose.theta_rad - th).abs() < 1e-12);
        }
    }
}
