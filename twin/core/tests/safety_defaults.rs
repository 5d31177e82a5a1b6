//! The safety stage's defaults: the rps profile is exactly the simulator's
//! `create_uni_barrier_certificate_with_boundary` (0.12 m, gain 150,
//! projection 0.03 m, 0.2 m/s), a user's value is never changed, and a
//! safety distance below the checks' too-close distance is reported.

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;

fn scene(safety: &str) -> Scene {
    Scene::parse(
        &format!(
            "duration_s = 0.1\n[safety]\n{safety}\n[[robots]]\nid = 0\npose = [-0.3, 0.0, 0.0]\n\
             [[robots]]\nid = 1\npose = [0.3, 0.0, 3.14159]\n[controller.constant]\ncommands = [[0.1, 0.0], [0.1, 0.0]]\n"
        ),
        "defaults.toml",
    )
    .unwrap()
}

fn settings(safety: &str) -> twin_core::pipeline::EffectiveSafety {
    let s = scene(safety);
    let twin = Twin::new(&s, &ControllerRegistry::builtin(), 0).unwrap();
    twin.summary().safety.settings.unwrap()
}

#[test]
fn rps_defaults_are_the_simulators() {
    let e = settings("profile = \"rps\"");
    assert_eq!(
        (
            e.safety_distance_m,
            e.gain,
            e.projection_distance_m,
            e.speed_limit_mps
        ),
        (0.12, 150.0, 0.03, 0.2)
    );
    // 0.12 m < 0.11 m + 0.025 m: said, not changed.
    assert_eq!(e.warnings.len(), 1, "{:?}", e.warnings);
    assert!(
        e.warnings[0].contains("0.120 m") && e.warnings[0].contains("0.135 m"),
        "{}",
        e.warnings[0]
    );
}

#[test]
fn user_values_are_kept_and_the_paper_default_is_raised() {
    let e = settings(
        "profile = \"rps\"\nsafety_distance_m = 0.1\nprojection_distance_m = 0.05\ngain = 10.0",
    );
    assert_eq!(
        (e.safety_distance_m, e.gain, e.projection_distance_m),
        (0.1, 10.0, 0.05)
    );
    assert!(
        e.warnings[0].contains("the scene's safety_distance_m"),
        "{}",
        e.warnings[0]
    );
    let p = settings("profile = \"paper\"");
    // 0.08 m raised to the 0.11 m robot + 0.04 m; no warning above 0.135 m.
    assert!((p.safety_distance_m - 0.15).abs() < 1e-12);
    assert_eq!((p.gain, p.projection_distance_m), (10.0, 0.05));
    assert!(p.warnings.is_empty(), "{:?}", p.warnings);
}

/// Steps between experiments run under the testbed's own certificates (the
/// rps simulator's defaults), whatever the scene asks for: two robots 0.6 m
/// apart driving at each other are held off by a 0.8 m safety distance, and
/// not by the testbed's 0.12 m.
#[test]
fn testbed_steps_use_the_testbeds_certificates() {
    use twin_core::control::Commands;
    use twin_core::pipeline::{SafetyLayer, StepOptions};
    let s = scene("profile = \"paper\"\nsafety_distance_m = 0.8\ngain = 1.0");
    let registry = ControllerRegistry::builtin();
    let step = |layer| {
        let mut twin = Twin::new(&s, &registry, 0).unwrap();
        let r = twin.step_with(
            Commands::unicycle(vec![[0.1, 0.0], [0.1, 0.0]]),
            StepOptions {
                checked: false,
                safety: layer,
                ..StepOptions::default()
            },
        );
        let (modified, safe) = (r.modified.clone(), r.safe.clone());
        (modified, safe, twin.summary().safety)
    };
    let (modified, safe, summary) = step(SafetyLayer::Scene);
    assert_eq!(modified, [true, true], "{safe:?}");
    assert!(safe[0][0] < 0.1 && safe[1][0] < 0.1, "{safe:?}");
    assert_eq!(summary.testbed, None, "no testbed step yet");

    let (modified, safe, summary) = step(SafetyLayer::Testbed);
    assert_eq!(modified, [false, false], "{safe:?}");
    assert_eq!(safe, [[0.1, 0.0], [0.1, 0.0]]);
    let t = summary.testbed.expect("a testbed step was filtered");
    assert_eq!(
        (
            t.safety_distance_m,
            t.gain,
            t.projection_distance_m,
            t.speed_limit_mps
        ),
        (0.12, 150.0, 0.03, 0.2)
    );
    // Its D_s is below the checks' too-close distance, but the values are not
    // the user's and the checks do not count its steps: no warning.
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    // The scene's own settings are still the run's.
    assert_eq!(summary.settings.unwrap().safety_distance_m, 0.8);
}
