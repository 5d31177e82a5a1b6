//! The drive-in: robots leave their chargers for an experiment's initial
//! conditions, as the testbed simulator's V2 initialization phase does
//! (`Robotarium.initialize` in rps V2, and the twin's own `rps` package):
//!
//! - every robot runs the hybrid pose controller (twin-control's
//!   [`HybridPoseController`], V2's `create_pose_controller_hybrid` with the
//!   initialization's settings: linear gain 0.8, speed 0.15 m/s, angular
//!   limit pi/3 rad/s, position error 0.05 m, epsilon 0.03 m, rotation error
//!   0.1 rad), and the twin's barrier certificates filter the commands;
//! - the phase ends when every robot is at its pose (`at_pose` with 0.05 m
//!   and 0.2 rad, on the camera's view);
//! - a robot that has not moved 0.1 m in 5 s while its goal asks for speed
//!   (above 0.1) is stuck: it drives to a random waypoint within 0.25 m of
//!   itself (clamped to the arena) until it has moved 0.1 m, drawing a new
//!   waypoint every 5 s.
//!
//! Differences from the Python loop, on purpose: the robots not yet there
//! are those whose at-pose test fails (V2 compares robot indices with the
//! values of a boolean mask), and each robot keeps its own controller phase
//! (V2 resets every robot's phase whenever any robot detours). The random
//! draws come from a seeded ChaCha stream, not numpy's.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_control::pose::{HybridPhase, HybridPoseController};
use twin_control::poses::at_pose;
use twin_core::control::Observation;

use crate::phase::{PhaseController, PhaseStep};

/// How the drive-in drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveSettings {
    /// The pose controller.
    pub controller: HybridPoseController,
    /// A robot is there within this distance of its goal (m)...
    pub at_position_m: f64,
    /// ...and this heading error (rad).
    pub at_rotation_rad: f64,
    /// A robot that moved less than `stuck_distance_m` in this long is stuck (s).
    pub stuck_s: f64,
    /// See `stuck_s` (m).
    pub stuck_distance_m: f64,
    /// Waypoints of a stuck robot are drawn within this of it, per axis (m).
    pub detour_m: f64,
    /// A robot whose goal command is at most this fast (`|[v, omega]|`) is
    /// settling, not stuck.
    pub settling_command: f64,
}

impl DriveSettings {
    /// The testbed simulator's V2 initialization.
    pub const V2: DriveSettings = DriveSettings {
        controller: HybridPoseController {
            linear_velocity_gain: 0.8,
            angular_velocity_gain: 2.0,
            velocity_magnitude_limit_mps: 0.15,
            angular_velocity_limit_radps: std::f64::consts::FRAC_PI_3,
            position_error_m: 0.05,
            position_epsilon_m: 0.03,
            rotation_error_rad: 0.1,
        },
        at_position_m: 0.05,
        at_rotation_rad: 0.2,
        stuck_s: 5.0,
        stuck_distance_m: 0.1,
        detour_m: 0.25,
        settling_command: 0.1,
    };
}

impl Default for DriveSettings {
    fn default() -> Self {
        Self::V2
    }
}

/// Drives robots to goal poses (the drive-in; also the docking's approach).
#[derive(Debug, Clone)]
pub struct DriveIn {
    settings: DriveSettings,
    /// Goal per robot; `None`: the robot is not driven (commanded still).
    goals: Vec<Option<[f64; 3]>>,
    phases: Vec<HybridPhase>,
    timers: Vec<u64>,
    anchors: Vec<[f64; 2]>,
    detour: Vec<bool>,
    waypoints: Vec<[f64; 3]>,
    arrived: Vec<bool>,
    boundary: [f64; 4],
    rng: ChaCha8Rng,
    step: u64,
    started: bool,
}

impl DriveIn {
    /// Drives robot `i` to `goals[i]` (`None`: holds it still), drawing
    /// detours from `seed`.
    #[must_use]
    pub fn new(goals: Vec<Option<[f64; 3]>>, settings: DriveSettings, seed: u64) -> Self {
        let n = goals.len();
        Self {
            settings,
            phases: vec![HybridPhase::Approach; n],
            timers: vec![0; n],
            anchors: vec![[0.0; 2]; n],
            detour: vec![false; n],
            waypoints: vec![[0.0; 3]; n],
            arrived: vec![false; n],
            boundary: [
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
            ],
            rng: ChaCha8Rng::seed_from_u64(seed),
            step: 0,
            started: false,
            goals,
        }
    }

    /// Whether robot `i` was at its goal at the last step (robots without a
    /// goal always are).
    #[must_use]
    pub fn arrived(&self, i: usize) -> bool {
        self.goals[i].is_none() || self.arrived[i]
    }

    /// Drives robot `i` to `goal` again (after a [`release`](PhaseController::release)),
    /// its controller and stuck timer afresh.
    pub fn resume(&mut self, i: usize, goal: [f64; 3]) {
        if i < self.goals.len() {
            self.goals[i] = Some(goal);
            self.phases[i] = HybridPhase::Approach;
            self.detour[i] = false;
            self.arrived[i] = false;
            self.timers[i] = self.step;
        }
    }

    /// Whether robot `i` is detouring around a blockage.
    #[must_use]
    pub fn is_detouring(&self, i: usize) -> bool {
        self.detour[i]
    }

    fn nearby(&mut self, p: [f64; 3]) -> [f64; 3] {
        let (b, d) = (self.boundary, self.settings.detour_m);
        let mut axis = |c: f64, lo: f64, hi: f64| {
            let (a, z) = ((c - d).max(lo), (c + d).min(hi));
            if z > a {
                self.rng.random_range(a..z)
            } else {
                c
            }
        };
        let x = axis(p[0], b[0], b[1]);
        let y = axis(p[1], b[2], b[3]);
        let theta = self
            .rng
            .random_range(-std::f64::consts::PI..std::f64::consts::PI);
        [x, y, theta]
    }
}

impl PhaseController for DriveIn {
    /// Stops driving robot `i` (it is commanded still from now on).
    fn release(&mut self, i: usize) {
        if let Some(g) = self.goals.get_mut(i) {
            *g = None;
        }
    }

    #[expect(
        clippy::needless_range_loop,
        reason = "robot i's state is in parallel arrays"
    )]
    fn command(&mut self, obs: &Observation<'_>, out: &mut Vec<[f64; 2]>) -> PhaseStep {
        let n = self.goals.len();
        out.clear();
        out.resize(obs.poses.len(), [0.0, 0.0]);
        if !self.started {
            self.started = true;
            self.boundary = obs.arena.boundary;
            for i in 0..n.min(obs.poses.len()) {
                self.anchors[i] = [obs.poses[i][0], obs.poses[i][1]];
            }
        }
        let s = self.settings;
        let stuck_steps = (s.stuck_s / obs.dt_s).round() as u64;
        let mut all = true;
        for i in 0..n.min(obs.poses.len()) {
            let Some(goal) = self.goals[i] else {
                continue;
            };
            let x = obs.poses[i];
            let mut u = s.controller.command(&mut self.phases[i], x, goal);
            self.arrived[i] = at_pose(x, goal, s.at_position_m, s.at_rotation_rad);
            if !self.arrived[i] {
                all = false;
                let a = self.anchors[i];
                let moved = (x[0] - a[0]).hypot(x[1] - a[1]);
                let since = self.step.saturating_sub(self.timers[i]);
                if self.detour[i] {
                    let mut fresh = HybridPhase::Approach;
                    u = s.controller.command(&mut fresh, x, self.waypoints[i]);
                    if moved > s.stuck_distance_m {
                        self.detour[i] = false;
                    } else if since > stuck_steps {
                        self.waypoints[i] = self.nearby(x);
                        self.timers[i] = self.step;
                    }
                } else if since > stuck_steps && moved < s.stuck_distance_m {
                    self.detour[i] = true;
                    self.waypoints[i] = self.nearby(x);
                    self.timers[i] = self.step;
                } else if moved > s.stuck_distance_m {
                    self.timers[i] = self.step;
                    self.anchors[i] = [x[0], x[1]];
                } else {
                    let mut fresh = HybridPhase::Approach;
                    let g = s.controller.command(&mut fresh, x, goal);
                    if g[0].hypot(g[1]) <= s.settling_command {
                        self.timers[i] = self.step;
                        self.anchors[i] = [x[0], x[1]];
                    }
                }
            }
            out[i] = u;
        }
        self.step += 1;
        if all {
            out.iter_mut().for_each(|u| *u = [0.0, 0.0]);
            PhaseStep::Done
        } else {
            PhaseStep::Drive
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use twin_core::scene::Arena;

    fn obs<'a>(poses: &'a [[f64; 3]], arena: &'a Arena, step: u64) -> Observation<'a> {
        Observation {
            step,
            time_s: step as f64 / 30.0,
            dt_s: 1.0 / 30.0,
            ids: &[],
            poses,
            arena,
            neighbours: &[],
            distances_m: &[],
        }
    }

    #[test]
    fn drives_then_reports_done() {
        let arena = Arena {
            boundary: [-1.6, 1.6, -1.0, 1.0],
            walls: true,
        };
        let mut d = DriveIn::new(vec![Some([0.5, 0.0, 0.0]), None], DriveSettings::V2, 1);
        let mut out = Vec::new();
        let poses = [[0.0, 0.0, 0.0], [1.0, 0.5, 0.0]];
        assert_eq!(
            d.command(&obs(&poses, &arena, 0), &mut out),
            PhaseStep::Drive
        );
        // Straight ahead at the speed limit times the linear gain.
        assert!((out[0][0] - 0.8 * 0.15).abs() < 1e-12 && out[0][1].abs() < 1e-12);
        assert_eq!(out[1], [0.0, 0.0]);
        let there = [[0.49, 0.0, 0.05], [1.0, 0.5, 0.0]];
        assert_eq!(
            d.command(&obs(&there, &arena, 1), &mut out),
            PhaseStep::Done
        );
        assert!(d.arrived(0) && d.arrived(1));
    }

    #[test]
    fn a_stuck_robot_detours_within_reach() {
        let arena = Arena {
            boundary: [-1.6, 1.6, -1.0, 1.0],
            walls: true,
        };
        let mut d = DriveIn::new(vec![Some([1.0, 0.0, 0.0])], DriveSettings::V2, 7);
        let mut out = Vec::new();
        let blocked = [[0.0, 0.0, 0.0]];
        for k in 0..=151 {
            let _ = d.command(&obs(&blocked, &arena, k), &mut out);
        }
        assert!(d.is_detouring(0));
        let w = d.waypoints[0];
        assert!(w[0].abs() <= 0.25 && w[1].abs() <= 0.25, "{w:?}");
    }
}
