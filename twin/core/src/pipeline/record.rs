//! What one step did, for scoring, recording and tests.

use serde::Serialize;

use super::safety::ActiveRow;
use super::safety_status::SafetyStatus;
use crate::battery::{BatteryState, PowerEvent};
use crate::checks::StepViolations;
use crate::control::CommandKind;
use crate::world::Contact;

/// The stages of a step, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Observe the robots (camera, with noise).
    Sense,
    /// Run the user's controller.
    Control,
    /// Filter commands through the barrier certificates.
    Safety,
    /// Wheel limits, the gap and the motors.
    Actuate,
    /// Advance the contact world.
    Physics,
    /// Contacts, damage, checks.
    Score,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 6] = [
        Stage::Sense,
        Stage::Control,
        Stage::Safety,
        Stage::Actuate,
        Stage::Physics,
        Stage::Score,
    ];

    /// The stage's name, as in docs and recordings.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Stage::Sense => "sense",
            Stage::Control => "control",
            Stage::Safety => "safety",
            Stage::Actuate => "actuate",
            Stage::Physics => "physics",
            Stage::Score => "score",
        }
    }
}

/// Wall-clock seconds spent in each stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    pub sense: f64,
    pub control: f64,
    pub safety: f64,
    pub actuate: f64,
    pub physics: f64,
    pub score: f64,
}

impl StageTimes {
    /// Seconds of `stage`.
    pub fn get_mut(&mut self, stage: Stage) -> &mut f64 {
        match stage {
            Stage::Sense => &mut self.sense,
            Stage::Control => &mut self.control,
            Stage::Safety => &mut self.safety,
            Stage::Actuate => &mut self.actuate,
            Stage::Physics => &mut self.physics,
            Stage::Score => &mut self.score,
        }
    }

    /// Seconds of `stage`.
    #[must_use]
    pub fn get(&self, stage: Stage) -> f64 {
        match stage {
            Stage::Sense => self.sense,
            Stage::Control => self.control,
            Stage::Safety => self.safety,
            Stage::Actuate => self.actuate,
            Stage::Physics => self.physics,
            Stage::Score => self.score,
        }
    }

    /// Sum of all stages (s).
    #[must_use]
    pub fn total(&self) -> f64 {
        self.sense + self.control + self.safety + self.actuate + self.physics + self.score
    }

    /// Adds another set of times.
    pub fn add(&mut self, o: &StageTimes) {
        self.sense += o.sense;
        self.control += o.control;
        self.safety += o.safety;
        self.actuate += o.actuate;
        self.physics += o.physics;
        self.score += o.score;
    }
}

/// One step: the state at its start (time `time_s`), what every stage did,
/// and the state at its end. Per-robot vectors are in scene order.
#[derive(Debug, Clone, Default, Serialize)]
pub struct StepRecord {
    /// Step index `k`, from 0.
    pub step: u64,
    /// `t_k = k dt` (s).
    pub time_s: f64,
    /// True poses `[x_m, y_m, theta_rad]` at `t_k`.
    pub true_poses: Vec<[f64; 3]>,
    /// True velocities `[vx_mps, vy_mps, omega_radps]` at `t_k`.
    pub velocities: Vec<[f64; 3]>,
    /// What the camera reported at `t_k` (what control and safety saw).
    pub observed_poses: Vec<[f64; 3]>,
    /// How the controller's raw commands are to be read.
    #[serde(skip)]
    pub nominal_kind: Option<CommandKind>,
    /// The controller's commands as it returned them.
    pub raw_commands: Vec<[f64; 2]>,
    /// Nominal unicycle commands `[v_mps, omega_radps]` (`u_hat`).
    pub nominal: Vec<[f64; 2]>,
    /// Commands after the safety filter (`u*`).
    pub safe: Vec<[f64; 2]>,
    /// Whether the safety filter changed the robot's command.
    pub modified: Vec<bool>,
    /// Barrier rows active at the safe commands (empty with barriers off).
    pub active_constraints: Vec<ActiveRow>,
    /// `|u* - u_hat|` of the robot's projection-point velocity (m/s).
    pub deviation_mps: Vec<f64>,
    /// Whether a physical robot is lost (stale pose, link down): held at its
    /// last pose and commanded to stop. Always false for virtual robots.
    pub lost: Vec<bool>,
    /// Whether the robot was braked to zero (non-finite command or a failed
    /// filter).
    pub braked: Vec<bool>,
    /// Commands after per-wheel clipping: what the motors executed.
    pub applied: Vec<[f64; 2]>,
    /// Whether the safe command exceeded the wheel limits.
    pub actuator_exceeded: Vec<bool>,
    /// Contacts during the step.
    pub contacts: Vec<Contact>,
    /// Whether each robot touched anything during the step.
    pub in_contact: Vec<bool>,
    /// Damage of each robot during the step (J).
    pub damage_increment_j: Vec<f64>,
    /// Damage of each robot up to the end of the step (J).
    pub damage_j: Vec<f64>,
    /// True poses at `t_{k+1}`.
    pub poses_after: Vec<[f64; 3]>,
    /// End-of-run check violations at `t_{k+1}`.
    pub violations: StepViolations,
    /// Smallest centre distance between two robots at `t_{k+1}` (m).
    pub min_pair_distance_m: Option<f64>,
    /// The safety filter's status this step.
    pub safety_status: SafetyStatus,
    /// Each robot's battery at `t_{k+1}` (empty with batteries off);
    /// physical robots' as they last reported it.
    pub battery: Vec<BatteryState>,
    /// What the batteries reported during the step (the robots' status
    /// texts, cut-offs).
    pub power_events: Vec<PowerEvent>,
    /// Wall-clock time of each stage in this step (s).
    pub stage_time_s: StageTimes,
}

impl StepRecord {
    /// Makes this record a copy of `src`, reusing its vectors' allocations
    /// (a hand-over that copies every step allocates nothing once warm).
    /// Every field is named: a field added to the record and not copied
    /// here does not compile.
    pub fn copy_from(&mut self, src: &StepRecord) {
        let StepRecord {
            step,
            time_s,
            true_poses,
            velocities,
            observed_poses,
            nominal_kind,
            raw_commands,
            nominal,
            safe,
            modified,
            active_constraints,
            deviation_mps,
            lost,
            braked,
            applied,
            actuator_exceeded,
            contacts,
            in_contact,
            damage_increment_j,
            damage_j,
            poses_after,
            violations,
            min_pair_distance_m,
            safety_status,
            battery,
            power_events,
            stage_time_s,
        } = src;
        self.step.clone_from(step);
        self.time_s.clone_from(time_s);
        self.true_poses.clone_from(true_poses);
        self.velocities.clone_from(velocities);
        self.observed_poses.clone_from(observed_poses);
        self.nominal_kind.clone_from(nominal_kind);
        self.raw_commands.clone_from(raw_commands);
        self.nominal.clone_from(nominal);
        self.safe.clone_from(safe);
        self.modified.clone_from(modified);
        self.active_constraints.clone_from(active_constraints);
        self.deviation_mps.clone_from(deviation_mps);
        self.lost.clone_from(lost);
        self.braked.clone_from(braked);
        self.applied.clone_from(applied);
        self.actuator_exceeded.clone_from(actuator_exceeded);
        self.contacts.clone_from(contacts);
        self.in_contact.clone_from(in_contact);
        self.damage_increment_j.clone_from(damage_increment_j);
        self.damage_j.clone_from(damage_j);
        self.poses_after.clone_from(poses_after);
        self.violations.clone_from(violations);
        self.min_pair_distance_m.clone_from(min_pair_distance_m);
        self.safety_status.clone_from(safety_status);
        self.battery.clone_from(battery);
        self.power_events.clone_from(power_events);
        self.stage_time_s.clone_from(stage_time_s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copy_from_gives_the_record_in_the_vectors_it_had() {
        let src = StepRecord {
            step: 7,
            time_s: 0.231,
            true_poses: vec![[1.0, 2.0, 3.0]; 3],
            modified: vec![true, false, true],
            nominal_kind: Some(CommandKind::Unicycle),
            min_pair_distance_m: Some(0.2),
            ..StepRecord::default()
        };
        let mut dst = StepRecord {
            true_poses: Vec::with_capacity(16),
            nominal: vec![[9.0, 9.0]; 5],
            ..StepRecord::default()
        };
        let allocation = dst.true_poses.as_ptr();
        dst.copy_from(&src);
        let json = |r: &StepRecord| serde_json::to_value(r).unwrap();
        assert_eq!(json(&dst), json(&src));
        assert_eq!(dst.nominal_kind, src.nominal_kind);
        assert!(
            dst.nominal.is_empty(),
            "a vector the source has empty is emptied"
        );
        assert_eq!(
            dst.true_poses.as_ptr(),
            allocation,
            "the allocation is reused"
        );
    }
}
