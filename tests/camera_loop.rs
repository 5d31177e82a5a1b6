//! End to end through the camera: four emulated GRITSBots (`gritsbot-emu`, real firmware
//! over UDP) driven by the twin through `hwbridge`, observed *only* through rendered
//! overhead-camera frames (the testbed's calibration and lens, 3 m up) and the OpenCV
//! tracker (`twin-track`'s camera pose source; the emulator streams no ground truth to the
//! bridge). They swap places across the arena's centre with the safety barriers on.
//! Checks: every camera frame's poses match the emulator's truth within the tracker's
//! accuracy (2 mm mean, 1 degree mean); the twin's view of each robot is a camera pose and
//! matches the truth of the frame it came from; no pair ever comes closer than D_s (in
//! the truth, sampled at every camera frame, and in the twin's view).

use std::net::SocketAddr;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use gritsbot_emu::{Emulator, EmulatorConfig, Pose2};
use hwbridge::{Bridge, BridgeConfig, PoseSettings, Registry};
use twin_control::wrap_angle as wrap;
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_render::{CameraModel, FrameState, Pose2 as RenderPose, RobotState, SceneStatic};
use twin_track::{RenderedCamera, Tracker, camera_feed, config_for_scene};

const ROBOT_TOP_M: f64 = 0.06;

const SCENE: &str = r#"
name = "camera_loop"
duration_s = 10.0
[noise]
enabled = false
[safety]
safety_distance_m = 0.15
[[robots]]
id = 0
kind = "physical"
pose = [-0.5, 0.02, 0.0]
[[robots]]
id = 1
kind = "physical"
pose = [0.5, -0.02, 3.14159]
[[robots]]
id = 2
kind = "physical"
pose = [0.03, -0.5, 1.5708]
[[robots]]
id = 3
kind = "physical"
pose = [-0.03, 0.5, -1.5708]
[controller.go_to]
goals = [[0.5, 0.02], [-0.5, -0.02], [0.03, 0.5], [-0.03, -0.5]]
"#;

/// One camera frame: the truth it showed, what the tracker saw.
struct Shot {
    truth: Vec<[f64; 3]>,
    tracked: Vec<Option<[f64; 3]>>,
}

#[test]
fn emulated_robots_seen_only_through_the_camera_stay_apart() {
    let scene = Scene::parse(SCENE, "camera_loop.toml").unwrap();
    let starts: Vec<[f64; 3]> = scene.robots.iter().map(|r| r.pose).collect();
    let n = starts.len();

    // The camera: the testbed's lens over a Robotarium with 6 cm robots.
    let render_scene = SceneStatic {
        robot_height_m: ROBOT_TOP_M,
        ..SceneStatic::robotarium()
    };
    let calib = RenderedCamera::new(&render_scene, CameraModel::robotarium(), 1280, 720)
        .unwrap()
        .calibration();
    let ids: Vec<u32> = (0..n as u32).collect();
    let config = config_for_scene(&render_scene).with_robot_ids(ids.clone());
    let (mut feed, source) = camera_feed(Tracker::new(calib, config).unwrap(), "rendered");

    // The bridge takes its poses from the camera only.
    let registry = Registry::for_emulator(&ids).unwrap();
    let bridge_config = BridgeConfig {
        registry,
        listen: "127.0.0.1:0".parse::<SocketAddr>().unwrap(),
        pose: PoseSettings::Tracker {
            listen: "127.0.0.1:0".parse().unwrap(),
        },
        ..BridgeConfig::default()
    };
    let bridge = Bridge::start_with_source(&bridge_config, Some(Box::new(source))).unwrap();
    let emu = Emulator::spawn(EmulatorConfig {
        robots: n,
        server: bridge.local_addr(),
        truth_to: None,
        poses: starts
            .iter()
            .map(|p| Pose2 {
                x_m: p[0],
                y_m: p[1],
                theta_rad: p[2],
            })
            .collect(),
        seed: 11,
        ..EmulatorConfig::default()
    })
    .unwrap();

    let stop = AtomicBool::new(false);
    let shots: Mutex<Vec<Shot>> = Mutex::new(Vec::new());
    let twin_view: Mutex<Vec<Vec<[f64; 3]>>> = Mutex::default();
    let summary = std::thread::scope(|s| {
        // Camera thread: renders the emulator's truth about 30 times a second and tracks it.
        s.spawn(|| {
            let mut cam =
                RenderedCamera::new(&render_scene, CameraModel::robotarium(), 1280, 720).unwrap();
            let started = Instant::now();
            let mut index = 0;
            while !stop.load(Ordering::Relaxed) {
                let due = started + Duration::from_secs_f64(index as f64 / 30.0);
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                let truth: Vec<[f64; 3]> = emu
                    .truth()
                    .robots
                    .iter()
                    .map(|t| [t.x_m, t.y_m, t.theta_rad])
                    .collect();
                let state = FrameState {
                    time_s: started.elapsed().as_secs_f64(),
                    robots: truth
                        .iter()
                        .enumerate()
                        .map(|(i, p)| RobotState::new(i as u32, RenderPose::new(p[0], p[1], p[2])))
                        .collect(),
                };
                let frame = cam.render(&state, index).unwrap();
                let t = feed.track(&frame).unwrap();
                let tracked = (0..n as u32)
                    .map(|id| t.pose(id).map(|p| [p.x_m, p.y_m, p.theta_rad]))
                    .collect();
                shots.lock().unwrap().push(Shot { truth, tracked });
                index += 1;
            }
        });

        let bridge = bridge;
        bridge.wait_ready(Some(Duration::from_secs(10))).unwrap();
        let mut twin = Twin::new(&scene, &ControllerRegistry::builtin(), 1)
            .unwrap()
            .with_fleet(Box::new(bridge));
        assert_eq!(twin.physical_robots(), &[0, 1, 2, 3]);
        while !twin.is_finished() {
            twin.step();
            twin_view.lock().unwrap().push(twin.poses());
        }
        let summary = twin.summary();
        twin.finish();
        stop.store(true, Ordering::Relaxed);

        summary
    });
    // D_s: the safety distance the twin's barriers enforced (the scene asks for 0.15 m).
    let d_s = summary.safety.settings.as_ref().unwrap().safety_distance_m;
    assert!(d_s >= 0.15);
    for r in &summary.robots {
        println!(
            "robot {}: lost {} steps, modified {}, braked {}, final {:?}",
            r.id, r.lost_steps, r.modified_steps, r.braked_steps, r.final_pose
        );
    }

    let shots = shots.into_inner().unwrap();
    assert!(shots.len() > 100, "only {} camera frames", shots.len());

    // 1. The tracker on every frame: every robot seen, within its accuracy.
    let (mut pos, mut head) = (Vec::new(), Vec::new());
    for (k, shot) in shots.iter().enumerate() {
        for (i, (t, seen)) in shot.truth.iter().zip(&shot.tracked).enumerate() {
            let p = seen.unwrap_or_else(|| panic!("frame {k}: robot {i} not seen"));
            pos.push((p[0] - t[0]).hypot(p[1] - t[1]));
            head.push(wrap(p[2] - t[2]).abs());
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    println!(
        "{} frames: position mean {:.3} mm max {:.3} mm, heading mean {:.3} deg max {:.3} deg",
        shots.len(),
        1e3 * mean(&pos),
        1e3 * max(&pos),
        mean(&head).to_degrees(),
        max(&head).to_degrees()
    );
    assert!(mean(&pos) <= 2e-3 && max(&pos) <= 4e-3);
    assert!(mean(&head).to_degrees() <= 1.0);

    // 2. The twin's view is the camera's: each step's pose of each robot is one of the
    // tracked poses, and matches the truth of that frame within the tracker's error.
    let view = twin_view.lock().unwrap();
    let mut matched = 0;
    for poses in view.iter() {
        for (i, p) in poses.iter().enumerate() {
            let best = shots
                .iter()
                .filter_map(|s| s.tracked[i].map(|t| (s, t)))
                .min_by(|a, b| {
                    let d = |t: [f64; 3]| (t[0] - p[0]).hypot(t[1] - p[1]);
                    d(a.1).total_cmp(&d(b.1))
                });
            let Some((shot, tracked)) = best else {
                continue;
            };
            if (tracked[0] - p[0]).hypot(tracked[1] - p[1]) > 1e-5 {
                continue; // the start pose before the first observation
            }
            matched += 1;
            let t = shot.truth[i];
            assert!(
                (p[0] - t[0]).hypot(p[1] - t[1]) <= 4e-3,
                "robot {i}: twin {p:?} vs truth {t:?}"
            );
        }
    }
    assert!(
        matched >= view.len() * n * 9 / 10,
        "{matched} of {} poses matched",
        view.len() * n
    );

    // 3. The truth never came closer than D_s.
    let mut closest = f64::INFINITY;
    for shot in &shots {
        for a in 0..n {
            for b in a + 1..n {
                let (p, q) = (shot.truth[a], shot.truth[b]);
                closest = closest.min((p[0] - q[0]).hypot(p[1] - q[1]));
            }
        }
    }
    println!("truth's closest pair {closest:.4} m");
    // The twin's own closest approach (its view: the camera's poses).
    let twin_closest = summary.min_pair_distance_m.unwrap();
    println!("twin's closest pair {twin_closest:.4} m (D_s {d_s} m)");
    assert!(
        twin_closest >= d_s,
        "twin's view: closest pair {twin_closest} m < D_s"
    );
    assert!(
        closest >= d_s,
        "truth: closest pair {closest} m < D_s {d_s} m"
    );
    // They did move towards their goals.
    let last = &shots.last().unwrap().truth;
    let moved: f64 = last
        .iter()
        .zip(&starts)
        .map(|(p, s)| (p[0] - s[0]).hypot(p[1] - s[1]))
        .fold(f64::INFINITY, f64::min);
    assert!(moved > 0.2, "some robot stayed near its start: {moved} m");
}
