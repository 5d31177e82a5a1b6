//! Docking: robots return to free chargers and settle on their pads within
//! the alignment tolerance, under the barrier certificates.
//!
//! A pad's docking pose faces into the arena, and the pad lies against the
//! wall (the testbed's slots: a robot on one touches the wall behind it).
//! Driving onto it head first would put the robot's projection point, which
//! the barriers keep `D_s / 2` off the walls, past the wall; so each robot:
//!
//! 1. **approach**: drives with the drive-in's controller ([`DriveIn`]: the
//!    hybrid pose controller, the stuck detours) to the pad's *pre-dock
//!    pose*, `predock_m` in front of the pad, facing into the arena;
//! 2. **reverse**: backs straight onto the pad along the pad's axis: with
//!    `s` the distance still to go along the axis and `e` the lateral
//!    offset, `v = -min(v_max, k_s (s - s_stop))` and `omega = k_h
//!    wrap(h + atan(k_e e) - theta)`, which steers the backing robot onto the
//!    axis (for `v < 0`, `e' = v sin(theta - h)`); the barriers certify its
//!    projection point, ahead of it, away from the wall;
//! 3. **docked**: stops `stop_short_m` before the pad's centre (clear of the
//!    wall), well within the tolerance.
//!
//! Whether a docked robot charges is for its charger to say (its status):
//! the cycle checks it and docks again elsewhere or retries.

use twin_control::wrap_angle;
use twin_core::control::Observation;
use twin_core::scene::Charger;

use crate::drive::{DriveIn, DriveSettings};
use crate::phase::{PhaseController, PhaseStep};

/// How robots dock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockSettings {
    /// The approach to the pre-dock pose (tighter than the drive-in's
    /// at-pose test, so the robot starts backing on the pad's axis).
    pub approach: DriveSettings,
    /// Distance of the pre-dock pose in front of the pad (m).
    pub predock_m: f64,
    /// Top backing speed (m/s).
    pub reverse_speed_mps: f64,
    /// `k_s` (1/s).
    pub along_gain: f64,
    /// `k_e` (1/m).
    pub lateral_gain: f64,
    /// `k_h` (1/s).
    pub heading_gain: f64,
    /// Where backing stops, short of the pad's centre (m).
    pub stop_short_m: f64,
    /// Backing is over when within this of the stop point (m).
    pub finish_m: f64,
    /// A docked (or backing) robot this far off its pad's axis goes round
    /// again from the pre-dock pose (m).
    pub redock_lateral_m: f64,
}

impl Default for DockSettings {
    fn default() -> Self {
        let mut approach = DriveSettings::V2;
        approach.at_position_m = 0.03;
        approach.at_rotation_rad = 0.12;
        Self {
            approach,
            predock_m: 0.2,
            reverse_speed_mps: 0.05,
            along_gain: 1.0,
            lateral_gain: 10.0,
            heading_gain: 2.0,
            stop_short_m: 0.005,
            finish_m: 0.002,
            redock_lateral_m: 0.015,
        }
    }
}

/// Where one robot is in its docking.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DockStage {
    /// Not docking (commanded still).
    Idle,
    /// Driving to the pre-dock pose.
    Approach,
    /// Backing onto the pad.
    Reverse,
    /// On the pad, stopped.
    Docked,
}

/// Docks robots onto pads.
#[derive(Debug, Clone)]
pub struct Docking {
    settings: DockSettings,
    /// Docking pose per robot (the pad's, possibly offset by a fault).
    targets: Vec<Option<[f64; 3]>>,
    stages: Vec<DockStage>,
    approach: DriveIn,
}

/// The pre-dock pose of a docking pose `pad` (`[x_m, y_m, heading_rad]`).
#[must_use]
pub fn predock_pose(pad: [f64; 3], predock_m: f64) -> [f64; 3] {
    let (s, c) = pad[2].sin_cos();
    [pad[0] + predock_m * c, pad[1] + predock_m * s, pad[2]]
}

impl Docking {
    /// Docks robot `i` at `targets[i]` (a docking pose; `None`: not docking).
    #[must_use]
    pub fn new(targets: Vec<Option<[f64; 3]>>, settings: DockSettings, seed: u64) -> Self {
        let goals = targets
            .iter()
            .map(|t| t.map(|p| predock_pose(p, settings.predock_m)))
            .collect();
        Self {
            stages: targets
                .iter()
                .map(|t| {
                    if t.is_some() {
                        DockStage::Approach
                    } else {
                        DockStage::Idle
                    }
                })
                .collect(),
            approach: DriveIn::new(goals, settings.approach, seed),
            targets,
            settings,
        }
    }

    /// Docks robot `i` at pad `pad` (its docking pose).
    #[must_use]
    pub fn target_of(pad: &Charger) -> [f64; 3] {
        pad.pose()
    }

    /// Robot `i`'s stage.
    #[must_use]
    pub fn stage(&self, i: usize) -> DockStage {
        self.stages[i]
    }

    /// Robot at `x`'s offset from `pad`'s axis (m, positive to the pad's left).
    fn lateral_m(&self, x: [f64; 3], pad: [f64; 3]) -> f64 {
        let (sn, cs) = pad[2].sin_cos();
        -(x[0] - pad[0]) * sn + (x[1] - pad[1]) * cs
    }

    /// `[v, omega]` backing robot at `x` onto `pad`, and whether it is there.
    fn reverse(&self, x: [f64; 3], pad: [f64; 3]) -> ([f64; 2], bool) {
        let s = self.settings;
        let (sn, cs) = pad[2].sin_cos();
        let (dx, dy) = (x[0] - pad[0], x[1] - pad[1]);
        let along = dx * cs + dy * sn;
        let lateral = -dx * sn + dy * cs;
        let to_go = along - s.stop_short_m;
        if to_go < s.finish_m {
            return ([0.0, 0.0], true);
        }
        let v = -(s.along_gain * to_go).min(s.reverse_speed_mps);
        let heading = pad[2] + (s.lateral_gain * lateral).atan();
        let w = s.heading_gain * wrap_angle(heading - x[2]);
        ([v, w], false)
    }
}

impl PhaseController for Docking {
    fn release(&mut self, i: usize) {
        if i < self.targets.len() {
            self.targets[i] = None;
            self.stages[i] = DockStage::Idle;
            self.approach.release(i);
        }
    }

    #[expect(
        clippy::needless_range_loop,
        reason = "robot i's state is in parallel arrays"
    )]
    fn command(&mut self, obs: &Observation<'_>, out: &mut Vec<[f64; 2]>) -> PhaseStep {
        let _ = self.approach.command(obs, out);
        let mut all = true;
        for i in 0..self.targets.len().min(obs.poses.len()) {
            let Some(pad) = self.targets[i] else {
                out[i] = [0.0, 0.0];
                continue;
            };
            if self.stages[i] == DockStage::Approach && self.approach.arrived(i) {
                self.stages[i] = DockStage::Reverse;
                self.approach.release(i);
            }
            out[i] = match self.stages[i] {
                DockStage::Approach => {
                    all = false;
                    out[i]
                }
                DockStage::Reverse
                    if self.lateral_m(obs.poses[i], pad).abs()
                        > 2.0 * self.settings.redock_lateral_m =>
                {
                    self.stages[i] = DockStage::Approach;
                    self.approach
                        .resume(i, predock_pose(pad, self.settings.predock_m));
                    all = false;
                    [0.0, 0.0]
                }
                DockStage::Reverse => {
                    let (u, there) = self.reverse(obs.poses[i], pad);
                    if there {
                        self.stages[i] = DockStage::Docked;
                    } else {
                        all = false;
                    }
                    u
                }
                DockStage::Docked => {
                    // Another robot's certificate may have pushed it off:
                    // back onto the axis, or round again from the pre-dock
                    // pose when it is too far off to steer back.
                    let (u, there) = self.reverse(obs.poses[i], pad);
                    let lateral_m = self.lateral_m(obs.poses[i], pad);
                    if lateral_m.abs() > self.settings.redock_lateral_m {
                        self.stages[i] = DockStage::Approach;
                        self.approach
                            .resume(i, predock_pose(pad, self.settings.predock_m));
                        all = false;
                        [0.0, 0.0]
                    } else if there {
                        [0.0, 0.0]
                    } else {
                        self.stages[i] = DockStage::Reverse;
                        all = false;
                        u
                    }
                }
                DockStage::Idle => [0.0, 0.0],
            };
        }
        if all {
            PhaseStep::Done
        } else {
            PhaseStep::Drive
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn backing_steers_onto_the_axis_and_stops_short() {
        let d = Docking::new(vec![None], DockSettings::default(), 0);
        let pad = [0.0, -0.945, FRAC_PI_2];
        // 10 cm in front, 1 cm to the pad's left (-x for a pad facing +y).
        let (u, there) = d.reverse([-0.01, -0.845, FRAC_PI_2], pad);
        assert!(!there);
        assert!((u[0] + 0.05).abs() < 1e-12, "backs at the top speed: {u:?}");
        // e = +0.01: aim at heading pi/2 + atan(0.1) > pi/2: turn left.
        assert!(u[1] > 0.0);
        let (u, there) = d.reverse([0.0, -0.945 + 0.006, FRAC_PI_2], pad);
        assert!(there && u == [0.0, 0.0]);
        assert_eq!(predock_pose(pad, 0.2)[1], -0.945 + 0.2);
    }
}
