//! Milliseconds per frame on the frames made by OpenCV alone (`tests/common/opencv_frames`:
//! OpenCV's own markers projected through the published lens, a camera 3.2 m up,
//! off-centre, yawed and tilted; 16 robots and the 4 reference markers, markers about
//! 11 px), blurred and noisy as issue 16 item 6 asks (blur 0.8 px + noise 2, blur 1.0 px +
//! noise 4), as a sequence: the robots drive (up to about 0.19 m/s, turning at 1 rad/s) over
//! `FRAMES` frames at 30 Hz, each frame with its own noise. Three ways of tracking:
//!
//! - **no prior**: a fresh tracker per frame (what `tests/independent.rs` measures), a
//!   full search of a frame nothing is known about;
//! - **full search every frame**: one tracker, `full_search_every = 1`;
//! - **tracking**: one tracker with its defaults: the first frame of a repeat is searched
//!   in full (no prior, as in the first row); every later frame follows the previous
//!   frame's markers, searches windows around those it loses and one band of
//!   `1 / full_search_every` of the rows (the rolling search). Its two kinds of frame
//!   are two rows: the later frames, and the first frames.
//!
//! Next to them, in the same run, the baseline: OpenCV's `detect_markers` with its default
//! parameters on the same grey frames, on OpenCV's default number of threads (the
//! tracker runs OpenCV on its `opencv_threads`, 1 by default). Found robots and the errors are over the frames of
//! the row, every repeat. Times are the tracker's own per frame (wall clock, all stages)
//! and the process's CPU time per frame (`CLOCK_PROCESS_CPUTIME_ID` around each call:
//! every thread; on a machine shared with other work the wall clock includes waiting for a
//! core, the CPU time does not), mean and max; each row also names the frame and robot of
//! its worst heading (the same in every repeat: the tracker is deterministic) and the
//! frame of its largest CPU time over the repeats. After each table, a digest of every
//! pose of each row: a change meant as a pure speedup must leave it unchanged. Prints
//! tables; `cargo bench -p twin-track --bench independent`.

#[allow(dead_code)]
#[path = "../tests/common/opencv_frames.rs"]
mod opencv_frames;

use std::hash::{DefaultHasher, Hash, Hasher};
use std::time::Instant;

use opencv::aruco;
use opencv::core::{Point2f, Vector};
use opencv_frames::{self as cvf, BlurIn, Camera, Placed, Truth};
use twin_control::wrap_angle;
use twin_track::{CameraCalibration, Frame, StageTimes, TrackedFrame, Tracker, TrackerConfig};

const ROBOTS: usize = 16;
const FRAMES: u64 = 30;
const REPEATS: usize = 3;
const DT_S: f64 = 1.0 / 30.0;

/// The robots at frame `k`: all swing 3 cm either way along one direction once a second
/// (at most 0.19 m/s), each turning at 1 rad/s one way or the other.
fn at(start: &[Placed], k: u64) -> Vec<Placed> {
    let t = k as f64 * DT_S;
    let swing = 0.03 * (std::f64::consts::TAU * t).sin();
    let dir = 0.6f64;
    start
        .iter()
        .enumerate()
        .map(|(i, r)| Placed {
            centre_m: [
                r.centre_m[0] + swing * dir.cos(),
                r.centre_m[1] + swing * dir.sin(),
            ],
            right_rad: r.right_rad + if i % 2 == 0 { t } else { -t },
            ..*r
        })
        .collect()
}

/// CPU time of the whole process (every thread, user and system), seconds: on a shared
/// machine the wall clock includes waiting for a core, this does not.
fn cpu_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid, writable timespec; the call only writes it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    if rc != 0 {
        return f64::NAN;
    }
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

/// Mean, median, 95th percentile, maximum and minimum, milliseconds.
fn stats(mut v: Vec<f64>) -> [f64; 5] {
    if v.is_empty() {
        return [f64::NAN; 5];
    }
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let p = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    [
        mean * 1e3,
        p(0.5) * 1e3,
        p(0.95) * 1e3,
        v[v.len() - 1] * 1e3,
        v[0] * 1e3,
    ]
}

/// What one way of tracking found and took.
#[derive(Default)]
struct Run {
    frame_s: Vec<f64>,
    stages: Vec<StageTimes>,
    found: Vec<usize>,
    position_m: Vec<f64>,
    heading_rad: Vec<f64>,
    full: usize,
    wrong: usize,
    cpu_s: Vec<f64>,
    /// The worst heading's error (rad), frame and robot.
    worst_heading: (f64, u64, u32),
    /// The worst CPU time's frame.
    worst_cpu_frame: u64,
    /// Every pose the row reported (id and the bits of x, y, heading), hashed: a change
    /// that only speeds the tracker up leaves it as it was.
    poses: DefaultHasher,
}

impl Run {
    fn score(&mut self, tracked: &TrackedFrame, truth: &[Truth], cpu_s: f64) {
        if self.cpu_s.iter().all(|c| *c < cpu_s) {
            self.worst_cpu_frame = tracked.index;
        }
        self.frame_s.push(tracked.stage_time_s.total_s());
        self.stages.push(tracked.stage_time_s);
        self.cpu_s.push(cpu_s);
        self.full += usize::from(tracked.full_search);
        for p in &tracked.poses {
            (
                p.id,
                p.x_m.to_bits(),
                p.y_m.to_bits(),
                p.theta_rad.to_bits(),
            )
                .hash(&mut self.poses);
        }
        let mut found = 0;
        for r in truth {
            if let Some(p) = tracked.pose(r.id) {
                found += 1;
                self.position_m.push((p.x_m - r.x_m).hypot(p.y_m - r.y_m));
                let e = wrap_angle(p.theta_rad - r.theta_rad).abs();
                if e > self.worst_heading.0 {
                    self.worst_heading = (e, tracked.index, r.id);
                }
                self.heading_rad.push(e);
            }
        }
        self.wrong += tracked
            .poses
            .iter()
            .filter(|p| !truth.iter().any(|r| r.id == p.id))
            .count();
        self.found.push(found);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cam = Camera::off_centre();
    let calib = CameraCalibration::robotarium_1280x720()?;
    let config = TrackerConfig::robotarium(cvf::MARKER_HEIGHT_M);
    let dict = aruco::get_predefined_dictionary(aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_100)?;
    let params = aruco::DetectorParameters::create()?;
    let load = || {
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
            .to_string()
    };
    println!(
        "twin-track on independent frames: {ROBOTS} robots + 4 reference markers, 1280 x 720, {FRAMES} frames x {REPEATS} repeats (after one to warm up), OpenCV threads: {} for the tracker (its `opencv_threads`), OpenCV's default {} for the baseline; load average at the start: {}",
        config
            .opencv_threads
            .map_or("OpenCV's default".to_string(), |n| n.to_string()),
        opencv::core::get_num_threads()?,
        load()
    );
    for (blur_px, noise, seed) in [(0.8, 2.0, 200), (1.0, 4.0, 300)] {
        let start = cvf::random_robots(ROBOTS, seed);
        let frames: Vec<(Frame, Vec<Truth>)> = (0..FRAMES)
            .map(|k| {
                let g = cvf::frame(
                    &cam,
                    &at(&start, k),
                    blur_px,
                    BlurIn::Light,
                    noise,
                    seed + k,
                );
                let frame = Frame {
                    index: k,
                    t_s: k as f64 * DT_S,
                    image: g.image,
                };
                (frame, g.truth)
            })
            .collect();

        let mut runs: Vec<(&str, Run)> = Vec::new();
        for (name, every, fresh) in [
            ("no prior (fresh tracker per frame)", 1, true),
            ("full search every frame", 1, false),
            (
                "tracking (prior + windows + rolling band), frames after the first",
                0,
                false,
            ),
        ] {
            let mut cfg = config.clone();
            if every > 0 {
                cfg.full_search_every = every;
            }
            let mut run = Run::default();
            let mut first = Run::default();
            for repeat in 0..=REPEATS {
                let mut tracker = Tracker::new(calib.clone(), cfg.clone())?;
                for (k, (frame, truth)) in frames.iter().enumerate() {
                    if fresh {
                        tracker = Tracker::new(calib.clone(), cfg.clone())?;
                    }
                    let cpu0 = cpu_s();
                    let tracked = tracker.track(frame)?;
                    let cpu = cpu_s() - cpu0;
                    if repeat > 0 {
                        // The tracking row's first frames (no prior) are a row of their own.
                        if every == 0 && k == 0 {
                            first.score(&tracked, truth, cpu);
                        } else {
                            run.score(&tracked, truth, cpu);
                        }
                    }
                }
            }
            runs.push((name, run));
            if every == 0 {
                runs.push(("tracking, first frames (full search, no prior)", first));
            }
        }

        let grays: Vec<_> = frames
            .iter()
            .map(|(f, _)| f.to_gray())
            .collect::<Result<_, _>>()?;
        // OpenCV's default thread count again (a tracker set its own).
        opencv::core::set_num_threads(-1)?;
        let mut baseline = Vec::new();
        let mut baseline_cpu = Vec::new();
        let mut baseline_found = 0;
        for repeat in 0..=REPEATS {
            for (g, (_, truth)) in grays.iter().zip(&frames) {
                let mut corners = Vector::<Vector<Point2f>>::new();
                let mut ids = Vector::<i32>::new();
                let mut rejected = Vector::<Vector<Point2f>>::new();
                let cpu0 = cpu_s();
                let t0 = Instant::now();
                aruco::detect_markers(g, &dict, &mut corners, &mut ids, &params, &mut rejected)?;
                if repeat > 0 {
                    baseline.push(t0.elapsed().as_secs_f64());
                    baseline_cpu.push(cpu_s() - cpu0);
                    baseline_found += ids
                        .iter()
                        .filter(|id| truth.iter().any(|r| r.id as i32 == *id))
                        .count();
                }
            }
        }
        let n = (FRAMES as usize * REPEATS) as f64;
        let b = stats(baseline);
        let bc = stats(baseline_cpu);
        println!();
        println!(
            "blur {blur_px} px + noise {noise} (load average after: {})",
            load()
        );
        println!();
        println!(
            "| ms per frame | frames | found of {ROBOTS} (mean, min) | wrong ids | position mean / max mm | heading mean / max deg | mean | median | p95 | max | CPU mean | CPU max | worst heading at (frame, robot) | CPU max at frame |"
        );
        println!("|---|---:|---|---|---|---|---:|---:|---:|---:|---:|---:|---|---:|");
        println!(
            "| baseline `detect_markers` (default parameters) | {} | {:.1} | | | | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | | |",
            (FRAMES as usize) * REPEATS,
            baseline_found as f64 / n,
            b[0],
            b[1],
            b[2],
            b[3],
            bc[0],
            bc[3],
        );
        for (name, run) in &runs {
            let s = stats(run.frame_s.clone());
            let c = stats(run.cpu_s.clone());
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
            let found: Vec<f64> = run.found.iter().map(|&f| f as f64).collect();
            println!(
                "| {name}{} | {} | {:.2}, {} | {} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} ({:.2}x) | {:.2} | {:.2} | {:.2} | {:.2} ({:.2}x) | {:.2} | {}, {} | {} |",
                if run.full > 0 && run.full < run.frame_s.len() {
                    format!(", {} searched in full", run.full)
                } else {
                    String::new()
                },
                run.frame_s.len(),
                mean(&found),
                run.found.iter().min().copied().unwrap_or(0),
                run.wrong,
                1e3 * mean(&run.position_m),
                1e3 * max(&run.position_m),
                mean(&run.heading_rad).to_degrees(),
                max(&run.heading_rad).to_degrees(),
                s[0],
                s[0] / b[0],
                s[1],
                s[2],
                s[3],
                c[0],
                c[0] / bc[0],
                c[3],
                run.worst_heading.1,
                run.worst_heading.2,
                run.worst_cpu_frame,
            );
        }
        println!();
        println!(
            "Poses digest (every pose of the row, each repeat, hashed; the same for a pure speedup): {}",
            runs.iter()
                .map(|(_, run)| format!("{:016x}", run.poses.finish()))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!();
        println!(
            "Stages (wall clock, ms per frame, mean / max): detect = OpenCV's searches, refine = following the prior and reading outlines"
        );
        println!();
        println!("| stages | convert | detect | refine | undistort + arena + poses |");
        println!("|---|---:|---:|---:|---:|");
        for (name, run) in &runs {
            let col = |f: &dyn Fn(&StageTimes) -> f64| {
                let s = stats(run.stages.iter().map(f).collect());
                format!("{:.2} / {:.2}", s[0], s[3])
            };
            println!(
                "| {name} | {} | {} | {} | {} |",
                col(&|t| t.convert_s),
                col(&|t| t.detect_s),
                col(&|t| t.refine_s),
                col(&|t| t.undistort_s + t.arena_s + t.poses_s),
            );
        }
    }
    println!();
    println!("load average at the end: {}", load());
    Ok(())
}
