//! The calibration file: the published one parses to the renderer's constants, a round
//! trip keeps every number, and bad files name the field that is wrong.

use twin_render::camera::{ROBOTARIUM_DISTORTION, ROBOTARIUM_INTRINSICS};
use twin_track::{CameraCalibration, TrackError};

fn field_of(text: &str) -> &'static str {
    match CameraCalibration::from_yaml(text, "test.yml") {
        Err(TrackError::Calibration { field, .. }) => field,
        other => panic!("expected a calibration error, got {other:?}"),
    }
}

const GOOD_K: &str = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 900., 0., 640., 0., 900., 360., 0., 0., 1. ]\n";
const GOOD_D: &str = "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0.1, -0.2, 0., 0., 0. ]\n";

#[test]
fn the_published_calibration_is_the_renderers() {
    let c = CameraCalibration::robotarium_1280x720().unwrap();
    let i = ROBOTARIUM_INTRINSICS;
    let d = ROBOTARIUM_DISTORTION;
    assert_eq!(
        [c.fx_px, c.fy_px, c.cx_px, c.cy_px],
        [i.fx_px, i.fy_px, i.cx_px, i.cy_px]
    );
    assert_eq!(c.distortion, vec![d.k1, d.k2, d.p1, d.p2, d.k3]);
    assert_eq!(c.image_size_px, Some([1280, 720]));
    // And the file on disk is the same text.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/camera_calib_1280x720.yml"
    );
    assert_eq!(CameraCalibration::load(path.as_ref()).unwrap(), c);
}

#[test]
fn to_yaml_round_trips() {
    let c = CameraCalibration::robotarium_1280x720().unwrap();
    let back = CameraCalibration::from_yaml(&c.to_yaml(), "round trip").unwrap();
    assert_eq!(back, c);
    let half = c.scaled_to(640, 360);
    assert!((half.fx_px - c.fx_px / 2.0).abs() < 1e-12);
    assert!((half.cx_px - ((c.cx_px + 0.5) / 2.0 - 0.5)).abs() < 1e-12);
}

#[test]
fn other_filestorage_formats_and_no_header_parse() {
    let yaml = format!("{GOOD_K}{GOOD_D}");
    let c = CameraCalibration::from_yaml(&yaml, "no header").unwrap();
    assert_eq!(c.fx_px, 900.0);
    assert_eq!(c.image_size_px, None);
    let json = r#"{
        "camera_matrix": {"type_id": "opencv-matrix", "rows": 3, "cols": 3, "dt": "d",
                          "data": [900.0, 0.0, 640.0, 0.0, 900.0, 360.0, 0.0, 0.0, 1.0]},
        "distortion_coefficients": {"type_id": "opencv-matrix", "rows": 1, "cols": 4, "dt": "d",
                          "data": [0.1, -0.2, 0.0, 0.0]}
    }"#;
    let c = CameraCalibration::from_yaml(json, "json").unwrap();
    assert_eq!(c.distortion.len(), 4);
}

#[test]
fn bad_files_name_the_field() {
    assert_eq!(field_of(""), "file");
    assert_eq!(field_of("not: [yaml"), "file");
    assert_eq!(field_of(GOOD_D), "camera_matrix");
    assert_eq!(field_of(GOOD_K), "distortion_coefficients");
    let k2x3 = "camera_matrix: !!opencv-matrix\n   rows: 2\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0. ]\n";
    assert_eq!(field_of(&format!("{k2x3}{GOOD_D}")), "camera_matrix");
    let negative = GOOD_K.replace("900., 0., 640.", "-900., 0., 640.");
    assert_eq!(field_of(&format!("{negative}{GOOD_D}")), "camera_matrix");
    let d3 = "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n   data: [ 0.1, 0., 0. ]\n";
    assert_eq!(
        field_of(&format!("{GOOD_K}{d3}")),
        "distortion_coefficients"
    );
    assert_eq!(
        field_of(&format!("{GOOD_K}{GOOD_D}image_width: 1280\n")),
        "image_height"
    );
    assert_eq!(
        field_of(&format!(
            "{GOOD_K}{GOOD_D}image_width: 12.5\nimage_height: 720\n"
        )),
        "image_width"
    );
    assert_eq!(field_of("camera_matrix: 3\n"), "camera_matrix");
    let missing = CameraCalibration::load("/nonexistent/camera_calib.yml".as_ref());
    assert!(
        matches!(missing, Err(TrackError::Calibration { field: "file", .. })),
        "{missing:?}"
    );
}
