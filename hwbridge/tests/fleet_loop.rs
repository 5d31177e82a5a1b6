//! The bridge as the twin's `Fleet`, driven by a hand-written loop that calls it the
//! way the twin's pipeline does (observe, command, finish), against emulated robots.

mod common;

use std::time::Duration;

use common::{emulator, registry, test_config, truth};
use hwbridge::{Bridge, EventKind};
use twin_core::pipeline::{Fleet, FleetRobot, Lost};

const DT_S: f64 = 1.0 / 30.0;

#[test]
fn a_hand_written_fleet_loop_drives_the_robots_to_their_goals() {
    let mut bridge = Bridge::start(&test_config(registry(&[1, 2, 3], None))).unwrap();
    let poses = [
        [-0.4, 0.0, 0.0],
        [0.0, 0.4, -std::f64::consts::FRAC_PI_2],
        [0.4, 0.0, std::f64::consts::PI],
    ];
    let goals = [[-0.1, 0.2], [0.0, 0.1], [0.1, -0.2]];
    let emu = emulator(3, bridge.local_addr(), bridge.pose_addr(), &poses);
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    // The scene lists its physical robots in its own order.
    bridge.attach(&[3, 1, 2]).unwrap();
    let order = [2usize, 0, 1];
    let fleet: &mut dyn Fleet = &mut bridge;
    let mut robots = vec![FleetRobot::Lost(Lost::NeverSeen); 3];
    for step in 0..(6.0 / DT_S) as u64 {
        fleet.observe(step, step as f64 * DT_S, &mut robots);
        let commands: Vec<[f64; 2]> = robots
            .iter()
            .zip(order)
            .map(|(r, k)| match r {
                FleetRobot::Tracked(t) => common::go_to(t.pose, goals[k], 0.15),
                FleetRobot::Lost(_) => [0.0, 0.0],
            })
            .collect();
        fleet.command(step, step as f64 * DT_S, &commands);
    }
    fleet.finish();
    for (k, g) in goals.iter().enumerate() {
        let p = truth(&emu, k);
        // The go-to law's tolerance is 1 cm; the stepper's last whole step and the
        // feed's delay add a few millimetres.
        assert!(
            (p[0] - g[0]).hypot(p[1] - g[1]) < 0.03,
            "robot {k} at {p:?}, goal {g:?}"
        );
    }
    assert!(
        bridge
            .events()
            .iter()
            .any(|e| e.kind == EventKind::Finished)
    );
}
