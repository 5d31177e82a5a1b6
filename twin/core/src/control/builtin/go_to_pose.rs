//! `go_to_pose`: drive every robot to a goal pose with the testbed's hybrid
//! or CLF pose controller.
//!
//! ```toml
//! [controller.go_to_pose]
//! goals = [[1.0, 0.0, 3.14], [-1.0, 0.0, 0.0]]   # [x_m, y_m, theta_rad] per robot
//! method = "hybrid"          # optional: or "clf"
//! max_speed_mps = 0.15       # optional: u_max, the top forward speed
//! position_error_m = 0.05    # optional: done within this distance...
//! rotation_error_rad = 0.05  # optional: ...and this heading error
//! ```
//!
//! `hybrid` ([`HybridPoseController`], rps v1 defaults: linear gain 1,
//! angular gain 2, angular limit pi, epsilon 0.03 m) drives straight to the
//! position, turning towards it at full rate whatever the distance, then
//! turns on the spot to the heading; it ends within `position_error_m -
//! 0.03` of the position. `clf` ([`ClfPoseController`], gains 1, 2.7, 1)
//! steers position and heading together; it stops within the errors. Both
//! are scaled to the wheel limits, keeping the path's curvature.

use serde::Deserialize;

use super::common::{inside_arena, one_per_robot, positive};
use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::model::RobotModel;
use crate::scene::SceneError;
use twin_control::pose::{ClfPoseController, HybridPhase, HybridPoseController};
use twin_control::poses::at_pose;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    goals: Vec<[f64; 3]>,
    method: Option<Method>,
    max_speed_mps: Option<f64>,
    position_error_m: Option<f64>,
    rotation_error_rad: Option<f64>,
}

#[derive(Clone, Copy, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
enum Method {
    Hybrid,
    Clf,
}

struct GoToPose {
    model: RobotModel,
    goals: Vec<[f64; 3]>,
    method: Method,
    hybrid: HybridPoseController,
    clf: ClfPoseController,
    phases: Vec<HybridPhase>,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    one_per_robot(params, "goals", &p.goals, "goal")?;
    let xy: Vec<[f64; 2]> = p.goals.iter().map(|g| [g[0], g[1]]).collect();
    inside_arena(params, "goals", &xy)?;
    if p.goals.iter().any(|g| !g[2].is_finite()) {
        return Err(params.error_at("goals", "goal headings must be finite numbers"));
    }
    let d = HybridPoseController::default();
    let position_error_m = positive(
        params,
        "position_error_m",
        p.position_error_m,
        d.position_error_m,
    )?;
    if position_error_m <= d.position_epsilon_m {
        return Err(params.error_at(
            "position_error_m",
            format!(
                "must exceed the approach epsilon {} m",
                d.position_epsilon_m
            ),
        ));
    }
    let hybrid = HybridPoseController {
        velocity_magnitude_limit_mps: positive(params, "max_speed_mps", p.max_speed_mps, 0.15)?,
        position_error_m,
        rotation_error_rad: positive(
            params,
            "rotation_error_rad",
            p.rotation_error_rad,
            d.rotation_error_rad,
        )?,
        ..d
    };
    Ok(Box::new(GoToPose {
        model: scene.model.clone(),
        phases: vec![HybridPhase::Approach; p.goals.len()],
        goals: p.goals,
        method: p.method.unwrap_or(Method::Hybrid),
        hybrid,
        clf: ClfPoseController::default(),
    }))
}

impl Controller for GoToPose {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let h = self.hybrid;
        let values = obs
            .poses
            .iter()
            .zip(&self.goals)
            .zip(&mut self.phases)
            .map(|((pose, goal), phase)| {
                let c = match self.method {
                    Method::Hybrid => h.command(phase, *pose, *goal),
                    Method::Clf => {
                        if at_pose(*pose, *goal, h.position_error_m, h.rotation_error_rad) {
                            [0.0, 0.0]
                        } else {
                            // At most u_max forward, the curvature kept.
                            let [v, w] = self.clf.command(*pose, *goal);
                            let k = (h.velocity_magnitude_limit_mps / v.abs().max(1e-12)).min(1.0);
                            [v * k, w * k]
                        }
                    }
                };
                self.model.scale_to_wheel_limits(c)
            })
            .collect();
        Commands::unicycle(values)
    }
}
