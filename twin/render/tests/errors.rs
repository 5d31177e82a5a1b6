//! Bad options and bad scene data give typed errors; non-finite robots are skipped and
//! counted, never drawn or propagated.

use twin_render::{
    CameraModel, FloorImage, FrameState, Pose2, RectM, RenderError, RenderOptions, Renderer,
    RobotState, SceneStatic, TopView, View,
};

#[test]
fn invalid_options_are_rejected() {
    let scene = SceneStatic::robotarium();
    for opts in [
        RenderOptions::new(0, 720, View::top()),
        RenderOptions::new(1280, 100_000, View::top()),
        RenderOptions::new(
            64,
            64,
            View::Top(TopView {
                fit_m: RectM {
                    x_min_m: 1.0,
                    x_max_m: 1.0,
                    y_min_m: 0.0,
                    y_max_m: 1.0,
                },
            }),
        ),
        RenderOptions::new(64, 64, {
            let mut c = CameraModel::robotarium();
            c.intrinsics.fx_px = -1.0;
            View::Camera(c)
        }),
    ] {
        assert!(
            matches!(
                Renderer::new(&scene, &opts),
                Err(RenderError::InvalidOption { .. })
            ),
            "{opts:?}"
        );
    }
}

#[test]
fn invalid_scenes_are_rejected() {
    let opts = RenderOptions::new(64, 64, View::top());
    let mut s = SceneStatic::robotarium();
    s.marker_side_m = f64::NAN;
    assert!(matches!(
        Renderer::new(&s, &opts),
        Err(RenderError::InvalidScene { .. })
    ));
    let mut s = SceneStatic::robotarium();
    s.floor_image = Some(FloorImage {
        width_px: 4,
        height_px: 4,
        rgba: vec![0; 3],
        world_rect: RectM::ROBOTARIUM,
    });
    let err = Renderer::new(&s, &opts).err().unwrap();
    assert!(err.to_string().contains("floor_image"), "{err}");
    let mut s = SceneStatic::robotarium();
    s.reference_markers[0].id = 100;
    assert!(matches!(
        Renderer::new(&s, &opts),
        Err(RenderError::UnknownMarker { id: 100 })
    ));
}

#[test]
fn non_finite_robots_are_skipped_and_counted() {
    let opts = RenderOptions::new(128, 80, View::top());
    let mut r = Renderer::new(&SceneStatic::robotarium(), &opts).unwrap();
    let empty = r
        .render(&FrameState {
            time_s: f64::NAN,
            robots: Vec::new(),
        })
        .unwrap();
    let mut bad = RobotState::new(1, Pose2::new(f64::NAN, 0.0, 0.0));
    bad.trail_m = vec![[f64::INFINITY, 0.0]];
    let mut unknown_marker = RobotState::new(2, Pose2::new(0.0, 0.0, 0.0));
    unknown_marker.marker_id = Some(1000);
    let frame = FrameState {
        time_s: f64::NAN,
        robots: vec![bad.clone()],
    };
    let img = r.render(&frame).unwrap();
    assert_eq!(img.skipped_items.robots, 1);
    assert!(img.rgba == empty.rgba, "a NaN robot must draw nothing");
    let img = r
        .render(&FrameState {
            time_s: 0.0,
            robots: vec![bad, unknown_marker],
        })
        .unwrap();
    assert_eq!(
        (img.skipped_items.robots, img.skipped_items.markers),
        (1, 1)
    );
}
