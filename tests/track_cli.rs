//! `twin track` end to end: a video and an image sequence of rendered camera frames,
//! tracked by the binary with the published calibration file; the testbed tracker's
//! JSON shape, the MCAP log, and errors for bad input (exit code 2).

use std::path::Path;

use opencv::core::Size;
use opencv::prelude::*;
use opencv::{imgcodecs, videoio};
use twin_render::{CameraModel, FrameState, Pose2, RobotState, SceneStatic};
use twin_tests::{root, scratch, twin, twin_ok};
use twin_track::RenderedCamera;

const FRAMES: usize = 5;

fn truth(k: usize) -> Vec<RobotState> {
    (0..12u32)
        .map(|i| {
            let x = -1.4 + 0.25 * f64::from(i) + 0.01 * k as f64;
            let y = if i % 2 == 0 { 0.45 } else { -0.55 };
            RobotState::new(i, Pose2::new(x, y, 0.5 * f64::from(i)))
        })
        .collect()
}

/// Renders the frames into `dir` as `run.avi` (MJPG) and `frame_%04d.png`.
fn make_inputs(dir: &Path) {
    let scene = SceneStatic {
        robot_height_m: 0.06,
        ..SceneStatic::robotarium()
    };
    let mut cam = RenderedCamera::new(&scene, CameraModel::robotarium(), 1280, 720).unwrap();
    let avi = dir.join("run.avi");
    let fourcc = videoio::VideoWriter::fourcc('M', 'J', 'P', 'G').unwrap();
    let mut writer = videoio::VideoWriter::new(
        avi.to_str().unwrap(),
        fourcc,
        30.0,
        Size::new(1280, 720),
        true,
    )
    .unwrap();
    writer.set(videoio::VIDEOWRITER_PROP_QUALITY, 95.0).unwrap();
    for k in 0..FRAMES {
        let state = FrameState {
            time_s: k as f64 / 30.0,
            robots: truth(k),
        };
        let frame = cam.render(&state, k as u64).unwrap();
        writer.write(&frame.image).unwrap();
        let png = dir.join(format!("frame_{k:04}.png"));
        imgcodecs::imwrite_def(png.to_str().unwrap(), &frame.image).unwrap();
    }
    writer.release().unwrap();
}

fn calib() -> String {
    root()
        .join("twin/track/data/camera_calib_1280x720.yml")
        .display()
        .to_string()
}

#[test]
fn twin_track_prints_the_testbed_trackers_shape_and_logs_mcap() {
    let dir = scratch("track-cli");
    make_inputs(&dir);
    for source in [dir.join("run.avi"), dir.join("frame_%04d.png")] {
        let stdout = twin_ok(&[
            "track",
            source.to_str().unwrap(),
            "--calib",
            &calib(),
            "--json",
        ]);
        let lines: Vec<&str> = stdout.lines().collect();
        assert_eq!(lines.len(), FRAMES, "{stdout}");
        for (k, line) in lines.iter().enumerate() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            let map = v.as_object().unwrap();
            assert_eq!(map.len(), 12, "frame {k}: {line}");
            for r in truth(k) {
                let p = &v[r.id.to_string()];
                let (x, y) = (p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap());
                assert!(p["theta"].is_number());
                let err = (x - r.pose.x_m).hypot(y - r.pose.y_m);
                assert!(
                    err < 4e-3,
                    "{}: robot {} off by {err} m",
                    source.display(),
                    r.id
                );
            }
        }
    }
    let mcap = dir.join("poses.mcap");
    let stdout = twin_ok(&[
        "track",
        dir.join("run.avi").to_str().unwrap(),
        "--calib",
        &calib(),
        "--out",
        mcap.to_str().unwrap(),
        "--robots",
        "0,1,2,3,4,5,6,7,8,9,10,11,12",
    ]);
    assert!(stdout.contains(&format!("frames: {FRAMES}")), "{stdout}");
    assert!(stdout.contains("missing: 12 (5 frames)"), "{stdout}");
    let bytes = std::fs::read(&mcap).unwrap();
    assert!(bytes.starts_with(b"\x89MCAP0\r\n") && bytes.ends_with(b"\x89MCAP0\r\n"));
}

#[test]
fn bad_input_is_exit_code_2_and_names_what_is_wrong() {
    let dir = scratch("track-cli-bad");
    let bad_calib = dir.join("camera_calib.yml");
    std::fs::write(&bad_calib, "%YAML:1.0\n---\ndistortion_coefficients: 1\n").unwrap();
    let out = twin(&["track", "device:0", "--calib", bad_calib.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("camera_matrix"), "{err}");

    let out = twin(&["track", "/nonexistent/run.mp4", "--calib", &calib()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such file"));

    let out = twin(&[
        "track",
        "x.mp4",
        "--calib",
        &calib(),
        "--dictionary",
        "DICT_9X9_50",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("DICT_9X9_50"));
}
