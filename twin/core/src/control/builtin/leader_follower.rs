//! `leader_follower`: one robot tours waypoints, the others follow it in
//! formation, as the testbed's `leader_follower.py` example.
//!
//! ```toml
//! [network]                     # who follows whom
//! graph = "edges"
//! edges = [[0, 1], [1, 2], [1, 3], [2, 3]]
//!
//! [controller.leader_follower]
//! waypoints = [[-1.0, 0.8], [-1.0, -0.8], [1.0, -0.8], [1.0, 0.8]]
//! leader = 0                    # optional: the leader's id (default: the first robot)
//! desired_distance_m = 0.2      # optional (rps)
//! formation_gain = 10.0         # optional (rps)
//! leader_speed_mps = 0.1        # optional (rps)
//! follower_speed_mps = 0.15     # optional (rps: 0.75 of the top speed)
//! close_enough_m = 0.05         # optional (rps)
//! laps = 1                      # optional: then the leader parks at the first waypoint
//! ```
//!
//! The leader drives to its current waypoint with the single-integrator
//! position controller (gains 0.8, limit `leader_speed_mps`) and moves on
//! within `close_enough_m`. A follower `i` keeps its distance to each of its
//! neighbours with the edge-tension law `u_i = k sum_{j in N_i} (|x_j -
//! x_i|^2 - d^2) (x_j - x_i)`, limited to `follower_speed_mps`. Both map
//! to unicycle commands with rps's si -> uni dynamics (linear gain 0.8).

use serde::Deserialize;

use super::common::{inside_arena, positive};
use crate::RobotId;
use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::model::RobotModel;
use crate::scene::{Network, SceneError};
use twin_control::formation::edge_tension_velocity;
use twin_control::mapping::{SiToUniGains, si_to_uni_dynamics};
use twin_control::single_integrator::{SiPositionController, limit_norm};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    waypoints: Vec<[f64; 2]>,
    leader: Option<RobotId>,
    desired_distance_m: Option<f64>,
    formation_gain: Option<f64>,
    leader_speed_mps: Option<f64>,
    follower_speed_mps: Option<f64>,
    close_enough_m: Option<f64>,
    laps: Option<u32>,
}

struct LeaderFollower {
    model: RobotModel,
    leader: usize,
    waypoints: Vec<[f64; 2]>,
    desired_distance_m: f64,
    formation_gain: f64,
    leader_controller: SiPositionController,
    follower_speed_mps: f64,
    close_enough_m: f64,
    /// Waypoints reached so far; the leader parks after `laps` tours.
    reached: usize,
    laps: usize,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    if scene.network == Network::None {
        return Err(params.error("`leader_follower` needs a `[network]`: who follows whom"));
    }
    if p.waypoints.is_empty() {
        return Err(params.error_at("waypoints", "the leader needs at least one waypoint"));
    }
    inside_arena(params, "waypoints", &p.waypoints)?;
    let leader = match p.leader {
        None => 0,
        Some(id) => scene
            .robot_index(id)
            .ok_or_else(|| params.error_at("leader", format!("robot {id} is not in the scene")))?,
    };
    let top = scene.model.max_speed_mps;
    Ok(Box::new(LeaderFollower {
        model: scene.model.clone(),
        leader,
        waypoints: p.waypoints,
        desired_distance_m: positive(params, "desired_distance_m", p.desired_distance_m, 0.2)?,
        formation_gain: positive(params, "formation_gain", p.formation_gain, 10.0)?,
        leader_controller: SiPositionController {
            velocity_magnitude_limit_mps: positive(
                params,
                "leader_speed_mps",
                p.leader_speed_mps,
                0.1,
            )?,
            ..SiPositionController::RPS_V2
        },
        follower_speed_mps: positive(
            params,
            "follower_speed_mps",
            p.follower_speed_mps,
            0.75 * top,
        )?,
        close_enough_m: positive(params, "close_enough_m", p.close_enough_m, 0.05)?,
        reached: 0,
        laps: p.laps.unwrap_or(1) as usize,
    }))
}

impl Controller for LeaderFollower {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let x: Vec<[f64; 2]> = obs.poses.iter().map(|p| [p[0], p[1]]).collect();
        let gains = SiToUniGains {
            linear_velocity_gain: 0.8,
            ..SiToUniGains::default()
        };
        let n_wp = self.waypoints.len();
        let done = self.reached >= self.laps * n_wp;
        let goal = if done {
            self.waypoints[0]
        } else {
            self.waypoints[self.reached % n_wp]
        };
        let l = self.leader;
        if !done && (goal[0] - x[l][0]).hypot(goal[1] - x[l][1]) < self.close_enough_m {
            self.reached += 1;
        }
        let values = (0..x.len())
            .map(|i| {
                let u = if i == l {
                    self.leader_controller.velocity(x[i], goal)
                } else {
                    let rel = obs.neighbours[i].iter().map(|&j| {
                        (
                            [x[j][0] - x[i][0], x[j][1] - x[i][1]],
                            self.desired_distance_m,
                        )
                    });
                    limit_norm(
                        edge_tension_velocity(rel, self.formation_gain),
                        self.follower_speed_mps,
                    )
                };
                self.model
                    .scale_to_wheel_limits(si_to_uni_dynamics(u, obs.poses[i][2], gains))
            })
            .collect();
        Commands::unicycle(values)
    }
}
