//! `go_to`: drive every robot to its goal position.
//!
//! ```toml
//! [controller.go_to]
//! goals = [[1.0, 0.0], [-1.0, 0.0]]   # [x_m, y_m] per robot
//! linear_gain = 0.8                   # optional (rps default)
//! angular_gain = 3.0                  # optional (rps default)
//! max_speed_mps = 0.15                # optional
//! tolerance_m = 0.01                  # optional: stop within this distance
//! ```
//!
//! The testbed simulator's CLF unicycle position controller:
//! `v = k_v |e| cos(phi)`, `omega = k_w |e| sin(phi)` with `e` the position
//! error and `phi` its bearing relative to the heading. Commands that would
//! ask a wheel for more than its maximum speed are scaled down, `v` and
//! `omega` together, so the robot keeps its path instead of saturating.

use serde::Deserialize;

use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::model::RobotModel;
use crate::scene::SceneError;
use twin_control::unicycle::clf_position;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    goals: Vec<[f64; 2]>,
    linear_gain: Option<f64>,
    angular_gain: Option<f64>,
    max_speed_mps: Option<f64>,
    tolerance_m: Option<f64>,
}

struct GoTo {
    model: RobotModel,
    goals: Vec<[f64; 2]>,
    linear_gain: f64,
    angular_gain: f64,
    max_speed_mps: f64,
    tolerance_m: f64,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    let n = scene.robots.len();
    if p.goals.len() != n {
        return Err(params.error_at(
            "goals",
            format!("expected one goal per robot ({n}), found {}", p.goals.len()),
        ));
    }
    if let Some(g) = p.goals.iter().find(|g| !scene.arena.contains(**g)) {
        return Err(params.error_at("goals", format!("goal {g:?} is outside the arena")));
    }
    for (key, v) in [
        ("linear_gain", p.linear_gain),
        ("angular_gain", p.angular_gain),
        ("max_speed_mps", p.max_speed_mps),
        ("tolerance_m", p.tolerance_m),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return Err(
                params.error_at(key, format!("expected a number greater than 0, found {v}"))
            );
        }
    }
    Ok(Box::new(GoTo {
        model: scene.model.clone(),
        goals: p.goals,
        linear_gain: p.linear_gain.unwrap_or(0.8),
        angular_gain: p.angular_gain.unwrap_or(3.0),
        max_speed_mps: p.max_speed_mps.unwrap_or(scene.model.max_speed_mps),
        tolerance_m: p.tolerance_m.unwrap_or(0.01),
    }))
}

impl Controller for GoTo {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let values = obs
            .poses
            .iter()
            .zip(&self.goals)
            .map(|(pose, goal)| {
                let e = (goal[0] - pose[0]).hypot(goal[1] - pose[1]);
                if e < self.tolerance_m {
                    return [0.0, 0.0];
                }
                let [v, w] = clf_position(*pose, *goal, self.linear_gain, self.angular_gain);
                self.model
                    .scale_to_wheel_limits([v.clamp(-self.max_speed_mps, self.max_speed_mps), w])
            })
            .collect();
        Commands::unicycle(values)
    }
}
