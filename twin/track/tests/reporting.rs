//! What the tracker reports besides poses: robots not seen are missing (never guessed),
//! no arena frame before the reference markers are seen, the last one held while they
//! are hidden, ids seen twice dropped; the height correction is what makes corner robots
//! right; the camera centre comes out of the homography; the MCAP log reads back.

mod common;

use common::{ROBOT_TOP_M, camera, scene};
use twin_render::{FrameState, Pose2, RobotState, SceneStatic};
use twin_track::{
    ArenaStatus, PoseLog, RenderedCamera, Tracker, config_for_scene, log::POSES_TOPIC,
};

fn robot(id: u32, x: f64, y: f64, theta: f64) -> RobotState {
    RobotState::new(id, Pose2::new(x, y, theta))
}

fn state(robots: Vec<RobotState>) -> FrameState {
    FrameState {
        time_s: 0.5,
        robots,
    }
}

#[test]
fn unseen_robots_are_missing_and_nothing_is_guessed() {
    let scene = scene();
    let mut cam = RenderedCamera::new(&scene, camera(), 1280, 720).unwrap();
    let config = config_for_scene(&scene).with_robot_ids([1, 2, 3, 4]);
    let mut tracker = Tracker::new(cam.calibration(), config).unwrap();
    let mut no_marker = robot(3, 0.2, 0.2, 0.0);
    no_marker.marker_id = None;
    let frame = cam
        .render(
            &state(vec![
                robot(1, -0.5, 0.0, 0.3),
                robot(2, 0.5, 0.0, 1.0),
                no_marker,
            ]),
            0,
        )
        .unwrap();
    let t = tracker.track(&frame).unwrap();
    assert!(matches!(t.arena, ArenaStatus::Fitted { references: 4, .. }));
    assert_eq!(t.poses.iter().map(|p| p.id).collect::<Vec<_>>(), vec![1, 2]);
    assert_eq!(t.missing, vec![3, 4]);
    assert_eq!(t.pose(1).unwrap().t_s, 0.5);
    // Robot 2 leaves the view: missing in the next frame, not held at its old pose.
    let frame = cam
        .render(&state(vec![robot(1, -0.5, 0.0, 0.3)]), 1)
        .unwrap();
    let t = tracker.track(&frame).unwrap();
    assert_eq!(t.missing, vec![2, 3, 4]);
    assert!(t.pose(2).is_none());
}

#[test]
fn no_arena_frame_before_the_reference_markers_then_the_last_one_is_held() {
    let with_refs = scene();
    let without = SceneStatic {
        reference_markers: Vec::new(),
        ..scene()
    };
    let robots = || state(vec![robot(5, 0.3, -0.4, 2.0)]);
    let mut blind = RenderedCamera::new(&without, camera(), 1280, 720).unwrap();
    let mut seeing = RenderedCamera::new(&with_refs, camera(), 1280, 720).unwrap();
    let mut tracker = Tracker::new(seeing.calibration(), config_for_scene(&with_refs)).unwrap();

    let t = tracker.track(&blind.render(&robots(), 0).unwrap()).unwrap();
    assert_eq!(t.arena, ArenaStatus::Unknown);
    assert!(t.poses.is_empty(), "no pose without an arena frame");
    assert_eq!(t.missing, vec![5]);

    let t = tracker
        .track(&seeing.render(&robots(), 1).unwrap())
        .unwrap();
    assert!(matches!(t.arena, ArenaStatus::Fitted { .. }));
    let fitted = *t.pose(5).unwrap();

    let t = tracker.track(&blind.render(&robots(), 2).unwrap()).unwrap();
    assert_eq!(
        t.arena,
        ArenaStatus::Held {
            frames_since_fit: 1
        }
    );
    let held = t.pose(5).unwrap();
    // The held fit maps the robot where the fitted one did. Its corners are measured
    // again (followed from the last frame's, not from OpenCV's outline), so the same to
    // a few hundredths of a millimetre, not bit for bit.
    assert!(
        (held.x_m - fitted.x_m).abs() < 5e-5 && (held.y_m - fitted.y_m).abs() < 5e-5,
        "held {held:?} vs fitted {fitted:?}"
    );
}

#[test]
fn an_id_seen_twice_is_reported_not_guessed() {
    let scene = scene();
    let mut cam = RenderedCamera::new(&scene, camera(), 1280, 720).unwrap();
    let mut tracker = Tracker::new(cam.calibration(), config_for_scene(&scene)).unwrap();
    let mut twin = robot(8, 0.6, 0.3, 0.0);
    twin.id = 9; // a different robot carrying marker 8
    let frame = cam
        .render(
            &state(vec![
                robot(8, -0.6, 0.3, 0.0),
                twin,
                robot(7, 0.0, -0.5, 0.0),
            ]),
            0,
        )
        .unwrap();
    let t = tracker.track(&frame).unwrap();
    assert_eq!(t.duplicate_ids, vec![8]);
    assert_eq!(t.missing, vec![8]);
    assert!(t.pose(7).is_some());
}

#[test]
fn the_height_correction_is_what_makes_corner_robots_right() {
    let scene = scene();
    let mut cam = RenderedCamera::new(&scene, camera(), 1280, 720).unwrap();
    let corner = robot(0, 1.54, 0.94, 0.7);
    let frame = cam.render(&state(vec![corner.clone()]), 0).unwrap();
    let mut right = Tracker::new(cam.calibration(), config_for_scene(&scene)).unwrap();
    let mut flat_config = config_for_scene(&scene);
    flat_config.marker_height_m = 0.0;
    let mut flat = Tracker::new(cam.calibration(), flat_config).unwrap();
    let err = |t: &mut Tracker| {
        let tracked = t.track(&frame).unwrap();
        let p = *tracked.pose(0).unwrap();
        (
            (p.x_m - corner.pose.x_m).hypot(p.y_m - corner.pose.y_m),
            tracked.camera_centre_m.unwrap(),
        )
    };
    let (good, centre) = err(&mut right);
    let (bad, _) = err(&mut flat);
    assert!(good < 2e-3, "corrected: {good} m");
    // 1.82 m from the nadir, 6 cm up, camera 3 m up: 3.6 cm of parallax.
    let want = 1.54f64.hypot(0.94) * ROBOT_TOP_M / 3.0;
    assert!(
        (bad - want).abs() < 3e-3,
        "uncorrected: {bad} m, expected about {want}"
    );
    // The camera centre recovered from the four floor markers.
    assert!(
        centre[0].abs() < 0.01 && centre[1].abs() < 0.01,
        "{centre:?}"
    );
    assert!((centre[2] - 3.0).abs() < 0.01, "{centre:?}");
}

#[test]
fn the_pose_log_reads_back_with_the_mcap_reader() {
    let scene = scene();
    let mut cam = RenderedCamera::new(&scene, camera(), 1280, 720).unwrap();
    let mut tracker = Tracker::new(cam.calibration(), config_for_scene(&scene)).unwrap();
    let dir = std::env::temp_dir().join(format!("twin-track-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("poses.mcap");
    let mut log = PoseLog::create(&path, "rendered").unwrap();
    for k in 0..3u32 {
        let s = FrameState {
            time_s: f64::from(k) / 30.0,
            robots: vec![robot(4, -0.2 + 0.01 * f64::from(k), 0.1, 0.0)],
        };
        let t = tracker
            .track(&cam.render(&s, u64::from(k)).unwrap())
            .unwrap();
        log.write(&t).unwrap();
    }
    assert_eq!(log.finish().unwrap(), 3);
    let bytes = std::fs::read(&path).unwrap();
    let messages: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(messages.len(), 3);
    let m = &messages[2];
    assert_eq!(m.channel.topic, POSES_TOPIC);
    assert_eq!(m.channel.message_encoding, "json");
    let schema = m.channel.schema.as_ref().unwrap();
    assert_eq!(
        (schema.name.as_str(), schema.encoding.as_str()),
        ("twin.track.TrackedFrame", "jsonschema")
    );
    assert_eq!(m.log_time, 66_666_667);
    let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
    assert_eq!(v["frame"], 2);
    assert_eq!(v["arena"], "fitted");
    assert!(
        (v["poses"]["4"]["x"].as_f64().unwrap() + 0.18).abs() < 2e-3,
        "{v}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn windowed_frames_give_the_full_searchs_poses_and_lose_nothing() {
    let scene = scene();
    let mut cam = RenderedCamera::new(&scene, camera(), 1280, 720).unwrap();
    let mut full_config = config_for_scene(&scene);
    full_config.full_search_every = 1;
    let mut full = Tracker::new(cam.calibration(), full_config).unwrap();
    let mut windowed = Tracker::new(cam.calibration(), config_for_scene(&scene)).unwrap();
    // Robots 0-5 drive; robot 5 leaves at frame 6; robot 6 arrives at frame 8.
    let mut windowed_frames = 0;
    let mut first_seen_6 = None;
    for k in 0..20u32 {
        let t = f64::from(k) / 30.0;
        let mut robots: Vec<RobotState> = (0..6)
            .filter(|&i| i != 5 || k < 6)
            .map(|i| {
                robot(
                    i,
                    -1.2 + 0.4 * f64::from(i) + 0.15 * t,
                    0.3 - 0.1 * t,
                    1.0 * t,
                )
            })
            .collect();
        if k >= 8 {
            robots.push(robot(6, 0.5, -0.6, 0.0));
        }
        let state = FrameState { time_s: t, robots };
        let frame = cam.render(&state, u64::from(k)).unwrap();
        let a = full.track(&frame).unwrap();
        let b = windowed.track(&frame).unwrap();
        windowed_frames += usize::from(!b.full_search);
        assert!(a.full_search);
        if k == 6 {
            assert!(b.full_search, "losing robot 5 forces a full search");
            assert_eq!(b.missing, vec![5]);
        }
        // Robot 6 is new at frame 8: found by the rolling search within
        // `full_search_every` (10) frames, when the band over it comes round, and
        // followed from then on.
        if b.pose(6).is_some() {
            first_seen_6.get_or_insert(k);
        }
        if let Some(first) = first_seen_6 {
            assert!(
                (8..18).contains(&first),
                "robot 6 first found at frame {first}"
            );
            assert!(
                b.pose(6).is_some(),
                "frame {k}: robot 6 lost after frame {first}"
            );
        }
        // No frame but the first and the one that lost robot 5 searches in full.
        assert_eq!(b.full_search, k == 0 || k == 6, "frame {k}");
        // The same poses to a few hundredths of a millimetre: a marker's corners are
        // refined from where it was last seen, which differs between the two where one
        // found it at a full search the other did not make.
        for p in &b.poses {
            let q = a.pose(p.id).unwrap();
            assert!(
                (p.x_m - q.x_m).abs() < 5e-5
                    && (p.y_m - q.y_m).abs() < 5e-5
                    && (p.theta_rad - q.theta_rad).abs() < 1e-3,
                "frame {k} robot {}: windowed {p:?} vs full {q:?}",
                p.id
            );
        }
    }
    assert_eq!(windowed_frames, 18);
    assert!(first_seen_6.is_some(), "robot 6 never found");
}
