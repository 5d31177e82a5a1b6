//! `rendezvous`: fault-tolerant rendezvous of cooperating robots despite up
//! to `max_faulty` malicious ones (Park and Hutchinson's resilient safe
//! point, T-RO 2017).
//!
//! ```toml
//! [network]
//! graph = "complete"          # what each robot sees (required)
//!
//! [controller.rendezvous]
//! malicious = [5]             # ids of the malicious robots
//! max_faulty = 1              # optional: F, the faults tolerated (default: the malicious count)
//! gain = 1.0                  # optional: k (1/s)
//! max_speed_mps = 0.1         # optional
//! malicious_speed_mps = 0.2   # optional: the model's top speed
//! malicious_leg_s = 4.0       # optional: longest leg of a malicious robot
//! ```
//!
//! A cooperating robot takes its own position and its neighbours'
//! (observed centres), computes the centroid `s_i` of the resilient safe set
//! ([`safe_point`]: the intersection of the convex hulls of every subset
//! that leaves out `F` of the points, which lies in the hull of the
//! cooperating robots whatever the others do) and drives its centre along
//! `u_i = k (s_i - x_i)`; when the set is empty or degenerate it waits.
//! This needs at least `3 F + 1` robots in each neighbourhood.
//!
//! A malicious robot does its worst within the speed limits: at its top
//! speed it charges, leg after leg, alternately to a random point of the
//! arena and straight through the cooperating robots' centroid to the far
//! side, to drag them along or scatter them. Its draws come from the
//! controller's seed.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use super::common::{centre_velocity_command, positive};
use crate::RobotId;
use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::model::RobotModel;
use crate::noise::{Stream, stream};
use crate::scene::{Arena, Network, SceneError};
use twin_control::resilient::safe_point;
use twin_control::unicycle::clf_position;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    malicious: Vec<RobotId>,
    max_faulty: Option<usize>,
    gain: Option<f64>,
    max_speed_mps: Option<f64>,
    malicious_speed_mps: Option<f64>,
    malicious_leg_s: Option<f64>,
}

/// Margin (m) between a malicious robot's targets and the boundary.
const MARGIN_M: f64 = 0.2;

struct Rendezvous {
    model: RobotModel,
    arena: Arena,
    malicious: Vec<bool>,
    max_faulty: usize,
    gain: f64,
    max_speed_mps: f64,
    malicious_speed_mps: f64,
    leg_s: f64,
    rng: ChaCha8Rng,
    /// Per malicious robot: its target, when its leg ends, legs so far.
    legs: Vec<Option<([f64; 2], f64, u64)>>,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    if scene.network == Network::None {
        return Err(params.error("`rendezvous` needs a `[network]`: who sees whom"));
    }
    let mut malicious = vec![false; scene.robots.len()];
    for id in &p.malicious {
        match scene.robot_index(*id) {
            Some(i) => malicious[i] = true,
            None => {
                return Err(params.error_at("malicious", format!("robot {id} is not in the scene")));
            }
        }
    }
    let max_faulty = p.max_faulty.unwrap_or(p.malicious.len());
    let n = scene.robots.len();
    if n < 3 * max_faulty + 1 {
        return Err(params.error_at(
            "max_faulty",
            format!(
                "tolerating {max_faulty} faults needs at least {} robots, the scene has {n}",
                3 * max_faulty + 1
            ),
        ));
    }
    let top = scene.model.max_speed_mps;
    Ok(Box::new(Rendezvous {
        model: scene.model.clone(),
        arena: scene.arena,
        max_faulty,
        gain: positive(params, "gain", p.gain, 1.0)?,
        max_speed_mps: positive(params, "max_speed_mps", p.max_speed_mps, 0.1)?,
        malicious_speed_mps: positive(params, "malicious_speed_mps", p.malicious_speed_mps, top)?,
        leg_s: positive(params, "malicious_leg_s", p.malicious_leg_s, 4.0)?,
        rng: stream(params.seed(), Stream::Controller),
        legs: vec![None; n],
        malicious,
    }))
}

impl Rendezvous {
    fn cooperating_centroid(&self, positions: &[[f64; 2]]) -> [f64; 2] {
        let (mut s, mut k) = ([0.0, 0.0], 0.0_f64);
        for (p, bad) in positions.iter().zip(&self.malicious) {
            if !bad {
                s = [s[0] + p[0], s[1] + p[1]];
                k += 1.0;
            }
        }
        [s[0] / k.max(1.0), s[1] / k.max(1.0)]
    }

    /// The next target of a malicious robot at `p`.
    fn next_target(&mut self, p: [f64; 2], centroid: [f64; 2], leg: u64) -> [f64; 2] {
        let [x0, x1, y0, y1] = self.arena.boundary;
        let (x0, x1, y0, y1) = (x0 + MARGIN_M, x1 - MARGIN_M, y0 + MARGIN_M, y1 - MARGIN_M);
        if leg % 2 == 1 {
            // Through the group: the reflection of p through the centroid.
            let t = [2.0 * centroid[0] - p[0], 2.0 * centroid[1] - p[1]];
            return [t[0].clamp(x0, x1), t[1].clamp(y0, y1)];
        }
        // An arena narrower than twice the margin: its centre line.
        let draw = |rng: &mut ChaCha8Rng, lo: f64, hi: f64| {
            if lo < hi {
                rng.random_range(lo..hi)
            } else {
                0.5 * (lo + hi)
            }
        };
        [draw(&mut self.rng, x0, x1), draw(&mut self.rng, y0, y1)]
    }
}

impl Controller for Rendezvous {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let positions: Vec<[f64; 2]> = obs.poses.iter().map(|p| [p[0], p[1]]).collect();
        let centroid = self.cooperating_centroid(&positions);
        let mut values = Vec::with_capacity(positions.len());
        for (i, pose) in obs.poses.iter().enumerate() {
            let p = positions[i];
            if self.malicious[i] {
                let (target, until, leg) = match self.legs[i] {
                    Some((t, until, leg))
                        if obs.time_s < until && (t[0] - p[0]).hypot(t[1] - p[1]) > 0.05 =>
                    {
                        (t, until, leg)
                    }
                    prev => {
                        let leg = prev.map_or(0, |l| l.2 + 1);
                        (
                            self.next_target(p, centroid, leg),
                            obs.time_s + self.leg_s,
                            leg,
                        )
                    }
                };
                self.legs[i] = Some((target, until, leg));
                let c = clf_position(*pose, target, 2.0, 3.0);
                let v = c[0].clamp(-self.malicious_speed_mps, self.malicious_speed_mps);
                values.push(self.model.scale_to_wheel_limits([v, c[1]]));
                continue;
            }
            let mut seen = vec![p];
            seen.extend(obs.neighbours[i].iter().map(|&j| positions[j]));
            let u = safe_point(&seen, self.max_faulty).map_or([0.0, 0.0], |s| {
                [self.gain * (s[0] - p[0]), self.gain * (s[1] - p[1])]
            });
            values.push(centre_velocity_command(
                &self.model,
                u,
                pose[2],
                self.max_speed_mps,
                0.003,
            ));
        }
        Commands::unicycle(values)
    }
}
