//! The overhead camera: OpenCV's pinhole model with plumb-bob (Brown-Conrady) distortion.
//!
//! Conventions (the tracker inverts exactly these):
//! - **World frame**: the arena floor is z = 0, x right along the 3.2 m side, y along the
//!   2 m side, z up; metres.
//! - **Camera frame** (OpenCV): x to the image's right, y to the image's bottom, z along
//!   the optical axis, away from the camera. `p_in_camera = camera_from_world *
//!   (p_in_world - position_m)`, where the rows of `camera_from_world` are the camera's
//!   x, y, z axes written in the world frame.
//! - **Projection** (the direction OpenCV's `projectPoints` goes, ideal -> distorted):
//!   `x = X/Z, y = Y/Z, r2 = x^2 + y^2`,
//!   `x_d = x (1 + k1 r2 + k2 r2^2 + k3 r2^3) + 2 p1 x y + p2 (r2 + 2 x^2)`,
//!   `y_d = y (1 + k1 r2 + k2 r2^2 + k3 r2^3) + p1 (r2 + 2 y^2) + 2 p2 x y`,
//!   `u = fx x_d + cx, v = fy y_d + cy`. The coefficient order is OpenCV's
//!   `[k1, k2, p1, p2, k3]`.
//! - **Pixels** (OpenCV): `(u, v) = (0, 0)` is the *centre* of the top-left pixel, u to
//!   the right, v down; the frame buffer's row v is image row v (row 0 first).
//! - **Resolution**: intrinsics are calibrated at `width_px x height_px`; rendering at
//!   another size rescales them about pixel edges, `fx' = fx s_x`,
//!   `cx' = (cx + 0.5) s_x - 0.5` (same for y), see [`CameraModel::scaled_to`].

use crate::error::{RenderError, Result};

/// Pinhole intrinsics at the calibration resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    pub width_px: u32,
    pub height_px: u32,
}

/// Plumb-bob distortion, OpenCV order `[k1, k2, p1, p2, k3]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Distortion {
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

/// Where the camera is and where it looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Optical centre in the world frame.
    pub position_m: [f64; 3],
    /// Rotation; rows are the camera's x (image right), y (image down) and z (optical axis)
    /// axes in world coordinates.
    pub camera_from_world: [[f64; 3]; 3],
}

/// A calibrated camera at a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    pub intrinsics: Intrinsics,
    pub distortion: Distortion,
    pub pose: CameraPose,
}

/// The published Robotarium calibration for 1280 x 720 (ROBOTARIUM.md section 4).
pub const ROBOTARIUM_INTRINSICS: Intrinsics = Intrinsics {
    fx_px: 975.356025,
    fy_px: 975.110604,
    cx_px: 608.861038,
    cy_px: 368.761697,
    width_px: 1280,
    height_px: 720,
};

/// The published Robotarium distortion, `[0.035122, -0.037097, -0.001608, -0.005216, 0]`.
pub const ROBOTARIUM_DISTORTION: Distortion = Distortion {
    k1: 0.035122,
    k2: -0.037097,
    p1: -0.001608,
    p2: -0.005216,
    k3: 0.0,
};

/// Default camera height: 3 m above the arena centre sees the whole 3.2 x 2 m floor, the
/// walls and the reference markers at 1280 x 720 (the floor's corners land near
/// (80, 697) and (1129, 42) px).
pub const DEFAULT_CAMERA_HEIGHT_M: f64 = 3.0;

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalized3(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot3(a, a).sqrt();
    (n > 1e-12 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

impl CameraPose {
    /// Straight down from `position_m`. With `yaw_rad = 0` the image's right is world +x and
    /// the image's top is world +y (the same picture as the top view); a positive yaw turns
    /// the camera counter-clockwise seen from above (the picture turns clockwise).
    #[must_use]
    pub fn looking_down(position_m: [f64; 3], yaw_rad: f64) -> CameraPose {
        let (s, c) = yaw_rad.sin_cos();
        CameraPose {
            position_m,
            camera_from_world: [[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]],
        }
    }

    /// From `eye_m` towards `target_m`, with world direction `up` appearing towards the top of
    /// the image. Errors when the view direction is zero or parallel to `up`.
    pub fn look_at(eye_m: [f64; 3], target_m: [f64; 3], up: [f64; 3]) -> Result<CameraPose> {
        let bad = |reason: &str| RenderError::InvalidOption {
            field: "camera.pose",
            reason: reason.to_string(),
        };
        let z = normalized3([
            target_m[0] - eye_m[0],
            target_m[1] - eye_m[1],
            target_m[2] - eye_m[2],
        ])
        .ok_or_else(|| bad("eye and target coincide or are not finite"))?;
        let x = normalized3(cross3(z, up)).ok_or_else(|| bad("up is parallel to the view"))?;
        let y = cross3(z, x);
        Ok(CameraPose {
            position_m: eye_m,
            camera_from_world: [x, y, z],
        })
    }

    /// `camera_from_world * (p_in_world - position)`.
    #[must_use]
    pub fn camera_from_world_point(&self, p_in_world: [f64; 3]) -> [f64; 3] {
        let d = [
            p_in_world[0] - self.position_m[0],
            p_in_world[1] - self.position_m[1],
            p_in_world[2] - self.position_m[2],
        ];
        let r = &self.camera_from_world;
        [dot3(r[0], d), dot3(r[1], d), dot3(r[2], d)]
    }

    /// The inverse: a camera-frame direction written in the world frame.
    #[must_use]
    pub fn world_from_camera_dir(&self, d_in_camera: [f64; 3]) -> [f64; 3] {
        let r = &self.camera_from_world;
        [0, 1, 2]
            .map(|i| r[0][i] * d_in_camera[0] + r[1][i] * d_in_camera[1] + r[2][i] * d_in_camera[2])
    }
}

impl Distortion {
    /// Ideal normalized image coordinates -> distorted ones (OpenCV `projectPoints`).
    #[must_use]
    pub fn distort(&self, xy: [f64; 2]) -> [f64; 2] {
        let [x, y] = xy;
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        [
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        ]
    }

    /// Distorted normalized coordinates -> ideal ones (Newton's method, to 1e-12);
    /// `None` if it does not converge (far outside the calibrated field).
    #[must_use]
    pub fn undistort(&self, xy_d: [f64; 2]) -> Option<[f64; 2]> {
        let [mut x, mut y] = xy_d;
        for _ in 0..30 {
            let [fx, fy] = self.distort([x, y]);
            let (ex, ey) = (fx - xy_d[0], fy - xy_d[1]);
            if ex.abs() < 1e-13 && ey.abs() < 1e-13 {
                return Some([x, y]);
            }
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
            let d_radial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2);
            let a = radial + 2.0 * x * x * d_radial + 2.0 * self.p1 * y + 6.0 * self.p2 * x;
            let b = 2.0 * x * y * d_radial + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let d = radial + 2.0 * y * y * d_radial + 6.0 * self.p1 * y + 2.0 * self.p2 * x;
            let det = a * d - b * b;
            if !det.is_finite() || det.abs() < 1e-12 {
                return None;
            }
            x -= (d * ex - b * ey) / det;
            y -= (a * ey - b * ex) / det;
        }
        let [fx, fy] = self.distort([x, y]);
        ((fx - xy_d[0]).abs() < 1e-9 && (fy - xy_d[1]).abs() < 1e-9).then_some([x, y])
    }
}

impl CameraModel {
    /// The Robotarium calibration, looking straight down from
    /// [`DEFAULT_CAMERA_HEIGHT_M`] above the arena centre.
    #[must_use]
    pub fn robotarium() -> CameraModel {
        CameraModel {
            intrinsics: ROBOTARIUM_INTRINSICS,
            distortion: ROBOTARIUM_DISTORTION,
            pose: CameraPose::looking_down([0.0, 0.0, DEFAULT_CAMERA_HEIGHT_M], 0.0),
        }
    }

    /// The same camera with intrinsics for a `width_px x height_px` image (see the module
    /// docs for the half-pixel rule). Distortion is in normalized coordinates and does not
    /// change.
    #[must_use]
    pub fn scaled_to(&self, width_px: u32, height_px: u32) -> CameraModel {
        let i = &self.intrinsics;
        let sx = f64::from(width_px) / f64::from(i.width_px.max(1));
        let sy = f64::from(height_px) / f64::from(i.height_px.max(1));
        CameraModel {
            intrinsics: Intrinsics {
                fx_px: i.fx_px * sx,
                fy_px: i.fy_px * sy,
                cx_px: (i.cx_px + 0.5) * sx - 0.5,
                cy_px: (i.cy_px + 0.5) * sy - 0.5,
                width_px,
                height_px,
            },
            ..*self
        }
    }

    /// World point -> pixel `(u, v)` at the calibration resolution; `None` behind the camera.
    #[must_use]
    pub fn project(&self, p_in_world: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = self.pose.camera_from_world_point(p_in_world);
        if z.is_nan() || z <= 1e-9 {
            return None;
        }
        let [xd, yd] = self.distortion.distort([x / z, y / z]);
        let i = &self.intrinsics;
        Some([i.fx_px * xd + i.cx_px, i.fy_px * yd + i.cy_px])
    }

    /// Pixel `(u, v)` -> the world point on the horizontal plane at height `z_m` seen there
    /// (the inverse of [`CameraModel::project`] for points of known height).
    #[must_use]
    pub fn pixel_to_plane(&self, uv_px: [f64; 2], z_m: f64) -> Option<[f64; 3]> {
        let i = &self.intrinsics;
        let [x, y] = self.distortion.undistort([
            (uv_px[0] - i.cx_px) / i.fx_px,
            (uv_px[1] - i.cy_px) / i.fy_px,
        ])?;
        let d = self.pose.world_from_camera_dir([x, y, 1.0]);
        let c = self.pose.position_m;
        if d[2].abs() < 1e-12 {
            return None;
        }
        let t = (z_m - c[2]) / d[2];
        (t > 0.0).then(|| [c[0] + t * d[0], c[1] + t * d[1], z_m])
    }

    /// Checks the numbers once; every renderer entry point calls it.
    pub fn validate(&self) -> Result<()> {
        let i = &self.intrinsics;
        let d = &self.distortion;
        let p = &self.pose;
        let finite = [
            i.fx_px, i.fy_px, i.cx_px, i.cy_px, d.k1, d.k2, d.p1, d.p2, d.k3,
        ]
        .iter()
        .chain(p.position_m.iter())
        .chain(p.camera_from_world.iter().flatten())
        .all(|v| v.is_finite());
        let bad = |reason: String| RenderError::InvalidOption {
            field: "camera",
            reason,
        };
        if !finite {
            return Err(bad("a camera number is not finite".into()));
        }
        if i.fx_px <= 0.0 || i.fy_px <= 0.0 || i.width_px == 0 || i.height_px == 0 {
            return Err(bad(format!(
                "focal lengths and size must be positive, got {i:?}"
            )));
        }
        let r = &p.camera_from_world;
        for a in 0..3 {
            for b in 0..3 {
                let want = if a == b { 1.0 } else { 0.0 };
                if (dot3(r[a], r[b]) - want).abs() > 1e-6 {
                    return Err(bad("camera_from_world is not a rotation".into()));
                }
            }
        }
        if dot3(cross3(r[0], r[1]), r[2]) < 0.0 {
            return Err(bad(
                "camera_from_world is a reflection, not a rotation".into()
            ));
        }
        Ok(())
    }
}

impl Default for CameraModel {
    fn default() -> Self {
        CameraModel::robotarium()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference pixels from OpenCV 5.1 `cv2.projectPoints` with the Robotarium K and D,
    /// rvec = Rodrigues(diag(1, -1, -1)), tvec = -R (0, 0, 3).
    const OPENCV: [([f64; 3], [f64; 2]); 7] = [
        ([-1.0, -1.0, 0.0], [279.887884, 696.173373]),
        ([1.0, -1.0, 0.0], [933.312008, 693.912850]),
        ([1.0, 1.0, 0.0], [934.009062, 42.216786]),
        ([-1.0, 1.0, 0.0], [279.190830, 39.956263]),
        ([1.6, 1.0, 0.0], [1128.909470, 41.935574]),
        ([-1.6, -1.0, 0.0], [80.114754, 697.267333]),
        ([0.3, -0.2, 0.05], [707.898154, 434.797057]),
    ];

    #[test]
    fn projection_matches_opencv_project_points() {
        let cam = CameraModel::robotarium();
        for (p, want) in OPENCV {
            let got = cam.project(p).unwrap();
            assert!(
                (got[0] - want[0]).abs() < 1e-5 && (got[1] - want[1]).abs() < 1e-5,
                "{p:?}: {got:?} vs {want:?}"
            );
        }
    }

    #[test]
    fn pixel_to_plane_inverts_project() {
        let cam = CameraModel::robotarium();
        for (p, _) in OPENCV {
            let uv = cam.project(p).unwrap();
            let back = cam.pixel_to_plane(uv, p[2]).unwrap();
            for k in 0..3 {
                assert!((back[k] - p[k]).abs() < 1e-9, "{p:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn look_at_straight_down_equals_looking_down() {
        let a = CameraPose::look_at([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]).unwrap();
        let b = CameraPose::looking_down([0.0, 0.0, 3.0], 0.0);
        for (ra, rb) in a
            .camera_from_world
            .iter()
            .flatten()
            .zip(b.camera_from_world.iter().flatten())
        {
            assert!((ra - rb).abs() < 1e-12);
        }
        assert!(CameraPose::look_at([0.0; 3], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]).is_err());
    }

    #[test]
    fn scaling_keeps_pixel_edges() {
        let cam = CameraModel::robotarium();
        let half = cam.scaled_to(640, 360);
        let p = [0.7, -0.4, 0.0];
        let a = cam.project(p).unwrap();
        let b = half.project(p).unwrap();
        assert!(((a[0] + 0.5) * 0.5 - 0.5 - b[0]).abs() < 1e-9);
        assert!(((a[1] + 0.5) * 0.5 - 0.5 - b[1]).abs() < 1e-9);
    }

    #[test]
    fn bad_cameras_are_rejected() {
        let mut cam = CameraModel::robotarium();
        cam.pose.camera_from_world[2] = [0.0, 0.0, 1.0];
        assert!(cam.validate().is_err());
        let mut cam = CameraModel::robotarium();
        cam.intrinsics.fx_px = f64::NAN;
        assert!(cam.validate().is_err());
        assert!(CameraModel::robotarium().validate().is_ok());
    }
}
