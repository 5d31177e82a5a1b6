//! Decodes the ArUco markers in rendered frames with a small independent decoder (sample
//! the 6x6 cells at the known pose, threshold, match DICT_4X4_100 in 4 rotations), so the
//! drawn bits and their orientation are what a tracker reads. The orientation is the
//! testbed's (ROBOTARIUM.md section 4): the robot faces the marker's right-hand edge as
//! printed, so the printed top edge faces a quarter turn counter-clockwise of the heading.

mod common;

use common::{Decoded, decode};
use twin_render::{
    CameraModel, Overlays, RectM, RenderOptions, Renderer, SceneStatic, TopView, View,
};

/// The printed top edge's world angle for a robot heading `theta_rad`, written out here
/// independently of the crate's `aruco::marker_up_rad`.
fn up_of_robot(theta_rad: f64) -> f64 {
    theta_rad + std::f64::consts::FRAC_PI_2
}

/// Marker-local (right, down) in side units -> world, for a marker whose top faces `up_rad`.
fn world_from_marker(centre: [f64; 2], up_rad: f64, side_m: f64, rd: [f64; 2]) -> [f64; 2] {
    let (s, c) = up_rad.sin_cos();
    // "up" is (c, s); "right" is up turned clockwise, (s, -c).
    let (right, down) = (rd[0] * side_m, rd[1] * side_m);
    [
        centre[0] + right * s - down * c,
        centre[1] - right * c - down * s,
    ]
}

/// The top view's pixel mapping, written out independently of the crate.
fn top_pixel(fit: &RectM, w: u32, h: u32, p: [f64; 2]) -> [f64; 2] {
    let ppm = (f64::from(w) / (fit.x_max_m - fit.x_min_m))
        .min(f64::from(h) / (fit.y_max_m - fit.y_min_m));
    let xc = 0.5 * (fit.x_min_m + fit.x_max_m);
    let yc = 0.5 * (fit.y_min_m + fit.y_max_m);
    [
        (p[0] - xc) * ppm + 0.5 * f64::from(w) - 0.5,
        -(p[1] - yc) * ppm + 0.5 * f64::from(h) - 0.5,
    ]
}

#[test]
fn robot_markers_decode_in_the_top_view_at_1280x720() {
    let scene = SceneStatic::robotarium();
    let frame = common::marker_frame();
    // Overlays on: ids and trails must not break the markers.
    let opts = RenderOptions::new(1280, 720, View::top()).with_overlays(Overlays::all());
    let img = Renderer::new(&scene, &opts)
        .unwrap()
        .render(&frame)
        .unwrap();
    let fit = TopView::ROBOTARIUM.fit_m;
    for r in &frame.robots {
        let c = [r.pose.x_m, r.pose.y_m];
        let got = decode(&img, |rd| {
            top_pixel(
                &fit,
                1280,
                720,
                world_from_marker(c, up_of_robot(r.pose.theta_rad), scene.marker_side_m, rd),
            )
        });
        assert_eq!(
            got,
            Ok(Decoded {
                id: r.marker_id.unwrap(),
                rotation: 0
            }),
            "robot {} at {:?}",
            r.id,
            r.pose
        );
    }
}

#[test]
fn a_marker_read_with_its_top_as_the_heading_is_rotated() {
    // Guards the test and the convention: reading the marker with its printed top edge as
    // the robot's front (the convention before issue 16) finds the same id, rotated.
    let scene = SceneStatic::robotarium();
    let frame = common::marker_frame();
    let fit = RectM {
        x_min_m: -1.6,
        x_max_m: -0.9,
        y_min_m: -0.8,
        y_max_m: 0.0,
    };
    let opts = RenderOptions::new(640, 640, View::Top(TopView { fit_m: fit }))
        .with_overlays(Overlays::none());
    let img = Renderer::new(&scene, &opts)
        .unwrap()
        .render(&frame)
        .unwrap();
    let r = &frame.robots[0];
    let c = [r.pose.x_m, r.pose.y_m];
    let th = r.pose.theta_rad;
    let got = decode(&img, |rd| {
        top_pixel(
            &fit,
            640,
            640,
            world_from_marker(c, th, scene.marker_side_m, rd),
        )
    })
    .unwrap();
    assert_eq!(got.id, r.marker_id.unwrap());
    assert_ne!(got.rotation, 0);
}

#[test]
fn robot_and_reference_markers_decode_in_the_camera_view() {
    let scene = SceneStatic::robotarium();
    let frame = common::marker_frame();
    let cam = CameraModel::robotarium();
    let opts = RenderOptions::new(1280, 720, View::Camera(cam)).with_overlays(Overlays::none());
    let img = Renderer::new(&scene, &opts)
        .unwrap()
        .render(&frame)
        .unwrap();
    let project = |p: [f64; 2]| cam.project([p[0], p[1], scene.robot_height_m]).unwrap();
    for r in &frame.robots {
        let c = [r.pose.x_m, r.pose.y_m];
        let got = decode(&img, |rd| {
            project(world_from_marker(
                c,
                up_of_robot(r.pose.theta_rad),
                scene.marker_side_m,
                rd,
            ))
        });
        assert_eq!(
            got,
            Ok(Decoded {
                id: r.marker_id.unwrap(),
                rotation: 0
            }),
            "robot {}",
            r.id
        );
    }
    for m in &scene.reference_markers {
        let got = decode(&img, |rd| {
            project(world_from_marker(m.centre_m, m.up_rad, m.side_m, rd))
        });
        assert_eq!(
            got,
            Ok(Decoded {
                id: m.id,
                rotation: 0
            }),
            "reference marker {}",
            m.id
        );
    }
}
