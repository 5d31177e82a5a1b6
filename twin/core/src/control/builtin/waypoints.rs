//! `waypoints`: every robot follows a track of waypoints, in order.
//!
//! ```toml
//! [controller.waypoints]
//! waypoints = [[-1.0, 0.0], [0.0, 0.5], [1.0, 0.0]]   # [x_m, y_m]
//! switch_m = 0.05       # optional: within this, head for the next one
//! stop_m = 0.01         # optional: within this of the last one, stop
//! repeat = false        # optional: start over after the last one
//! linear_gain = 0.8     # optional (rps default)
//! angular_gain = 3.0    # optional (rps default)
//! max_speed_mps = 0.1   # optional
//! ```
//!
//! Each robot drives to its current waypoint with the CLF unicycle position
//! controller ([`clf_position`]), but at the speed it would have 0.3 m
//! away (so it cruises between waypoints instead of slowing at each), and
//! switches to the next one within `switch_m`. At the last waypoint it
//! slows down and stops within `stop_m` (or starts over with `repeat`).
//! Commands are scaled to the wheel limits, keeping the path's curvature.
//! This is the track of the paper's simulation-to-hardware gap runs.

use serde::Deserialize;

use super::common::{inside_arena, positive};
use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::model::RobotModel;
use crate::scene::SceneError;
use twin_control::unicycle::clf_position;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    waypoints: Vec<[f64; 2]>,
    switch_m: Option<f64>,
    stop_m: Option<f64>,
    repeat: Option<bool>,
    linear_gain: Option<f64>,
    angular_gain: Option<f64>,
    max_speed_mps: Option<f64>,
}

/// Distance (m) at which the cruise speed is taken.
const CRUISE_DISTANCE_M: f64 = 0.3;

struct Waypoints {
    model: RobotModel,
    waypoints: Vec<[f64; 2]>,
    switch_m: f64,
    stop_m: f64,
    repeat: bool,
    linear_gain: f64,
    angular_gain: f64,
    max_speed_mps: f64,
    /// Each robot's current waypoint.
    current: Vec<usize>,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    if p.waypoints.is_empty() {
        return Err(params.error_at("waypoints", "a track needs at least one waypoint"));
    }
    inside_arena(params, "waypoints", &p.waypoints)?;
    Ok(Box::new(Waypoints {
        model: scene.model.clone(),
        waypoints: p.waypoints,
        switch_m: positive(params, "switch_m", p.switch_m, 0.05)?,
        stop_m: positive(params, "stop_m", p.stop_m, 0.01)?,
        repeat: p.repeat.unwrap_or(false),
        linear_gain: positive(params, "linear_gain", p.linear_gain, 0.8)?,
        angular_gain: positive(params, "angular_gain", p.angular_gain, 3.0)?,
        max_speed_mps: positive(params, "max_speed_mps", p.max_speed_mps, 0.1)?,
        current: vec![0; scene.robots.len()],
    }))
}

impl Controller for Waypoints {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let last = self.waypoints.len() - 1;
        let values = obs
            .poses
            .iter()
            .zip(&mut self.current)
            .map(|(pose, k)| {
                let dist = |g: [f64; 2]| (g[0] - pose[0]).hypot(g[1] - pose[1]);
                while *k < last && dist(self.waypoints[*k]) < self.switch_m {
                    *k += 1;
                }
                if *k == last && self.repeat && dist(self.waypoints[last]) < self.switch_m {
                    *k = 0;
                }
                let goal = self.waypoints[*k];
                let e = dist(goal);
                if *k == last && !self.repeat && e < self.stop_m {
                    return [0.0, 0.0];
                }
                let [v, w] = clf_position(*pose, goal, self.linear_gain, self.angular_gain);
                // Cruise: between waypoints, the CLF's command as if the
                // waypoint were at least the cruise distance away.
                let scale = if *k < last || self.repeat {
                    CRUISE_DISTANCE_M.max(e) / e.max(1e-9)
                } else {
                    1.0
                };
                let (v, w) = (v * scale, w * scale);
                self.model
                    .scale_to_wheel_limits([v.clamp(-self.max_speed_mps, self.max_speed_mps), w])
            })
            .collect();
        Commands::unicycle(values)
    }
}
