//! Camera frames made by OpenCV alone, independently of twin-render: the markers are
//! OpenCV's own images (`aruco::draw_marker`), placed in 3D (robots' markers at the
//! marker height, the reference markers on the floor) and projected through the
//! testbed's published camera model with `calib3d::project_points` for a camera that is
//! off-centre, yawed and tilted; blur and noise are OpenCV's (`gaussian_blur`, `randn`
//! with a fixed seed).
//!
//! How a marker reaches the frame: its image (16 px a cell, with a one-cell white margin,
//! the paper it is printed on) is warped with `warp_perspective` by the homography that
//! takes its four corners to their *distorted* projections. Distortion bends straight
//! lines, so inside the marker that homography is not exact: [`Generated::warp_error_px`]
//! is its largest deviation from `project_points` over the 7 x 7 cell corners of every
//! marker (about a thousandth of a pixel for 11 px markers; the tests check it). Each
//! object is drawn 8 x 8 supersampled in linear light into a patch of the frame, then
//! area-averaged back (`resize`, `INTER_AREA`: the pixel's integral, as a sensor takes it),
//! and the frame is encoded as 8-bit sRGB. Robots are dark discs (their top at the marker
//! height, their sides down to the floor) carrying the marker sticker; the floor is plain
//! grey under a mild vignette.
//!
//! Truth follows the testbed's heading convention (ROBOTARIUM.md section 4): with the
//! marker's corners c0..c3 in OpenCV's order (top-left, top-right, bottom-right,
//! bottom-left as printed) in arena coordinates, position = their mean and
//! heading = atan2 of (c1 + c2 - c0 - c3) / 2.

use opencv::core::{self, Mat, Point, Point2d, Point3d, Rect, Scalar, Size, Vector};
use opencv::prelude::*;
use opencv::{aruco, calib3d, imgproc};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The published 1280 x 720 calibration (ROBOTARIUM.md section 4).
pub const FX: f64 = 975.356025;
pub const FY: f64 = 975.110604;
pub const CX: f64 = 608.861038;
pub const CY: f64 = 368.761697;
pub const DISTORTION: [f64; 5] = [0.035122, -0.037097, -0.001608, -0.005216, 0.0];
pub const WIDTH: i32 = 1280;
pub const HEIGHT: i32 = 720;
/// Robot marker side (6 cells with the black border), metres.
pub const MARKER_SIDE_M: f64 = 0.036;
/// The marker height the tracker is configured with.
pub const MARKER_HEIGHT_M: f64 = 0.06;
const ROBOT_DIAMETER_M: f64 = 0.11;
/// Source pixels per marker cell.
const CELL_PX: i32 = 16;
/// Supersampling per axis.
const SS: i32 = 8;
/// Linear reflectances (times the light).
const PAPER: f64 = 0.85;
const INK: f64 = 0.04;
const FLOOR: f64 = 0.32;

/// Where the camera is: centre in the arena frame and its rotation (OpenCV's rvec, tvec).
#[derive(Debug, Clone)]
pub struct Camera {
    pub centre_m: [f64; 3],
    pub rvec: Mat,
    pub tvec: Mat,
}

impl Camera {
    /// Looking down from `centre_m` (image right = +x, image up = +y), then yawed by
    /// `yaw_deg` about the vertical and tilted by `tilt_deg` about the horizontal axis at
    /// `tilt_axis_deg` from +x (rotations of the camera in the arena frame).
    pub fn new(centre_m: [f64; 3], yaw_deg: f64, tilt_deg: f64, tilt_axis_deg: f64) -> Camera {
        let rot = |v: [f64; 3]| -> [[f64; 3]; 3] {
            let mut m = Mat::default();
            calib3d::rodrigues_def(&Mat::from_slice(&v).unwrap(), &mut m).unwrap();
            std::array::from_fn(|r| {
                std::array::from_fn(|c| *m.at_2d::<f64>(r as i32, c as i32).unwrap())
            })
        };
        let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| -> [[f64; 3]; 3] {
            std::array::from_fn(|r| {
                std::array::from_fn(|c| (0..3).map(|k| a[r][k] * b[k][c]).sum())
            })
        };
        let (a, t) = (tilt_axis_deg.to_radians(), tilt_deg.to_radians());
        // World rotation of the camera body, applied to the straight-down camera whose
        // axes (rows of camera_from_world) are x = +x, y = -y, z = -z.
        let body = mul(
            rot([t * a.cos(), t * a.sin(), 0.0]),
            rot([0.0, 0.0, yaw_deg.to_radians()]),
        );
        let body_t: [[f64; 3]; 3] = std::array::from_fn(|r| std::array::from_fn(|c| body[c][r]));
        let down = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        let r = mul(down, body_t);
        let mut rvec = Mat::default();
        calib3d::rodrigues_def(&Mat::from_slice_2d(&r).unwrap(), &mut rvec).unwrap();
        let t: [f64; 3] =
            std::array::from_fn(|i| -(0..3).map(|k| r[i][k] * centre_m[k]).sum::<f64>());
        Camera {
            centre_m,
            rvec,
            tvec: Mat::from_slice(&t).unwrap().try_clone().unwrap(),
        }
    }

    /// The camera of these tests: 3.2 m up, 7 cm right of and 4 cm below the arena's
    /// centre, yawed 1.2 degrees and tilted 0.9 degrees.
    pub fn off_centre() -> Camera {
        Camera::new([0.07, -0.04, 3.2], 1.2, 0.9, 35.0)
    }

    /// Points in the arena frame -> distorted pixels (`project_points` with the published
    /// intrinsics and distortion).
    pub fn project(&self, pts: &[[f64; 3]]) -> Vec<[f64; 2]> {
        let obj: Vector<Point3d> = pts.iter().map(|p| Point3d::new(p[0], p[1], p[2])).collect();
        let k = Mat::from_slice_2d(&[[FX, 0.0, CX], [0.0, FY, CY], [0.0, 0.0, 1.0]]).unwrap();
        let dist = Mat::from_slice(&DISTORTION).unwrap();
        let mut img = Vector::<Point2d>::new();
        calib3d::project_points_def(&obj, &self.rvec, &self.tvec, &k, &dist, &mut img).unwrap();
        img.iter().map(|p| [p.x, p.y]).collect()
    }
}

/// A marker in the arena: `id`, centre, the world direction of its printed right-hand
/// edge (`right_rad`: the robot's heading under the testbed's convention), height.
#[derive(Debug, Clone, Copy)]
pub struct Placed {
    pub id: u32,
    pub centre_m: [f64; 2],
    pub right_rad: f64,
    pub z_m: f64,
}

impl Placed {
    /// Marker-image point `(a, b)` (side units from the printed top-left, a right, b down)
    /// in the arena frame.
    pub fn world(&self, a: f64, b: f64) -> [f64; 3] {
        let (s, c) = self.right_rad.sin_cos();
        let (right, up) = ([c, s], [-s, c]);
        let (da, db) = ((a - 0.5) * MARKER_SIDE_M, (0.5 - b) * MARKER_SIDE_M);
        [
            self.centre_m[0] + da * right[0] + db * up[0],
            self.centre_m[1] + da * right[1] + db * up[1],
            self.z_m,
        ]
    }

    /// Corners c0..c3 (OpenCV's order) in the arena frame.
    pub fn corners_m(&self) -> [[f64; 3]; 4] {
        [
            self.world(0.0, 0.0),
            self.world(1.0, 0.0),
            self.world(1.0, 1.0),
            self.world(0.0, 1.0),
        ]
    }
}

/// One robot's truth under the testbed's convention.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    pub id: u32,
    pub x_m: f64,
    pub y_m: f64,
    pub theta_rad: f64,
}

impl Truth {
    /// Position = mean of the corners, heading = atan2 of (c1 + c2 - c0 - c3) / 2.
    pub fn of(m: &Placed) -> Truth {
        let c = m.corners_m();
        let mean = |k: usize| 0.25 * (c[0][k] + c[1][k] + c[2][k] + c[3][k]);
        let fwd = |k: usize| 0.5 * (c[1][k] + c[2][k] - c[0][k] - c[3][k]);
        Truth {
            id: m.id,
            x_m: mean(0),
            y_m: mean(1),
            theta_rad: fwd(1).atan2(fwd(0)),
        }
    }
}

/// `n` robots with distinct DICT_4X4_50 ids below 47 at random poses, the first four near
/// the arena's corners (centres 7 cm from both walls), clear of each other and of the
/// reference markers.
pub fn random_robots(n: usize, seed: u64) -> Vec<Placed> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ids: Vec<u32> = (0..47).collect();
    for i in (1..ids.len()).rev() {
        ids.swap(i, rng.random_range(0..=i));
    }
    let corners = [[-1.53, -0.93], [1.53, -0.93], [1.53, 0.93], [-1.53, 0.93]];
    let refs = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    let mut out: Vec<Placed> = Vec::new();
    while out.len() < n {
        let i = out.len();
        let xy: [f64; 2] = if i < 4 {
            corners[i]
        } else {
            [rng.random_range(-1.5..1.5), rng.random_range(-0.9..0.9)]
        };
        let clear = out
            .iter()
            .all(|r| (r.centre_m[0] - xy[0]).hypot(r.centre_m[1] - xy[1]) > 0.13)
            && refs
                .iter()
                .all(|c| (c[0] - xy[0]).hypot(c[1] - xy[1]) > 0.1);
        if clear {
            out.push(Placed {
                id: ids[i],
                centre_m: xy,
                right_rad: rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
                z_m: MARKER_HEIGHT_M,
            });
        }
    }
    out
}

/// The reference markers 47-50 on the floor, printed upright (their top towards +y).
pub fn reference_markers() -> Vec<Placed> {
    [
        (47, [-1.0, -1.0]),
        (48, [1.0, -1.0]),
        (49, [1.0, 1.0]),
        (50, [-1.0, 1.0]),
    ]
    .into_iter()
    .map(|(id, centre_m)| Placed {
        id,
        centre_m,
        right_rad: 0.0,
        z_m: 0.0,
    })
    .collect()
}

/// A generated frame and how exact its warps were.
pub struct Generated {
    /// 8-bit BGR, as a camera gives it.
    pub image: Mat,
    pub truth: Vec<Truth>,
    /// Largest deviation of a marker's warp from `project_points` (7 x 7 cell corners).
    pub warp_error_px: f64,
}

/// Where the blur is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlurIn {
    /// In linear light, before the frame is encoded: what a lens does.
    Light,
    /// On the encoded 8-bit frame (a filter applied to a finished image).
    CodeValues,
}

/// Draws `robots` and the reference markers seen by `cam`, blurs by `blur_px` (0: none)
/// and adds Gaussian noise of `noise` grey levels to the encoded frame (0: none; OpenCV's
/// `randn`, seeded by `seed`).
pub fn frame(
    cam: &Camera,
    robots: &[Placed],
    blur_px: f64,
    blur_in: BlurIn,
    noise: f64,
    seed: u64,
) -> Generated {
    let mut lin =
        Mat::new_rows_cols_with_default(HEIGHT, WIDTH, core::CV_32FC1, Scalar::all(FLOOR)).unwrap();
    let mut warp_error_px: f64 = 0.0;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    for m in reference_markers() {
        warp_error_px = warp_error_px.max(draw_object(&mut lin, cam, &m, None));
    }
    for m in robots {
        let body = rng.random_range(0.03..0.25);
        warp_error_px = warp_error_px.max(draw_object(&mut lin, cam, m, Some(body)));
    }
    // Vignette: 18 % darker in the frame's corners.
    let r2max = CX * CX + CY * CY;
    for v in 0..HEIGHT {
        let row = lin.at_row_mut::<f32>(v).unwrap();
        for (u, px) in row.iter_mut().enumerate() {
            let r2 = (u as f64 - CX).powi(2) + (f64::from(v) - CY).powi(2);
            *px *= (1.0 - 0.18 * r2 / r2max) as f32;
        }
    }
    let gauss = |m: &Mat| {
        let mut out = Mat::default();
        imgproc::gaussian_blur(
            m,
            &mut out,
            Size::new(0, 0),
            blur_px,
            blur_px,
            core::BORDER_REPLICATE,
        )
        .unwrap();
        out
    };
    if blur_px > 0.0 && blur_in == BlurIn::Light {
        lin = gauss(&lin);
    }
    let mut grey =
        Mat::new_rows_cols_with_default(HEIGHT, WIDTH, core::CV_8UC1, Scalar::all(0.0)).unwrap();
    for v in 0..HEIGHT {
        let src = lin.at_row::<f32>(v).unwrap();
        let dst = grey.at_row_mut::<u8>(v).unwrap();
        for (d, s) in dst.iter_mut().zip(src) {
            *d = srgb_code(f64::from(*s));
        }
    }
    if blur_px > 0.0 && blur_in == BlurIn::CodeValues {
        grey = gauss(&grey);
    }
    if noise > 0.0 {
        core::set_rng_seed(seed as i32).unwrap();
        let mut n =
            Mat::new_rows_cols_with_default(HEIGHT, WIDTH, core::CV_32FC1, Scalar::all(0.0))
                .unwrap();
        core::randn(&mut n, &Scalar::all(0.0), &Scalar::all(noise)).unwrap();
        let mut g = Mat::default();
        grey.convert_to(&mut g, core::CV_32F, 1.0, 0.0).unwrap();
        let mut sum = Mat::default();
        core::add(&g, &n, &mut sum, &core::no_array(), -1).unwrap();
        sum.convert_to(&mut grey, core::CV_8U, 1.0, 0.0).unwrap(); // rounds, saturates
    }
    let mut image = Mat::default();
    imgproc::cvt_color_def(&grey, &mut image, imgproc::COLOR_GRAY2BGR).unwrap();
    Generated {
        image,
        truth: robots.iter().map(Truth::of).collect(),
        warp_error_px,
    }
}

fn srgb_code(lin: f64) -> u8 {
    let l = lin.clamp(0.0, 1.0);
    let s = if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (255.0 * s).round() as u8
}

/// The marker's sticker: OpenCV's marker image with a one-cell white margin, in linear
/// reflectance (f32), and an all-ones alpha of the same size.
fn sticker(id: u32) -> (Mat, Mat) {
    let name = if id < 50 {
        aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_50
    } else {
        aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_100
    };
    let dict = aruco::get_predefined_dictionary(name).unwrap();
    let mut marker = Mat::default();
    aruco::draw_marker(&dict, id as i32, 6 * CELL_PX, &mut marker, 1).unwrap();
    let mut paper = Mat::default();
    core::copy_make_border(
        &marker,
        &mut paper,
        CELL_PX,
        CELL_PX,
        CELL_PX,
        CELL_PX,
        core::BORDER_CONSTANT,
        Scalar::all(255.0),
    )
    .unwrap();
    let mut lin = Mat::default();
    paper
        .convert_to(&mut lin, core::CV_32F, (PAPER - INK) / 255.0, INK)
        .unwrap();
    let alpha = Mat::new_rows_cols_with_default(
        paper.rows(),
        paper.cols(),
        core::CV_32FC1,
        Scalar::all(1.0),
    )
    .unwrap();
    (lin, alpha)
}

/// Draws one marker (on a robot body of reflectance `body` when given) into `lin`;
/// returns the warp's largest deviation from `project_points`, pixels.
fn draw_object(lin: &mut Mat, cam: &Camera, m: &Placed, body: Option<f64>) -> f64 {
    // The body: top disc at the marker height, bottom disc on the floor.
    let mut outline: Vec<[f64; 3]> = Vec::new();
    if body.is_some() {
        let r = 0.5 * ROBOT_DIAMETER_M;
        for k in 0..48 {
            let a = f64::from(k) / 48.0 * std::f64::consts::TAU;
            let (x, y) = (m.centre_m[0] + r * a.cos(), m.centre_m[1] + r * a.sin());
            outline.push([x, y, m.z_m]);
            outline.push([x, y, 0.0]);
        }
    }
    // The sticker's corners (margin included) and the marker's 7 x 7 cell corners.
    let margin = 1.0 / 6.0;
    let sticker_corners = [
        m.world(-margin, -margin),
        m.world(1.0 + margin, -margin),
        m.world(1.0 + margin, 1.0 + margin),
        m.world(-margin, 1.0 + margin),
    ];
    let grid: Vec<[f64; 3]> = (0..7)
        .flat_map(|j| (0..7).map(move |i| (i, j)))
        .map(|(i, j)| m.world(f64::from(i) / 6.0, f64::from(j) / 6.0))
        .collect();
    let mut pts = outline.clone();
    pts.extend(sticker_corners);
    pts.extend(&grid);
    let px = cam.project(&pts);
    let (body_px, rest) = px.split_at(outline.len());
    let (sticker_px, grid_px) = rest.split_at(4);

    // The patch of the frame these cover, 2 px margin.
    let lo = |k: usize| px.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| px.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
    let x0 = ((lo(0) - 2.0).floor() as i32).max(0);
    let y0 = ((lo(1) - 2.0).floor() as i32).max(0);
    let x1 = ((hi(0) + 3.0).ceil() as i32).min(WIDTH);
    let y1 = ((hi(1) + 3.0).ceil() as i32).min(HEIGHT);
    let roi = Rect::new(x0, y0, x1 - x0, y1 - y0);
    // Frame pixel (u, v) (centres at integers) -> supersampled patch coordinates.
    let sup = |p: [f64; 2]| {
        [
            (p[0] - f64::from(x0) + 0.5) * f64::from(SS) - 0.5,
            (p[1] - f64::from(y0) + 0.5) * f64::from(SS) - 0.5,
        ]
    };
    let size = Size::new(roi.width * SS, roi.height * SS);
    let mut patch = Mat::default();
    imgproc::resize(
        &Mat::roi(lin, roi).unwrap(),
        &mut patch,
        size,
        0.0,
        0.0,
        imgproc::INTER_NEAREST,
    )
    .unwrap();

    if let Some(b) = body {
        let shift = 8;
        let pts: Vector<Point> = body_px
            .iter()
            .map(|p| {
                let s = sup(*p);
                Point::new(
                    (s[0] * f64::from(1 << shift)).round() as i32,
                    (s[1] * f64::from(1 << shift)).round() as i32,
                )
            })
            .collect();
        let mut hull = Vector::<Point>::new();
        imgproc::convex_hull(&pts, &mut hull, false, true).unwrap();
        imgproc::fill_convex_poly(&mut patch, &hull, Scalar::all(b), imgproc::LINE_8, shift)
            .unwrap();
    }

    // The sticker: warped by the homography that takes its corners to their distorted
    // projections.
    let (colour, alpha) = sticker(m.id);
    let n = f64::from(colour.cols());
    let src: Vector<Point2d> = [
        [-0.5, -0.5],
        [n - 0.5, -0.5],
        [n - 0.5, n - 0.5],
        [-0.5, n - 0.5],
    ]
    .iter()
    .map(|p| Point2d::new(p[0], p[1]))
    .collect();
    let dst: Vector<Point2d> = sticker_px
        .iter()
        .map(|p| {
            let s = sup(*p);
            Point2d::new(s[0], s[1])
        })
        .collect();
    let h = calib3d::find_homography(&src, &dst, &mut Mat::default(), 0, 3.0).unwrap();
    let warp = |img: &Mat| {
        let mut out = Mat::default();
        imgproc::warp_perspective(
            img,
            &mut out,
            &h,
            size,
            imgproc::INTER_LINEAR,
            core::BORDER_CONSTANT,
            Scalar::all(0.0),
        )
        .unwrap();
        out
    };
    let (wc, wa) = (warp(&colour), warp(&alpha));
    {
        let p = patch.data_typed_mut::<f32>().unwrap();
        let (c, a) = (
            wc.data_typed::<f32>().unwrap(),
            wa.data_typed::<f32>().unwrap(),
        );
        for ((p, c), a) in p.iter_mut().zip(c).zip(a) {
            *p = *p * (1.0 - a) + c;
        }
    }
    let mut back = Mat::default();
    imgproc::resize(
        &patch,
        &mut back,
        Size::new(roi.width, roi.height),
        0.0,
        0.0,
        imgproc::INTER_AREA,
    )
    .unwrap();
    back.copy_to(&mut Mat::roi_mut(lin, roi).unwrap()).unwrap();

    // How far the homography is from the lens model inside the marker.
    let hm: [[f64; 3]; 3] = std::array::from_fn(|r| {
        std::array::from_fn(|c| *h.at_2d::<f64>(r as i32, c as i32).unwrap())
    });
    let mut worst: f64 = 0.0;
    for (k, want) in grid_px.iter().enumerate() {
        let (i, j) = ((k % 7) as f64, (k / 7) as f64);
        // Source coordinates of cell corner (i, j): one cell of margin, CELL_PX a cell.
        let cell = f64::from(CELL_PX);
        let s = [cell * (i + 1.0) - 0.5, cell * (j + 1.0) - 0.5];
        let w = hm[2][0] * s[0] + hm[2][1] * s[1] + hm[2][2];
        let got = [
            (hm[0][0] * s[0] + hm[0][1] * s[1] + hm[0][2]) / w,
            (hm[1][0] * s[0] + hm[1][1] * s[1] + hm[1][2]) / w,
        ];
        let want = sup(*want);
        let d = (got[0] - want[0]).hypot(got[1] - want[1]) / f64::from(SS);
        worst = worst.max(d);
    }
    worst
}
