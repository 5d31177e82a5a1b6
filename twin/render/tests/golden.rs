//! Image golden tests on whatever adapter is present (lavapipe here): each view and overlay
//! set against a PNG in tests/golden/, within a tolerance (see `common::check_golden`).
//! Re-bless with `TWIN_RENDER_BLESS=1 cargo test --release -p twin-render --test golden`.

mod common;

use twin_render::{CameraModel, CameraPose, Overlays, RenderOptions, Renderer, View};

#[test]
fn top_view_all_overlays_1280x720() {
    let opts = RenderOptions::new(1280, 720, View::top()).with_overlays(Overlays::all());
    let mut r = Renderer::new(&common::busy_scene(), &opts).unwrap();
    let img = r.render(&common::busy_frame()).unwrap();
    common::check_golden("top_all_overlays_1280x720", &img);
}

#[test]
fn camera_view_no_overlays_1280x720() {
    let opts = RenderOptions::new(1280, 720, View::camera()).with_overlays(Overlays::none());
    let mut r = Renderer::new(&common::busy_scene(), &opts).unwrap();
    let img = r.render(&common::busy_frame()).unwrap();
    common::check_golden("camera_no_overlays_1280x720", &img);
}

#[test]
fn tilted_camera_with_robot_height_640x360() {
    let mut cam = CameraModel::robotarium();
    cam.pose = CameraPose::look_at([0.4, -2.2, 2.4], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]).unwrap();
    let opts = RenderOptions::new(640, 360, View::Camera(cam));
    let mut scene = common::busy_scene();
    scene.robot_height_m = 0.06;
    let mut r = Renderer::new(&scene, &opts).unwrap();
    let img = r.render(&common::busy_frame()).unwrap();
    common::check_golden("tilted_camera_default_overlays_640x360", &img);
}
