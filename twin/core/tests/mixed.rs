//! Mixed experiments in the core: a physical robot followed through a
//! `Fleet` is a kinematic body the virtual robots collide with, and a lost
//! one is held still and commanded to stop.

use std::sync::{Arc, Mutex};

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{Fleet, FleetRobot, Lost, TrackedPose, Twin};
use twin_core::scene::Scene;

/// The commands a fleet was sent, by step.
type Commands = Arc<Mutex<Vec<(u64, [f64; 2])>>>;

/// A scripted physical robot: at step k it is at `path(k)`, except during
/// `lost_steps`; records every command it receives.
struct Script {
    path: fn(u64) -> [f64; 3],
    lost_steps: std::ops::Range<u64>,
    commands: Commands,
    finished: Arc<Mutex<bool>>,
}

impl Fleet for Script {
    fn observe(&mut self, step: u64, _time_s: f64, robots: &mut [FleetRobot]) {
        robots[0] = if self.lost_steps.contains(&step) {
            FleetRobot::Lost(Lost::Stale)
        } else {
            FleetRobot::Tracked(TrackedPose {
                pose: (self.path)(step),
                age_s: 0.0,
            })
        };
    }
    fn command(&mut self, step: u64, _time_s: f64, commands: &[[f64; 2]]) {
        self.commands.lock().unwrap().push((step, commands[0]));
    }
    fn finish(&mut self) {
        *self.finished.lock().unwrap() = true;
    }
}

fn scene(barriers: bool) -> Scene {
    Scene::parse(
        &format!(
            r#"
            duration_s = 4.0
            [noise]
            enabled = false
            [safety]
            enabled = {barriers}
            [[robots]]
            id = 0
            kind = "physical"
            pose = [0.3, 0.0, 3.14159]
            [[robots]]
            id = 1
            pose = [-0.3, 0.0, 0.0]
            [controller.constant]
            commands = [[0.0, 0.0], [0.15, 0.0]]
            "#
        ),
        "mixed.toml",
    )
    .unwrap()
}

#[test]
fn virtual_robot_collides_with_a_physical_one() {
    let commands = Arc::new(Mutex::new(Vec::new()));
    let finished = Arc::new(Mutex::new(false));
    let fleet = Script {
        // The physical robot creeps towards the virtual one.
        path: |k| [0.3 - 0.0005 * k as f64, 0.0, std::f64::consts::PI],
        lost_steps: 0..0,
        commands: commands.clone(),
        finished: finished.clone(),
    };
    let s = scene(false);
    let mut twin = Twin::new(&s, &ControllerRegistry::builtin(), 1)
        .unwrap()
        .with_fleet(Box::new(fleet));
    assert_eq!(twin.physical_robots(), &[0]);
    let mut records = Vec::new();
    let summary = twin.run(|r| records.push(r.clone()));
    // The twin's view of the physical robot is its tracked pose.
    for r in &records {
        let want = 0.3 - 0.0005 * r.step as f64;
        assert!(
            (r.true_poses[0][0] - want).abs() < 1e-6,
            "step {}: {:?}",
            r.step,
            r.true_poses[0]
        );
        assert!(!r.lost[0]);
    }
    // The virtual robot hit it: contact, damage, no overlap beyond slop.
    assert!(records.iter().any(|r| r.in_contact[1] && r.in_contact[0]));
    assert!(summary.robots[1].damage_j > 0.0, "{:?}", summary.robots[1]);
    for r in &records {
        let d = (r.poses_after[0][0] - r.poses_after[1][0])
            .hypot(r.poses_after[0][1] - r.poses_after[1][1]);
        assert!(
            d >= s.model.diameter_m - 2e-3,
            "step {}: overlap, centres {d} m apart",
            r.step
        );
    }
    // The physical robot was pushed by nothing: it followed its script.
    let last = records.last().unwrap();
    assert!((last.poses_after[0][0] - (0.3 - 0.0005 * last.step as f64)).abs() < 1e-4);
    // Every step's command went out, and the run's end stopped the fleet.
    assert_eq!(commands.lock().unwrap().len(), records.len());
    assert!(*finished.lock().unwrap());
}

#[test]
fn lost_robot_is_held_and_commanded_to_stop() {
    let commands = Arc::new(Mutex::new(Vec::new()));
    let fleet = Script {
        path: |k| [0.3 + 0.001 * k as f64, 0.5, 0.0],
        lost_steps: 30..60,
        commands: commands.clone(),
        finished: Arc::new(Mutex::new(false)),
    };
    let s = Scene::parse(
        r#"
        duration_s = 3.0
        [noise]
        enabled = false
        [[robots]]
        id = 0
        kind = "physical"
        pose = [0.3, 0.5, 0.0]
        [[robots]]
        id = 1
        pose = [-0.8, -0.5, 0.0]
        [controller.constant]
        commands = [[0.1, 0.0], [0.0, 0.0]]
        "#,
        "lost.toml",
    )
    .unwrap();
    let mut twin = Twin::new(&s, &ControllerRegistry::builtin(), 1)
        .unwrap()
        .with_fleet(Box::new(fleet));
    let mut records = Vec::new();
    let summary = twin.run(|r| records.push(r.clone()));
    for r in &records {
        let lost = (30..60).contains(&r.step);
        assert_eq!(r.lost[0], lost, "step {}", r.step);
        let cmd = commands.lock().unwrap()[r.step as usize].1;
        if lost {
            assert_eq!(cmd, [0.0, 0.0], "a lost robot must be told to stop");
            // Held where it was last seen (step 29).
            assert!((r.true_poses[0][0] - (0.3 + 0.029)).abs() < 1e-9);
        } else {
            assert!(cmd[0] > 0.0);
        }
    }
    assert_eq!(summary.robots[0].lost_steps, 30);
}

#[test]
fn a_robot_first_seen_far_from_its_scene_pose_is_put_there_at_rest() {
    // Expected at (0.3, 0.5); first seen at step 10 against the east wall
    // (1 mm into it, as a tracker's noise puts it), where it stays.
    let at_wall = |_k: u64| [1.6 - 0.054, 0.0, 0.0];
    let fleet = Script {
        path: at_wall,
        lost_steps: 0..10,
        commands: Arc::new(Mutex::new(Vec::new())),
        finished: Arc::new(Mutex::new(false)),
    };
    let s = scene(false);
    let mut twin = Twin::new(&s, &ControllerRegistry::builtin(), 1)
        .unwrap()
        .with_fleet(Box::new(fleet));
    let mut records = Vec::new();
    let summary = twin.run(|r| records.push(r.clone()));
    let seen = &records[10];
    assert!(!seen.lost[0]);
    assert!(seen.in_contact[0], "it touches the wall");
    for r in &records[10..] {
        assert!(
            (r.poses_after[0][0] - at_wall(0)[0]).abs() < 1e-5,
            "step {}: {:?}",
            r.step,
            r.poses_after[0]
        );
        let v = twin_speed(r);
        assert!(v < 1e-6, "step {}: moving at {v} m/s", r.step);
    }
    // Not a 1.4 m jump in one step into a wall.
    assert_eq!(summary.robots[0].damage_j, 0.0, "{:?}", summary.robots[0]);
}

/// Robot 0's speed after a step, from its poses before and after.
fn twin_speed(r: &twin_core::pipeline::StepRecord) -> f64 {
    let (a, b) = (r.true_poses[0], r.poses_after[0]);
    (b[0] - a[0]).hypot(b[1] - a[1]) / 0.033
}
