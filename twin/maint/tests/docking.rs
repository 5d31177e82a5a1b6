//! Docking under the barrier certificates (issue 15 item 3): ten robots
//! spread over the arena return to ten of the testbed's charger slots, all
//! at once, through the twin's whole pipeline (barriers, wheel limits,
//! contacts, noise, batteries), and every one ends on its pad, charging,
//! with zero damage.

use twin_core::battery::ChargerState;
use twin_core::control::{Commands, Controller, Observation};
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_maint::dock::{DockSettings, DockStage, Docking};
use twin_maint::phase::run_phase;
use twin_maint::slots::slot_chargers;

struct Still;

impl Controller for Still {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        Commands::unicycle(vec![[0.0, 0.0]; obs.poses.len()])
    }
}

#[test]
fn docking_of_10_robots_to_10_pads_under_barriers_with_zero_damage() {
    // The slot layout, with the pads' centres 0.09 m from the walls: the
    // docking runs under the testbed's certificates (`run_phase`), whose
    // boundary certificate keeps a robot's projection point 0.09 m off a
    // wall, so a slot against the wall (0.055 m, the testbed simulator's)
    // cannot be reached under the barriers. The corner column (slots 0 and
    // 1) is left out: robots did not reach its pre-dock poses, 0.09 m from
    // the side wall, in 180 s (the pads of `twin_maint::operate::pads`
    // leave out both corner columns).
    let pads: Vec<_> = slot_chargers([-1.6, 1.6, -1.0, 1.0], 0.18, 12)
        .into_iter()
        .skip(2)
        .collect();
    let mut text = String::from("duration_s = 600.0\nseed = 3\n");
    for p in &pads {
        text += &format!(
            "[[chargers]]\nposition = [{}, {}]\n",
            p.position[0], p.position[1]
        );
    }
    // Two rows in the middle of the arena, facing every way.
    for i in 0..10 {
        let (x, y) = (-0.8 + 0.4 * (i % 5) as f64, if i < 5 { -0.3 } else { 0.3 });
        text += &format!(
            "[[robots]]\nid = {i}\npose = [{x}, {y}, {}]\nsoc = 0.5\n",
            0.7 * i as f64
        );
    }
    text += "[controller.constant]\ncommands = [[0.0, 0.0]]\n";
    let scene = Scene::parse(&text, "docking.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.chargers, pads, "the scene's pads are the slots");
    let mut twin = Twin::with_controller(&scene, Box::new(Still), 3).unwrap();

    // Robots 0-4 take the bottom pads (even slots), 5-9 the top ones.
    let targets = (0..10)
        .map(|i| {
            let slot = if i < 5 { 2 * i } else { 2 * (i - 5) + 1 };
            Some(pads[slot].pose())
        })
        .collect();
    let mut docking = Docking::new(targets, DockSettings::default(), 3);
    let mut closest_m = f64::INFINITY;
    let run = run_phase(&mut twin, &mut docking, 240 * 30, &mut |r| {
        if let Some(d) = r.min_pair_distance_m {
            closest_m = closest_m.min(d);
        }
    });
    let secs = run.steps as f64 / 30.0;
    eprintln!("10 robots docked in {secs:.1} s, closest pair {closest_m:.3} m");
    let stages: Vec<_> = (0..10).map(|i| docking.stage(i)).collect();
    assert!(
        run.done,
        "not every robot docked in 240 s: {stages:?} at {:?}",
        twin.poses()
    );
    // A few steps still, so every charger reports.
    let mut hold = twin_maint::phase::Hold { steps: 30 };
    let _ = run_phase(&mut twin, &mut hold, 30, &mut |_| {});
    let summary = twin.summary();
    assert_eq!(summary.damage_j, 0.0, "no collisions");
    let poses = twin.poses();
    for (i, pose) in poses.iter().enumerate().take(10) {
        assert_eq!(docking.stage(i), DockStage::Docked, "robot {i}");
        let slot = if i < 5 { 2 * i } else { 2 * (i - 5) + 1 };
        let off_m = (pose[0] - pads[slot].position[0]).hypot(pose[1] - pads[slot].position[1]);
        assert!(
            off_m <= pads[slot].tolerance_m,
            "robot {i} is {off_m} m off its pad"
        );
        let b = twin.record().battery[i];
        assert_eq!(b.charger, ChargerState::Charging, "robot {i}: {b:?}");
    }
    assert!(closest_m > 0.11, "robots touched: {closest_m} m");
}
