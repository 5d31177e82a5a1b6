//! Your own controller, run exactly as the `twin` CLI runs a scene.
//!
//! ```sh
//! cargo run --release -p twin-core --example my_controller            # the bundled scene
//! cargo run --release -p twin-core --example my_controller -- my.toml 7   # a scene, a seed
//! ```
//!
//! Three steps: implement [`Controller`] (one call per step: an
//! [`Observation`] in, one command per robot out), write a factory that
//! reads the controller's parameters from the scene's
//! `[controller.<name>]` table with [`ControllerParams::parse`] (mistakes
//! are reported with file, line and column like every scene error), and
//! register it under a name in a [`ControllerRegistry`]. A scene that says
//! `[controller.circle_patrol]` then runs it through the same [`Twin`] as
//! `twin run`: same pipeline, barriers, damage, checks and summary.

use serde::Deserialize;
use twin_core::control::{Commands, Controller, ControllerParams, ControllerRegistry, Observation};
use twin_core::pipeline::Twin;
use twin_core::scene::{Scene, SceneError};
use twin_core::sensors::DISTANCE_SENSOR_LAYOUT;

/// The parameters, as written in the scene.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    radius_m: f64,
    speed_mps: f64,
    stop_distance_m: Option<f64>,
}

/// Robots patrol a circle around the origin counter-clockwise: each steers
/// (as a single integrator) towards the point of the circle a little ahead
/// of it, and slows down when its forward distance sensor sees something
/// closer than `stop_distance_m`.
struct CirclePatrol {
    radius_m: f64,
    speed_mps: f64,
    stop_distance_m: f64,
}

impl Controller for CirclePatrol {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        // The sensor looking straight ahead (heading 0 in the robot's frame).
        let forward = DISTANCE_SENSOR_LAYOUT
            .iter()
            .position(|s| s[2] == 0.0)
            .unwrap();
        let values = obs
            .poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                // The point of the circle 0.3 rad ahead of the robot's angle.
                let a = p[1].atan2(p[0]) + 0.3;
                let target = [self.radius_m * a.cos(), self.radius_m * a.sin()];
                let (dx, dy) = (target[0] - p[0], target[1] - p[1]);
                let norm = dx.hypot(dy).max(1e-9);
                // Readings are NaN when nothing is in range: the comparison
                // is then false.
                let blocked = obs
                    .distances_m
                    .get(i)
                    .is_some_and(|d| d[forward] < self.stop_distance_m);
                let speed = if blocked {
                    0.2 * self.speed_mps
                } else {
                    self.speed_mps
                };
                [speed * dx / norm, speed * dy / norm]
            })
            .collect();
        Commands::single_integrator(values)
    }
}

/// Builds the controller from the scene, checking its parameters.
fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    if !p.radius_m.is_finite() || p.radius_m <= 0.0 {
        return Err(params.error_at("radius_m", "expected a radius greater than 0"));
    }
    let top = params.scene().model.max_speed_mps;
    if !p.speed_mps.is_finite() || p.speed_mps <= 0.0 || p.speed_mps > top {
        return Err(params.error_at("speed_mps", format!("expected a speed in (0, {top}] m/s")));
    }
    Ok(Box::new(CirclePatrol {
        radius_m: p.radius_m,
        speed_mps: p.speed_mps,
        stop_distance_m: p.stop_distance_m.unwrap_or(0.15),
    }))
}

fn main() -> std::process::ExitCode {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/examples/my_controller.toml").into()
    });
    // The built-in controllers and ours, side by side.
    let mut registry = ControllerRegistry::builtin();
    registry.register(
        "circle_patrol",
        "patrol a circle, slow down before obstacles",
        build,
    );

    let scene = match Scene::load(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    let seed = args
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or(scene.seed);
    let mut twin = match Twin::new(&scene, &registry, seed) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    let summary = twin.run(|_| {});
    // The same summary `twin run --json` prints.
    println!(
        "{}",
        serde_json::to_string_pretty(&summary).expect("summaries serialize")
    );
    eprintln!(
        "{}: {} steps, damage {:.3e} J, closest pair {:?} m, {}",
        summary.scene,
        summary.steps,
        summary.damage_j,
        summary.min_pair_distance_m,
        summary.verdict.message
    );
    std::process::ExitCode::SUCCESS
}
