//! The tracker on frames made by OpenCV alone, independently of twin-render
//! (`common::opencv_frames`: OpenCV's own marker images projected with `project_points`
//! through the published camera model, a camera 3.2 m up, off-centre, yawed and tilted by
//! about a degree; markers about 11 px). The truth follows the testbed's heading
//! convention, `(c1 + c2 - c0 - c3) / 2` of the marker's corners as printed, so these
//! tests pin it: a tracker a quarter turn off fails every heading. Run with `--nocapture`
//! for the figures, next to OpenCV's default detector on the same frames.

mod common;

use common::opencv_frames::{self as cvf, BlurIn, Camera};
use opencv::aruco;
use opencv::core::{Point2f, Vector};
use twin_control::wrap_angle;
use twin_track::{CameraCalibration, Frame, Tracker, TrackerConfig};

const ROBOTS: usize = 16;
const FRAMES: u64 = 5;

/// What one case found, over its frames.
#[derive(Debug, Default)]
struct Case {
    /// Robots found per frame.
    found: Vec<usize>,
    position_m: Vec<f64>,
    heading_rad: Vec<f64>,
    /// Robots OpenCV's `detect_markers` with default parameters finds per frame.
    opencv_found: Vec<usize>,
    /// The tracker's time per frame (all stages), for the report only.
    frame_s: Vec<f64>,
}

impl Case {
    fn mean(v: &[f64]) -> f64 {
        v.iter().sum::<f64>() / v.len().max(1) as f64
    }

    fn max(v: &[f64]) -> f64 {
        v.iter().copied().fold(0.0, f64::max)
    }

    fn report(&self, label: &str) {
        println!(
            "{label}: found {:?} of {ROBOTS}{}; position mean {:.3} max {:.3} mm; heading mean {:.3} max {:.3} deg; {:.1} ms a frame (mean, as loaded as the machine is)",
            self.found,
            if self.opencv_found.is_empty() {
                String::new()
            } else {
                format!(" (OpenCV default {:?})", self.opencv_found)
            },
            1e3 * Case::mean(&self.position_m),
            1e3 * Case::max(&self.position_m),
            Case::mean(&self.heading_rad).to_degrees(),
            Case::max(&self.heading_rad).to_degrees(),
            1e3 * Case::mean(&self.frame_s),
        );
    }
}

/// Each frame gets a fresh tracker (no prior from earlier frames) with a full search.
fn run(blur_px: f64, noise: f64, seed: u64) -> Case {
    let cam = Camera::off_centre();
    let calib = CameraCalibration::robotarium_1280x720().unwrap();
    let dict =
        aruco::get_predefined_dictionary(aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_100).unwrap();
    let params = aruco::DetectorParameters::create().unwrap();
    let mut case = Case::default();
    for k in 0..FRAMES {
        let robots = cvf::random_robots(ROBOTS, seed + k);
        let g = cvf::frame(&cam, &robots, blur_px, BlurIn::Light, noise, seed + k);
        assert!(g.warp_error_px < 0.01, "warp error {} px", g.warp_error_px);
        let config = TrackerConfig::robotarium(cvf::MARKER_HEIGHT_M);
        let mut tracker = Tracker::new(calib.clone(), config).unwrap();
        let frame = Frame {
            index: 0,
            t_s: 0.0,
            image: g.image,
        };
        let tracked = tracker.track(&frame).unwrap();
        case.frame_s.push(tracked.stage_time_s.total_s());
        let mut found = 0;
        for r in &g.truth {
            if let Some(p) = tracked.pose(r.id) {
                found += 1;
                case.position_m.push((p.x_m - r.x_m).hypot(p.y_m - r.y_m));
                case.heading_rad
                    .push(wrap_angle(p.theta_rad - r.theta_rad).abs());
            }
        }
        // Nothing is reported that is not there.
        for p in &tracked.poses {
            assert!(
                g.truth.iter().any(|r| r.id == p.id),
                "frame {k}: robot {} reported but not in the frame",
                p.id
            );
        }
        case.found.push(found);

        let gray = frame.to_gray().unwrap();
        let mut corners = Vector::<Vector<Point2f>>::new();
        let mut ids = Vector::<i32>::new();
        let mut rejected = Vector::<Vector<Point2f>>::new();
        aruco::detect_markers(&gray, &dict, &mut corners, &mut ids, &params, &mut rejected)
            .unwrap();
        let robot_ids: Vec<i32> = g.truth.iter().map(|r| r.id as i32).collect();
        case.opencv_found
            .push(ids.iter().filter(|id| robot_ids.contains(id)).count());
    }
    case
}

#[test]
fn the_generated_frames_follow_project_points() {
    // The generator's own check: each marker's warp stays within a hundredth of a pixel
    // of the lens model at its 7 x 7 cell corners, and the truth is the corners' own.
    let cam = Camera::off_centre();
    let robots = cvf::random_robots(ROBOTS, 1);
    let g = cvf::frame(&cam, &robots, 0.0, BlurIn::Light, 0.0, 1);
    println!("largest warp error {:.5} px", g.warp_error_px);
    assert!(g.warp_error_px < 0.01);
    for (m, t) in robots.iter().zip(&g.truth) {
        assert!((t.x_m - m.centre_m[0]).hypot(t.y_m - m.centre_m[1]) < 1e-12);
        assert!(wrap_angle(t.theta_rad - m.right_rad).abs() < 1e-12);
    }
    // The markers are about 11 px across from 3.2 m.
    let c = cam.project(&robots[4].corners_m());
    let side = (c[0][0] - c[1][0]).hypot(c[0][1] - c[1][1]);
    assert!((10.0..12.5).contains(&side), "{side} px");
}

#[test]
fn clean_independent_frames_every_robot_with_the_testbeds_heading() {
    let case = run(0.0, 0.0, 100);
    case.report("clean");
    assert!(case.found.iter().all(|n| *n == ROBOTS), "{:?}", case.found);
    assert!(Case::mean(&case.position_m) <= 1e-3);
    assert!(Case::max(&case.position_m) <= 2e-3);
    assert!(Case::mean(&case.heading_rad).to_degrees() <= 0.5);
    assert!(Case::max(&case.heading_rad).to_degrees() <= 1.5);
}

#[test]
fn blurred_independent_frames_fifteen_of_sixteen() {
    // Gaussian blur of 0.8 px (in linear light, a lens's) and sensor noise of 2 grey levels.
    let case = run(0.8, 2.0, 200);
    case.report("blur 0.8 px + noise 2");
    assert!(case.found.iter().all(|n| *n >= 15), "{:?}", case.found);
    assert!(Case::mean(&case.position_m) <= 2e-3);
    assert!(Case::max(&case.position_m) <= 2e-3);
    assert!(Case::mean(&case.heading_rad).to_degrees() <= 1.0);
    assert!(Case::max(&case.heading_rad).to_degrees() <= 1.0);
}

#[test]
fn noisier_independent_frames_twelve_of_sixteen() {
    // Blur of 1 px and noise of 4 grey levels: a webcam's frame.
    let case = run(1.0, 4.0, 300);
    case.report("blur 1.0 px + noise 4");
    assert!(case.found.iter().all(|n| *n >= 12), "{:?}", case.found);
    assert!(Case::mean(&case.position_m) <= 2e-3);
    assert!(Case::max(&case.position_m) <= 2e-3);
    assert!(Case::mean(&case.heading_rad).to_degrees() <= 1.0);
    assert!(Case::max(&case.heading_rad).to_degrees() <= 1.0);
}

/// A sequence tracked by one tracker with its defaults (the previous frame's markers as
/// the prior, a full search every 10th frame): the robots drive (swinging 3 cm either way
/// once a second, turning at 1 rad/s), each frame with its own noise.
fn run_sequence(blur_px: f64, noise: f64, seed: u64, frames: u64) -> Case {
    let cam = Camera::off_centre();
    let calib = CameraCalibration::robotarium_1280x720().unwrap();
    let start = cvf::random_robots(ROBOTS, seed);
    let mut tracker = Tracker::new(calib, TrackerConfig::robotarium(cvf::MARKER_HEIGHT_M)).unwrap();
    let mut case = Case::default();
    for k in 0..frames {
        let t = k as f64 / 30.0;
        let swing = 0.03 * (std::f64::consts::TAU * t).sin();
        let robots: Vec<cvf::Placed> = start
            .iter()
            .enumerate()
            .map(|(i, r)| cvf::Placed {
                centre_m: [
                    r.centre_m[0] + swing * 0.6f64.cos(),
                    r.centre_m[1] + swing * 0.6f64.sin(),
                ],
                right_rad: r.right_rad + if i % 2 == 0 { t } else { -t },
                ..*r
            })
            .collect();
        let g = cvf::frame(&cam, &robots, blur_px, BlurIn::Light, noise, seed + k);
        let frame = Frame {
            index: k,
            t_s: t,
            image: g.image,
        };
        let tracked = tracker.track(&frame).unwrap();
        // The first frame is a full search with no prior; the time is the rest's.
        if k > 0 {
            case.frame_s.push(tracked.stage_time_s.total_s());
        }
        let mut found = 0;
        for r in &g.truth {
            if let Some(p) = tracked.pose(r.id) {
                found += 1;
                case.position_m.push((p.x_m - r.x_m).hypot(p.y_m - r.y_m));
                case.heading_rad
                    .push(wrap_angle(p.theta_rad - r.theta_rad).abs());
            }
        }
        for p in &tracked.poses {
            assert!(
                g.truth.iter().any(|r| r.id == p.id),
                "frame {k}: robot {} reported but not in the frame",
                p.id
            );
        }
        case.found.push(found);
    }
    case
}

#[test]
fn a_tracked_sequence_of_blurred_and_noisier_independent_frames() {
    for (blur_px, noise, seed, least) in [(0.8, 2.0, 400, 15), (1.0, 4.0, 500, 12)] {
        let case = run_sequence(blur_px, noise, seed, 12);
        case.report(&format!(
            "tracked sequence, blur {blur_px} px + noise {noise}"
        ));
        assert!(case.found.iter().all(|n| *n >= least), "{:?}", case.found);
        assert!(Case::mean(&case.position_m) <= 2e-3);
        assert!(Case::max(&case.position_m) <= 2e-3);
        assert!(Case::mean(&case.heading_rad).to_degrees() <= 1.0);
        assert!(Case::max(&case.heading_rad).to_degrees() <= 1.0);
    }
}

#[test]
fn the_noise_estimate_finds_opencvs_noise() {
    // `noise_level` decides whether the outline search smooths the frame first: it must
    // read OpenCV's `randn` noise on these frames, blurred or not, and nothing on a clean one.
    let cam = Camera::off_centre();
    let robots = cvf::random_robots(ROBOTS, 7);
    for (blur_px, noise) in [(0.0, 0.0), (0.8, 1.0), (0.8, 2.0), (1.0, 4.0), (0.0, 4.0)] {
        let g = cvf::frame(&cam, &robots, blur_px, BlurIn::Light, noise, 7);
        let frame = Frame {
            index: 0,
            t_s: 0.0,
            image: g.image,
        };
        let estimate = twin_track::noise_level(&frame.to_gray().unwrap()).unwrap();
        println!("blur {blur_px} px, noise {noise}: estimated {estimate:.2}");
        assert!(
            (estimate - noise).abs() <= 0.1 * noise + 0.25,
            "blur {blur_px} noise {noise}: estimated {estimate}"
        );
    }
}

#[test]
fn robots_coming_into_view_are_found_within_full_search_every_frames() {
    // Eight robots in view from the start; eight more come into view one a frame from
    // frame 3, so that they meet the rolling search's bands at every phase. A robot at
    // rest is found within `full_search_every` frames of coming into view, one that moves
    // within one more; then it is followed in every frame. No frame after the first
    // searches the whole frame: a newcomer costs nothing extra.
    let cam = Camera::off_centre();
    let calib = CameraCalibration::robotarium_1280x720().unwrap();
    let config = TrackerConfig::robotarium(cvf::MARKER_HEIGHT_M);
    let bands = u64::from(config.full_search_every);
    let start = cvf::random_robots(ROBOTS, 600);
    let appears = |i: usize| if i < 8 { 0 } else { 3 + (i as u64 - 8) };
    for moving in [false, true] {
        let mut tracker = Tracker::new(calib.clone(), config.clone()).unwrap();
        let mut first_seen: Vec<Option<u64>> = vec![None; ROBOTS];
        let mut rows_searched = vec![false; 720];
        for k in 0..3 + 8 + bands + 1 {
            let t = k as f64 / 30.0;
            let swing = if moving {
                0.03 * (std::f64::consts::TAU * t).sin()
            } else {
                0.0
            };
            let robots: Vec<cvf::Placed> = start
                .iter()
                .enumerate()
                .filter(|(i, _)| appears(*i) <= k)
                .map(|(_, r)| cvf::Placed {
                    centre_m: [r.centre_m[0] + swing, r.centre_m[1] + 0.5 * swing],
                    ..*r
                })
                .collect();
            let g = cvf::frame(&cam, &robots, 0.8, BlurIn::Light, 2.0, 600 + k);
            let frame = Frame {
                index: k,
                t_s: t,
                image: g.image,
            };
            let tracked = tracker.track(&frame).unwrap();
            assert_eq!(tracked.full_search, k == 0, "frame {k}");
            if let Some([a, b]) = tracked.band_rows_px {
                rows_searched[a as usize..b as usize].fill(true);
            }
            for p in &tracked.poses {
                assert!(
                    robots.iter().any(|r| r.id == p.id),
                    "frame {k}: robot {} reported but not in the frame",
                    p.id
                );
            }
            for (i, r) in start.iter().enumerate() {
                let seen = tracked.pose(r.id).is_some();
                if seen && first_seen[i].is_none() {
                    first_seen[i] = Some(k);
                }
                if let Some(first) = first_seen[i] {
                    assert!(
                        seen,
                        "moving {moving}: robot {} lost at frame {k} (found at {first})",
                        r.id
                    );
                }
            }
        }
        let bound = bands + u64::from(moving);
        for (i, r) in start.iter().enumerate() {
            let first = first_seen[i].unwrap_or(u64::MAX);
            println!(
                "moving {moving}: robot {} in view from frame {}, found at {first}",
                r.id,
                appears(i)
            );
            assert!(
                first >= appears(i) && first < appears(i) + bound,
                "moving {moving}: robot {} in view from frame {}, found at {first}",
                r.id,
                appears(i)
            );
        }
        assert!(
            rows_searched.iter().all(|r| *r),
            "every row is in some band"
        );
    }
}

#[test]
fn a_followed_marker_replaced_by_another_is_not_kept_under_its_old_id() {
    // A followed marker's id is ranked against every code only one frame in four (or when
    // its fit's residual jumps); in between its own pattern's fit keeps it. Here robot A's
    // marker is swapped for an id no robot has, in place, at every phase of the four: the
    // old id must not be reported from that frame on, and the new one must be found.
    let cam = Camera::off_centre();
    let calib = CameraCalibration::robotarium_1280x720().unwrap();
    let config = TrackerConfig::robotarium(cvf::MARKER_HEIGHT_M);
    let start = cvf::random_robots(ROBOTS, 700);
    let spare = (0..47)
        .find(|id| start.iter().all(|r| r.id != *id))
        .unwrap();
    for swap_at in 3..7u64 {
        let mut tracker = Tracker::new(calib.clone(), config.clone()).unwrap();
        let old = start[5].id;
        let mut new_found = None;
        for k in 0..swap_at + 4 {
            let t = k as f64 / 30.0;
            let robots: Vec<cvf::Placed> = start
                .iter()
                .enumerate()
                .map(|(i, r)| cvf::Placed {
                    id: if i == 5 && k >= swap_at { spare } else { r.id },
                    centre_m: [r.centre_m[0] + 0.2 * t, r.centre_m[1]],
                    right_rad: r.right_rad + t,
                    ..*r
                })
                .collect();
            let g = cvf::frame(&cam, &robots, 0.8, BlurIn::Light, 2.0, 700 + k);
            let frame = Frame {
                index: k,
                t_s: t,
                image: g.image,
            };
            let tracked = tracker.track(&frame).unwrap();
            for p in &tracked.poses {
                assert!(
                    robots.iter().any(|r| r.id == p.id),
                    "swapped at {swap_at}: frame {k}: robot {} reported but not in the frame",
                    p.id
                );
            }
            if k < swap_at {
                assert!(
                    tracked.pose(old).is_some(),
                    "swapped at {swap_at}: frame {k}"
                );
            }
            if tracked.pose(spare).is_some() && new_found.is_none() {
                new_found = Some(k);
            }
        }
        println!("swapped at {swap_at}: the new id found at frame {new_found:?}");
        assert_eq!(new_found, Some(swap_at), "swapped at {swap_at}");
    }
}

#[test]
fn a_reference_marker_covered_is_not_carried() {
    // The reference markers do not move, so outside their turn to be ranked their corners
    // are carried while their pixels match the last frame's; one half covered (a patch
    // of grey painted over its right half and its quiet zone in frames 6-11: the left half
    // still matches where it was) must drop out of the arena fit at once, whatever its
    // turn, and come back when uncovered.
    let cam = Camera::off_centre();
    let calib = CameraCalibration::robotarium_1280x720().unwrap();
    let config = TrackerConfig::robotarium(cvf::MARKER_HEIGHT_M);
    let robots = cvf::random_robots(ROBOTS, 800);
    let covered = cvf::reference_markers()[1];
    let px = cam.project(&covered.corners_m());
    let lo = |k: usize| px.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min) - 4.0;
    let hi = |k: usize| px.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max) + 4.0;
    let mid = 0.5 * (lo(0) + hi(0));
    let rect = opencv::core::Rect::new(
        mid as i32,
        lo(1) as i32,
        (hi(0) - mid) as i32,
        (hi(1) - lo(1)) as i32,
    );
    let back_by = 12 + u64::from(config.full_search_every);
    let mut tracker = Tracker::new(calib, config).unwrap();
    for k in 0..=back_by {
        let mut g = cvf::frame(&cam, &robots, 0.8, BlurIn::Light, 2.0, 800 + k);
        let hidden = (6..12).contains(&k);
        if hidden {
            opencv::imgproc::rectangle(
                &mut g.image,
                rect,
                opencv::core::Scalar::all(150.0),
                -1,
                opencv::imgproc::LINE_8,
                0,
            )
            .unwrap();
        }
        let frame = Frame {
            index: k,
            t_s: k as f64 / 30.0,
            image: g.image,
        };
        let tracked = tracker.track(&frame).unwrap();
        let seen = tracked.references_seen.contains(&covered.id);
        println!(
            "frame {k}: covered {hidden}, reference {} seen {seen}, arena {:?}",
            covered.id, tracked.arena
        );
        // Back in view it is found by the rolling search, within `full_search_every`.
        if k < 6 || hidden {
            assert_eq!(seen, !hidden, "frame {k}");
        }
        if k >= back_by {
            assert!(seen, "frame {k}");
        }
    }
}
