//! Collisions in the contact world: the damage the twin reports is the
//! kinetic energy lost in contact steps, and bodies never overlap.

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{StepRecord, Twin};
use twin_core::scene::Scene;

/// Two robots 0.6 m apart drive at each other at `speed` for 2 s, then stop.
fn head_on(speed: f64) -> Scene {
    Scene::parse(
        &format!(
            r#"
            duration_s = 4.0
            seed = 3
            [noise]
            enabled = false
            [safety]
            enabled = false
            [[robots]]
            id = 0
            pose = [-0.3, 0.0, 0.0]
            [[robots]]
            id = 1
            pose = [0.3, 0.0, 3.141592653589793]
            [controller.constant]
            commands = [[{speed}, 0.0], [{speed}, 0.0]]
            until_s = 2.0
            "#
        ),
        "head_on.toml",
    )
    .unwrap()
}

/// One robot 0.3 m from the east wall drives into it for 2 s, then stops.
fn into_wall(speed: f64) -> Scene {
    Scene::parse(
        &format!(
            r#"
            duration_s = 4.0
            [noise]
            enabled = false
            [safety]
            enabled = false
            [[robots]]
            id = 0
            pose = [1.3, 0.2, 0.0]
            [controller.constant]
            commands = [[{speed}, 0.0]]
            until_s = 2.0
            "#
        ),
        "wall.toml",
    )
    .unwrap()
}

/// The kinetic energy lost by each robot over the steps it was in contact,
/// computed from the recorded speeds alone.
#[expect(clippy::needless_range_loop, reason = "robot i's speed in two records")]
fn energy_lost_in_contact(records: &[StepRecord], mass_kg: f64) -> Vec<f64> {
    let n = records[0].true_poses.len();
    let mut lost = vec![0.0; n];
    for (k, r) in records.iter().enumerate() {
        for i in 0..n {
            if !r.in_contact[i] {
                continue;
            }
            let before = r.velocities[i][0].hypot(r.velocities[i][1]);
            let after = match records.get(k + 1) {
                Some(next) => next.velocities[i][0].hypot(next.velocities[i][1]),
                None => continue,
            };
            lost[i] += (0.5 * mass_kg * (before * before - after * after)).max(0.0);
        }
    }
    lost
}

fn run(scene: &Scene) -> (Vec<StepRecord>, twin_core::pipeline::RunSummary) {
    let mut twin = Twin::new(scene, &ControllerRegistry::builtin(), scene.seed).unwrap();
    let mut records = Vec::new();
    let summary = twin.run(|r| records.push(r.clone()));
    (records, summary)
}

#[test]
fn head_on_collision_damage_is_the_energy_lost() {
    let scene = head_on(0.15);
    let (records, summary) = run(&scene);
    let m = scene.model.mass_kg;
    let lost = energy_lost_in_contact(&records, m);
    let contact_steps = records
        .iter()
        .filter(|r| r.in_contact.iter().any(|c| *c))
        .count();
    assert!(contact_steps > 0, "the robots never touched");
    for (i, robot) in summary.robots.iter().enumerate() {
        assert!(robot.damage_j > 0.0, "robot {i} took no damage");
        assert!(
            (robot.damage_j - lost[i]).abs() <= 1e-9 + 1e-6 * lost[i],
            "robot {i}: reported {} J, energy lost in contact {} J",
            robot.damage_j,
            lost[i]
        );
    }
    // The first impact alone dissipates at least (1 - e^2) of the approach
    // energy of both robots (the gap makes the approach speed alpha_1 v).
    let v = scene.model.gap[0] * 0.15;
    let e = scene.model.restitution;
    let impact = (1.0 - e * e) * 2.0 * 0.5 * m * v * v;
    assert!(
        summary.damage_j >= 0.9 * impact,
        "damage {} J < impact loss {impact} J",
        summary.damage_j
    );
    // Symmetric head-on: both robots take the same damage.
    let (d0, d1) = (summary.robots[0].damage_j, summary.robots[1].damage_j);
    assert!((d0 - d1).abs() <= 0.05 * d0.max(d1), "{d0} vs {d1}");
    // Real impulses: contacts carry a positive impulse between the robots.
    assert!(
        records
            .iter()
            .flat_map(|r| &r.contacts)
            .any(|c| c.impulse_ns > 0.0)
    );
    // The robots end apart, not overlapping, and never overlapped more than
    // rapier's slop.
    let d = scene.model.diameter_m;
    let last = records.last().unwrap();
    let gap = (last.poses_after[0][0] - last.poses_after[1][0])
        .hypot(last.poses_after[0][1] - last.poses_after[1][1]);
    assert!(
        gap >= d - 1e-3,
        "robots overlap at the end: centres {gap} m apart"
    );
    assert!(
        summary.min_pair_distance_m.unwrap() >= d - 2e-3,
        "min distance {:?}",
        summary.min_pair_distance_m
    );
    // The end-of-run checks saw the collision.
    assert!(summary.checks.too_close_steps > 0);
    assert!(!summary.verdict.passed);
}

#[test]
fn wall_collision_damage_is_the_energy_lost() {
    let scene = into_wall(0.15);
    let (records, summary) = run(&scene);
    let lost = energy_lost_in_contact(&records, scene.model.mass_kg);
    let damage = summary.robots[0].damage_j;
    assert!(damage > 0.0);
    assert!(
        (damage - lost[0]).abs() <= 1e-9 + 1e-6 * lost[0],
        "{damage} vs {}",
        lost[0]
    );
    assert!(
        records
            .iter()
            .flat_map(|r| &r.contacts)
            .any(|c| c.b == twin_core::world::Body::Wall || c.a == twin_core::world::Body::Wall)
    );
    // Never through the wall: the centre stays a radius inside the boundary.
    let x_max = scene.arena.boundary[1];
    let r = scene.model.radius_m();
    for rec in &records {
        assert!(
            rec.poses_after[0][0] <= x_max - r + 1e-3,
            "x = {}",
            rec.poses_after[0][0]
        );
    }
    assert_eq!(summary.checks.outside_boundaries_steps, 0);
}

#[test]
fn no_contact_no_damage() {
    let scene = head_on(0.02);
    let (records, summary) = run(&scene);
    // 2 s at 0.02 m/s: 4 cm each, they stay 0.5 m apart.
    assert!(records.iter().all(|r| r.contacts.is_empty()));
    assert_eq!(summary.damage_j, 0.0);
    assert_eq!(summary.safety_score, 1.0);
    assert!(summary.may_run_without_barriers);
}

#[test]
fn free_motion_follows_the_unicycle_with_the_gap() {
    // Away from everything, one step moves the robot by dt * alpha * rates.
    let scene = Scene::parse(
        r#"
        duration_s = 1.0
        [noise]
        enabled = false
        [[robots]]
        id = 0
        pose = [0.0, 0.0, 0.5]
        [controller.constant]
        commands = [[0.1, 0.5]]
        "#,
        "free.toml",
    )
    .unwrap();
    let (records, _) = run(&scene);
    let g = scene.model.gap;
    let dt = scene.dt_s;
    for r in &records[1..] {
        let (p, q) = (r.true_poses[0], r.poses_after[0]);
        let want = [
            p[0] + dt * g[0] * 0.1 * p[2].cos(),
            p[1] + dt * g[1] * 0.1 * p[2].sin(),
            p[2] + dt * g[2] * 0.5,
        ];
        for k in 0..3 {
            assert!(
                (q[k] - want[k]).abs() < 2e-5,
                "step {}: {q:?} vs {want:?}",
                r.step
            );
        }
    }
}
