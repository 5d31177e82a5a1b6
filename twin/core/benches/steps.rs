//! Steps per second of the twin with barriers off, for 10, 100 and 1000
//! robots, against a bare rapier world with the same bodies (the baseline,
//! measured in the same run).
//!
//! `cargo bench -p twin-core --bench steps`

use std::time::Instant;

use rapier2d::prelude::*;
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_core::scene::bench::{CrossingCrowd, CrowdScene};

/// `n` robots on a 0.25 m grid (the crossing crowd, 1.6 times as wide as
/// tall), each driving to the mirror of its start (they cross, collide and
/// push, since barriers are off).
fn scene(n: usize, steps: usize) -> Scene {
    CrowdScene {
        crowd: &CrossingCrowd::new(n, 0.25, 1.6),
        name: None,
        duration_s: steps as f64 / 30.0,
        seed: 1,
        safety: "enabled = false",
    }
    .scene("bench.toml")
    .expect("bench scene")
}

/// Steps per second of a bare rapier world with the same robots moving.
fn rapier_baseline(scene: &Scene, steps: usize) -> f64 {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    world.integration_parameters.dt = scene.dt_s as f32;
    world.integration_parameters.contact_recycling = false;
    let handles: Vec<_> = scene
        .robots
        .iter()
        .map(|r| {
            world
                .insert(
                    RigidBodyBuilder::dynamic()
                        .translation(Vector::new(r.pose[0] as f32, r.pose[1] as f32)),
                    ColliderBuilder::ball(scene.model.radius_m() as f32).mass(0.06),
                )
                .0
        })
        .collect();
    let t = Instant::now();
    for k in 0..steps {
        for (i, h) in handles.iter().enumerate() {
            let a = (i + k / 30) as f32;
            world.bodies[*h].set_linvel(Vector::new(0.1 * a.cos(), 0.1 * a.sin()), true);
        }
        world.step();
    }
    steps as f64 / t.elapsed().as_secs_f64()
}

fn main() {
    println!("twin steps per second, barriers off (release build, one thread)\n");
    println!(
        "{:>6}  {:>7}  {:>12}  {:>14}  {:>9}  {:>8}  {:>8}  {:>8}",
        "robots", "steps", "twin step/s", "rapier step/s", "twin/rap", "physics", "score", "other"
    );
    for (n, steps) in [(10usize, 20_000usize), (100, 3_000), (1000, 300)] {
        let s = scene(n, steps);
        let registry = ControllerRegistry::builtin();
        // Warm-up run (allocations, caches), then the measured one.
        let mut warm = Twin::new(&s, &registry, 1).unwrap();
        for _ in 0..steps.min(200) {
            warm.step();
        }
        let mut twin = Twin::new(&s, &registry, 1).unwrap();
        let t = Instant::now();
        let summary = twin.run(|_| {});
        let rate = steps as f64 / t.elapsed().as_secs_f64();
        let base = rapier_baseline(&s, steps);
        let st = summary.stage_time_s;
        let total = st.total();
        println!(
            "{n:>6}  {steps:>7}  {rate:>12.0}  {base:>14.0}  {:>9.2}  {:>7.1}%  {:>7.1}%  {:>7.1}%",
            rate / base,
            100.0 * st.physics / total,
            100.0 * st.score / total,
            100.0 * (total - st.physics - st.score) / total
        );
    }
    println!("\ntargets: >= 20000 step/s at 10 robots, >= 1000 step/s at 100 robots");
}
