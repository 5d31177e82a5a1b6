//! From a [`View`] to what the GPU needs: the uniforms of the background (static layer),
//! world (per frame) and screen layers, the camera's pinhole intermediate and undistortion
//! lookup table, and world -> output pixel for labels.

use crate::camera::CameraModel;
use crate::options::{RenderOptions, View};
use crate::pipelines::ViewUniform;

/// Supersampling of the camera view's undistorted intermediate image (per axis).
pub const CAMERA_SUPERSAMPLE: f64 = 2.0;
/// Near plane of the camera, metres.
const NEAR_M: f64 = 0.01;

/// Column-major 4x4 matrix as WGSL's `mat4x4<f32>` wants it.
pub type Mat4 = [[f32; 4]; 4];

fn columns(rows: [[f64; 4]; 4]) -> Mat4 {
    std::array::from_fn(|c| std::array::from_fn(|r| rows[r][c] as f32))
}

/// The screen layer's uniform: OpenCV pixel coordinates of a `w x h` target.
#[must_use]
pub fn screen_uniform(width_px: u32, height_px: u32) -> ViewUniform {
    ViewUniform {
        clip_from_layer: clip_from_pixel(width_px, height_px),
        px_size: 1.0,
        ..ViewUniform::default()
    }
}

/// `clip_from_pixel` for a screen layer in OpenCV pixel coordinates of a `w x h` target.
#[must_use]
pub fn clip_from_pixel(width_px: u32, height_px: u32) -> Mat4 {
    let (w, h) = (f64::from(width_px), f64::from(height_px));
    columns([
        [2.0 / w, 0.0, 0.0, 1.0 / w - 1.0],
        [0.0, -2.0 / h, 0.0, 1.0 - 1.0 / h],
        [0.0, 0.0, 0.0, 0.5],
        [0.0, 0.0, 0.0, 1.0],
    ])
}

/// The undistorted pinhole image the camera view's static background is drawn into
/// (then warped through the lens model once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    pub width_px: u32,
    pub height_px: u32,
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// Largest squared normalized radius seen by the output image.
    pub r2_max: f64,
}

/// Everything derived from the options once.
#[derive(Debug, Clone)]
pub struct Projection {
    /// Background target size (the output for the top view, the pinhole for the camera).
    pub world_width_px: u32,
    pub world_height_px: u32,
    /// The background's clip-from-world (orthographic, or the undistorted pinhole).
    pub clip_from_world: Mat4,
    /// Metres per output pixel on the floor near the image centre (for stroke widths).
    pub m_per_px: f64,
    /// Metres per background pixel (for the antialiasing margin).
    pub m_per_world_px: f64,
    /// The camera scaled to the output size, and its pinhole intermediate.
    pub camera: Option<(CameraModel, Pinhole)>,
    top: Option<crate::options::TopView>,
    width_px: u32,
    height_px: u32,
}

impl Projection {
    /// Assumes `options` validated.
    #[must_use]
    pub fn new(options: &RenderOptions) -> Projection {
        let (w, h) = (options.width_px, options.height_px);
        match options.view {
            View::Top(top) => {
                let ppm = top.pixels_per_m(w, h);
                let [xc, yc] = top.fit_m.centre_m();
                let (sx, sy) = (2.0 * ppm / f64::from(w), 2.0 * ppm / f64::from(h));
                Projection {
                    world_width_px: w,
                    world_height_px: h,
                    clip_from_world: columns([
                        [sx, 0.0, 0.0, -sx * xc],
                        [0.0, sy, 0.0, -sy * yc],
                        [0.0, 0.0, 0.0, 0.5],
                        [0.0, 0.0, 0.0, 1.0],
                    ]),
                    m_per_px: 1.0 / ppm,
                    m_per_world_px: 1.0 / ppm,
                    camera: None,
                    top: Some(top),
                    width_px: w,
                    height_px: h,
                }
            }
            View::Camera(cam) => {
                let cam = cam.scaled_to(w, h);
                let pin = pinhole_for(&cam);
                let r = cam.pose.camera_from_world;
                let c = cam.pose.position_m;
                let t: [f64; 3] =
                    std::array::from_fn(|i| -(r[i][0] * c[0] + r[i][1] * c[1] + r[i][2] * c[2]));
                let camera_from_world = [
                    [r[0][0], r[0][1], r[0][2], t[0]],
                    [r[1][0], r[1][1], r[1][2], t[1]],
                    [r[2][0], r[2][1], r[2][2], t[2]],
                ];
                let (pw, ph) = (f64::from(pin.width_px), f64::from(pin.height_px));
                let clip_from_camera = [
                    [
                        2.0 * pin.fx_px / pw,
                        0.0,
                        2.0 * (pin.cx_px + 0.5) / pw - 1.0,
                        0.0,
                    ],
                    [
                        0.0,
                        -2.0 * pin.fy_px / ph,
                        1.0 - 2.0 * (pin.cy_px + 0.5) / ph,
                        0.0,
                    ],
                    [0.0, 0.0, 1.0, -NEAR_M],
                    [0.0, 0.0, 1.0, 0.0],
                ];
                let mut m = [[0.0f64; 4]; 4];
                for (i, row) in m.iter_mut().enumerate() {
                    for (j, v) in row.iter_mut().enumerate() {
                        *v = (0..3)
                            .map(|k| clip_from_camera[i][k] * camera_from_world[k][j])
                            .sum::<f64>()
                            + if j == 3 { clip_from_camera[i][3] } else { 0.0 };
                    }
                }
                let height_m = cam.pose.camera_from_world_point([0.0; 3])[2]
                    .abs()
                    .max(NEAR_M);
                let m_per_px = height_m / cam.intrinsics.fx_px;
                Projection {
                    world_width_px: pin.width_px,
                    world_height_px: pin.height_px,
                    clip_from_world: columns(m),
                    m_per_px,
                    m_per_world_px: m_per_px / CAMERA_SUPERSAMPLE,
                    camera: Some((cam, pin)),
                    top: None,
                    width_px: w,
                    height_px: h,
                }
            }
        }
    }

    /// The per-frame world layer, drawn straight into the output: the top view's matrix, or
    /// the camera with distortion applied per vertex.
    #[must_use]
    pub fn world_uniform(&self) -> ViewUniform {
        let Some((cam, pin)) = &self.camera else {
            return ViewUniform {
                clip_from_layer: self.clip_from_world,
                px_size: self.m_per_px as f32,
                ..ViewUniform::default()
            };
        };
        let r = cam.pose.camera_from_world;
        let c = cam.pose.position_m;
        let t: [f64; 3] =
            std::array::from_fn(|i| -(r[i][0] * c[0] + r[i][1] * c[1] + r[i][2] * c[2]));
        let i = &cam.intrinsics;
        let d = &cam.distortion;
        ViewUniform {
            camera_from_world: columns([
                [r[0][0], r[0][1], r[0][2], t[0]],
                [r[1][0], r[1][1], r[1][2], t[1]],
                [r[2][0], r[2][1], r[2][2], t[2]],
                [0.0, 0.0, 0.0, 1.0],
            ]),
            intrinsics: [i.fx_px, i.fy_px, i.cx_px, i.cy_px].map(|v| v as f32),
            dist: [d.k1, d.k2, d.p1, d.p2].map(|v| v as f32),
            extra: [
                d.k3,
                f64::from(self.width_px),
                f64::from(self.height_px),
                NEAR_M,
            ]
            .map(|v| v as f32),
            px_size: self.m_per_px as f32,
            mode: 1,
            r2_max: (2.25 * pin.r2_max) as f32,
            ..ViewUniform::default()
        }
    }

    /// The static layer's target: the output for the top view, the supersampled pinhole image
    /// for the camera.
    #[must_use]
    pub fn background_uniform(&self) -> ViewUniform {
        ViewUniform {
            clip_from_layer: self.clip_from_world,
            px_size: self.m_per_world_px as f32,
            ..ViewUniform::default()
        }
    }

    /// World point -> output pixel (OpenCV convention); `None` if not visible.
    #[must_use]
    pub fn world_to_pixel(&self, p_m: [f64; 3]) -> Option<[f64; 2]> {
        if let Some(top) = &self.top {
            return Some(top.world_to_pixel([p_m[0], p_m[1]], self.width_px, self.height_px));
        }
        self.camera.as_ref().and_then(|(cam, _)| cam.project(p_m))
    }

    /// For each output pixel, the pinhole texture coordinate its ray hits (RG f32 pairs,
    /// rows top first); (-1, -1) where the distortion cannot be inverted.
    #[must_use]
    pub fn undistort_lut(&self) -> Vec<[f32; 2]> {
        let Some((cam, pin)) = &self.camera else {
            return Vec::new();
        };
        let i = &cam.intrinsics;
        let mut out = Vec::with_capacity((self.width_px * self.height_px) as usize);
        for v in 0..self.height_px {
            for u in 0..self.width_px {
                let xd = (f64::from(u) - i.cx_px) / i.fx_px;
                let yd = (f64::from(v) - i.cy_px) / i.fy_px;
                out.push(match cam.distortion.undistort([xd, yd]) {
                    Some([x, y]) => [
                        ((pin.fx_px * x + pin.cx_px + 0.5) / f64::from(pin.width_px)) as f32,
                        ((pin.fy_px * y + pin.cy_px + 0.5) / f64::from(pin.height_px)) as f32,
                    ],
                    None => [-1.0, -1.0],
                });
            }
        }
        out
    }
}

/// The pinhole image that covers every output pixel's undistorted ray, with a margin, at
/// [`CAMERA_SUPERSAMPLE`] times the output's focal length.
fn pinhole_for(cam: &CameraModel) -> Pinhole {
    let i = &cam.intrinsics;
    let (w, h) = (f64::from(i.width_px), f64::from(i.height_px));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let steps = 64;
    let mut r2_max = 0.0f64;
    for k in 0..=steps {
        let t = f64::from(k) / f64::from(steps);
        for (u, v) in [
            (-0.5 + t * w, -0.5),
            (-0.5 + t * w, h - 0.5),
            (-0.5, -0.5 + t * h),
            (w - 0.5, -0.5 + t * h),
        ] {
            let xd = [(u - i.cx_px) / i.fx_px, (v - i.cy_px) / i.fy_px];
            let [x, y] = cam.distortion.undistort(xd).unwrap_or(xd);
            r2_max = r2_max.max(x * x + y * y);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    let s = CAMERA_SUPERSAMPLE;
    let (fx, fy) = (i.fx_px * s, i.fy_px * s);
    let margin_px = 4.0;
    let width_px = ((x1 - x0) * fx + 2.0 * margin_px)
        .ceil()
        .clamp(16.0, 16384.0) as u32;
    let height_px = ((y1 - y0) * fy + 2.0 * margin_px)
        .ceil()
        .clamp(16.0, 16384.0) as u32;
    Pinhole {
        width_px,
        height_px,
        fx_px: fx,
        fy_px: fy,
        cx_px: margin_px - x0 * fx - 0.5,
        cy_px: margin_px - y0 * fy - 0.5,
        r2_max,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn apply(m: &Mat4, p: [f64; 3]) -> [f64; 2] {
        let v = [p[0], p[1], p[2], 1.0];
        let r: [f64; 4] = std::array::from_fn(|i| (0..4).map(|j| f64::from(m[j][i]) * v[j]).sum());
        [r[0] / r[3], r[1] / r[3]]
    }

    #[test]
    fn pinhole_matrix_agrees_with_the_camera_model() {
        let opts = RenderOptions::new(1280, 720, View::camera());
        let proj = Projection::new(&opts);
        let (cam, pin) = proj.camera.unwrap();
        for p in [[0.3, -0.2, 0.0], [-1.5, 0.9, 0.05], [1.0, 1.0, 0.0]] {
            let ndc = apply(&proj.clip_from_world, p);
            // Pinhole pixel (OpenCV convention) from NDC.
            let u = (ndc[0] + 1.0) * 0.5 * f64::from(pin.width_px) - 0.5;
            let v = (1.0 - ndc[1]) * 0.5 * f64::from(pin.height_px) - 0.5;
            let pc = cam.pose.camera_from_world_point(p);
            let (x, y) = (pc[0] / pc[2], pc[1] / pc[2]);
            assert!(
                (u - (pin.fx_px * x + pin.cx_px)).abs() < 2e-3
                    && (v - (pin.fy_px * y + pin.cy_px)).abs() < 2e-3
            );
            assert!(
                u > 0.0 && v > 0.0 && u < f64::from(pin.width_px) && v < f64::from(pin.height_px)
            );
        }
    }

    #[test]
    fn top_matrix_agrees_with_world_to_pixel() {
        let opts = RenderOptions::default();
        let proj = Projection::new(&opts);
        let p = [1.2, -0.7, 0.0];
        let ndc = apply(&proj.clip_from_world, p);
        let u = (ndc[0] + 1.0) * 640.0 - 0.5;
        let v = (1.0 - ndc[1]) * 360.0 - 0.5;
        let want = proj.world_to_pixel(p).unwrap();
        assert!((u - want[0]).abs() < 1e-3 && (v - want[1]).abs() < 1e-3);
        let px = apply(&clip_from_pixel(1280, 720), [want[0], want[1], 0.0]);
        assert!((px[0] - ndc[0]).abs() < 1e-5 && (px[1] - ndc[1]).abs() < 1e-5);
    }
}
