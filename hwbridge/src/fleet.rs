//! The bridge as the twin's [`Fleet`]: `observe` paces the twin in real time and
//! reports each physical robot as tracked or lost; `command` sends the safe
//! commands; `finish` stops every robot; `power` gives their batteries as
//! their heartbeats and status messages report them.

use twin_core::RobotId;
use twin_core::battery::ChargerState;
use twin_core::pipeline::{Fleet, FleetRobot, Lost, ReportedPower, TrackedPose};

use crate::bridge::Bridge;
use crate::events::Condition;

impl Fleet for Bridge {
    fn observe(&mut self, _step: u64, time_s: f64, robots: &mut [FleetRobot]) {
        let observed = Bridge::observe(self, time_s);
        for (slot, o) in robots.iter_mut().zip(&observed) {
            *slot = match (o.condition, o.pose, o.age_s) {
                (Condition::Tracked, Some(pose), Some(age_s)) => {
                    FleetRobot::Tracked(TrackedPose { pose, age_s })
                }
                (Condition::NeverSeen, ..) => FleetRobot::Lost(Lost::NeverSeen),
                (Condition::Stale, ..) => FleetRobot::Lost(Lost::Stale),
                _ => FleetRobot::Lost(Lost::LinkDown),
            };
        }
        // More slots than attached robots: the twin and the registry disagree.
        for slot in robots.iter_mut().skip(observed.len()) {
            *slot = FleetRobot::Lost(Lost::NeverSeen);
        }
    }

    fn command(&mut self, step: u64, _time_s: f64, commands: &[[f64; 2]]) {
        Bridge::command(self, step, commands);
    }

    fn finish(&mut self) {
        Bridge::finish(self);
    }

    fn attach(&mut self, ids: &[RobotId]) -> Result<(), String> {
        // The scene's ids of physical robots are the robots' own (registry) ids.
        let ids: Vec<u32> = ids.iter().map(|id| id.get()).collect();
        Bridge::attach(self, &ids).map_err(|e| e.to_string())?;
        self.wait_ready(None).map_err(|e| e.to_string())
    }

    fn power(&mut self, robots: &mut [Option<ReportedPower>]) {
        let reported = Bridge::power(self);
        for (slot, p) in robots
            .iter_mut()
            .zip(reported.iter().chain(std::iter::repeat(&None)))
        {
            *slot = p.map(|p| ReportedPower {
                voltage_v: p.v_bat_volts,
                current_a: p.i_bat_amps,
                charger: ChargerState::from(p.charger),
            });
        }
    }
}
