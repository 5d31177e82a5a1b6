//! Mixed experiments end to end over loopback: the twin runs a swap10-style scene
//! in which 3 of the 10 robots are physical (emulated GRITSBots from
//! `gritsbot-emu`, behind a real bridge, tracked by the emulator's ground-truth
//! feed) and 7 are virtual. One world: barriers keep every pair apart, the twin's
//! view of the physical robots follows their true trajectories, and a robot whose
//! link dies mid-run stops, is held as an obstacle, and rejoins.
//!
//! Each run takes its scene's duration in wall time (the bridge paces the twin).

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use common::{emulator, registry, test_config};
use hwbridge::{Bridge, Condition, EventKind};
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{StepRecord, Twin};
use twin_core::scene::{RobotKind, Scene};

/// Scene ids of the physical robots.
const PHYSICAL: [u32; 3] = [0, 3, 6];
/// The scene's safety distance (m).
const D_S_M: f64 = 0.2;
/// What the twin's own scene tests allow under `D_s`: one frame of camera noise.
const DS_TOLERANCE_M: f64 = 0.005;

/// The bundled mixed scene (`config/swap10_mixed.toml`): ten robots on a 0.6 m
/// circle swap places, each taking the place of the robot three further round, on
/// chords that cross all over the circle's inner part; the barriers alone keep them
/// apart. (Swapping with the robot opposite, all through the centre, jams the go-to
/// law head-on.) Robots 0, 3 and 6 are physical.
fn swap10(duration_s: f64) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/config/swap10_mixed.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replace("duration_s = 30.0", &format!("duration_s = {duration_s}"));
    let scene = Scene::parse(&text, path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.safety.safety_distance_m, Some(D_S_M));
    scene
}

/// How far robot `i` ended from its goal (the place of robot `i + 3`).
fn miss_m(scene: &Scene, i: usize, end: [f64; 3]) -> f64 {
    let g = scene.robots[(i + 3) % 10].pose;
    (end[0] - g[0]).hypot(end[1] - g[1])
}

/// Scene indices and initial poses of the physical robots.
fn physical(scene: &Scene) -> (Vec<usize>, Vec<[f64; 3]>) {
    scene
        .robots
        .iter()
        .enumerate()
        .filter(|(_, r)| r.kind == RobotKind::Physical)
        .map(|(i, r)| (i, r.pose))
        .unzip()
}

#[test]
fn three_physical_and_seven_virtual_robots_swap_places_in_one_world() {
    let scene = swap10(30.0);
    let (idx, poses) = physical(&scene);
    let bridge = Bridge::start(&test_config(registry(&PHYSICAL, None))).unwrap();
    let emu = emulator(3, bridge.local_addr(), bridge.pose_addr(), &poses);
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    let handle = bridge.handle();
    let mut twin = Twin::new(&scene, &ControllerRegistry::builtin(), scene.seed)
        .unwrap()
        .with_fleet(Box::new(bridge));
    assert_eq!(twin.physical_robots(), idx.as_slice());

    // The twin's view of each physical robot against its true pose right after the
    // step (the emulator's ground truth, in-process).
    let mut worst_m: f64 = 0.0;
    let mut sum_m = 0.0;
    let mut samples = 0u32;
    let summary = twin.run(|r: &StepRecord| {
        let truth = emu.truth();
        for (k, &i) in idx.iter().enumerate() {
            let t = truth.get(k).unwrap();
            let v = r.true_poses[i];
            let e = (v[0] - t.x_m).hypot(v[1] - t.y_m);
            worst_m = worst_m.max(e);
            sum_m += e;
            samples += 1;
        }
    });
    let mean_m = sum_m / f64::from(samples);
    let min_m = summary.min_pair_distance_m.unwrap();
    eprintln!(
        "mixed swap: closest pair {min_m:.4} m (D_s {D_S_M}), damage {} J, view vs truth \
         mean {mean_m:.4} m, worst {worst_m:.4} m",
        summary.damage_j
    );
    assert!(
        min_m >= D_S_M - DS_TOLERANCE_M,
        "a pair came {min_m} m close"
    );
    assert_eq!(summary.damage_j, 0.0);
    // The feed is exact (ground truth) and arrives at 30 Hz: the view is at most one
    // frame (33 ms) plus the step's own run (a few ms) behind. At the top speed,
    // 0.15 m/s through the gap 0.8645, that is 5-6 mm; the worst case allows
    // 100 ms of scheduling delay on a loaded machine (13 mm) and the
    // stepper's last whole step.
    assert!(worst_m < 0.02, "view vs truth: worst {worst_m} m");
    assert!(mean_m < 0.008, "view vs truth: mean {mean_m} m");
    for (i, r) in summary.robots.iter().enumerate() {
        eprintln!(
            "robot {}: {:?} ends {:.3} m from its goal, {} steps modified by the barriers",
            r.id,
            r.kind,
            miss_m(&scene, i, r.final_pose),
            r.modified_steps
        );
    }
    for (i, r) in summary.robots.iter().enumerate() {
        let kind = if idx.contains(&i) {
            RobotKind::Physical
        } else {
            RobotKind::Virtual
        };
        assert_eq!(r.kind, kind);
        assert_eq!(r.lost_steps, 0, "robot {} was lost", r.id);
        // Every robot, physical or virtual, arrived. The barriers keep projection
        // points (5 cm ahead of the axles) D_s + 10 cm apart, and neighbouring
        // goals are 0.37 m apart: a robot parked askew can hold a neighbour a few
        // centimetres short.
        let d = miss_m(&scene, i, r.final_pose);
        assert!(d < 0.06, "robot {} ended {d} m from its goal", r.id);
    }
    let report = handle.report();
    assert!(
        report.robots.iter().all(|r| r.link.commands_sent > 600),
        "{report:?}"
    );
    assert!(
        !handle
            .events()
            .iter()
            .any(|e| matches!(e.kind, EventKind::Lost { .. }))
    );
}

#[test]
fn a_physical_robot_whose_link_dies_stops_is_held_and_rejoins() {
    let scene = swap10(30.0);
    let (idx, poses) = physical(&scene);
    let (proxy, bridge) = common::bridge_behind_relay(&PHYSICAL, 9);
    let emu = emulator(3, proxy.front(), bridge.pose_addr(), &poses);
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    let handle = bridge.handle();
    let mut twin = Twin::new(&scene, &ControllerRegistry::builtin(), scene.seed)
        .unwrap()
        .with_fleet(Box::new(bridge));
    // Robot 3 (emulated robot 1) loses its link 3 s in, for 3 s.
    let victim = emu.robots()[1].addr;
    let victim_index = idx[1];
    let (kill_step, restore_step) = (90u64, 180u64);
    let stop = AtomicBool::new(false);
    let mut kill_emu_s = 0.0;
    let mut lost_at_step = None;
    let mut lost_after_restore = false;
    let mut at_restore = [0.0; 3];
    let (summary, samples) = std::thread::scope(|s| {
        let sampler = s.spawn(|| common::sample_truth(&emu, &stop));
        let summary = twin.run(|r: &StepRecord| {
            if r.step == kill_step {
                proxy.set(|f| f.dead.push(victim));
                kill_emu_s = emu.truth().t_secs;
            }
            if r.step == restore_step {
                proxy.set(|f| f.dead.clear());
                at_restore = r.true_poses[victim_index];
            }
            if r.lost[victim_index] && lost_at_step.is_none() {
                lost_at_step = Some(r.step);
            }
            if r.step > restore_step + 30 && r.lost[victim_index] {
                lost_after_restore = true;
            }
        });
        stop.store(true, Ordering::Relaxed);
        (summary, sampler.join().unwrap())
    });
    let moved_at = common::last_moved_s(&samples, 1, kill_emu_s, kill_emu_s + 2.0);
    let stop_s = moved_at - kill_emu_s;
    let lost_at_step = lost_at_step.expect("never marked lost");
    let min_m = summary.min_pair_distance_m.unwrap();
    eprintln!(
        "dead link: stopped {stop_s:.3} s after the kill, lost from step {lost_at_step} \
         (killed at {kill_step}), {} lost steps, closest pair {min_m:.4} m",
        summary.robots[victim_index].lost_steps
    );
    // The robot's watchdog: 500 ms after its last datagram (which left before the
    // kill), detected at its next 5 ms poll; samples 1 ms apart.
    assert!(stop_s <= 0.51, "stopped {stop_s} s after the kill");
    // The bridge calls the link down after 0.35 s of silence; the twin sees it at
    // its next step: within 0.5 s (15 steps).
    assert!(
        lost_at_step > kill_step && lost_at_step <= kill_step + 15,
        "lost at {lost_at_step}"
    );
    // The others were kept safe from the held robot and each other.
    assert!(
        min_m >= D_S_M - DS_TOLERANCE_M,
        "a pair came {min_m} m close"
    );
    assert_eq!(summary.damage_j, 0.0);
    // It rejoined, and drove on towards its goal.
    assert!(
        !lost_after_restore,
        "not followed again after the link returned"
    );
    assert!(has_recovered(&handle, PHYSICAL[1]));
    let r = &summary.robots[victim_index];
    let (before, after) = (
        miss_m(&scene, victim_index, at_restore),
        miss_m(&scene, victim_index, r.final_pose),
    );
    eprintln!(
        "dead link: robot 3 {before:.3} m from its goal when the link returned, {after:.3} m at the end"
    );
    assert!(
        after < before - 0.2,
        "robot 3 did not drive on: {before} m -> {after} m"
    );
    assert!(handle.events().iter().any(|e| e.robot == Some(3)
        && e.kind
            == EventKind::Lost {
                condition: Condition::LinkDown
            }));
}

fn has_recovered(handle: &hwbridge::BridgeHandle, id: u32) -> bool {
    handle
        .events()
        .iter()
        .any(|e| e.robot == Some(id) && matches!(e.kind, EventKind::Recovered { .. }))
}
