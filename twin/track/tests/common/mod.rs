//! Shared by the tracking tests: the testbed camera, robots at random poses (corners
//! included), image noise and blur, error statistics; `opencv_frames`: frames made by
//! OpenCV alone.

#![allow(dead_code)]

pub mod opencv_frames;

use opencv::core::{self, Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use twin_control::wrap_angle;
use twin_render::{CameraModel, FrameState, Pose2, RobotState, SceneStatic};
use twin_track::{Frame, RenderedCamera, TrackedFrame, Tracker, config_for_scene};

/// Height of a GRITSBot X's top (its marker) above the floor in these tests, metres.
pub const ROBOT_TOP_M: f64 = 0.06;

/// The Robotarium scene with robots `ROBOT_TOP_M` tall.
pub fn scene() -> SceneStatic {
    SceneStatic {
        robot_height_m: ROBOT_TOP_M,
        ..SceneStatic::robotarium()
    }
}

/// The published calibration, 3 m above the arena centre (the renderer's default: the
/// arena fills the 1280 x 720 frame as on the testbed).
pub fn camera() -> CameraModel {
    CameraModel::robotarium()
}

/// `n` robots (ids 0..n) at random non-overlapping poses inside the arena, the first four
/// in its four corners (centres 6 cm from both walls), none over a reference marker.
pub fn random_robots(n: u32, seed: u64) -> Vec<RobotState> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let refs = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    let mut out: Vec<RobotState> = Vec::new();
    let corners = [[-1.54, -0.94], [1.54, -0.94], [1.54, 0.94], [-1.54, 0.94]];
    while out.len() < n as usize {
        let i = out.len();
        let xy = if i < 4 {
            corners[i]
        } else {
            [rng.random_range(-1.54..1.54), rng.random_range(-0.94..0.94)]
        };
        let clear_of_robots = out
            .iter()
            .all(|r| (r.pose.x_m - xy[0]).hypot(r.pose.y_m - xy[1]) > 0.13);
        let clear_of_refs = refs
            .iter()
            .all(|c| (c[0] - xy[0]).hypot(c[1] - xy[1]) > 0.1);
        if clear_of_robots && clear_of_refs {
            let theta = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            out.push(RobotState::new(i as u32, Pose2::new(xy[0], xy[1], theta)));
        }
    }
    out
}

/// Gaussian pixel noise of `std` code values (clamped to 0..=255), seeded.
pub fn add_noise(frame: &mut Frame, std: f64, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, std).unwrap();
    let bytes = frame.image.data_bytes_mut().unwrap();
    for b in bytes.iter_mut() {
        let v = f64::from(*b) + normal.sample(&mut rng);
        *b = v.round().clamp(0.0, 255.0) as u8;
    }
}

/// Gaussian blur of `sigma_px`.
pub fn blur(frame: &mut Frame, sigma_px: f64) {
    let mut out = Mat::default();
    imgproc::gaussian_blur(
        &frame.image,
        &mut out,
        Size::new(0, 0),
        sigma_px,
        sigma_px,
        core::BORDER_REPLICATE,
    )
    .unwrap();
    frame.image = out;
}

/// Errors of one frame's poses against the truth.
#[derive(Debug, Default, Clone)]
pub struct Errors {
    pub expected: usize,
    pub found: usize,
    pub position_m: Vec<f64>,
    pub heading_rad: Vec<f64>,
}

impl Errors {
    pub fn add(&mut self, truth: &[RobotState], tracked: &TrackedFrame) {
        self.expected += truth.len();
        for r in truth {
            if let Some(p) = tracked.pose(r.id) {
                self.found += 1;
                self.position_m
                    .push((p.x_m - r.pose.x_m).hypot(p.y_m - r.pose.y_m));
                self.heading_rad
                    .push(wrap_angle(p.theta_rad - r.pose.theta_rad).abs());
            }
        }
    }

    pub fn mean(v: &[f64]) -> f64 {
        v.iter().sum::<f64>() / v.len().max(1) as f64
    }

    pub fn max(v: &[f64]) -> f64 {
        v.iter().copied().fold(0.0, f64::max)
    }

    pub fn report(&self, label: &str) -> String {
        format!(
            "{label}: found {}/{}; position mean {:.3} mm max {:.3} mm; heading mean {:.3} deg max {:.3} deg",
            self.found,
            self.expected,
            1e3 * Errors::mean(&self.position_m),
            1e3 * Errors::max(&self.position_m),
            Errors::mean(&self.heading_rad).to_degrees(),
            Errors::max(&self.heading_rad).to_degrees(),
        )
    }
}

/// Renders `frames` sets of `robots` random robots, applies `degrade` to each frame,
/// tracks them, and returns the errors.
pub fn run_accuracy(
    frames: u32,
    robots: u32,
    seed: u64,
    mut degrade: impl FnMut(&mut Frame, u64),
) -> Errors {
    let scene = scene();
    let mut cam = RenderedCamera::new(&scene, camera(), 1280, 720).unwrap();
    let config = config_for_scene(&scene).with_robot_ids(0..robots);
    let mut tracker = Tracker::new(cam.calibration(), config).unwrap();
    let mut errors = Errors::default();
    for k in 0..frames {
        let truth = random_robots(robots, seed + u64::from(k));
        let state = FrameState {
            time_s: f64::from(k) / 30.0,
            robots: truth.clone(),
        };
        let mut frame = cam.render(&state, u64::from(k)).unwrap();
        degrade(&mut frame, seed + u64::from(k));
        let tracked = tracker.track(&frame).unwrap();
        errors.add(&truth, &tracked);
    }
    errors
}
