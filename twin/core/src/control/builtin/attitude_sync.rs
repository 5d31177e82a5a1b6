//! `attitude_sync`: passivity-based attitude synchronization over the
//! communication graph, with speed consensus.
//!
//! ```toml
//! [network]
//! graph = "cycle"               # C_N (required)
//!
//! [controller.attitude_sync]
//! speeds_mps = [0.03, ...]      # each robot's initial speed
//! gain = 1.0                    # optional: k (1/s)
//! reference_rate_radps = 0.25   # optional: omega_d, the common turn rate
//! speed_gain = 0.5              # optional: k_v (1/s)
//! ```
//!
//! Robot `i` turns at `omega_i = omega_d + k sum_{j in N_i} sin(theta_j -
//! theta_i)` ([`attitude_sync_rate`], the planar case of Hatanaka et al.'s
//! passivity-based law: it needs only relative headings) and drives at its
//! speed `v_i`, which it agrees on with its neighbours by consensus,
//! `v_i' = k_v sum_{j in N_i} (v_j - v_i)` (the speeds are exchanged over
//! the network). With a reference turn rate every robot drives on a circle
//! of radius `v / omega_d`; once synchronized they all drive the same
//! circle, shifted, so the group stays where it started. Headings
//! synchronize from any start within an open half circle.

use serde::Deserialize;

use super::common::{non_negative, one_per_robot, positive};
use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::model::RobotModel;
use crate::scene::{Network, SceneError};
use twin_control::consensus::{attitude_sync_rate, scalar_consensus_rate};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    speeds_mps: Vec<f64>,
    gain: Option<f64>,
    reference_rate_radps: Option<f64>,
    speed_gain: Option<f64>,
}

struct AttitudeSync {
    model: RobotModel,
    speeds_mps: Vec<f64>,
    gain: f64,
    reference_rate_radps: f64,
    speed_gain: f64,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    if scene.network == Network::None {
        return Err(params.error("`attitude_sync` needs a `[network]`"));
    }
    one_per_robot(params, "speeds_mps", &p.speeds_mps, "speed")?;
    let top = scene.model.max_speed_mps;
    if let Some(v) = p
        .speeds_mps
        .iter()
        .find(|v| !(v.is_finite() && v.abs() <= top))
    {
        return Err(params.error_at(
            "speeds_mps",
            format!("speed {v} is beyond the robot's top speed {top} m/s"),
        ));
    }
    let rate = p.reference_rate_radps.unwrap_or(0.25);
    if !rate.is_finite() {
        return Err(params.error_at("reference_rate_radps", "expected a finite number"));
    }
    Ok(Box::new(AttitudeSync {
        model: scene.model.clone(),
        speeds_mps: p.speeds_mps,
        gain: positive(params, "gain", p.gain, 1.0)?,
        reference_rate_radps: rate,
        speed_gain: non_negative(params, "speed_gain", p.speed_gain, 0.5)?,
    }))
}

impl Controller for AttitudeSync {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let headings: Vec<f64> = obs.poses.iter().map(|p| p[2]).collect();
        let values = (0..headings.len())
            .map(|i| {
                let w = attitude_sync_rate(
                    &headings,
                    i,
                    &obs.neighbours[i],
                    self.gain,
                    self.reference_rate_radps,
                );
                self.model.scale_to_wheel_limits([self.speeds_mps[i], w])
            })
            .collect();
        // The speed states move on by one step of their consensus.
        let rates: Vec<f64> = (0..self.speeds_mps.len())
            .map(|i| scalar_consensus_rate(&self.speeds_mps, i, &obs.neighbours[i]))
            .collect();
        for (v, r) in self.speeds_mps.iter_mut().zip(rates) {
            *v += self.speed_gain * r * obs.dt_s;
        }
        Commands::unicycle(values)
    }
}
