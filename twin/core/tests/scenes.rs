//! Every bundled scene loads, runs with its own seed and meets the outcome
//! its experiment promises. A scene that misses its outcome is a failing
//! test; a scene without an outcome test fails `every_scene_has_a_test`.
//!
//! Safety is asserted as the barrier certificates must deliver it: zero
//! damage and no pair of robots closer than the scene's `D_s`, less
//! `scene_run::DS_TOLERANCE_M` for what one frame of camera noise (2 mm per
//! axis) and the 30 Hz step can take.
//!
//! Run with `--nocapture` to see each scene's measured outcome.

use twin_control::consensus::heading_spread_rad;
use twin_control::coverage::Density;
use twin_control::formation::{formation_error_m, regular_polygon_distances};
use twin_control::mapping::projection_point;
use twin_control::resilient::{convex_hull, in_convex_polygon};
use twin_core::scene::Scene;

mod scene_run;
use scene_run::{Run, centroid, dist, param, points, scenes_dir, spread};

/// The scenes with an outcome test below (keep in step with `scenes/`).
const TESTED: [&str; 10] = [
    "attitude_sync9",
    "consensus",
    "coverage_r13",
    "demo",
    "hexagon6",
    "leader_follower",
    "operate3",
    "rendezvous_faulty",
    "swap10",
    "waypoints",
];

#[test]
fn every_scene_has_a_test() {
    let mut names: Vec<String> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| Scene::load(&p).unwrap_or_else(|e| panic!("{e}")).name)
        .collect();
    names.sort();
    assert_eq!(
        names, TESTED,
        "each bundled scene needs an outcome test here"
    );
}

/// Go-to scenes: every robot ends within 5 cm of its goal, safely.
fn assert_go_to_outcome(name: &str) {
    let run = Run::of(name);
    let goals = points(&param(&run.scene, "goals"));
    let worst = run
        .last()
        .iter()
        .zip(&goals)
        .map(|(p, g)| dist([p[0], p[1]], *g))
        .fold(0.0, f64::max);
    eprintln!("{name}: farthest robot {worst:.4} m from its goal");
    assert!(
        worst <= 0.05,
        "{name}: a robot ended {worst:.3} m from its goal"
    );
    run.assert_safe();
}

#[test]
fn swap10_all_reach_their_goals_safely() {
    assert_go_to_outcome("swap10");
}

#[test]
fn demo_all_reach_their_goals_safely() {
    assert_go_to_outcome("demo");
}

#[test]
fn hexagon6_forms_the_hexagon() {
    let run = Run::of("hexagon6");
    let side = param(&run.scene, "polygon_side_m").as_float().unwrap();
    let d = regular_polygon_distances(6, side);
    let start = formation_error_m(&run.positions(0), &d);
    let end = formation_error_m(&run.positions(run.poses.len() - 1), &d);
    eprintln!(
        "hexagon6: worst side/diagonal error {start:.3} m at the start, {end:.4} m at the end"
    );
    assert!(
        end <= 0.02,
        "hexagon6: a side or diagonal is {end:.3} m off"
    );
    run.assert_safe();
}

/// The cooperating robots gather as tightly as the barriers allow (within
/// 10 cm of the tightest pentagon), stay gathered while the
/// malicious robot keeps charging through, and meet inside the hull of
/// their own starts. The hull is checked with the barriers' slack: the
/// algorithm never leaves it, but a barrier dodging the charging robot can
/// push a cooperating robot a little.
#[test]
fn rendezvous_faulty_gathers_despite_the_malicious_robot() {
    let run = Run::of("rendezvous_faulty");
    let bad = run.scene.robot_index(twin_core::RobotId(5)).unwrap();
    let good = |step: usize| -> Vec<[f64; 2]> {
        let mut p = run.positions(step);
        p.remove(bad);
        p
    };
    let last = run.poses.len() - 1;
    let end = good(last);
    // The barriers keep the projection points D_s + 2 d apart (d ahead of
    // the axles): the tightest five can be is a regular pentagon of that side.
    let s = &run.scene.safety;
    let si_ds = s.safety_distance_m.unwrap() + 2.0 * s.projection_distance_m;
    let tightest = si_ds / (2.0 * (std::f64::consts::PI / 5.0).sin());
    let hull = convex_hull(&good(0));
    let meeting = centroid(&end);
    // The last 20 s: the group holds still while the malicious robot roams.
    let from = run.step_at(run.scene.duration_s - 20.0);
    let drift = dist(centroid(&good(from)), meeting);
    let roamed: f64 = (from..last)
        .map(|k| dist(run.positions(k)[bad], run.positions(k + 1)[bad]))
        .sum();
    let nearest = (from..=last)
        .map(|k| dist(run.positions(k)[bad], centroid(&good(k))))
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "rendezvous_faulty: spread {:.3} m -> {:.3} m (tightest {tightest:.3} m); \
         last 20 s: group drift {drift:.3} m, malicious robot drove {roamed:.2} m, came within {nearest:.2} m",
        spread(&good(0)),
        spread(&end)
    );
    assert!(
        spread(&end) <= tightest + 0.10,
        "not gathered: spread {:.3} m",
        spread(&end)
    );
    assert!(drift <= 0.10, "the group was dragged {drift:.3} m");
    assert!(
        roamed >= 1.0 && nearest <= 0.5,
        "the malicious robot did not attack"
    );
    assert!(
        in_convex_polygon(meeting, &hull, 0.10),
        "met outside their hull: {meeting:?}"
    );
    run.assert_safe();
}

/// The malicious robot's random legs come from the controller's seeded
/// stream: two runs are the same, bit for bit.
#[test]
fn rendezvous_faulty_is_repeatable() {
    let (a, b) = (Run::of("rendezvous_faulty"), Run::of("rendezvous_faulty"));
    assert_eq!(a.poses, b.poses);
}

#[test]
fn attitude_sync9_synchronizes_headings_and_speeds() {
    let run = Run::of("attitude_sync9");
    let spread_at =
        |k: usize| heading_spread_rad(&run.poses[k].iter().map(|p| p[2]).collect::<Vec<_>>());
    let last_s = run.step_at(run.scene.duration_s - 2.0)..run.poses.len();
    let heading = last_s.clone().map(spread_at).fold(0.0, f64::max);
    let speed = last_s
        .map(|k| {
            let v: Vec<f64> = run.applied[k].iter().map(|u| u[0]).collect();
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        })
        .fold(0.0, f64::max);
    eprintln!(
        "attitude_sync9: heading spread {:.3} rad -> {heading:.4} rad, speed spread {speed:.5} m/s (last 2 s)",
        spread_at(0)
    );
    assert!(
        heading < 0.05,
        "headings not synchronized: {heading:.3} rad"
    );
    assert!(speed < 0.002, "speeds disagree by {speed:.4} m/s");
    run.assert_safe();
}

#[test]
fn coverage_r13_cost_decreases_and_converges() {
    let run = Run::of("coverage_r13");
    let s = &run.scene;
    let image: Vec<String> = param(s, "density_image")
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap().to_string())
        .collect();
    let region: Vec<f64> = param(s, "density_region_m")
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    let density = Density::from_text_image(
        &image,
        [region[0], region[1], region[2], region[3]],
        1.0,
        0.05,
        4,
    )
    .unwrap();
    let cost = |k: usize| density.voronoi(&run.positions(k)).cost;
    let per_s: Vec<f64> = (0..=s.duration_s as usize)
        .map(|t| cost(run.step_at(t as f64)))
        .collect();
    let (h0, hend) = (per_s[0], *per_s.last().unwrap());
    let rises = per_s
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::MIN, f64::max);
    let last10 = (per_s[per_s.len() - 11] - hend).abs();
    eprintln!(
        "coverage_r13: cost {h0:.5} -> {hend:.5} ({:.0} %), largest 1 s rise {:.2} % of the start, last 10 s change {:.2} %",
        100.0 * hend / h0,
        100.0 * rises / h0,
        100.0 * last10 / h0
    );
    assert!(
        hend < 0.6 * h0,
        "the cost fell only to {:.0} %",
        100.0 * hend / h0
    );
    assert!(
        rises <= 0.01 * h0,
        "the cost rose by {:.2} % of its start in one second",
        100.0 * rises / h0
    );
    assert!(
        last10 <= 0.01 * h0,
        "not converged: {:.2} % in the last 10 s",
        100.0 * last10 / h0
    );
    run.assert_safe();
}

#[test]
fn waypoints_visits_the_track_in_order() {
    let run = Run::of("waypoints");
    let wps = points(&param(&run.scene, "waypoints"));
    let track: Vec<[f64; 2]> = run.poses.iter().map(|p| [p[0][0], p[0][1]]).collect();
    let mut k = 0;
    for p in &track {
        if k < wps.len() && dist(*p, wps[k]) <= 0.05 {
            k += 1;
        }
    }
    let closest: Vec<f64> = wps
        .iter()
        .map(|w| {
            track
                .iter()
                .map(|p| dist(*p, *w))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let end = dist([run.last()[0][0], run.last()[0][1]], *wps.last().unwrap());
    eprintln!(
        "waypoints: {k} of {} reached in order, closest {closest:.3?}, final error {end:.4} m",
        wps.len()
    );
    assert_eq!(k, wps.len(), "waypoint {k} never reached within 5 cm");
    assert!(end <= 0.02, "stopped {end:.3} m from the last waypoint");
    run.assert_safe();
}

/// The robots meet: every robot ends within the standoff (plus 12 cm) of
/// its two cycle neighbours (projection points, which the controller
/// steers), the group has contracted, holds still (the standoff keeps it
/// from pressing on the barriers) and met inside the hull of its starts.
#[test]
fn consensus_meets_and_holds_still() {
    let run = Run::of("consensus");
    let d = run.scene.safety.projection_distance_m;
    let standoff = param(&run.scene, "standoff_m").as_float().unwrap();
    let points = |k: usize| -> Vec<[f64; 2]> {
        run.poses[k]
            .iter()
            .map(|p| projection_point(*p, d))
            .collect()
    };
    let last = run.poses.len() - 1;
    let (start, end) = (points(0), points(last));
    let n = end.len();
    let worst_edge = (0..n)
        .map(|i| dist(end[i], end[(i + 1) % n]))
        .fold(0.0, f64::max);
    let drift = dist(
        centroid(&points(run.step_at(run.scene.duration_s - 10.0))),
        centroid(&end),
    );
    eprintln!(
        "consensus: spread {:.3} m -> {:.3} m, longest cycle edge {worst_edge:.3} m (standoff {standoff} m), \
         drift in the last 10 s {drift:.3} m, average moved {:.3} m",
        spread(&start),
        spread(&end),
        dist(centroid(&start), centroid(&end))
    );
    assert!(
        worst_edge <= standoff + 0.12,
        "neighbours {worst_edge:.3} m apart"
    );
    assert!(
        spread(&end) <= 0.6 * spread(&start),
        "not contracted: spread {:.3} m",
        spread(&end)
    );
    assert!(drift <= 0.02, "the group drifts: {drift:.3} m in 10 s");
    assert!(
        in_convex_polygon(centroid(&end), &convex_hull(&start), 0.0),
        "met outside the start hull"
    );
    run.assert_safe();
}

#[test]
fn leader_follower_tours_and_keeps_formation() {
    assert_tour_in_formation("leader_follower", &[[0, 1], [1, 2], [1, 3], [2, 3]]);
}

/// `twin operate`'s experiment: the same leader-follower tour with 3 robots
/// in a triangle.
#[test]
fn operate3_tours_and_keeps_formation() {
    assert_tour_in_formation("operate3", &[[0, 1], [1, 2], [0, 2]]);
}

/// Leader-follower scenes: the leader reaches every waypoint in order and,
/// after 20 s, the network's edges stay within 0.1 m of the desired
/// distance (their mean within 0.05 m), safely.
fn assert_tour_in_formation(name: &str, edges: &[[usize; 2]]) {
    let run = Run::of(name);
    let wps = points(&param(&run.scene, "waypoints"));
    let mut k = 0;
    for poses in &run.poses {
        if k < wps.len() && dist([poses[0][0], poses[0][1]], wps[k]) <= 0.06 {
            k += 1;
        }
    }
    let want = param(&run.scene, "desired_distance_m").as_float().unwrap();
    let from = run.step_at(20.0);
    let (mut lo, mut hi, mut sum, mut count) = (f64::MAX, 0.0_f64, 0.0, 0.0);
    for step in from..run.poses.len() {
        let p = run.positions(step);
        for &[a, b] in edges {
            let d = dist(p[a], p[b]);
            (lo, hi, sum, count) = (lo.min(d), hi.max(d), sum + d, count + 1.0);
        }
    }
    eprintln!(
        "{name}: {k} of {} waypoints reached; edges after 20 s in [{lo:.3}, {hi:.3}] m, mean {:.3} m (desired {want} m)",
        wps.len(),
        sum / count
    );
    assert_eq!(k, wps.len(), "{name}: the leader missed waypoint {k}");
    assert!(
        lo >= want - 0.1 && hi <= want + 0.1,
        "{name}: formation lost: edges in [{lo:.3}, {hi:.3}] m"
    );
    assert!(
        (sum / count - want).abs() <= 0.05,
        "{name}: mean edge {:.3} m",
        sum / count
    );
    run.assert_safe();
}
