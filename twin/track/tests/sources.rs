//! Frame sources behind one interface: rendered frames, a video file written by OpenCV
//! (MJPG), an image sequence; a missing camera or file is an error that names it; frames
//! of another size use the rescaled calibration or are refused.

mod common;

use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::{imgcodecs, imgproc, videoio};
use twin_render::FrameState;
use twin_track::{
    Frame, FrameSource, RenderedCamera, RenderedSource, SourceSpec, TrackError, Tracker,
    VideoSource, config_for_scene, open_source,
};

fn states(n: u32) -> Vec<FrameState> {
    (0..n)
        .map(|k| FrameState {
            time_s: f64::from(k) / 30.0,
            robots: common::random_robots(12, 40 + u64::from(k)),
        })
        .collect()
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("twin-track-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Tracks a whole source; returns (frames, robots found, worst position error m).
fn track_all(
    source: &mut dyn FrameSource,
    tracker: &mut Tracker,
    truth: &[FrameState],
) -> (usize, usize, f64) {
    let (mut frames, mut found, mut worst) = (0, 0, 0.0f64);
    while let Some(frame) = source.next_frame().unwrap() {
        let t = tracker.track(&frame).unwrap();
        let want = &truth[frame.index as usize];
        assert!(
            (frame.t_s - want.time_s).abs() < 1e-6,
            "time stamp of frame {}",
            frame.index
        );
        for r in &want.robots {
            if let Some(p) = t.pose(r.id) {
                found += 1;
                worst = worst.max((p.x_m - r.pose.x_m).hypot(p.y_m - r.pose.y_m));
            }
        }
        frames += 1;
    }
    (frames, found, worst)
}

#[test]
fn rendered_frames_are_a_source() {
    let scene = common::scene();
    let cam = RenderedCamera::new(&scene, common::camera(), 1280, 720).unwrap();
    let calib = cam.calibration();
    let truth = states(3);
    let mut source = RenderedSource::new(cam, truth.clone());
    let mut tracker = Tracker::new(calib, config_for_scene(&scene)).unwrap();
    let (frames, found, worst) = track_all(&mut source, &mut tracker, &truth);
    assert_eq!((frames, found), (3, 36));
    assert!(worst < 2e-3, "{worst}");
    assert_eq!(source.name(), "rendered");
}

#[test]
fn a_video_file_and_an_image_sequence_are_sources() {
    let scene = common::scene();
    let mut cam = RenderedCamera::new(&scene, common::camera(), 1280, 720).unwrap();
    let calib = cam.calibration();
    let truth = states(4);
    let dir = temp_dir("video");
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
    assert!(writer.is_opened().unwrap());
    writer.set(videoio::VIDEOWRITER_PROP_QUALITY, 95.0).unwrap();
    for (k, s) in truth.iter().enumerate() {
        let frame = cam.render(s, k as u64).unwrap();
        writer.write(&frame.image).unwrap();
        let png = dir.join(format!("frame_{k:04}.png"));
        imgcodecs::imwrite_def(png.to_str().unwrap(), &frame.image).unwrap();
    }
    writer.release().unwrap();

    // MJPG at quality 95: JPEG blocks cost a little accuracy, nothing is lost.
    let mut video = VideoSource::open_file(&avi).unwrap();
    assert_eq!(video.fps(), 30.0);
    let mut tracker = Tracker::new(calib.clone(), config_for_scene(&scene)).unwrap();
    let (frames, found, worst) = track_all(&mut video, &mut tracker, &truth);
    assert_eq!((frames, found), (4, 48));
    assert!(worst < 4e-3, "MJPG worst error {worst}");

    let pattern = dir.join("frame_%04d.png");
    let spec: SourceSpec = pattern.to_str().unwrap().parse().unwrap();
    assert!(matches!(spec, SourceSpec::File(_)));
    let mut seq = open_source(&spec).unwrap();
    let mut tracker = Tracker::new(calib, config_for_scene(&scene)).unwrap();
    let mut n = 0;
    while let Some(frame) = seq.next_frame().unwrap() {
        let t = tracker.track(&frame).unwrap();
        assert_eq!(t.poses.len(), 12, "png frame {}", frame.index);
        n += 1;
    }
    assert_eq!(n, 4);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_cameras_and_files_are_errors_that_name_them() {
    match VideoSource::open_device(97) {
        Err(TrackError::Source { source_name, .. }) => assert_eq!(source_name, "device:97"),
        Err(other) => panic!("{other}"),
        Ok(_) => panic!("there is no camera 97"),
    }
    let err = VideoSource::open_file("/nonexistent/run.mp4".as_ref())
        .err()
        .unwrap();
    assert!(err.to_string().contains("/nonexistent/run.mp4"), "{err}");
    let dir = temp_dir("notvideo");
    let junk = dir.join("junk.mp4");
    std::fs::write(&junk, b"this is not a video").unwrap();
    assert!(matches!(
        VideoSource::open_file(&junk),
        Err(TrackError::Source { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(Frame::from_rgba(0, 0.0, 4, 4, &[0; 10]).is_err());
}

#[test]
fn other_frame_sizes_use_the_rescaled_calibration_or_are_refused() {
    let scene = common::scene();
    let mut cam = RenderedCamera::new(&scene, common::camera(), 1280, 720).unwrap();
    let calib = cam.calibration();
    let truth = &states(1)[0];
    let frame = cam.render(truth, 0).unwrap();
    // 1920 x 1080 of the same picture (the testbed's later camera mode).
    let mut big = Mat::default();
    imgproc::resize(
        &frame.image,
        &mut big,
        Size::new(1920, 1080),
        0.0,
        0.0,
        imgproc::INTER_CUBIC,
    )
    .unwrap();
    let mut tracker = Tracker::new(calib.clone(), config_for_scene(&scene)).unwrap();
    let t = tracker
        .track(&Frame {
            index: 0,
            t_s: 0.0,
            image: big,
        })
        .unwrap();
    assert_eq!(t.poses.len(), 12);
    for r in &truth.robots {
        let p = t.pose(r.id).unwrap();
        assert!((p.x_m - r.pose.x_m).hypot(p.y_m - r.pose.y_m) < 3e-3);
    }
    let square = Mat::new_rows_cols_with_default(
        720,
        720,
        opencv::core::CV_8UC3,
        opencv::core::Scalar::all(128.0),
    )
    .unwrap();
    let refused = tracker.track(&Frame {
        index: 3,
        t_s: 0.1,
        image: square,
    });
    assert!(
        matches!(refused, Err(TrackError::Frame { index: 3, .. })),
        "{refused:?}"
    );
}
