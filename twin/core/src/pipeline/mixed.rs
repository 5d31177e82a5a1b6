//! Mixed experiments: the physical robots of a run, followed through a
//! [`Fleet`] as kinematic bodies of the contact world.

use super::fleet::{Fleet, FleetRobot, Lost};
use crate::battery::{BatteryState, ReportedPower};
use crate::world::ContactWorld;

/// The physical side of a run.
pub(super) struct Mixed {
    fleet: Box<dyn Fleet>,
    /// Scene indices of the physical robots, in fleet order.
    physical: Vec<usize>,
    state: Vec<FleetRobot>,
    /// Last pose each physical robot was tracked at.
    last_pose: Vec<[f64; 3]>,
    /// Whether each has been tracked yet (its body was placed there).
    seen: Vec<bool>,
    commands: Vec<[f64; 2]>,
    power: Vec<Option<ReportedPower>>,
    pub(super) lost_steps: Vec<u64>,
}

impl Mixed {
    /// Attaches `fleet` for the robots at scene indices `physical`, making
    /// their bodies kinematic.
    pub(super) fn new(
        fleet: Box<dyn Fleet>,
        physical: Vec<usize>,
        world: &mut ContactWorld,
    ) -> Self {
        let last_pose = physical.iter().map(|&i| world.pose(i)).collect();
        for &i in &physical {
            world.make_kinematic(i);
        }
        let n = physical.len();
        Self {
            fleet,
            state: vec![FleetRobot::Lost(Lost::NeverSeen); n],
            last_pose,
            seen: vec![false; n],
            commands: vec![[0.0; 2]; n],
            power: vec![None; n],
            lost_steps: vec![0; n],
            physical,
        }
    }

    /// Scene indices of the physical robots.
    pub(super) fn physical(&self) -> &[usize] {
        &self.physical
    }

    /// The sense stage for physical robots: their tracked pose is both the
    /// twin's truth and what the controller observes (the tracker's own
    /// noise is real). Lost robots stay where they were last seen. Their
    /// bodies are set to move to these poses during the physics step; where a
    /// robot is first seen its body is put, at rest (the scene's pose is
    /// where it was expected, not where it came from).
    pub(super) fn sense(
        &mut self,
        step: u64,
        time_s: f64,
        world: &mut ContactWorld,
        true_poses: &mut [[f64; 3]],
        observed_poses: &mut [[f64; 3]],
        lost: &mut [bool],
    ) {
        self.fleet.observe(step, time_s, &mut self.state);
        for (k, &i) in self.physical.iter().enumerate() {
            match &self.state[k] {
                FleetRobot::Tracked(t) if t.pose.iter().all(|v| v.is_finite()) => {
                    self.last_pose[k] = t.pose;
                    lost[i] = false;
                    if !self.seen[k] {
                        self.seen[k] = true;
                        world.place(i, t.pose);
                    }
                }
                _ => {
                    lost[i] = true;
                    self.lost_steps[k] += 1;
                }
            }
            true_poses[i] = self.last_pose[k];
            observed_poses[i] = self.last_pose[k];
            world.follow(i, self.last_pose[k]);
        }
    }

    /// The physical robots' batteries, as they report them (an entry stays
    /// as it was while nothing is reported).
    pub(super) fn power(&mut self, battery: &mut [BatteryState]) {
        self.fleet.power(&mut self.power);
        for (k, &i) in self.physical.iter().enumerate() {
            if let (Some(p), Some(b)) = (&self.power[k], battery.get_mut(i)) {
                *b = p.state();
            } else if let Some(b) = battery.get_mut(i) {
                b.reported = true;
            }
        }
    }

    /// The actuate stage for physical robots: their safe commands go to the
    /// fleet; lost robots are commanded to stop.
    pub(super) fn actuate(&mut self, step: u64, time_s: f64, safe: &[[f64; 2]], lost: &[bool]) {
        for (k, &i) in self.physical.iter().enumerate() {
            self.commands[k] = if lost[i] { [0.0, 0.0] } else { safe[i] };
        }
        self.fleet.command(step, time_s, &self.commands);
    }

    /// The fleet back, to drive the same robots in another twin.
    pub(super) fn into_fleet(self) -> Box<dyn Fleet> {
        self.fleet
    }

    /// The run ends: the fleet stops every robot.
    pub(super) fn finish(&mut self) {
        self.fleet.finish();
    }
}
