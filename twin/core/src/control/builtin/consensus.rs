//! `consensus`: the robots meet by averaging positions with their
//! neighbours, as the testbed's `consensus.py` example.
//!
//! ```toml
//! [network]
//! graph = "cycle"           # who talks to whom (required)
//!
//! [controller.consensus]
//! gain = 1.0                # optional: k (1/s)
//! max_speed_mps = 0.15      # optional
//! standoff_m = 0.0          # optional: stop pulling within this distance
//! ```
//!
//! Each robot's projection point `x_i` (the scene's
//! `safety.projection_distance_m` ahead of its axle) follows
//! `u_i = k sum_{j in N_i} (x_j - x_i)` ([`consensus_velocity`]), limited to
//! `max_speed_mps`, as a single-integrator command. On a connected graph
//! the points meet at the average of their starting positions; the speed
//! limit shifts the meeting point a little, within the hull of the starts.
//! Robots cannot all meet in one point: with `standoff_m > 0` a neighbour
//! within the standoff stops pulling
//! ([`consensus_velocity_with_standoff`]), so the robots settle once they
//! are close instead of pressing on the barriers (which turn that pressure
//! into a slow drift of the whole group).

use serde::Deserialize;

use super::common::{non_negative, positive};
use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::scene::{Network, SceneError};
use twin_control::consensus::{consensus_velocity, consensus_velocity_with_standoff};
use twin_control::mapping::projection_point;
use twin_control::single_integrator::limit_norm;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    gain: Option<f64>,
    max_speed_mps: Option<f64>,
    standoff_m: Option<f64>,
}

struct Consensus {
    gain: f64,
    standoff_m: f64,
    max_speed_mps: f64,
    projection_distance_m: f64,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    if scene.network == Network::None {
        return Err(params.error("`consensus` needs a `[network]` to average over"));
    }
    Ok(Box::new(Consensus {
        gain: positive(params, "gain", p.gain, 1.0)?,
        standoff_m: non_negative(params, "standoff_m", p.standoff_m, 0.0)?,
        max_speed_mps: positive(params, "max_speed_mps", p.max_speed_mps, 0.15)?,
        projection_distance_m: scene.safety.projection_distance_m,
    }))
}

impl Controller for Consensus {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let points: Vec<[f64; 2]> = obs
            .poses
            .iter()
            .map(|p| projection_point(*p, self.projection_distance_m))
            .collect();
        let values = (0..points.len())
            .map(|i| {
                let n = &obs.neighbours[i];
                let u = if self.standoff_m > 0.0 {
                    consensus_velocity_with_standoff(&points, i, n, self.standoff_m)
                } else {
                    consensus_velocity(&points, i, n)
                };
                limit_norm([self.gain * u[0], self.gain * u[1]], self.max_speed_mps)
            })
            .collect();
        Commands::single_integrator(values)
    }
}
