//! Milliseconds per frame for 20 robots at 1280 x 720 (the testbed's camera, rendered by
//! twin-render), per stage of the tracker, next to OpenCV's `detect_markers` with its
//! default parameters on the same frames (the baseline: what a plain ArUco tracker
//! spends before any mapping). Prints a table; `cargo bench -p twin-track --bench track`.

use std::time::Instant;

use opencv::aruco;
use opencv::core::{Point2f, Vector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_render::{CameraModel, FrameState, Pose2, RobotState, SceneStatic};
use twin_track::{Frame, RenderedCamera, StageTimes, Tracker, config_for_scene};

const ROBOTS: u32 = 20;
const FRAMES: u64 = 10;
const REPEATS: usize = 20;

fn robots(seed: u64) -> Vec<RobotState> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<RobotState> = Vec::new();
    while out.len() < ROBOTS as usize {
        let xy = [rng.random_range(-1.5..1.5), rng.random_range(-0.9..0.9)];
        let clear = out
            .iter()
            .all(|r| (r.pose.x_m - xy[0]).hypot(r.pose.y_m - xy[1]) > 0.13)
            && [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
                .iter()
                .all(|c: &[f64; 2]| (c[0] - xy[0]).hypot(c[1] - xy[1]) > 0.1);
        if clear {
            let theta = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            out.push(RobotState::new(
                out.len() as u32,
                Pose2::new(xy[0], xy[1], theta),
            ));
        }
    }
    out
}

/// Mean, median, 95th percentile and minimum, milliseconds. On a shared machine the
/// minimum is the best estimate of the uncontended cost.
fn stats(mut v: Vec<f64>) -> (f64, f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let p = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (mean * 1e3, p(0.5) * 1e3, p(0.95) * 1e3, v[0] * 1e3)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = SceneStatic {
        robot_height_m: 0.06,
        ..SceneStatic::robotarium()
    };
    let mut cam = RenderedCamera::new(&scene, CameraModel::robotarium(), 1280, 720)?;
    let frames: Vec<Frame> = (0..FRAMES)
        .map(|k| {
            let state = FrameState {
                time_s: k as f64 / 30.0,
                robots: robots(k),
            };
            cam.render(&state, k)
        })
        .collect::<Result<_, _>>()?;
    let config = config_for_scene(&scene).with_robot_ids(0..ROBOTS);
    let mut tracker = Tracker::new(cam.calibration(), config)?;

    // Warm-up, and a check that the frames are trackable.
    for f in &frames {
        let t = tracker.track(f)?;
        assert_eq!(
            t.poses.len(),
            ROBOTS as usize,
            "frame {}: {:?}",
            f.index,
            t.missing
        );
    }

    let mut per_stage: Vec<StageTimes> = Vec::new();
    let mut wall = Vec::new();
    for _ in 0..REPEATS {
        for f in &frames {
            let t0 = Instant::now();
            let t = tracker.track(f)?;
            wall.push(t0.elapsed().as_secs_f64());
            per_stage.push(t.stage_time_s);
        }
    }

    let dict = aruco::get_predefined_dictionary(aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_100)?;
    let params = aruco::DetectorParameters::create()?;
    let grays: Vec<_> = frames
        .iter()
        .map(|f| f.to_gray())
        .collect::<Result<_, _>>()?;
    let mut baseline = Vec::new();
    let mut baseline_found = 0;
    for _ in 0..REPEATS {
        for g in &grays {
            let mut corners = Vector::<Vector<Point2f>>::new();
            let mut ids = Vector::<i32>::new();
            let mut rejected = Vector::<Vector<Point2f>>::new();
            let t0 = Instant::now();
            aruco::detect_markers(g, &dict, &mut corners, &mut ids, &params, &mut rejected)?;
            baseline.push(t0.elapsed().as_secs_f64());
            baseline_found += ids.len();
        }
    }

    let n = per_stage.len();
    println!(
        "twin-track: {ROBOTS} robots + 4 reference markers, 1280 x 720, {FRAMES} frames x {REPEATS} repeats, {} OpenCV threads",
        opencv::core::get_num_threads()?
    );
    println!("| stage | mean ms | median ms | p95 ms | min ms |");
    println!("|---|---:|---:|---:|---:|");
    type Row = (&'static str, fn(&StageTimes) -> f64);
    let rows: [Row; 7] = [
        ("convert (BGR -> grey)", |s| s.convert_s),
        ("detect (OpenCV ArUco, tuned)", |s| s.detect_s),
        ("refine (sub-pixel edges)", |s| s.refine_s),
        ("undistort", |s| s.undistort_s),
        ("arena (homography, camera centre)", |s| s.arena_s),
        ("poses (height correction, squares)", |s| s.poses_s),
        ("**total (sum of stages)**", |s| s.total_s()),
    ];
    for (name, get) in rows {
        let (mean, med, p95, min) = stats(per_stage.iter().map(get).collect());
        println!("| {name} | {mean:.2} | {med:.2} | {p95:.2} | {min:.2} |");
    }
    let (mean, med, p95, min) = stats(wall);
    println!("| track() wall time | {mean:.2} | {med:.2} | {p95:.2} | {min:.2} |");
    let (bmean, bmed, bp95, bmin) = stats(baseline);
    println!(
        "| baseline: detect_markers, default parameters ({:.1} markers/frame) | {bmean:.2} | {bmed:.2} | {bp95:.2} | {bmin:.2} |",
        baseline_found as f64 / (FRAMES as usize * REPEATS) as f64
    );
    println!(
        "track() / baseline (mean): {:.2}; {n} frames timed",
        mean / bmean
    );
    Ok(())
}
