//! Every kind of scene mistake is reported with its file, line, column and
//! field.

use twin_core::control::ControllerRegistry;
use twin_core::scene::{Scene, SceneError};

const GOOD: &str = r#"name = "ok"
duration_s = 5.0
seed = 1

[arena]
boundary = [-1.6, 1.6, -1.0, 1.0]

[[robots]]
id = 0
pose = [0.0, 0.0, 0.0]

[[robots]]
id = 1
pose = [0.5, 0.0, 0.0]

[controller.go_to]
goals = [[1.0, 0.0], [-1.0, 0.0]]

[safety]
gain = 1.0
"#;

/// Replaces the first occurrence of `from` in the good scene and returns the
/// error, checked through the controller too (as `twin check` does).
fn error_of(from: &str, to: &str) -> SceneError {
    assert!(GOOD.contains(from), "test bug: {from:?} not in the scene");
    let src = GOOD.replacen(from, to, 1);
    match Scene::parse(&src, "scenes/bad.toml") {
        Err(e) => e,
        Ok(scene) => match ControllerRegistry::builtin().build(&scene) {
            Err(e) => e,
            Ok(_) => panic!("no error for {to:?}"),
        },
    }
}

#[track_caller]
fn expect(e: &SceneError, line: usize, column: usize, field: &str, words: &str) {
    let shown = e.to_string();
    assert_eq!((e.line, e.column), (line, column), "{shown}");
    assert_eq!(e.field, field, "{shown}");
    assert!(
        e.message.contains(words),
        "message lacks {words:?}: {shown}"
    );
    assert!(
        shown.starts_with(&format!("scenes/bad.toml:{line}:{column}: field `{field}`")),
        "{shown}"
    );
}

#[test]
fn the_good_scene_is_good() {
    let scene = Scene::parse(GOOD, "scenes/good.toml").unwrap();
    assert_eq!(scene.robots.len(), 2);
    ControllerRegistry::builtin().build(&scene).unwrap();
}

#[test]
fn unknown_field() {
    let e = error_of("gain = 1.0", "gain = 1.0\ngamma = 2.0");
    expect(&e, 21, 1, "safety.gamma", "unknown field `gamma`");
}

#[test]
fn wrong_type() {
    let e = error_of("duration_s = 5.0", "duration_s = \"five\"");
    expect(&e, 2, 14, "duration_s", "invalid type");
}

#[test]
fn out_of_range_number() {
    let e = error_of("gain = 1.0", "gain = -1.0");
    expect(&e, 20, 8, "safety.gain", "greater than 0");
}

#[test]
fn wrong_array_length() {
    let e = error_of("pose = [0.5, 0.0, 0.0]", "pose = [0.5, 0.0]");
    expect(&e, 14, 8, "robots[1].pose", "length 2");
}

#[test]
fn unknown_enum_value() {
    let e = error_of("gain = 1.0", "gain = 1.0\nprofile = \"fast\"");
    expect(&e, 21, 11, "safety.profile", "unknown variant `fast`");
}

#[test]
fn missing_field() {
    let e = error_of("duration_s = 5.0\n", "");
    assert_eq!(e.field, "duration_s", "{e}");
    assert!(e.message.contains("missing"), "{e}");
    assert!(e.line >= 1 && e.column >= 1);
}

#[test]
fn missing_nested_field() {
    let e = error_of("pose = [0.5, 0.0, 0.0]\n", "");
    assert_eq!(e.field, "robots[1].pose", "{e}");
    assert_eq!(e.line, 12, "{e}");
}

#[test]
fn syntax_error() {
    let e = error_of("[arena]", "[arena");
    assert_eq!((e.line, e.column), (5, 7), "{e}");
}

#[test]
fn duplicate_robot_id() {
    let e = error_of("id = 1", "id = 0");
    expect(&e, 13, 6, "robots[1].id", "used twice");
}

#[test]
fn robot_outside_the_arena() {
    let e = error_of("pose = [0.5, 0.0, 0.0]", "pose = [2.5, 0.0, 0.0]");
    expect(&e, 14, 8, "robots[1].pose", "outside the arena");
}

#[test]
fn overlapping_robots() {
    let e = error_of("pose = [0.5, 0.0, 0.0]", "pose = [0.05, 0.0, 0.0]");
    expect(&e, 14, 8, "robots[1].pose", "overlaps robot 0");
}

#[test]
fn bad_boundary() {
    let e = error_of(
        "boundary = [-1.6, 1.6, -1.0, 1.0]",
        "boundary = [1.6, -1.6, -1.0, 1.0]",
    );
    expect(&e, 6, 12, "arena.boundary", "x_min < x_max");
}

#[test]
fn reserved_marker() {
    let e = error_of("id = 1\n", "id = 1\nmarker = 48\n");
    expect(&e, 14, 10, "robots[1].marker", "reserved");
}

#[test]
fn unknown_controller() {
    let e = error_of(
        "[controller.go_to]\ngoals = [[1.0, 0.0], [-1.0, 0.0]]",
        "[controller.fly_to]\nheight = 1",
    );
    assert_eq!(e.line, 16, "{e}");
    assert!(e.field.starts_with("controller"), "{e}");
    assert!(
        e.message.contains("unknown controller `fly_to`") && e.message.contains("go_to"),
        "{e}"
    );
}

#[test]
fn unknown_controller_parameter() {
    let e = error_of(
        "goals = [[1.0, 0.0], [-1.0, 0.0]]",
        "goals = [[1.0, 0.0], [-1.0, 0.0]]\nspeed = 3",
    );
    expect(&e, 18, 1, "controller.go_to.speed", "unknown field `speed`");
}

#[test]
fn controller_parameter_count() {
    let e = error_of("goals = [[1.0, 0.0], [-1.0, 0.0]]", "goals = [[1.0, 0.0]]");
    expect(
        &e,
        17,
        9,
        "controller.go_to.goals",
        "one goal per robot (2), found 1",
    );
}

#[test]
fn controller_parameter_type() {
    let e = error_of(
        "goals = [[1.0, 0.0], [-1.0, 0.0]]",
        "goals = [[1.0, 0.0], [-1.0, \"x\"]]",
    );
    expect(&e, 17, 29, "controller.go_to.goals[1][1]", "invalid type");
}

#[test]
fn missing_file() {
    let e = Scene::load("/nonexistent/scene.toml").unwrap_err();
    assert!(
        e.to_string().contains("/nonexistent/scene.toml") && e.message.contains("cannot read"),
        "{e}"
    );
}
