//! Physical robots in a mixed experiment: the interface through which the
//! twin sees and drives robots that exist outside it.
//!
//! A scene marks robots `physical` or `virtual`. Virtual robots are
//! simulated; physical ones enter the contact world as kinematic bodies that
//! follow their tracked poses, so barriers, contacts, damage and sensors
//! treat both alike. A [`Fleet`] (e.g. `hwbridge`'s bridge) supplies those
//! poses and carries the twin's safe commands to the real robots.

use crate::RobotId;
use crate::battery::ReportedPower;

/// A physical robot's pose as its tracker (motion capture, camera) reported
/// it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedPose {
    /// `[x_m, y_m, theta_rad]` in the arena frame.
    pub pose: [f64; 3],
    /// Age of the observation at the time it is handed to the twin (s).
    pub age_s: f64,
}

/// Why a physical robot cannot be followed this step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Lost {
    /// No pose has ever been received.
    NeverSeen,
    /// The latest pose is older than the fleet's limit.
    Stale,
    /// The robot's link is down (no heartbeat within the limit).
    LinkDown,
}

/// The state of one physical robot at one step.
#[derive(Debug, Clone, PartialEq)]
pub enum FleetRobot {
    /// Followed: its latest tracked pose.
    Tracked(TrackedPose),
    /// Not followed this step, and why. The twin holds it at its last known
    /// pose (a static obstacle for the others) and commands it to stop.
    Lost(Lost),
}

/// The physical robots of a run, in the order the twin attached them (scene
/// order of the robots whose kind is `physical`).
pub trait Fleet: Send {
    /// The twin's step `step` starts at twin time `time_s`: report every
    /// physical robot. A fleet that runs in real time may block here until
    /// the step is due.
    fn observe(&mut self, step: u64, time_s: f64, robots: &mut [FleetRobot]);

    /// The step's safe commands `[v_mps, omega_radps]` for the physical
    /// robots, same order; lost robots get `[0, 0]`.
    fn command(&mut self, step: u64, time_s: f64, commands: &[[f64; 2]]);

    /// The run ends: stop every robot.
    fn finish(&mut self) {}

    /// From now on the fleet drives the physical robots `ids` (their scene
    /// ids, in the order of the next twin's physical robots), once each is
    /// ready to be followed: for a maintenance cycle, whose robots change
    /// from one experiment to the next. A fleet whose robots are fixed
    /// refuses (the default).
    ///
    /// # Errors
    /// The robots cannot be driven: unknown, or not ready in time.
    fn attach(&mut self, ids: &[RobotId]) -> Result<(), String> {
        Err(format!(
            "this fleet drives a fixed set of robots; cannot attach {ids:?}"
        ))
    }

    /// The physical robots' batteries as they last reported them (their
    /// heartbeats and status messages), same order; `None` where nothing
    /// was reported. The default reports nothing.
    fn power(&mut self, robots: &mut [Option<ReportedPower>]) {
        robots.iter_mut().for_each(|r| *r = None);
    }
}
