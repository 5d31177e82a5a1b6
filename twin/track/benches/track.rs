//! Milliseconds per frame for 20 robots at 1280 x 720 (the testbed's camera, rendered by
//! twin-render), per stage of the tracker, in two modes: searching every frame in full,
//! and the default (windows around the last frame's markers, a full search every 10th
//! frame). The robots drive (0.15 m/s, turning) so consecutive frames are a real
//! sequence. Next to them, the baseline: OpenCV's `detect_markers` with its default
//! parameters on the same frames (what a plain ArUco tracker spends before any mapping).
//! Prints a table; `cargo bench -p twin-track --bench track`.

use std::time::Instant;

use opencv::aruco;
use opencv::core::{Point2f, Vector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_render::{CameraModel, FrameState, Pose2, RobotState, SceneStatic};
use twin_track::{Frame, RenderedCamera, StageTimes, Tracker, config_for_scene};

const ROBOTS: u32 = 20;
const FRAMES: u64 = 60;
const REPEATS: usize = 5;
const DT_S: f64 = 1.0 / 30.0;

/// Starting poses clear of each other and of the reference markers, inside a margin the
/// formation does not leave in `FRAMES` frames.
fn starts(seed: u64) -> Vec<RobotState> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<RobotState> = Vec::new();
    while out.len() < ROBOTS as usize {
        let xy = [rng.random_range(-1.4..1.2), rng.random_range(-0.85..0.75)];
        let clear = out
            .iter()
            .all(|r| (r.pose.x_m - xy[0]).hypot(r.pose.y_m - xy[1]) > 0.14)
            && [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
                .iter()
                .all(|c: &[f64; 2]| (c[0] - xy[0]).hypot(c[1] - xy[1]) > 0.25);
        if clear {
            let theta = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let id = out.len() as u32;
            out.push(RobotState::new(id, Pose2::new(xy[0], xy[1], theta)));
        }
    }
    out
}

/// The formation at frame `k`: all translate at 0.15 m/s, each turns at 0.5 rad/s.
fn at(start: &[RobotState], k: u64) -> Vec<RobotState> {
    let t = k as f64 * DT_S;
    start
        .iter()
        .map(|r| {
            let p = Pose2::new(
                r.pose.x_m + 0.12 * t,
                r.pose.y_m + 0.09 * t,
                r.pose.theta_rad + 0.5 * t,
            );
            RobotState {
                pose: p,
                ..r.clone()
            }
        })
        .collect()
}

/// Mean, median, 95th percentile and minimum, milliseconds. On a shared machine the
/// minimum is the best estimate of the uncontended cost.
fn stats(mut v: Vec<f64>) -> (f64, f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let p = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (mean * 1e3, p(0.5) * 1e3, p(0.95) * 1e3, v[0] * 1e3)
}

type Row = (&'static str, fn(&StageTimes) -> f64);
const ROWS: [Row; 7] = [
    ("convert (BGR -> grey)", |s| s.convert_s),
    ("detect (OpenCV ArUco, tuned)", |s| s.detect_s),
    ("refine (sub-pixel edges, second reading)", |s| s.refine_s),
    ("undistort", |s| s.undistort_s),
    ("arena (homography, camera centre)", |s| s.arena_s),
    ("poses (height correction, squares)", |s| s.poses_s),
    ("**total**", |s| s.total_s()),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = SceneStatic {
        robot_height_m: 0.06,
        ..SceneStatic::robotarium()
    };
    let mut cam = RenderedCamera::new(&scene, CameraModel::robotarium(), 1280, 720)?;
    let start = starts(7);
    let frames: Vec<Frame> = (0..FRAMES)
        .map(|k| {
            let state = FrameState {
                time_s: k as f64 * DT_S,
                robots: at(&start, k),
            };
            cam.render(&state, k)
        })
        .collect::<Result<_, _>>()?;

    println!(
        "twin-track: {ROBOTS} robots + 4 reference markers, 1280 x 720, {FRAMES} frames x {REPEATS} repeats, OpenCV threads: {} (the tracker's `opencv_threads`)",
        config_for_scene(&scene)
            .opencv_threads
            .map_or("OpenCV's default".to_string(), |n| n.to_string())
    );
    let mut totals = Vec::new();
    for (mode, every) in [
        ("full search every frame", 1),
        ("default: windows, full every 10th", 10),
    ] {
        let mut config = config_for_scene(&scene).with_robot_ids(0..ROBOTS);
        config.full_search_every = every;
        let mut per_stage: Vec<StageTimes> = Vec::new();
        let mut full = 0;
        for repeat in 0..=REPEATS {
            let mut tracker = Tracker::new(cam.calibration(), config.clone())?;
            for f in &frames {
                let t = tracker.track(f)?;
                assert!(
                    t.missing.is_empty(),
                    "{mode}: frame {} misses {:?}",
                    f.index,
                    t.missing
                );
                if repeat > 0 {
                    // repeat 0 warms up
                    per_stage.push(t.stage_time_s);
                    full += usize::from(t.full_search);
                }
            }
        }
        println!();
        println!(
            "{mode} ({full} of {} frames searched in full)",
            per_stage.len()
        );
        println!();
        println!("| stage | mean ms | median ms | p95 ms | min ms |");
        println!("|---|---:|---:|---:|---:|");
        for (name, get) in ROWS {
            let (mean, med, p95, min) = stats(per_stage.iter().map(get).collect());
            println!("| {name} | {mean:.2} | {med:.2} | {p95:.2} | {min:.2} |");
        }
        totals.push(stats(per_stage.iter().map(StageTimes::total_s).collect()));
    }

    let dict = aruco::get_predefined_dictionary(aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_100)?;
    let params = aruco::DetectorParameters::create()?;
    let grays: Vec<_> = frames
        .iter()
        .map(Frame::to_gray)
        .collect::<Result<_, _>>()?;
    let mut baseline = Vec::new();
    let mut found = 0;
    for _ in 0..REPEATS {
        for g in &grays {
            let mut corners = Vector::<Vector<Point2f>>::new();
            let mut ids = Vector::<i32>::new();
            let mut rejected = Vector::<Vector<Point2f>>::new();
            let t0 = Instant::now();
            aruco::detect_markers(g, &dict, &mut corners, &mut ids, &params, &mut rejected)?;
            baseline.push(t0.elapsed().as_secs_f64());
            found += ids.len();
        }
    }
    let (bmean, bmed, bp95, bmin) = stats(baseline);
    println!();
    println!(
        "baseline: detect_markers, default parameters, finds {:.1} of 24 markers a frame",
        found as f64 / (FRAMES as usize * REPEATS) as f64
    );
    println!();
    println!("| | mean ms | median ms | p95 ms | min ms |");
    println!("|---|---:|---:|---:|---:|");
    println!("| baseline | {bmean:.2} | {bmed:.2} | {bp95:.2} | {bmin:.2} |");
    for ((mean, med, p95, min), name) in totals
        .iter()
        .zip(["tracker, full search", "tracker, default"])
    {
        println!(
            "| {name} | {mean:.2} ({:.2}x) | {med:.2} | {p95:.2} | {min:.2} ({:.2}x) |",
            mean / bmean,
            min / bmin
        );
    }
    println!();
    println!(
        "load average: {}",
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    Ok(())
}
