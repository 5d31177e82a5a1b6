//! The boundary check fires as the testbed simulator's does: its robots
//! meet no walls, so a robot that drives into the arena's edge is outside
//! once it has been commanded a radius beyond it, and the verdict rejects
//! the run in the simulator's words.

use std::f64::consts::{FRAC_PI_2, PI};

use twin_core::checks::ApiGeneration;
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;

/// One robot 0.2 m inside the edge in direction `heading`, driving at it at
/// `speed` for 20 s, barriers off, no noise.
fn towards_edge(pose: [f64; 3], speed: f64, profile: &str) -> Scene {
    Scene::parse(
        &format!(
            r#"
            duration_s = 20.0
            [noise]
            enabled = false
            [safety]
            enabled = false
            [model]
            profile = "{profile}"
            [[robots]]
            id = 0
            pose = [{}, {}, {}]
            [controller.constant]
            commands = [[{speed}, 0.0]]
            "#,
            pose[0], pose[1], pose[2]
        ),
        "edge.toml",
    )
    .unwrap()
}

const EDGES: [[f64; 3]; 4] = [
    [1.4, 0.0, 0.0],
    [-1.4, 0.0, PI],
    [0.0, 0.8, FRAC_PI_2],
    [0.0, -0.8, -FRAC_PI_2],
];

#[test]
fn a_robot_driving_off_each_edge_is_outside_and_rejected() {
    for pose in EDGES {
        let scene = towards_edge(pose, 0.1, "gritsbot-x-v2");
        let mut twin = Twin::new(&scene, &ControllerRegistry::builtin(), 1).unwrap();
        let s = twin.run(|_| {});
        // The simulator's robot crosses the edge after 0.2 m (2 s at 0.1 m/s)
        // and stays outside: 18 s of 20. The twin's reaches the wall later
        // (the gap: 86 % of the commanded speed), then presses on; it counts
        // once commanded a radius past the wall.
        let outside = s.checks.outside_boundaries_steps;
        assert!(
            (480..=560).contains(&outside),
            "edge {pose:?}: {outside} of {} steps outside",
            s.checks.steps
        );
        // The robot itself stayed inside, held by the wall.
        let p = s.robots[0].final_pose;
        assert!(
            p[0].abs() < 1.6 - 0.054 && p[1].abs() < 1.0 - 0.054,
            "{p:?}"
        );
        assert!(!s.verdict.passed);
        assert!(
            s.verdict
                .text
                .contains("Errors detected, your script will NOT run on the Robotarium!"),
            "{}",
            s.verdict.text
        );
        assert!(s.verdict.text.contains(&format!(
            "Simulation had {outside} time steps where robots were outside boundaries."
        )));
        // v1 counts the same steps for its one robot, in its words.
        let v1 = s.checks.verdict(ApiGeneration::V1, scene.dt_s);
        assert!(v1.text.contains(&format!(
            "Simulation had {outside} iteration(s) robots were outside the boundaries."
        )));
    }
}

#[test]
fn a_robot_that_stops_at_the_wall_is_not_outside() {
    // 0.2 m from the edge at 0.1 m/s for 1 s: it stops 10 cm short.
    let mut scene = towards_edge(EDGES[0], 0.1, "gritsbot-x-v2");
    scene.duration_s = 1.0;
    let s = Twin::new(&scene, &ControllerRegistry::builtin(), 1)
        .unwrap()
        .run(|_| {});
    assert_eq!(s.checks.outside_boundaries_steps, 0);
    assert!(s.verdict.passed, "{}", s.verdict.text);
}
