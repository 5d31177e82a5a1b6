//! Frames from the twin's overhead-camera view ([`twin_render`]): [`RenderedCamera`]
//! renders one [`FrameState`] at a time, [`RenderedSource`] plays a list of them as a
//! [`FrameSource`]. Overlays are off (a tracker sees what the testbed's camera sees).

use std::collections::VecDeque;

use twin_render::{CameraModel, FrameState, Overlays, RenderOptions, Renderer, SceneStatic, View};

use crate::calib::CameraCalibration;
use crate::config::{ReferenceMarker, TrackerConfig};
use crate::error::Result;
use crate::source::{Frame, FrameSource};

/// A renderer for the camera view of one scene.
pub struct RenderedCamera {
    renderer: Renderer,
    camera: CameraModel,
    size_px: [u32; 2],
}

impl RenderedCamera {
    /// A `width_px x height_px` camera view of `scene` through `camera`.
    pub fn new(
        scene: &SceneStatic,
        camera: CameraModel,
        width_px: u32,
        height_px: u32,
    ) -> Result<RenderedCamera> {
        let options = RenderOptions::new(width_px, height_px, View::Camera(camera))
            .with_overlays(Overlays::none());
        Ok(RenderedCamera {
            renderer: Renderer::new(scene, &options)?,
            camera,
            size_px: [width_px, height_px],
        })
    }

    /// Renders `state` as frame `index` (time stamp `state.time_s`).
    pub fn render(&mut self, state: &FrameState, index: u64) -> Result<Frame> {
        let img = self.renderer.render(state)?;
        Frame::from_rgba(index, state.time_s, img.width_px, img.height_px, &img.rgba)
    }

    /// The camera model at the calibration resolution.
    #[must_use]
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// The calibration a tracker needs for these frames (intrinsics rescaled to the
    /// rendered size, as the renderer does).
    #[must_use]
    pub fn calibration(&self) -> CameraCalibration {
        calibration_of(&self.camera.scaled_to(self.size_px[0], self.size_px[1]))
    }
}

/// The calibration file's view of a renderer camera model (plumb-bob, 5 coefficients).
#[must_use]
pub fn calibration_of(camera: &CameraModel) -> CameraCalibration {
    let i = &camera.intrinsics;
    let d = &camera.distortion;
    CameraCalibration {
        fx_px: i.fx_px,
        fy_px: i.fy_px,
        cx_px: i.cx_px,
        cy_px: i.cy_px,
        distortion: vec![d.k1, d.k2, d.p1, d.p2, d.k3],
        image_size_px: Some([i.width_px, i.height_px]),
    }
}

/// The tracker settings that match a rendered scene: its reference markers, marker side
/// and robot top height; robots in DICT_4X4_50, references in DICT_4X4_100.
#[must_use]
pub fn config_for_scene(scene: &SceneStatic) -> TrackerConfig {
    let mut config = TrackerConfig::robotarium(scene.robot_height_m);
    config.marker_side_m = scene.marker_side_m;
    config.reference_markers = scene
        .reference_markers
        .iter()
        .map(|m| ReferenceMarker {
            id: m.id,
            position_m: m.centre_m,
        })
        .collect();
    config
}

/// Rendered frames of a list of states, in order.
pub struct RenderedSource {
    camera: RenderedCamera,
    states: VecDeque<FrameState>,
    next_index: u64,
}

impl RenderedSource {
    #[must_use]
    pub fn new(camera: RenderedCamera, states: impl IntoIterator<Item = FrameState>) -> Self {
        RenderedSource {
            camera,
            states: states.into_iter().collect(),
            next_index: 0,
        }
    }

    /// Queues one more state.
    pub fn push(&mut self, state: FrameState) {
        self.states.push_back(state);
    }
}

impl FrameSource for RenderedSource {
    fn next_frame(&mut self) -> Result<Option<Frame>> {
        let Some(state) = self.states.pop_front() else {
            return Ok(None);
        };
        let frame = self.camera.render(&state, self.next_index)?;
        self.next_index += 1;
        Ok(Some(frame))
    }

    fn name(&self) -> &str {
        "rendered"
    }
}
