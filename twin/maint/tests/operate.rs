//! Continuous operation (issue 15): the paper's runs reproduced, 3 robots
//! for 240 simulated minutes of 6-minute cycles (3 minutes of experiment,
//! the rest charging) with a stated freeze rate.

use twin_core::control::ControllerRegistry;
use twin_core::scene::Scene;
use twin_maint::operate::{FaultRates, OperateSettings, operate};

fn experiment() -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/operate3.toml");
    Scene::load(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_papers_continuous_operation_3_robots_240_minutes() {
    let scene = experiment();
    let registry = ControllerRegistry::builtin();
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
    let r = operate(
        &scene,
        &mut |seed| Ok(registry.build_seeded(&scene, seed)?),
        &settings,
        &mut |_| {},
    )
    .unwrap();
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
    assert_eq!(r.cycles, 40);
    assert_eq!(r.experiments + r.skipped, 40);
}
