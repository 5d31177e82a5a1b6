//! `formation`: distributed formation control of a regular polygon from
//! relative positions in each robot's own frame, without communication.
//!
//! ```toml
//! [controller.formation]
//! polygon_side_m = 0.4      # a regular N-gon, robots in scene order around it
//! law = "distance_error"    # optional: or "edge_tension"
//! gain = 1.0                # optional: k (1/s; 1/(m^2 s) for edge tension)
//! max_speed_mps = 0.1       # optional
//! deadband_mps = 0.005      # optional: stop below this speed
//! ```
//!
//! Robot `i` senses every other robot `j` as `p_ij`, its position in `i`'s
//! own frame (`x` forward, `y` left), and nothing else: no heading, no
//! global position, no messages. It follows the distance-error gradient
//! ([`distance_error_velocity`]) `u_i = k sum_j (|p_ij| - d_ij) p_ij /
//! |p_ij|`, or the testbed's edge tension ([`edge_tension_velocity`])
//! `u_i = k sum_j (|p_ij|^2 - d_ij^2) p_ij`, with `d_ij` the polygon's
//! distances (complete sensing graph, so the shape is rigid), limited to
//! `max_speed_mps`, and drives its centre along `u_i`
//! with rps's si -> uni dynamics with backwards motion, which needs only the
//! velocity in its own frame. The formation is reached up to rotation,
//! translation and reflection. The distance-error law is the default: the
//! edge tension pulls a long diagonal `2 d^2` times harder per metre of
//! error, so 2 mm of camera noise on the hexagon's diagonals already asks
//! for centimetres per second and the robots never settle.

use serde::Deserialize;

use super::common::{non_negative, positive};
use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::model::RobotModel;
use crate::scene::SceneError;
use twin_control::formation::{
    distance_error_velocity, edge_tension_velocity, in_robot_frame, regular_polygon_distances,
};
use twin_control::mapping::{SiToUniGains, body_si_to_uni_dynamics_with_backwards_motion};
use twin_control::single_integrator::limit_norm;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    polygon_side_m: f64,
    law: Option<Law>,
    gain: Option<f64>,
    max_speed_mps: Option<f64>,
    deadband_mps: Option<f64>,
}

#[derive(Clone, Copy, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
enum Law {
    DistanceError,
    EdgeTension,
}

struct Formation {
    model: RobotModel,
    law: Law,
    distances_m: Vec<Vec<f64>>,
    gain: f64,
    max_speed_mps: f64,
    deadband_mps: f64,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    let n = scene.robots.len();
    if n < 3 {
        return Err(params.error(format!(
            "a polygon needs at least 3 robots, the scene has {n}"
        )));
    }
    let side = positive(params, "polygon_side_m", Some(p.polygon_side_m), 0.0)?;
    Ok(Box::new(Formation {
        model: scene.model.clone(),
        law: p.law.unwrap_or(Law::DistanceError),
        distances_m: regular_polygon_distances(n, side),
        gain: positive(params, "gain", p.gain, 1.0)?,
        max_speed_mps: positive(params, "max_speed_mps", p.max_speed_mps, 0.1)?,
        deadband_mps: non_negative(params, "deadband_mps", p.deadband_mps, 0.005)?,
    }))
}

impl Formation {
    /// The law of one robot: its input is only what it senses, the
    /// neighbours' positions in its own frame with their desired distances.
    fn law(&self, sensed: &[([f64; 2], f64)]) -> [f64; 2] {
        let sensed = sensed.iter().copied();
        let u = match self.law {
            Law::DistanceError => distance_error_velocity(sensed, self.gain),
            Law::EdgeTension => edge_tension_velocity(sensed, self.gain),
        };
        if u[0].hypot(u[1]) < self.deadband_mps {
            return [0.0, 0.0];
        }
        let u = limit_norm(u, self.max_speed_mps);
        let c = body_si_to_uni_dynamics_with_backwards_motion(u, SiToUniGains::default());
        self.model.scale_to_wheel_limits(c)
    }
}

impl Controller for Formation {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let poses = obs.poses;
        let values = (0..poses.len())
            .map(|i| {
                // What robot i's on-board sensing would give it.
                let sensed: Vec<([f64; 2], f64)> = (0..poses.len())
                    .filter(|&j| j != i)
                    .map(|j| {
                        let p = in_robot_frame(poses[i], [poses[j][0], poses[j][1]]);
                        (p, self.distances_m[i][j])
                    })
                    .collect();
                self.law(&sensed)
            })
            .collect();
        Commands::unicycle(values)
    }
}
