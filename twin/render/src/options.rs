//! How to draw: image size, view (top or camera) and overlay switches.

use crate::camera::CameraModel;
use crate::error::{RenderError, Result};
use crate::scene::RectM;

/// An orthographic view from straight above: world +x to the right, world +y up, the
/// rectangle `fit_m` centred and scaled uniformly to fit the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TopView {
    pub fit_m: RectM,
}

impl TopView {
    /// The Robotarium arena plus a 0.08 m margin (shows the walls).
    pub const ROBOTARIUM: TopView = TopView {
        fit_m: RectM {
            x_min_m: -1.68,
            x_max_m: 1.68,
            y_min_m: -1.08,
            y_max_m: 1.08,
        },
    };

    /// Pixels per metre at `width_px x height_px`.
    #[must_use]
    pub fn pixels_per_m(&self, width_px: u32, height_px: u32) -> f64 {
        (f64::from(width_px) / self.fit_m.width_m())
            .min(f64::from(height_px) / self.fit_m.height_m())
    }

    /// World point -> pixel `(u, v)`, OpenCV convention ((0, 0) is the centre of the
    /// top-left pixel, v down).
    #[must_use]
    pub fn world_to_pixel(&self, p_m: [f64; 2], width_px: u32, height_px: u32) -> [f64; 2] {
        let ppm = self.pixels_per_m(width_px, height_px);
        let [xc, yc] = self.fit_m.centre_m();
        [
            (p_m[0] - xc) * ppm + 0.5 * f64::from(width_px) - 0.5,
            -(p_m[1] - yc) * ppm + 0.5 * f64::from(height_px) - 0.5,
        ]
    }
}

impl Default for TopView {
    fn default() -> Self {
        TopView::ROBOTARIUM
    }
}

/// Which picture to make.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// Orthographic, from straight above; no distortion.
    Top(TopView),
    /// The overhead camera with its intrinsics and lens distortion, rescaled to the image
    /// size (see [`CameraModel::scaled_to`]).
    Camera(CameraModel),
}

impl View {
    /// [`TopView::ROBOTARIUM`].
    #[must_use]
    pub fn top() -> View {
        View::Top(TopView::ROBOTARIUM)
    }

    /// [`CameraModel::robotarium`].
    #[must_use]
    pub fn camera() -> View {
        View::Camera(CameraModel::robotarium())
    }
}

/// Overlay switches. [`Overlays::default`] is what a user's video shows; use
/// [`Overlays::none`] for frames that feed a tracker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Overlays {
    pub trails: bool,
    /// A circle of each robot's safety radius.
    pub safety_radius: bool,
    /// An orange halo while the safety filter changes the robot's command.
    pub barrier_active: bool,
    /// A red flash around robots in contact and at contact points.
    pub contacts: bool,
    /// Robot id labels.
    pub ids: bool,
    /// The run time in the top-left corner.
    pub time: bool,
}

impl Overlays {
    #[must_use]
    pub const fn none() -> Overlays {
        Overlays {
            trails: false,
            safety_radius: false,
            barrier_active: false,
            contacts: false,
            ids: false,
            time: false,
        }
    }

    #[must_use]
    pub const fn all() -> Overlays {
        Overlays {
            trails: true,
            safety_radius: true,
            barrier_active: true,
            contacts: true,
            ids: true,
            time: true,
        }
    }
}

impl Default for Overlays {
    /// Trails, barrier and contact highlights, ids and time; no safety circles.
    fn default() -> Self {
        Overlays {
            safety_radius: false,
            ..Overlays::all()
        }
    }
}

/// Smallest and largest accepted image side.
pub const MIN_SIDE_PX: u32 = 16;
pub const MAX_SIDE_PX: u32 = 8192;

/// Everything about how frames are drawn; validated once by the renderer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    pub width_px: u32,
    pub height_px: u32,
    pub view: View,
    pub overlays: Overlays,
}

impl RenderOptions {
    /// 1280 x 720 top view with the default overlays.
    #[must_use]
    pub fn new(width_px: u32, height_px: u32, view: View) -> RenderOptions {
        RenderOptions {
            width_px,
            height_px,
            view,
            overlays: Overlays::default(),
        }
    }

    #[must_use]
    pub fn with_overlays(self, overlays: Overlays) -> RenderOptions {
        RenderOptions { overlays, ..self }
    }

    /// Checks sizes and the view; returns the first problem.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [("width_px", self.width_px), ("height_px", self.height_px)] {
            if !(MIN_SIDE_PX..=MAX_SIDE_PX).contains(&v) {
                return Err(RenderError::InvalidOption {
                    field,
                    reason: format!("{v} is outside {MIN_SIDE_PX}..={MAX_SIDE_PX}"),
                });
            }
        }
        match &self.view {
            View::Top(top) if !top.fit_m.is_valid() => Err(RenderError::InvalidOption {
                field: "view.fit_m",
                reason: format!("{:?} is empty or not finite", top.fit_m),
            }),
            View::Top(_) => Ok(()),
            View::Camera(cam) => cam.validate(),
        }
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions::new(1280, 720, View::top())
    }
}
