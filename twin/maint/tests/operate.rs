//! Continuous operation (issue 15): the paper's runs reproduced, 3 robots
//! for 240 simulated minutes of 6-minute cycles (3 minutes of experiment,
//! the rest charging) with a stated freeze rate.

use twin_core::control::ControllerRegistry;
use twin_core::scene::Scene;
use twin_maint::operate::{FaultRates, OperateError, OperateReport, OperateSettings, operate};

fn experiment() -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/operate3.toml");
    Scene::load(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"))
}

/// `scene` operated with `settings`, its controller the built-in one the
/// scene names.
fn run(scene: &Scene, settings: &OperateSettings) -> Result<OperateReport, OperateError> {
    let registry = ControllerRegistry::builtin();
    operate(
        scene,
        &mut |seed| Ok(registry.build_seeded(scene, seed)?),
        settings,
        &mut |_| {},
    )
}

#[test]
fn the_papers_continuous_operation_3_robots_240_minutes() {
    let scene = experiment();
    let settings = OperateSettings {
        robots: 3,
        chargers: 3,
        duration_s: 240.0 * 60.0,
        faults: FaultRates {
            freeze: 0.01,
            ..FaultRates::default()
        },
        seed: 11,
        ..OperateSettings::default()
    };
    let t = std::time::Instant::now();
    let r = run(&scene, &settings).unwrap();
    eprintln!(
        "{:.1} s wall: cycles {}, experiments {}, skipped {}, success {:.3}, availability {:.3}, damage {} J",
        t.elapsed().as_secs_f64(),
        r.cycles,
        r.experiments,
        r.skipped,
        r.success_rate,
        r.availability,
        r.damage_j
    );
    for robot in &r.robots {
        eprintln!("{robot:?}");
    }
    for i in &r.interventions {
        eprintln!("{i:?}");
    }
    // 240 minutes of 6-minute cycles: 40 cycles. The paper's runs had 60
    // charge cycles per robot in 240 minutes (a 4-minute cycle); with the
    // issue's 3 + 3 minutes a robot can have at most 40, fewer when it waits
    // on its pad for charge (an experiment needs every robot above the
    // charge of a whole cycle of driving plus the reserve).
    assert_eq!(r.cycles, 40);
    assert_eq!(r.experiments + r.skipped, 40);
    assert!(r.experiments >= 28, "{} experiments", r.experiments);
    let mut failures = 0;
    for robot in &r.robots {
        assert_eq!(robot.experiments, r.experiments, "{robot:?}");
        assert_eq!(robot.charge_cycles + robot.failures, robot.experiments);
        assert!(robot.charge_cycles >= 25, "{robot:?}");
        assert!(robot.min_soc > 0.05, "a robot ran flat: {robot:?}");
        failures += robot.failures;
    }
    // Only the injected freezes fail a cycle (as in the paper: robots whose
    // software froze), each needing an operator.
    assert_eq!(r.interventions.len() as u32, failures);
    for i in &r.interventions {
        assert!(i.reason.contains("froze"), "{i:?}");
    }
    // The paper: 98.1 %, 99.1 %, 100 %.
    assert!(r.success_rate >= 0.95, "success {}", r.success_rate);
    assert_eq!(r.damage_j, 0.0);
    assert!(r.availability > 0.95, "availability {}", r.availability);
}

#[test]
fn an_operation_is_deterministic_and_faults_are_put_right() {
    let scene = experiment();
    let settings = OperateSettings {
        robots: 4,
        chargers: 5,
        duration_s: 30.0 * 60.0,
        faults: FaultRates {
            freeze: 0.2,
            pad: 0.2,
            miss: 0.2,
        },
        seed: 5,
        ..OperateSettings::default()
    };
    let (a, b) = (
        run(&scene, &settings).unwrap(),
        run(&scene, &settings).unwrap(),
    );
    assert_eq!(a, b, "same scene, settings and seed, another operation");
    assert_eq!(a.cycles, 5);
    // With faults this frequent some happened, and the operator put each
    // right: frozen robots back on pads, failed pads repaired.
    assert!(!a.interventions.is_empty());
    assert!(
        a.interventions.iter().any(|i| i.robot.is_some()),
        "{:?}",
        a.interventions
    );
    for r in &a.robots {
        assert!((0.0..=1.0).contains(&r.availability), "{r:?}");
    }
    // A fleet larger than the experiment: each cycle takes 3 of the 4.
    let runs: u32 = a.robots.iter().map(|r| r.experiments).sum();
    assert_eq!(runs, 3 * a.experiments);
}

#[test]
fn too_few_robots_or_pads_is_an_error() {
    let scene = experiment();
    let few = OperateSettings {
        robots: 2,
        chargers: 2,
        ..OperateSettings::default()
    };
    let e = run(&scene, &few).unwrap_err();
    assert!(e.to_string().contains("3 robots"), "{e}");
    let pads = OperateSettings {
        robots: 3,
        chargers: 2,
        ..OperateSettings::default()
    };
    let e = run(&scene, &pads).unwrap_err();
    assert!(e.to_string().contains("chargers"), "{e}");
}

/// The 10-robot swap with its 0.2 m safety distance: the robots drive to
/// and from the pads under the testbed's own certificates, so every robot
/// docks after every experiment.
#[test]
fn ten_robots_with_a_wide_safety_distance_dock_every_cycle() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/swap10.toml");
    let scene = Scene::load(std::path::Path::new(path)).unwrap();
    let settings = OperateSettings {
        robots: 10,
        chargers: 10,
        duration_s: 18.0 * 60.0,
        experiment_s: 60.0,
        ..OperateSettings::default()
    };
    let r = run(&scene, &settings).unwrap();
    assert_eq!((r.cycles, r.experiments), (3, 3));
    assert_eq!(r.success_rate, 1.0, "{:?}", r.interventions);
    assert_eq!(r.damage_j, 0.0);
}

/// The swap from a fleet of 20 on 20 pads, as the operate bench runs it:
/// 10 robots return among 10 resting ones, next to every column. With the
/// experiment's 0.2 m certificates (projection points 0.3 m apart, the
/// pads' spacing) and a pad column in each corner, a quarter of the
/// robot-experiments ended off their pads (0.75 over 2 h); without faults
/// every miss now is a docking failure.
#[test]
fn ten_of_twenty_robots_return_among_the_resting_ones() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/swap10.toml");
    let scene = Scene::load(std::path::Path::new(path)).unwrap();
    let settings = OperateSettings {
        robots: 20,
        chargers: 20,
        duration_s: 2.0 * 3600.0,
        experiment_s: 180.0,
        ..OperateSettings::default()
    };
    let r = run(&scene, &settings).unwrap();
    assert!(r.experiments >= 15, "{} experiments", r.experiments);
    assert!(
        r.success_rate >= 0.95,
        "success {}: {:?}",
        r.success_rate,
        r.interventions
    );
    assert_eq!(r.damage_j, 0.0);
}
