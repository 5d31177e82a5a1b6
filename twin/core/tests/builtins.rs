//! The built-in controllers as a controller author relies on them: the
//! formation law sees only relative positions in each robot's own frame,
//! the resilient rendezvous ignores a malicious robot, and mistakes in
//! their parameters are located in the scene file.

use twin_core::RobotId;
use twin_core::control::{CommandKind, ControllerRegistry, Observation};
use twin_core::scene::{Scene, SceneError};

fn scene(poses: &[[f64; 3]], extra: &str) -> String {
    let mut s = String::from("duration_s = 1.0\n[noise]\nenabled = false\n");
    for (i, p) in poses.iter().enumerate() {
        s += &format!(
            "[[robots]]\nid = {i}\npose = [{}, {}, {}]\n",
            p[0], p[1], p[2]
        );
    }
    s + extra
}

fn error_of(src: &str) -> SceneError {
    let scene = match Scene::parse(src, "bad.toml") {
        Ok(s) => s,
        Err(e) => return e,
    };
    match ControllerRegistry::builtin().build(&scene) {
        Ok(_) => panic!("no error for\n{src}"),
        Err(e) => e,
    }
}

/// Commands of the scene's controller for one observation of `poses`.
fn commands(scene: &Scene, poses: &[[f64; 3]], neighbours: &[Vec<usize>]) -> Vec<[f64; 2]> {
    let mut c = ControllerRegistry::builtin()
        .build(scene)
        .unwrap_or_else(|e| panic!("{e}"));
    let ids: Vec<RobotId> = (0..poses.len() as u32).map(RobotId).collect();
    let obs = Observation {
        step: 0,
        time_s: 0.0,
        dt_s: scene.dt_s,
        ids: &ids,
        poses,
        arena: &scene.arena,
        neighbours,
        distances_m: &[],
    };
    let out = c.command(&obs);
    assert_eq!(out.kind, CommandKind::Unicycle);
    out.values
}

const SIX: [[f64; 3]; 6] = [
    [0.3, 0.1, 0.5],
    [-0.2, 0.4, 2.0],
    [-0.5, -0.1, -1.0],
    [0.0, -0.5, 3.0],
    [0.6, -0.3, 1.2],
    [0.1, 0.6, -2.5],
];

/// Moving and turning the whole scene leaves every formation command as it
/// was: the law can only be using positions relative to each robot's frame.
#[test]
fn formation_depends_only_on_relative_positions_in_own_frames() {
    let src = scene(&SIX, "[controller.formation]\npolygon_side_m = 0.4\n");
    let s = Scene::parse(&src, "formation.toml").unwrap();
    let none = vec![Vec::new(); 6];
    let a = commands(&s, &SIX, &none);
    let (sin, cos) = 0.7f64.sin_cos();
    let moved: Vec<[f64; 3]> = SIX
        .iter()
        .map(|p| {
            [
                0.2 + cos * p[0] - sin * p[1],
                -0.1 + sin * p[0] + cos * p[1],
                p[2] + 0.7,
            ]
        })
        .collect();
    let b = commands(&s, &moved, &none);
    for (x, y) in a.iter().zip(&b) {
        assert!(
            (x[0] - y[0]).abs() < 1e-9 && (x[1] - y[1]).abs() < 1e-9,
            "{x:?} vs {y:?}"
        );
    }
    assert!(a.iter().any(|c| c[0] != 0.0), "the robots move at all");
}

/// Wherever the malicious robot stands, the cooperating robots' commands
/// point into their own hull (here: the square's corners all head inwards).
#[test]
fn rendezvous_commands_ignore_the_malicious_robot() {
    let square = [
        [0.5, 0.5, 0.0],
        [-0.5, 0.5, 0.0],
        [-0.5, -0.5, 0.0],
        [0.5, -0.5, 0.0],
    ];
    let extra = "[network]\ngraph = \"complete\"\n[controller.rendezvous]\nmalicious = [4]\n";
    let complete: Vec<Vec<usize>> = (0..5)
        .map(|i| (0..5).filter(|&j| j != i).collect())
        .collect();
    for bad in [[1.4, 0.9], [-1.4, 0.0], [0.0, 0.0], [0.4, -0.2]] {
        let mut poses = square.to_vec();
        poses.push([bad[0], bad[1], 0.0]);
        let s = Scene::parse(&scene(&poses, extra), "rdv.toml").unwrap();
        let c = commands(&s, &poses, &complete);
        // Robots facing +x: those on the right (x = 0.5) back up towards
        // the middle, those on the left drive forward.
        for (p, u) in square.iter().zip(&c) {
            assert!(
                u[0] * -p[0] > 0.0,
                "robot at {p:?} drives {u:?} with the malicious robot at {bad:?}"
            );
        }
    }
}

#[test]
fn builtin_parameter_mistakes_are_located() {
    let two = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]];
    let e = error_of(&scene(&two, "[controller.consensus]\ngain = 1.0\n"));
    assert!(e.message.contains("needs a `[network]`"), "{e}");
    let e = error_of(&scene(
        &two,
        "[controller.formation]\npolygon_side_m = 0.4\n",
    ));
    assert!(e.message.contains("at least 3 robots"), "{e}");
    let e = error_of(&scene(
        &SIX,
        "[controller.formation]\npolygon_side_m = -0.4\n",
    ));
    assert_eq!(e.field, "controller.formation.polygon_side_m", "{e}");
    let e = error_of(&scene(
        &SIX,
        "[network]\ngraph = \"complete\"\n[controller.rendezvous]\nmalicious = [9]\n",
    ));
    assert!(e.message.contains("robot 9 is not in the scene"), "{e}");
    let e = error_of(&scene(
        &two,
        "[network]\ngraph = \"complete\"\n[controller.rendezvous]\nmalicious = [1]\n",
    ));
    assert!(e.message.contains("at least 4 robots"), "{e}");
    let e = error_of(&scene(
        &two,
        "[controller.go_to_pose]\ngoals = [[0.0, 0.0, 0.0]]\n",
    ));
    assert!(e.message.contains("one goal per robot (2)"), "{e}");
    let e = error_of(&scene(
        &two,
        "[controller.go_to_pose]\ngoals = [[0, 0, 0], [9, 0, 0]]\n",
    ));
    assert!(e.message.contains("outside the arena"), "{e}");
    let e = error_of(&scene(
        &two,
        "[controller.coverage]\ndensity_region_m = [0, 1, 0, 1]\ndensity_image = [\"##\", \"#\"]\n",
    ));
    assert_eq!(e.field, "controller.coverage.density_image", "{e}");
    let e = error_of(&scene(
        &two,
        "[network]\ngraph = \"cycle\"\n[controller.attitude_sync]\nspeeds_mps = [0.1]\n",
    ));
    assert!(e.message.contains("at least 3 robots"), "{e}");
    let e = error_of(&scene(
        &SIX[..3],
        "[network]\ngraph = \"cycle\"\n[controller.attitude_sync]\nspeeds_mps = [0.1, 0.1, 0.9]\n",
    ));
    assert!(e.message.contains("beyond the robot's top speed"), "{e}");
    let e = error_of(&scene(&two, "[controller.waypoints]\nwaypoints = []\n"));
    assert!(e.message.contains("at least one waypoint"), "{e}");
    let e = error_of(&scene(
        &two,
        "[controller.waypoints]\nwaypoints = [[0, 0]]\nspeed = 1\n",
    ));
    assert!(e.message.contains("unknown field `speed`"), "{e}");
    let e = error_of(&scene(
        &two,
        "[network]\ngraph = \"line\"\n[controller.leader_follower]\nwaypoints = [[0, 0]]\nleader = 7\n",
    ));
    assert_eq!(e.field, "controller.leader_follower.leader", "{e}");
}

/// A controller that returns the wrong number of commands stops the run
/// with a message naming it, instead of NaN padding or truncation.
#[test]
fn wrong_number_of_commands_is_an_error() {
    use twin_core::control::{Commands, Controller, Observation};
    struct One;
    impl Controller for One {
        fn command(&mut self, _: &Observation<'_>) -> Commands {
            Commands::unicycle(vec![[0.1, 0.0]])
        }
    }
    let scene = twin_core::scene::Scene::parse(
        "duration_s = 2.0\n[[robots]]\nid = 0\npose = [0.0, 0.0, 0.0]\n[[robots]]\nid = 1\npose = [0.5, 0.0, 0.0]\n[controller.one]\n",
        "wrong.toml",
    )
    .unwrap();
    let mut twin = twin_core::pipeline::Twin::with_controller(&scene, Box::new(One), 0).unwrap();
    let s = twin.run(|r| assert!(r.safe.iter().flatten().all(|v| *v == 0.0)));
    assert_eq!(s.steps, 1, "the run stops at the mistake");
    assert_eq!(
        s.controller_error.as_deref(),
        Some("the controller `one` returned 1 commands for 2 robots at step 0")
    );
}

/// Commands given from outside (`step_with`: scripts, maintenance) in the
/// wrong number are the same mistake: not padded with NaN or cut, the robots
/// stop and the run is finished, with a message.
#[test]
fn step_with_the_wrong_number_of_commands_is_an_error() {
    use twin_core::control::Commands;
    use twin_core::pipeline::{StepOptions, Twin};
    let scene = twin_core::scene::Scene::parse(
        "duration_s = 2.0\n[[robots]]\nid = 0\npose = [0.0, 0.0, 0.0]\n[[robots]]\nid = 1\npose = [0.5, 0.0, 0.0]\n[controller.constant]\ncommands = [[0.1, 0.0], [0.1, 0.0]]\n",
        "wrong.toml",
    )
    .unwrap();
    for given in [vec![[0.1, 0.0]], vec![[0.1, 0.0]; 3]] {
        let got = given.len();
        let mut twin = Twin::new(
            &scene,
            &twin_core::control::ControllerRegistry::builtin(),
            0,
        )
        .unwrap();
        let r = twin.step_with(Commands::unicycle(given), StepOptions::default());
        assert_eq!(r.raw_commands, vec![[0.0, 0.0]; 2], "not padded or cut");
        assert!(r.safe.iter().flatten().all(|v| *v == 0.0));
        assert!(twin.is_finished());
        assert_eq!(
            twin.controller_error(),
            Some(format!("step_with was given {got} commands for 2 robots at step 0").as_str())
        );
    }
}
