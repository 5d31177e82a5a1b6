//! The summary of a run: what `twin run` prints.

use std::collections::BTreeMap;

use serde::Serialize;

use super::record::StageTimes;
use super::safety::EffectiveSafety;
use super::safety_status::SafetyStatus;
use crate::RobotId;
use crate::battery::ChargerState;
use crate::checks::{CheckCounts, CheckVerdict};
use crate::scene::{BarrierMode, BarrierProfile, RobotKind};

/// One robot's share of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotSummary {
    pub id: RobotId,
    pub kind: RobotKind,
    /// `D_i` (J).
    pub damage_j: f64,
    /// `s_i = 1 - D_i / d_i,max`.
    pub safety_score: f64,
    /// Steps in which the safety filter changed its command.
    pub modified_steps: u64,
    /// Steps in which it was braked (non-finite command, failed filter).
    pub braked_steps: u64,
    /// Steps in which a physical robot was lost (stale pose, link down).
    pub lost_steps: u64,
    /// Mean over all steps of `|u* - u_hat|` (m/s, projection point).
    pub mean_deviation_mps: f64,
    /// Largest `|u* - u_hat|` (m/s).
    pub max_deviation_mps: f64,
    /// Pose at the end `[x_m, y_m, theta_rad]`.
    pub final_pose: [f64; 3],
    /// Its battery over the run (absent with batteries off).
    pub battery: Option<BatterySummary>,
}

/// One robot's battery over a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatterySummary {
    /// State of charge at the start.
    pub initial_soc: f64,
    /// State of charge at the end.
    pub final_soc: f64,
    /// Lowest state of charge.
    pub min_soc: f64,
    /// Terminal voltage at the end (V).
    pub final_voltage_v: f64,
    /// The charger's state at the end.
    pub charger: ChargerState,
    /// Simulated seconds spent charging on a pad.
    pub charging_s: f64,
    /// When its cell went flat and cut it off (s), if it did.
    pub cut_off_at_s: Option<f64>,
    /// The state comes from the robot's reports (a physical robot).
    pub reported: bool,
}

/// How the safety filter ran.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetySummary {
    pub enabled: bool,
    pub profile: BarrierProfile,
    pub mode: BarrierMode,
    /// The barrier settings in force, defaults applied (`None`: barriers off).
    pub settings: Option<EffectiveSafety>,
    /// The testbed's own settings, where they filtered some steps (a
    /// maintenance cycle's drive-in and return; see
    /// [`SafetyLayer`](super::safety::SafetyLayer)).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub testbed: Option<EffectiveSafety>,
    /// Steps per status (serialized by name: `solved`, `pass_through`, ...).
    pub status_steps: BTreeMap<SafetyStatus, u64>,
}

/// Everything `twin run` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    pub scene: String,
    pub scene_file: String,
    /// SHA-256 of the scene file.
    pub scene_hash: String,
    pub seed: u64,
    pub steps: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
    /// `D` (J).
    pub damage_j: f64,
    /// `S = 1 - D / D_max`.
    pub safety_score: f64,
    /// `S > 0` and every `s_i > 0`.
    pub may_run_without_barriers: bool,
    pub robots: Vec<RobotSummary>,
    /// Smallest centre distance between two robots over the run (m).
    pub min_pair_distance_m: Option<f64>,
    pub checks: CheckCounts,
    pub verdict: CheckVerdict,
    pub safety: SafetySummary,
    /// Wall-clock seconds per stage over the run.
    pub stage_time_s: StageTimes,
    /// The controller's mistake that ended the run early, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_error: Option<String>,
}
